"""
Launch the COCPG generator (cocpg_node, node name ``cocpg``) with a params file.

``ros2 launch cocpg_ros cocpg.launch.py [params_file:=FILE] [sync:=true|false]
[trajectory:=true|false] [lean:=true|false] [use_sim_time:=true|false] [namespace:=NS]
[lifecycle:=true [autostart:=true|false]]``

- ``params_file``: the ROS params file (default: the shipped config/cocpg.yaml; ``cocpg fit``
  writes one for a wearer).
- ``sync``: ``true`` or ``false`` sets ``sync.enabled`` (lock to the measured gait on
  ``daq/joint_states``); empty (the default) keeps what the params file says.
- ``trajectory``: ``true`` or ``false`` sets ``trajectory.enabled`` (the preview
  ``~/trajectory`` for joint_trajectory_controller or a loop of the lab's own); empty keeps
  the params file's.
- ``lean``: ``true`` sets ``publish_reference: false`` (no ``~/reference`` or ``~/phase``
  per sample: the model stepped in batches, ``~/trajectory`` and ``~/commands`` go on),
  ``false`` sets it true; empty keeps the params file's.
- ``use_sim_time``: follow /clock (the node says so in its log while it waits for it).
- ``namespace``: run the node as ``/NS/cocpg`` (its topics ``/NS/cocpg/reference``, ...) and
  listen for the measured gait on ``/NS/daq/joint_states``; ``/diagnostics`` and ``/clock``
  stay global.  A params file's ``cocpg:`` section still applies.
- ``lifecycle``: ``true`` runs the managed ``cocpg_lifecycle_node`` instead (same name,
  parameters, topics and services, plus the lifecycle services).  With ``autostart:=true``
  (the default) it is configured at once and activated when it reaches ``inactive``; with
  ``autostart:=false`` it waits unconfigured for ``ros2 lifecycle set /cocpg configure`` and
  ``... activate``.  An activation refused (``start_pose: measured`` without a usable
  measurement) leaves it inactive: activate it by hand once the measurement is there.

DDS: unless FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE is set (a
DDS configuration of the user's own, kept as it is), the processes get the shipped Fast DDS
profile config/fastdds.xml (discovery within a fraction of a second; docs/NODE.md).

Stopping: Ctrl-C (or launch's own SIGINT) makes the node blend to the standing pose within
at most 2 s, publishing all along, then exit 0 (``process has finished cleanly``).
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
import yaml

SHARE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # installed or source
NODE_NAME = 'cocpg'
BOOLEANS = {'true': True, 'false': False}
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
# Loaded by Fast DDS from the working directory by itself: the user's, too.
WORKING_DIRECTORY_PROFILES = ('DEFAULT_FASTRTPS_PROFILES.xml', 'DEFAULT_FASTDDS_PROFILES.xml')
DDS_PROFILE = os.path.join(SHARE, 'config', 'fastdds.xml')


def dds_profile():
    """Return the actions that set the shipped Fast DDS profile, unless the user has one."""
    if (any(os.environ.get(n) for n in PROFILE_VARIABLES) or not os.path.isfile(DDS_PROFILE)
            or any(os.path.isfile(n) for n in WORKING_DIRECTORY_PROFILES)):
        return []
    return [SetEnvironmentVariable(n, DDS_PROFILE) for n in PROFILE_VARIABLES]


def namespace_of(context) -> str:
    """Return the ``namespace`` argument as an absolute namespace ('' for none)."""
    ns = LaunchConfiguration('namespace').perform(context).strip().strip('/')
    return f'/{ns}' if ns else ''


def boolean(context, name: str, allow_empty: bool = False):
    """Return the launch argument ``name`` as True/False (None if empty and allowed)."""
    text = LaunchConfiguration(name).perform(context).strip().lower()
    if allow_empty and not text:
        return None
    if text not in BOOLEANS:
        raise ValueError(f'launch argument {name}:={text!r}: use true or false'
                         + (' (or leave it empty)' if allow_empty else ''))
    return BOOLEANS[text]


def params_for_namespace(path: str, ns: str):
    """
    Return the params of node ``cocpg`` in ``path`` as a dict, for a namespaced node.

    A params file's ``cocpg:`` (or ``/cocpg:``) section names the node without a namespace,
    and rcl would not apply it to ``/NS/cocpg``; launch_ros writes a dict for the node's
    full name.  Wildcard sections (``/**``) apply by themselves and are left to the file.
    """
    with open(path, encoding='utf-8') as f:
        data = yaml.safe_load(f) or {}
    out = {}
    for key in (NODE_NAME, '/' + NODE_NAME, f'{ns}/{NODE_NAME}'):
        section = data.get(key) if isinstance(data, dict) else None
        if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
            out.update(section['ros__parameters'])
    return out


def generator(context, *args, **kwargs):
    """Return the cocpg_node action for the performed launch arguments."""
    ns = namespace_of(context)
    params_file = LaunchConfiguration('params_file').perform(context)
    if not os.path.isfile(params_file):
        raise FileNotFoundError(f'launch argument params_file:={params_file}: no such file')
    parameters = [params_file]
    if ns:
        # The node refuses a params file with nothing for it: the file goes to it only if
        # one of its sections applies to /NS/cocpg (a wildcard), its node's own sections as
        # a dict for the full name.
        from cocpg_ros.params_file import matching_sections, ParamsFileError
        own = params_for_namespace(params_file, ns)
        try:
            matching_sections(params_file, NODE_NAME, ns)
        except ParamsFileError as e:
            if not own:
                raise ValueError(f'launch argument params_file:={params_file}: {e}') from None
            parameters = []
        parameters.append(own)
    overrides = {'use_sim_time': boolean(context, 'use_sim_time')}
    sync = boolean(context, 'sync', allow_empty=True)
    if sync is not None:
        overrides['sync.enabled'] = sync
    preview = boolean(context, 'trajectory', allow_empty=True)
    if preview is not None:
        overrides['trajectory.enabled'] = preview
    lean = boolean(context, 'lean', allow_empty=True)
    if lean is not None:
        overrides['publish_reference'] = not lean
    parameters.append(overrides)
    remappings = []
    if ns:  # the measured gait of this namespace (relative: resolved in it)
        remappings = [('/daq/joint_states', 'daq/joint_states')]
    if boolean(context, 'lifecycle'):
        return managed(ns, parameters, remappings, boolean(context, 'autostart'))
    return [Node(package='cocpg_ros', executable='cocpg_node', name=NODE_NAME,
                 namespace=ns or None, output='screen', parameters=parameters,
                 remappings=remappings)]


def managed(ns: str, parameters, remappings, autostart: bool):
    """Return cocpg_lifecycle_node as ``cocpg`` and, with ``autostart``, its transitions."""
    from launch.actions import EmitEvent, RegisterEventHandler
    from launch.events import matches_action
    from launch_ros.actions import LifecycleNode
    from launch_ros.event_handlers import OnStateTransition
    from launch_ros.events.lifecycle import ChangeState
    from lifecycle_msgs.msg import Transition

    node = LifecycleNode(package='cocpg_ros', executable='cocpg_lifecycle_node',
                         name=NODE_NAME, namespace=ns, output='screen',
                         parameters=parameters, remappings=remappings)
    if not autostart:
        return [node]

    def change(transition):
        return EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                           transition_id=transition))
    activate = RegisterEventHandler(OnStateTransition(
        target_lifecycle_node=node, start_state='configuring', goal_state='inactive',
        entities=[change(Transition.TRANSITION_ACTIVATE)]))
    return [node, activate, change(Transition.TRANSITION_CONFIGURE)]


def declare_arguments():
    """Return this file's launch arguments (closed_loop.launch.py passes them on)."""
    return [
        DeclareLaunchArgument('params_file', default_value=os.path.join(
            SHARE, 'config', 'cocpg.yaml'), description='ROS params file for the cocpg node'),
        DeclareLaunchArgument('sync', default_value='', description=(
            'true/false: sync.enabled (lock to the measured gait); empty: as the params file '
            'says')),
        DeclareLaunchArgument('trajectory', default_value='', description=(
            'true/false: trajectory.enabled (the preview ~/trajectory); empty: as the params '
            'file says')),
        DeclareLaunchArgument('lean', default_value='', description=(
            'true: publish_reference false (no ~/reference or ~/phase per sample); false: '
            'true; empty: as the params file says')),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='follow /clock instead of the system clock'),
        DeclareLaunchArgument('namespace', default_value='', description=(
            'namespace of the nodes and their topics (also the /daq topics); empty: none')),
        DeclareLaunchArgument('lifecycle', default_value='false', description=(
            'run cocpg_lifecycle_node (managed: configure, activate) instead of cocpg_node')),
        DeclareLaunchArgument('autostart', default_value='true', description=(
            'with lifecycle:=true: configure and activate at once (false: wait for ros2 '
            'lifecycle set)')),
    ]


def generate_launch_description():
    """Return the launch description: cocpg_node with params_file (default: the shipped)."""
    return LaunchDescription(declare_arguments() + dds_profile()
                             + [OpaqueFunction(function=generator)])
