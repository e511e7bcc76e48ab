<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gaze_intent_core</name>
  <version>0.1.0</version>
  <description>ROS-free core of gaze-based shared autonomy: the gaze device model and Pupil Core source, AoI analysis, intent features, numpy Gaussian HMMs, intent estimators, kappa calibration and metrics, the arbitration core, the gaze-following learner. Imports neither rclpy nor any message package.</description>
  <maintainer email="maintainers@gaze-intent.example.org">Gaze Intent Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-zmq</exec_depend>
  <exec_depend>python3-msgpack</exec_depend>
  <!-- pip-only dependencies (requirements.txt): none; no rosdep keys exist for them -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
