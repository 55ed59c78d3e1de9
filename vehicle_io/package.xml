<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- The ChickenSpeedModulator as a ROS 2 package: its launch file and pod.yaml. The node itself is the chicken-traffic
     CLI (pip install "chicken-traffic[ros]" from this repository), run with rclpy: rosdep cannot install it. -->
<package format="3">
  <name>vehicle_io</name>
  <version>0.1.0</version>
  <description>
    Sequential Chicken between nav2 and the motor driver: modulates nav2's /cmd_vel by the game against the pedestrians
    the pod's yolov8_ros fork detects, under a safety envelope, and publishes /cmd_vel_chicken_modulated and
    /chicken_game_info (the drop-in for the OpenPodcar2 pod's own chicken node).
  </description>
  <maintainer email="maintainers@chicken-traffic.invalid">chicken-traffic contributors</maintainer>
  <license>MIT</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosidl_runtime_py</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>vision_msgs</exec_depend>
  <exec_depend>people_msgs</exec_depend>
  <exec_depend>yolov8_msgs</exec_depend>
  <exec_depend>pod2_msgs</exec_depend>
  <exec_depend>pod2_bringup</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
