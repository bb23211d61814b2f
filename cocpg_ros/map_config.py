"""
The node's output map from its parameters: validated, with the knobs' departure.

The output map's parameters are rows of the node's table (group ``map``): all live;
coefficients, cadence and follow_cadence ramp in over transition_time, a switch of
output_map cross-fades the two maps' outputs; a change is refused with the reason when a
coefficient array is malformed or its curve (at any omega) leaves position_limits; a later
narrowing of position_limits is not refused on account of the curve (the limiter acts and
diagnostics report it).

The knobs (d11, d22, p1, p3, the per-leg trims, the shape) act on the harmonic map from its
departure (cocpg_core/knobs.py): the model parameters in force when the coefficients were
given, at start or with a live change of a coefficient array.  A change of a knob is checked
against position_limits as a change of the map is.

No ROS import here.
"""

import math

from cocpg_core import knobs
from cocpg_core.map_params import (check_within_limits, COEFFICIENT_NAMES, DEPARTURE_OMEGA,
                                   MapConfig)
from cocpg_ros.node_params import names

DEG = math.pi / 180.0
CHECKED_NAMES = names(group='map') | set(knobs.KNOB_NAMES)


def node_map_config(value, changes: dict, limits, params, departure) -> MapConfig:
    """
    Return the output map of the node's parameters (``value(name)``) with ``changes``.

    ``departure``: the one accepted last (None at start); a change of a coefficient array
    makes ``params`` the new one.  Raises ValueError, saying why, for a malformed map or,
    when the map or a knob changes (or at start), a curve outside ``limits`` at some omega.
    """
    if departure is None or set(COEFFICIENT_NAMES) & set(changes):
        departure = params.replace(omega=DEPARTURE_OMEGA)
    try:
        cfg = MapConfig(kind=value('output_map'),
                        coefficients=tuple(value(n) for n in COEFFICIENT_NAMES),
                        cadence=float(value('harmonic.cadence')),
                        follow_cadence=float(value('harmonic.follow_cadence')),
                        departure=departure)
    except TypeError as e:
        raise ValueError(str(e)) from None
    # Computed here, on the executor thread, so that the sample thread finds them cached.
    factors = knobs.basis(departure).factors(params)
    knobs.landmarks(cfg.coefficients)
    if not changes or CHECKED_NAMES & set(changes):
        check_within_limits(cfg, [v / DEG for v in limits.lower],
                            [v / DEG for v in limits.upper], factors)
    return cfg
