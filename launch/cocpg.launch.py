"""Launch the COCPG generator with the shipped (or a given) params file."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Return the launch description: cocpg_node with params_file (default: the shipped)."""
    default_params = os.path.join(get_package_share_directory('cocpg_ros'), 'config',
                                  'cocpg.yaml')
    params = LaunchConfiguration('params_file')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS params file for the cocpg node'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='follow /clock instead of the system clock'),
        Node(package='cocpg_ros', executable='cocpg_node', name='cocpg', output='screen',
             parameters=[params, {'use_sim_time': LaunchConfiguration('use_sim_time')}]),
    ])
