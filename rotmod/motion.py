"""When a record starts to move: the time reference shared by unsynchronised sensors.

Holds :func:`first_distance_time` (when a cumulative distance first exceeds a
threshold after the record's own rest), :func:`time_offset` (the offset between
two clocks from the instant each says the vehicle had rolled the same distance) and
:func:`fitted_time_offset` (that offset refined by fitting a position track's start of
motion to a distance record's: many fixes, not the one that crosses a threshold).
The WID recordings need it: the wheel IMUs and the GNSS file have unsynchronised
clocks, and the car starts from rest (docs/design.md, Evaluation, the WID dataset's README).

Units: s, m.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

MOTION_DISTANCE_M = 0.3  #: distance rolled that marks the start of motion
FIT_SPAN_M = 5.0  #: m: the start of motion fitted runs until the distance record has rolled this far
FIT_REST_S = 2.0  #: s of the rest before the motion that the fit takes in
FIT_LOSS_M = 0.1  #: m: residuals beyond this count less and less (soft L1: a fix that jumped)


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


def fitted_time_offset(t_a: ArrayLike, distance_a: ArrayLike, t_b: ArrayLike, north_b: ArrayLike,
                       east_b: ArrayLike, guess: float, span: float = FIT_SPAN_M,
                       loss_scale: float = FIT_LOSS_M) -> float:
    """Offset (s) to add to clock a (a distance record: a wheel) to read clock b (a position track,
    ``north_b``, ``east_b`` in m at ``t_b``), fitted over the start of motion.

    The track's points from :data:`FIT_REST_S` before record a first moves until it has moved
    ``span`` m (on clock b through ``guess``, :func:`time_offset`'s threshold crossing) are fitted as
    a straight start, ``p(t) = p0 + u(psi) (d_a(t - offset) - d_a(t_rest))``: the rest position
    ``p0``, the direction ``psi`` and the offset, by least squares with a soft-L1 loss of scale
    ``loss_scale`` (m). A threshold crossing dates the motion by one point of each record; a
    receiver that wanders at rest by decimetres before the car moves crosses early. The road's
    curvature over ``span`` (a car pulling out turns in its first metres) bends the start by a
    decimetre, which the loss tolerates. The fit is
    local: from a guess up to half a second early or two late it finds the offset, from one a
    second early the span it takes is mostly rest and it does not.
    Returns ``guess`` when fewer than 8 points fall in the span.
    """
    t_a, d_a = np.asarray(t_a, dtype=float), np.asarray(distance_a, dtype=float)
    t_b = np.asarray(t_b, dtype=float)
    north_b, east_b = np.asarray(north_b, dtype=float), np.asarray(east_b, dtype=float)
    t_rest = first_distance_time(t_a, d_a) - FIT_REST_S
    t_end = first_distance_time(t_a, d_a, span) if np.nanmax(d_a) > span else float(t_a[-1])
    sel = (t_b - guess >= t_rest) & (t_b - guess <= t_end)
    if sel.sum() < 8:
        return guess
    tb, nb, eb = t_b[sel], north_b[sel], east_b[sel]
    d_rest = float(np.interp(t_rest, t_a, d_a))

    def residual(p: NDArray) -> NDArray:
        n0, e0, psi, offset = p
        rolled = np.interp(tb - offset, t_a, d_a) - d_rest
        return np.concatenate([nb - n0 - np.cos(psi) * rolled, eb - e0 - np.sin(psi) * rolled])

    psi0 = float(np.arctan2(eb[-1] - eb[0], nb[-1] - nb[0]))
    fit = least_squares(residual, [nb[0], eb[0], psi0, guess], loss="soft_l1", f_scale=loss_scale)
    return float(fit.x[3])
