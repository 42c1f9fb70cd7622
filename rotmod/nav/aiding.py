"""Measurement models of the aiding filter: what each update says about the error state.

Each function returns ``(residual, H, R)`` for :meth:`rotmod.nav.ekf.ErrorStateFilter.update`,
with ``residual = predicted - measured = H dx + noise`` and ``dx`` "estimated minus
true" (see :mod:`rotmod.nav.ekf`). Velocities are those of the navigated point (the
wheel hub, the platform centre); body frame FRD; NED; SI units.

- :func:`nhc` the non-holonomic constraint: a wheel centre (and a car's rear axle)
  moves neither sideways nor up;
- :func:`odometry` the distance the wheel rolled over the increment, ``turn r (1 + k)``;
- :func:`zupt`, :func:`zaru` zero velocity and zero angular rate at a stop;
- :func:`sensor_sums` a revolution's sensor-frame gyro sums: the cross-axis biases and
  the spin axis's tilt, where modulation cancels both from the increments;
- :func:`position_fix` a GNSS position, the antenna's lever arm included.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rotmod.nav.ekf import ATT, BG, POS, RADIUS, SPIN, VEL, FilterSettings, N, skew


def _body_velocity_rows(c_nb: NDArray, v_n: NDArray) -> NDArray:
    """``d v_b / d dx`` (3 x N): ``v_b = C_bn v_n`` with velocity and attitude errors."""
    H = np.zeros((3, N))
    c_bn = c_nb.T
    H[:, VEL] = c_bn
    H[:, ATT] = -c_bn @ skew(v_n)
    return H


def nhc(c_nb: NDArray, v_n: NDArray, s: FilterSettings) -> tuple[NDArray, NDArray, NDArray]:
    """Sideways and vertical body velocity are zero."""
    v_b = c_nb.T @ v_n
    return v_b[1:], _body_velocity_rows(c_nb, v_n)[1:], np.eye(2) * s.nhc**2


def odometry(c_nb: NDArray, v_n: NDArray, rolled_speed: float, radius_scale: float, s: FilterSettings
             ) -> tuple[NDArray, NDArray, NDArray]:
    """Forward body velocity equals the wheel's rolling speed ``rolled_speed (1 + k)``.

    ``rolled_speed`` (m/s, forward positive) is the nominal radius times the turn over
    the increment's duration; ``v_n`` the navigation's mean velocity over it.
    """
    H = _body_velocity_rows(c_nb, v_n)[:1]
    H[0, RADIUS] = -rolled_speed
    predicted = (c_nb.T @ v_n)[0]
    sigma = s.odometry + s.odometry_share * abs(rolled_speed)
    return np.array([predicted - rolled_speed * (1.0 + radius_scale)]), H, np.array([[sigma**2]])


def zupt(v_n: NDArray, s: FilterSettings) -> tuple[NDArray, NDArray, NDArray]:
    """The vehicle stands still: NED velocity zero."""
    H = np.zeros((3, N))
    H[:, VEL] = np.eye(3)
    return np.array(v_n, dtype=float), H, np.eye(3) * s.zupt**2


def zaru(residual: NDArray, bias_h: NDArray, duration: float, s: FilterSettings, axle: bool = False
         ) -> tuple[NDArray, NDArray, NDArray]:
    """The vehicle does not turn: what the gyros show beyond the Earth's rotation is bias.

    ``residual`` (rad, mount x, y, z) is the bias-corrected increment, the modulation
    turn off, less the Earth and transport rotation; ``bias_h`` the sensor-to-mount bias
    map. ``axle``: the axle's component too. Only without an index sensor: with one, the
    axle component at a stop carries the module's held-angle error, which the next pulse
    takes back, and is no measure of the bias.
    """
    k = 3 if axle else 2
    H = np.zeros((k, N))
    H[:, BG] = -bias_h[:k] * duration
    sigma = s.zaru * duration + s.gyro_noise * np.sqrt(duration)
    return np.asarray(residual, dtype=float)[:k], H, np.eye(k) * sigma**2


def sensor_sums(sums: NDArray, vehicle_m: NDArray, bias: NDArray, tilt: NDArray, bias_xy_map: NDArray,
                duration: float, turn: float, s: FilterSettings) -> tuple[NDArray, NDArray, NDArray]:
    """An increment's cross-axis sensor-frame gyro sums: ``b T + m turn + M^T w``.

    ``sums`` (rad, x and y) as the module sent them; ``vehicle_m`` (rad, mount x and y)
    the vehicle's rotation over the increment with the estimated biases taken off;
    ``bias``, ``tilt`` the estimates (rad/s, rad); ``bias_xy_map`` the 2 x 2 mean sensor
    rotation ``M``. Over a full revolution ``M`` is zero and the sums are the bias and the
    spin axis's tilt alone; held still, the increment itself carries the same bias (no
    information); in between, the part ``I - M^T M`` of it.
    """
    M = bias_xy_map
    predicted = bias * duration + tilt * turn + M.T @ vehicle_m
    H = np.zeros((2, N))
    share = np.eye(2) - M.T @ M
    H[:, BG.start:BG.start + 2] = share * duration
    H[:, SPIN] = share * turn
    sigma = s.sensor_sums + 0.1 * float(np.linalg.norm(vehicle_m))  # the mean-rotation model's error
    return predicted - np.asarray(sums, dtype=float), H, np.eye(2) * sigma**2


def position_fix(predicted_minus_fix_ned: NDArray, c_nb: NDArray, lever_b: NDArray, sigma_h: float,
                 sigma_v: float) -> tuple[NDArray, NDArray, NDArray]:
    """A GNSS position: ``predicted_minus_fix_ned`` (m) is the antenna's predicted position
    (navigated point plus ``C_nb lever_b``) less the fix, in NED."""
    H = np.zeros((3, N))
    H[:, POS] = np.eye(3)
    H[:, ATT] = skew(c_nb @ np.asarray(lever_b, dtype=float))
    return np.asarray(predicted_minus_fix_ned, dtype=float), H, np.diag([sigma_h**2, sigma_h**2, sigma_v**2])
