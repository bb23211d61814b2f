"""Launch the COCPG generator with the shipped (or a given) params file."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import UnlessCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Return the launch description: cocpg_node with params_file (default: the shipped)."""
    default_params = os.path.join(get_package_share_directory('cocpg_ros'), 'config',
                                  'cocpg.yaml')
    params = LaunchConfiguration('params_file')
    lifecycle_args, lifecycle_actions = lifecycle_variant(params)
    return LaunchDescription(lifecycle_args + [
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS params file for the cocpg node'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='follow /clock instead of the system clock'),
        Node(package='cocpg_ros', executable='cocpg_node', name='cocpg', output='screen',
             parameters=[params, {'use_sim_time': LaunchConfiguration('use_sim_time')}],
             condition=UnlessCondition(LaunchConfiguration('lifecycle'))),
    ] + lifecycle_actions)


# -- issue 14: the lifecycle variant (lifecycle:=true [autostart:=true|false]) ----------------
def lifecycle_variant(params):
    """
    Return (arguments, actions) of ``lifecycle:=true``: cocpg_lifecycle_node as ``cocpg``.

    With ``autostart:=true`` (the default) it is configured at once and activated when it
    reaches ``inactive``; with ``autostart:=false`` it waits unconfigured for
    ``ros2 lifecycle set /cocpg configure`` and ``... activate``.  An activation refused
    (``start_pose: measured`` without a usable measurement) leaves it inactive: activate
    it by hand once the measurement is there.
    """
    from launch.actions import EmitEvent, RegisterEventHandler
    from launch.conditions import IfCondition
    from launch.events import matches_action
    from launch_ros.actions import LifecycleNode
    from launch_ros.event_handlers import OnStateTransition
    from launch_ros.events.lifecycle import ChangeState
    from lifecycle_msgs.msg import Transition

    lifecycle = LaunchConfiguration('lifecycle')
    auto = IfCondition(LaunchConfiguration('autostart'))
    node = LifecycleNode(package='cocpg_ros', executable='cocpg_lifecycle_node', name='cocpg',
                         namespace='', output='screen',
                         parameters=[params, {'use_sim_time':
                                              LaunchConfiguration('use_sim_time')}],
                         condition=IfCondition(lifecycle))
    configure = EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                            transition_id=Transition.TRANSITION_CONFIGURE),
                          condition=auto)
    activate = RegisterEventHandler(OnStateTransition(
        target_lifecycle_node=node, start_state='configuring', goal_state='inactive',
        entities=[EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                              transition_id=Transition.TRANSITION_ACTIVATE))]),
        condition=auto)
    return [
        DeclareLaunchArgument('lifecycle', default_value='false',
                              description='run cocpg_lifecycle_node (managed) instead of '
                                          'cocpg_node'),
        DeclareLaunchArgument('autostart', default_value='true',
                              description='with lifecycle:=true: configure and activate at '
                                          'once (false: wait for ros2 lifecycle set)'),
    ], [node, activate, configure]
# -- end issue 14 --
