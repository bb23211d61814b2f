"""
The Fast DDS profile of the cocpg processes (config/fastdds.xml), unless the user has one.

Fast DDS reads an XML profiles file named by an environment variable when a process creates
its first participant: ``FASTRTPS_DEFAULT_PROFILES_FILE`` (Fast DDS 2.x, ROS 2 Jazzy) or
``FASTDDS_DEFAULT_PROFILES_FILE`` (Fast DDS 3).  :func:`environment` returns an environment
with both set to the shipped profile, and :func:`use_in_this_process` sets them in this
process, but only where neither is set already: a user's own DDS configuration is kept as
it is (either variable set, or a ``DEFAULT_FASTRTPS_PROFILES.xml`` /
``DEFAULT_FASTDDS_PROFILES.xml`` in the working directory, which Fast DDS loads by itself).
No ROS import, so that it can run before rclpy creates anything.
"""

import os
from typing import Dict, Mapping, Optional

PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
PROFILE_NAME = 'fastdds.xml'
# Files Fast DDS 2 and 3 load from the working directory when present.
WORKING_DIRECTORY_FILES = ('DEFAULT_FASTRTPS_PROFILES.xml', 'DEFAULT_FASTDDS_PROFILES.xml')


def profile_path() -> str:
    """Return the path of the shipped profile: config/ of the source tree or the share."""
    here = os.path.dirname(os.path.abspath(__file__))
    source = os.path.join(os.path.dirname(here), 'config', PROFILE_NAME)
    if os.path.isfile(source):
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory('cocpg_ros'), 'config', PROFILE_NAME)
    except (ImportError, LookupError, ValueError):
        return source


def user_profile(env: Optional[Mapping[str, str]] = None,
                 cwd: Optional[str] = None) -> Optional[str]:
    """Return the user's profiles file (either variable, or one in ``cwd``), or None."""
    env = os.environ if env is None else env
    for name in PROFILE_VARIABLES:
        if env.get(name):
            return env[name]
    for name in WORKING_DIRECTORY_FILES:
        path = os.path.join(os.getcwd() if cwd is None else cwd, name)
        if os.path.isfile(path):
            return path
    return None


def settings(env: Optional[Mapping[str, str]] = None,
             cwd: Optional[str] = None) -> Dict[str, str]:
    """Return the variables to add to ``env`` (default os.environ): {} if the user has one."""
    if user_profile(env, cwd) is not None:
        return {}
    path = profile_path()
    if not os.path.isfile(path):
        return {}
    return {name: path for name in PROFILE_VARIABLES}


def environment(env: Optional[Mapping[str, str]] = None,
                cwd: Optional[str] = None) -> Dict[str, str]:
    """Return a copy of ``env`` (default os.environ) with the profile set where not set."""
    out = dict(os.environ if env is None else env)
    out.update(settings(out, cwd))
    return out


def use_in_this_process() -> Optional[str]:
    """Set the profile for this process (before rclpy.init); return the file in force."""
    os.environ.update(settings())
    return user_profile()
