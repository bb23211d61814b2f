"""ament_python package cocpg_ros: the COCPG gait generator, its tools and bags."""

import glob
import os

from setuptools import setup

package_name = 'cocpg_ros'


def tree(share_dir, src_dir):
    """Return data_files entries installing every file under src_dir below share_dir."""
    out = []
    for root, _dirs, files in os.walk(src_dir):
        paths = [os.path.join(root, f) for f in files]
        if paths:
            out.append((os.path.join(share_dir, root), paths))
    return out


share = os.path.join('share', package_name)
setup(
    name=package_name,
    version='0.1.0',
    packages=['cocpg_core', 'cocpg_core.sim', 'cocpg_core.sync', 'cocpg_ros'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        (share, ['package.xml']),
        (os.path.join(share, 'config'), glob.glob('config/*.yaml') + glob.glob('config/*.xml')),
        (os.path.join(share, 'launch'), glob.glob('launch/*.py')),
    ] + tree(share, 'bags'),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='cocpg developers',
    maintainer_email='cocpg@example.org',
    description='Cardioid-oscillator CPG (Fu et al. 2024) hip and knee reference trajectories '
                'for lower-limb exoskeletons.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            # Through cocpg_ros.entry: a Ctrl-C during the imports stops cleanly too.
            'cocpg = cocpg_ros.entry:cocpg',
            'cocpg_node = cocpg_ros.entry:cocpg_node',
            'cocpg_lifecycle_node = cocpg_ros.entry:cocpg_lifecycle_node',
            'daq_node = cocpg_ros.entry:daq_node',
            'preview_follower = cocpg_ros.entry:preview_follower',
        ],
    },
)
