"""The ChickenSpeedModulator on the OpenPodcar2 pod, in place of the pod's own chicken node.

    ros2 launch vehicle_io pod_chicken.launch.py [config:=/path/to/pod.yaml] [start_steering:=false]

Starts ``chicken-traffic ros-bridge --config pod.yaml`` (``vehicle_io/pod.yaml`` beside this directory by
default) and the pod's Twist consumer, pod2_bringup's ``Podcar_Steer_node.py`` (it turns a Twist into the
AckermannDrive its motor driver ``Podcar_motor_driver.py`` takes, and the steering commands), with its ``/cmd_vel``
remapped to ``/cmd_vel_chicken_modulated``: the motor driver then moves only on the node's output. The node's
backend is rclpy where the CLI's Python imports it (Jazzy), else Cyclone DDS: on Humble, whose rclpy is Python
3.10's, the pod's nodes must then run ``RMW_IMPLEMENTATION=rmw_cyclonedds_cpp``.
Set ``start_steering:=false`` when the pod's own bringup starts that node already remapped.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, ThisLaunchFileDir
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([
        DeclareLaunchArgument("config", default_value=PathJoinSubstitution([ThisLaunchFileDir(), "..", "pod.yaml"]),
                              description="the node's settings (vehicle_io/pod.yaml)"),
        DeclareLaunchArgument("start_steering", default_value="true",
                              description="start pod2_bringup's Podcar_Steer_node.py with /cmd_vel remapped to the node's output"),
        ExecuteProcess(name="chicken_speed_modulator", output="screen",
                       cmd=["chicken-traffic", "ros-bridge", "--config", LaunchConfiguration("config")]),
        Node(package="pod2_bringup", executable="Podcar_Steer_node.py", name="Podcar_Steer_control", output="screen",
             remappings=[("/cmd_vel", "/cmd_vel_chicken_modulated")], condition=IfCondition(LaunchConfiguration("start_steering"))),
    ])
