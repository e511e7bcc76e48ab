<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gaze_intent_experiments</name>
  <version>0.1.0</version>
  <description>Offline drivers: the fast in-process data generator, dataset reading, GHMM training, evaluation and reports, the closed-loop experiment, operator calibration, the gaze-following experiment, the main job (run_main).</description>
  <maintainer email="maintainers@gaze-intent.example.org">Gaze Intent Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>gaze_intent_msgs</exec_depend>
  <exec_depend>gaze_intent_core</exec_depend>
  <exec_depend>gaze_intent_nodes</exec_depend>
  <exec_depend>teleop_sim_node</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pip-only dependencies (requirements.txt): rosbags; no rosdep keys exist for them -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
