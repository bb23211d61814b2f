"""The closed-loop bench in a full ROS install: DAQ replay, generator and recorder."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Return daq_node (a bag), cocpg_node (params_file) and cocpg record (into out_bag)."""
    share = get_package_share_directory('cocpg_ros')
    return LaunchDescription([
        DeclareLaunchArgument('bag', default_value=os.path.join(
            share, 'bags', 'gaitprint_healthy_young'), description='recording to replay'),
        DeclareLaunchArgument('params_file', default_value=os.path.join(
            share, 'config', 'cocpg.yaml'), description='params file of the generator'),
        DeclareLaunchArgument('out_bag', default_value='closed_loop_bag',
                              description='bag to record into (must not exist)'),
        Node(package='cocpg_ros', executable='daq_node', name='daq', output='screen',
             parameters=[{'bag': LaunchConfiguration('bag')}]),
        Node(package='cocpg_ros', executable='cocpg_node', name='cocpg', output='screen',
             parameters=[LaunchConfiguration('params_file')]),
        ExecuteProcess(cmd=['ros2', 'run', 'cocpg_ros', 'cocpg', 'record', '-o',
                            LaunchConfiguration('out_bag')], output='screen'),
    ])
