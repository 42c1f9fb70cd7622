"""Initial alignment: levelling from the accelerometers, heading given or from GNSS.

Holds :func:`level` (roll and pitch from a mean specific force), :func:`align`
(``C_nb`` from body increments over a static period and a heading) and
:func:`heading_from_track` (course from the first GNSS displacement). MEMS gyros
cannot find north by gyrocompassing (the Earth rate is far below their bias), so
heading comes from outside.

Body FRD: at rest and level the specific force is ``(0, 0, -g)``. Angles in rad.
Reference: Groves 2nd ed. §5.6.2 (levelling).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from rotmod import earth
from rotmod.frames import attitude_from_euler


def level(f_b: ArrayLike) -> tuple[float, float]:
    """Roll and pitch (rad) from the mean specific force ``f_b`` (m/s^2, body FRD)."""
    f = np.asarray(f_b, dtype=float)
    roll = float(np.arctan2(-f[1], -f[2]))
    pitch = float(np.arctan2(f[0], np.hypot(f[1], f[2])))
    return roll, pitch


def align(dtheta_b: ArrayLike, dv_b: ArrayLike, heading: float) -> Rotation:
    """``C_nb`` from body increments over a period at rest (rad, m/s, (n, 3)) and a heading.

    Each velocity increment is in the body frame at the start of its step, which
    turns with the Earth during the step; rotating it by half the step's rotation
    refers it to mid-step, removing a tilt of ``Earth rate * step / 2`` (18 urad for
    a 0.5 s step) from the levelling.
    """
    half = Rotation.from_rotvec(0.5 * np.atleast_2d(np.asarray(dtheta_b, dtype=float)))
    f = half.inv().apply(np.atleast_2d(np.asarray(dv_b, dtype=float))).sum(axis=0)
    roll, pitch = level(f)
    return attitude_from_euler(roll, pitch, heading)


def heading_from_track(lat: ArrayLike, lon: ArrayLike, min_distance: float = 10.0) -> float:
    """Course (rad) from the first fix to the first one at least ``min_distance`` m away."""
    lat = np.asarray(lat, dtype=float)
    lon = np.asarray(lon, dtype=float)
    d = earth.lla_difference_ned(lat, lon, 0.0, lat[0], lon[0], 0.0)
    far = np.nonzero(np.hypot(d[:, 0], d[:, 1]) >= min_distance)[0]
    if len(far) == 0:
        raise ValueError(f"the track never moves {min_distance} m from its start")
    n, e = d[far[0], 0], d[far[0], 1]
    return float(np.arctan2(e, n))
