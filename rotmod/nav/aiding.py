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

import math

import numpy as np
from numpy.typing import NDArray

from rotmod.frames import cross3
from rotmod.nav.ekf import ATT, BG, POS, RADIUS, SCALE, SPIN, VEL, FilterSettings, N, skew

DOWN = np.array([0.0, 0.0, 1.0])
EYE2 = np.eye(2)  # made once: np.eye costs more than the arithmetic it joins, per increment


def vehicle_forward(c_nb: NDArray, axle_b: NDArray | None = None) -> NDArray:
    """The vehicle's forward axis in NED (unit vector): the body's x, or with ``axle_b`` the
    level direction across the axle (as in :func:`vehicle_velocity`)."""
    if axle_b is None:
        return c_nb[:, 0].copy()
    ad = cross3(c_nb @ axle_b, DOWN)
    return ad / float(np.linalg.norm(ad))


def vehicle_heading(c_nb: NDArray, axle_b: NDArray | None = None) -> float:
    """The vehicle's heading (rad, from north towards east): :func:`vehicle_forward`'s azimuth."""
    f = vehicle_forward(c_nb, axle_b)
    return math.atan2(float(f[1]), float(f[0]))


def vehicle_velocity(c_nb: NDArray, v_n: NDArray, axle_b: NDArray | None = None) -> tuple[NDArray, NDArray]:
    """The velocity in the vehicle frame (forward, right, down; m/s) and its rows of ``H`` (3 x N).

    With ``axle_b`` None the vehicle frame is the body frame, ``v_v = C_bn v_n``. With
    ``axle_b`` (the axle in the body frame, a unit vector pointing right) it is built from the axle's
    direction ``a = C_nb axle_b`` and gravity alone, level along the track: right ``a``,
    forward ``a x down`` normalised, down their cross product. That frame does not
    depend on the body's rotation about the axle: the right frame for a wheel without an
    index sensor, whose body frame turns about the axle with the module's angle estimate
    (its own gyro, integrated) and is no longer the vehicle's (the road's grade is then
    not modelled). An attitude error ``phi`` moves the axle by ``-phi x a``.
    """
    v = np.asarray(v_n, dtype=float)
    H = np.zeros((3, N))
    if axle_b is None:
        c_bn = c_nb.T
        H[:, VEL] = c_bn
        H[:, ATT] = (skew(v) @ c_nb).T  # -C_bn [v x] = C_bn [v x]^T
        return c_bn @ v, H
    a = c_nb @ axle_b
    ad = cross3(a, DOWN)
    n = float(np.linalg.norm(ad))
    x = ad / n
    z = cross3(x, a)
    E = np.array([x, a, z])

    def through_x(u: NDArray) -> NDArray:
        """``g`` with ``dx . u = da . g`` (``dx`` from a change ``da`` of the axle)."""
        return cross3(DOWN, (u - x * float(x @ u)) / n)

    g = np.array([through_x(v), v, through_x(cross3(a, v)) + cross3(v, x)])
    H[:, VEL] = E
    H[:, ATT] = -np.array([cross3(a, gi) for gi in g])  # da . g = -(phi x a) . g = -phi . (a x g)
    return E @ v, H


def nhc(c_nb: NDArray, v_n: NDArray, s: FilterSettings, axle_b: NDArray | None = None,
        vehicle: tuple[NDArray, NDArray] | None = None) -> tuple[NDArray, NDArray, NDArray]:
    """Sideways and vertical vehicle velocity are zero (the vehicle frame of :func:`vehicle_velocity`;
    ``vehicle`` its result where the caller has it for the same attitude and velocity)."""
    v_v, H = vehicle or vehicle_velocity(c_nb, v_n, axle_b)
    return v_v[1:], H[1:], EYE2 * s.nhc**2


def odometry(c_nb: NDArray, v_n: NDArray, rolled_speed: float, radius_scale: float, s: FilterSettings,
             axle_b: NDArray | None = None, axis_scale: float | None = None,
             vehicle: tuple[NDArray, NDArray] | None = None, nav_speed: float | None = None
             ) -> tuple[NDArray, NDArray, NDArray]:
    """Forward vehicle velocity equals the wheel's rolling speed ``rolled_speed (1 + k)``.

    ``rolled_speed`` (m/s, forward positive) is the nominal radius times the turn over
    the increment's duration; ``v_n`` the navigation's mean velocity over it; the vehicle
    frame as in :func:`vehicle_velocity`. ``axis_scale`` (``s``) where the turn is the
    module's integrated axis gyro (no index sensor), which reads ``1 + s`` times the true
    turn: the speed is then ``rolled_speed (1 + k) / (1 + s)``, so that ``k`` is the
    radius's alone and ``s`` what the gravity seen turning about the axle says (an index
    sensor's turns are exact: None). ``vehicle`` as in :func:`nhc`. ``nav_speed`` (m/s): the
    navigation's forward speed to compare where it is not that of ``v_n`` (the mean over a
    pulse-to-pulse chain, against the chain's mean rolled speed); ``H`` is the present state's.
    """
    v_v, H = vehicle or vehicle_velocity(c_nb, v_n, axle_b)
    H = H[:1].copy()
    gyro = 1.0 if axis_scale is None else 1.0 / (1.0 + axis_scale)
    predicted = rolled_speed * (1.0 + radius_scale) * gyro
    H[0, RADIUS] = -rolled_speed * gyro
    if axis_scale is not None:
        H[0, SCALE] = predicted * gyro
    sigma = s.odometry + s.odometry_share * abs(rolled_speed)
    forward = v_v[0] if nav_speed is None else nav_speed
    return np.array([forward - predicted]), H, np.array([[sigma**2]])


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
    (m00, m01), (m10, m11) = bias_xy_map.tolist()  # in scalars: a 2 x 2's arithmetic, every increment
    v0, v1 = float(vehicle_m[0]), float(vehicle_m[1])
    # b T + m turn + M^T w
    predicted = (float(bias[0]) * duration + float(tilt[0]) * turn + m00 * v0 + m10 * v1,
                 float(bias[1]) * duration + float(tilt[1]) * turn + m01 * v0 + m11 * v1)
    s00, s01, s11 = 1.0 - (m00 * m00 + m10 * m10), -(m00 * m01 + m10 * m11), 1.0 - (m01 * m01 + m11 * m11)
    H = np.zeros((2, N))  # share = I - M^T M (symmetric) times T on the biases, times the turn on the tilt
    b, m = BG.start, SPIN.start
    T = duration
    H[0, b], H[0, b + 1], H[1, b], H[1, b + 1] = s00 * T, s01 * T, s01 * T, s11 * T
    H[0, m], H[0, m + 1], H[1, m], H[1, m + 1] = s00 * turn, s01 * turn, s01 * turn, s11 * turn
    sigma = s.sensor_sums + 0.1 * math.hypot(v0, v1)  # the mean-rotation model's error
    return np.array([predicted[0] - float(sums[0]), predicted[1] - float(sums[1])]), H, EYE2 * sigma**2


def position_fix(predicted_minus_fix_ned: NDArray, c_nb: NDArray, lever_b: NDArray, sigma_h: float,
                 sigma_v: float) -> tuple[NDArray, NDArray, NDArray]:
    """A GNSS position: ``predicted_minus_fix_ned`` (m) is the antenna's predicted position
    (navigated point plus ``C_nb lever_b``) less the fix, in NED."""
    H = np.zeros((3, N))
    H[:, POS] = np.eye(3)
    H[:, ATT] = skew(c_nb @ np.asarray(lever_b, dtype=float))
    return np.asarray(predicted_minus_fix_ned, dtype=float), H, np.diag([sigma_h**2, sigma_h**2, sigma_v**2])
