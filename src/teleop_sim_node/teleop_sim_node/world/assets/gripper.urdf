<?xml version="1.0"?>
<!-- Floating parallel gripper of the gripper world (teleop_sim_node/world/sim.py).
     The root link frame is the tool-centre point (TCP, docs/CONVENTIONS.md): the midpoint
     between the fingertips, +z up toward the wrist, fingers closing along +-y.
     Wrist flange top at z = 0.16 m (paper §3.2: "about 16 cm from the wrist to the midpoint
     between the fingers"). Each finger joint is the y of its inner pad face, so the opening
     is q_left + q_right; 0.07 m each opens 0.14 m, wide enough for the 0.10 m cylinders.
     The geometry here must match GRIPPER_BOXES in sim.py (the AoI mesh of the effector). -->
<robot name="parallel_gripper">
  <link name="tcp">
    <inertial>
      <origin xyz="0 0 0.12"/>
      <mass value="0.5"/>
      <inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0015"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.11"/>
      <geometry><box size="0.05 0.18 0.03"/></geometry>
      <material name="grey"><color rgba="0.55 0.55 0.6 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.11"/>
      <geometry><box size="0.05 0.18 0.03"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.1425"/>
      <geometry><box size="0.04 0.04 0.035"/></geometry>
      <material name="dark"><color rgba="0.3 0.3 0.35 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.1425"/>
      <geometry><box size="0.04 0.04 0.035"/></geometry>
    </collision>
  </link>

  <link name="finger_left">
    <inertial>
      <origin xyz="0 0.0075 0"/>
      <mass value="0.05"/>
      <inertia ixx="4.2e-5" ixy="0" ixz="0" iyy="4.4e-5" iyz="0" izz="3.5e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 0.0075 0"/>
      <geometry><box size="0.025 0.015 0.10"/></geometry>
      <material name="dark"><color rgba="0.3 0.3 0.35 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0.0075 0"/>
      <geometry><box size="0.025 0.015 0.10"/></geometry>
    </collision>
  </link>
  <joint name="finger_left_joint" type="prismatic">
    <parent link="tcp"/>
    <child link="finger_left"/>
    <origin xyz="0 0 0.045"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.07" effort="40" velocity="0.3"/>
  </joint>

  <link name="finger_right">
    <inertial>
      <origin xyz="0 -0.0075 0"/>
      <mass value="0.05"/>
      <inertia ixx="4.2e-5" ixy="0" ixz="0" iyy="4.4e-5" iyz="0" izz="3.5e-6"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.0075 0"/>
      <geometry><box size="0.025 0.015 0.10"/></geometry>
      <material name="dark"><color rgba="0.3 0.3 0.35 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 -0.0075 0"/>
      <geometry><box size="0.025 0.015 0.10"/></geometry>
    </collision>
  </link>
  <joint name="finger_right_joint" type="prismatic">
    <parent link="tcp"/>
    <child link="finger_right"/>
    <origin xyz="0 0 0.045"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.07" effort="40" velocity="0.3"/>
  </joint>
</robot>
