"""
cocpg_core: the cardioid-oscillator CPG of Fu et al. 2024 (numpy/scipy only, no ROS).

Fu Q, Luo T, Cui T, Ma X, Liang S, Huang Y, Wang S (2024). Cardioid oscillator-based
pattern generator for imitating the time-ratio-asymmetrical behavior of the lower limb
exoskeleton. Front. Neurobot. 18:1379906. doi:10.3389/fnbot.2024.1379906
"""

from .cycle import locked_cycle, LockedCycle, rhs, time_scale
from .generator import Generator
from .model import field, joint_angles, joint_velocities, STATE_LIMIT
from .params import CocpgParams, PARAM_SPECS, SPECS

__all__ = [
    'CocpgParams', 'Generator', 'LockedCycle', 'PARAM_SPECS', 'SPECS', 'STATE_LIMIT',
    'field', 'joint_angles', 'joint_velocities', 'locked_cycle', 'rhs', 'time_scale',
]
