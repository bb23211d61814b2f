"""
The closed-loop bench: DAQ replay (daq_node), generator (cocpg_node) and recorder.

``ros2 launch cocpg_ros closed_loop.launch.py [bag:=BAG] [speed:=1.0] [out_bag:=DIR]
[params_file:=FILE] [sync:=true|false] [use_sim_time:=true|false] [namespace:=NS]``

- ``bag``: the recording daq_node replays (default: the shipped GaitPrint walk), at
  ``speed`` times real time;
- ``params_file``, ``sync``, ``use_sim_time``, ``namespace``: as in cocpg.launch.py (whose
  arguments and generator this file takes over); ``namespace`` moves the /daq topics and the
  recorder's too;
- ``out_bag``: the bag ``cocpg record`` writes (must not exist): the generator's
  ``cocpg/reference``, ``cocpg/phase``, ``cocpg/sync`` and the replay's ``daq/joint_states``.

DDS: the shipped Fast DDS profile, as in cocpg.launch.py (unless the user has one).

Every process is a launch_ros ``Node``, so launch's SIGINT reaches each of them (``ros2 run``
would not pass it on).  Shutdown order, on Ctrl-C or any launch shutdown: all three get
SIGINT at once; daq_node stops at once; cocpg_node blends to the standing pose within at
most 2 s and exits; the recorder (``--linger``) records on while the generator's and the
replay's topics still have a publisher, for at most ``LINGER_S``, then closes the bag.  So the
bag ends with the generator's last samples (the standing pose), and everything is over well
before launch would escalate to SIGTERM (5 s).
"""

import importlib.util
import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

HERE = os.path.dirname(os.path.abspath(__file__))
SHARE = os.path.dirname(HERE)  # installed (share/cocpg_ros) or the source tree
LINGER_S = 4.0  # the recorder's longest wait for the generator after the stop signal (s)
RECORDED = ('cocpg/reference', 'cocpg/phase', 'cocpg/sync', 'daq/joint_states')


def _generator_launch():
    """Return the module of cocpg.launch.py beside this file (its arguments, its node)."""
    spec = importlib.util.spec_from_file_location('cocpg_generator_launch',
                                                  os.path.join(HERE, 'cocpg.launch.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GENERATOR = _generator_launch()


def replay_and_recorder(context, *args, **kwargs):
    """Return the daq_node and recorder actions for the performed launch arguments."""
    ns = GENERATOR.namespace_of(context)
    text = LaunchConfiguration('speed').perform(context)
    try:
        speed = float(text)
    except ValueError:
        raise ValueError(f'launch argument speed:={text!r}: a number, times real time '
                         '(e.g. 1.0)') from None
    sim = GENERATOR.boolean(context, 'use_sim_time')
    remappings = []
    if ns:  # relative names: resolved in the node's namespace
        remappings = [('/daq/joint_states', 'daq/joint_states'),
                      ('/daq/heel_contact', 'daq/heel_contact')]
    daq = Node(package='cocpg_ros', executable='daq_node', name='daq', namespace=ns or None,
               output='screen', remappings=remappings, parameters=[{
                   'bag': LaunchConfiguration('bag').perform(context), 'speed': speed,
                   'use_sim_time': sim}])
    recorder = Node(package='cocpg_ros', executable='cocpg', name='recorder',
                    namespace=ns or None, output='screen', arguments=[
                        'record', '-o', LaunchConfiguration('out_bag').perform(context),
                        '--linger', str(LINGER_S), *RECORDED])
    return [daq, recorder]


def generate_launch_description():
    """Return daq_node (bag, speed), cocpg_node (params_file, sync) and cocpg record."""
    return LaunchDescription(GENERATOR.declare_arguments() + GENERATOR.dds_profile() + [
        DeclareLaunchArgument('bag', default_value=os.path.join(
            SHARE, 'bags', 'gaitprint_healthy_young'), description='recording to replay'),
        DeclareLaunchArgument('speed', default_value='1.0',
                              description='replay speed, times real time'),
        DeclareLaunchArgument('out_bag', default_value='closed_loop_bag',
                              description='bag to record into (must not exist)'),
        OpaqueFunction(function=GENERATOR.generator),
        OpaqueFunction(function=replay_and_recorder),
    ])
