<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>exosuit_control</name>
  <version>0.1.0</version>
  <description>
    Adaptive gravity compensation (AGC) of a cable-driven elbow soft exosuit: simulated arm plant,
    AGC controller, cable transmission and metabolic monitor as rclpy nodes.
  </description>
  <maintainer email="exosuit-control@example.org">exosuit_control developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- The mcap Python package (requirements.txt pins it). rosdistro has no key for it alone;
       mcap-ros2-support, the same project's ROS 2 layer, is the key that installs it. -->
  <exec_depend>mcap-ros2-support</exec_depend>
  <!-- launch/exosuit.launch.py, for ros2 launch on a full ROS install. -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
