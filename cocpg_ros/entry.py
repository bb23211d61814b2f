"""
The console scripts' entry points (setup.py): a Ctrl-C while Python still imports is a stop too.

``cocpg_node``, ``cocpg_lifecycle_node``, ``daq_node`` and ``cocpg`` (what ``ros2 run`` and
``ros2 launch`` start) import numpy, rclpy and the node for a second or more, several on a
loaded machine; a SIGINT or SIGTERM then used to end in a KeyboardInterrupt traceback.
Here the stop handlers (:mod:`cocpg_ros.stop_signals`, which imports nothing heavy) are
installed first, a signal during the imports ends the process with status 0, and the real
entry point installs its own.  Each process also takes the shipped Fast DDS profile
(config/fastdds.xml: discovery within a fraction of a second) unless the user has one
(cocpg_ros/dds_profile.py).
"""

import importlib

from cocpg_ros.stop_signals import exit_now

# The processes of run_node (cocpg_ros/fixed_rate.py): they end at once when it returns.
RUN_NODE_MODULES = ('cocpg_ros.cocpg_node', 'cocpg_ros.lifecycle_node', 'cocpg_ros.daq_node')


def _run(module: str) -> int:
    from cocpg_ros import dds_profile
    from cocpg_ros.stop_signals import StopRequested, StopSignals
    dds_profile.use_in_this_process()
    early = StopSignals().install()
    early.interruptible = True
    try:
        main = importlib.import_module(module).main
    except StopRequested:
        early.ignore_from_now()
        return 0
    finally:
        early.interruptible = False
    if early.requested:
        early.ignore_from_now()
        return 0
    early.restore()
    status = main()
    if module in RUN_NODE_MODULES:
        exit_now(status)  # the node has stopped: no finalization to wait for
    return status


def cocpg_node() -> int:
    """Run the generator node (its main in cocpg_ros/cocpg_node.py)."""
    return _run('cocpg_ros.cocpg_node')


def cocpg_lifecycle_node() -> int:
    """Run the managed generator node (its main in cocpg_ros/lifecycle_node.py)."""
    return _run('cocpg_ros.lifecycle_node')


def daq_node() -> int:
    """Run the DAQ replay node (its main in cocpg_ros/daq_node.py)."""
    return _run('cocpg_ros.daq_node')


def preview_follower() -> int:
    """Run the example controller of the preview (cocpg_ros/preview_follower.py)."""
    return _run('cocpg_ros.preview_follower')


def cocpg() -> int:
    """Run the cocpg command line (cocpg_ros.cli.main)."""
    return _run('cocpg_ros.cli')
