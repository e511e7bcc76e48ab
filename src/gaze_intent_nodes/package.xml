<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gaze_intent_nodes</name>
  <version>0.1.0</version>
  <description>The ROS 2 layer: QoS and the topic table, node helpers, message converters, bag schema/writer/recovery, live view, the thin nodes (eye tracker, intent estimator, arbitration, bag recorder/player, live view) and graph tools.</description>
  <maintainer email="maintainers@gaze-intent.example.org">Gaze Intent Maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>gaze_intent_msgs</exec_depend>
  <exec_depend>gaze_intent_core</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pip-only dependencies (requirements.txt): rosbags, foxglove-sdk; no rosdep keys exist for them -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
