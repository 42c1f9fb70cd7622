"""Evaluation figures: asymptotic error estimates, errors against truth, autonomy time.

Holds :func:`asymptotic` (docs/design.md, Why rotate: attitude, velocity and position error growth
from residual gyro and accelerometer errors), :func:`navigation_errors`
(position, velocity and attitude error of a navigation track against truth),
:func:`autonomy_time` (time until the horizontal error first exceeds each
threshold, docs/design.md, Evaluation) and :func:`path_length`.

Units: SI and radians; the figures dictionaries state theirs in their keys.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotmod import earth
from rotmod.frames import euler_from_attitude
from rotmod.types import NavTrack

G_ASYMPTOTIC = 9.81  #: g of the asymptotic estimates, m/s^2 (docs/design.md, Why rotate)


def asymptotic(dw: ArrayLike, da: ArrayLike, t: ArrayLike) -> dict[str, NDArray]:
    """Asymptotic error estimates per axis at time(s) ``t`` (s).

    ``dw`` residual gyro error (rad/s), ``da`` residual accelerometer error (m/s^2):
    ``e = dw t``, ``dV = da t + dw g t^2/2``, ``dS = da t^2/2 + dw g t^3/6``.
    Returns ``e_deg``, ``dV_mps``, ``dS_km`` with shape ``broadcast(t, dw)``.
    """
    dw = np.asarray(dw, dtype=float)
    da = np.asarray(da, dtype=float)
    t = np.asarray(t, dtype=float)[..., None] if np.ndim(t) else float(t)
    g = G_ASYMPTOTIC
    return {
        "e_deg": np.rad2deg(dw * t),
        "dV_mps": da * t + dw * g * t**2 / 2,
        "dS_km": (da * t**2 / 2 + dw * g * t**3 / 6) / 1000.0,
    }


def navigation_errors(nav: NavTrack, truth: NavTrack) -> dict[str, NDArray]:
    """Errors of ``nav`` against ``truth`` at the same instants.

    Returns ``ned_m`` (n, 3), ``horizontal_m`` (n,), ``velocity_mps`` (n, 3, NED) and
    ``attitude_rad`` (n, 3: roll, pitch, yaw of ``C_nb_nav C_nb_true^T`` expressed as
    small angles about the true body axes).
    """
    ned = earth.lla_difference_ned(nav.lat, nav.lon, nav.alt, truth.lat, truth.lon, truth.alt)
    att = (truth.c_nb.inv() * nav.c_nb).as_rotvec()
    return {
        "ned_m": ned,
        "horizontal_m": np.hypot(ned[:, 0], ned[:, 1]),
        "velocity_mps": nav.velocity_n - truth.velocity_n,
        "attitude_rad": att,
        "euler_rad": euler_from_attitude(nav.c_nb) - euler_from_attitude(truth.c_nb),
    }


def autonomy_time(t: ArrayLike, horizontal_error: ArrayLike,
                  thresholds: tuple[float, ...] = (10.0, 50.0, 100.0)) -> dict[float, float | None]:
    """Time from the start of ``t`` until the error first exceeds each threshold (m).

    ``None`` where it never does within the record.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(horizontal_error, dtype=float)
    out: dict[float, float | None] = {}
    for thr in thresholds:
        over = np.nonzero(e > thr)[0]
        out[thr] = float(t[over[0]] - t[0]) if len(over) else None
    return out


def path_length(lat: ArrayLike, lon: ArrayLike, alt: ArrayLike) -> NDArray:
    """Cumulative distance along a track of positions (m), starting at zero."""
    r = earth.lla_to_ecef(lat, lon, alt)
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(r, axis=0), axis=1))])
