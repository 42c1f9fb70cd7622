"""When a record starts to move: the time reference shared by unsynchronised sensors.

Holds :func:`first_distance_time` (when a cumulative distance first exceeds a
threshold after the record's own rest) and :func:`time_offset` (the offset between
two clocks from the instant each says the vehicle had rolled the same distance).
The WID recordings need it: the wheel IMUs and the GNSS file have unsynchronised
clocks, and the car starts from rest (DESIGN §6, the WID README).

Units: s, m.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

MOTION_DISTANCE_M = 0.3  #: distance rolled that marks the start of motion


def first_distance_time(t: ArrayLike, distance: ArrayLike, threshold: float = MOTION_DISTANCE_M) -> float:
    """First time (s) at which ``distance`` (m, cumulative from rest) exceeds ``threshold``.

    Interpolated between samples; ``ValueError`` when it never does.
    """
    t = np.asarray(t, dtype=float)
    d = np.asarray(distance, dtype=float)
    above = np.nonzero(d > threshold)[0]
    if len(above) == 0:
        raise ValueError(f"the record never moves {threshold} m")
    k = int(above[0])
    if k == 0:
        return float(t[0])
    return float(np.interp(threshold, [d[k - 1], d[k]], [t[k - 1], t[k]]))


def time_offset(t_a: ArrayLike, distance_a: ArrayLike, t_b: ArrayLike, distance_b: ArrayLike,
                threshold: float = MOTION_DISTANCE_M) -> float:
    """Offset (s) to add to clock a to read clock b: both at the first ``threshold`` m of motion."""
    return first_distance_time(t_b, distance_b, threshold) - first_distance_time(t_a, distance_a, threshold)
