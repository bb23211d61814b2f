"""
The sync's offline simulator and the degraded recordings it is judged on.

For the tests and ``benchmarks/bench_sync.py``: nothing that users run imports it.  The
metrics of a run are :mod:`cocpg_core.locking`'s, the same ``cocpg evaluate`` uses.
"""

from .degrade import (add_noise, CONDITIONS, cycle_stream, degrade, flatten_maxima,
                      offset_left, ramp_speeds, read_fda_children, rp_speed, speeds_of,
                      warp_strides)
from .replay import Fault, Replay, run_times, simulate
from ..locking import (heel_strikes, hip_peaks, LOCK_TOLERANCE, phase_errors, run_figures,
                       stride_frequency, strides_to_lock, sync_figures)
from ..sync import wrap

__all__ = ['add_noise', 'CONDITIONS', 'cycle_stream', 'degrade', 'Fault', 'flatten_maxima',
           'heel_strikes', 'hip_peaks', 'LOCK_TOLERANCE', 'offset_left', 'phase_errors',
           'ramp_speeds', 'read_fda_children', 'Replay', 'rp_speed', 'run_figures', 'run_times',
           'simulate', 'speeds_of', 'stride_frequency', 'strides_to_lock', 'sync_figures',
           'warp_strides', 'wrap']
