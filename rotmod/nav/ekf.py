"""The error-state Kalman filter of the navigation, at increment rate.

Holds :class:`FilterSettings` (initial uncertainties and noise, named once) and
:class:`ErrorStateFilter`: the covariance of the navigation's errors and the
prediction and update steps. The navigator (:mod:`rotmod.nav.navigator`) owns the
whole-state solution and applies each correction to it (closed loop: the error
state is zero after every update); the measurement models are
:mod:`rotmod.nav.aiding`'s.

Error state (19), every entry "estimated minus true":

    0-2   position, NED metres             3-5   velocity, NED m/s
    6-8   attitude phi, rad, with C_nb_est = (I - [phi x]) C_nb_true
    9-11  gyro bias, sensor frame (x, y across the axis; z the axis), rad/s
    12-14 accelerometer bias, sensor frame, m/s^2
    15    axis-gyro scale-factor error (what closure left), 1
    16    wheel-radius scale, 1 (distance per turn is 2 pi r (1 + k))
    17-18 tilt of the spin axis in the sensor frame, rad: the sensor's z is off the axle
          (the WID DOTs by 1 to 2 deg), so the spin shows on the cross axes as ``m turn``

A sensor-frame bias reaches a mount-frame increment through the mean rotation of
the sensor over it, ``M = mean Rz(phi)`` across the axis (:func:`bias_map`): the
identity for a fixed IMU, ``Rz(phi)`` for a wheel held still, about zero over a
full revolution (that is the modulation). So the filter learns the biases where
modulation does not cancel them (stops, slow and uneven turns) and applies them
there.

Dynamics per increment of duration ``T`` (``dv_n`` the velocity increment in NED,
``C_nm`` mount to NED, ``H = blockdiag(M, 1)``)::

    dr  += dv T
    dv  += [dv_n x] phi - C_nm H db_a T
    phi += C_nm (H db_g T + e_z turn ds + [M dm turn, 0])

Several filters may share one covariance (:class:`JointCovariance`: the wheels of one axle): each
keeps its own block of states, and the blocks' cross-covariance is carried through every
prediction, reset and update, so that a measurement of one wheel corrects the other as far as
their errors are correlated, and a measurement across them (the rigid axle) is exact.

References: P. D. Groves, *Principles of GNSS, Inertial and Multisensor Integrated
Navigation Systems*, 2nd ed., ch. 14 (the error-state filter), ch. 16.3 (NHC, ZUPT);
Wheel-INS (Niu et al., 2021) for the wheel's states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import get_lapack_funcs

N = 19
POS, VEL, ATT, BG, BA = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)
SCALE, RADIUS = 15, 16
SPIN = slice(17, 19)  #: the spin axis's tilt in the sensor frame (x, y), rad
PINNED = [2, 5]  #: height and vertical velocity, held on a level road
DEG = np.pi / 180.0
G_TILT = 9.81  #: m/s^2, the g that turns an accelerometer bias into a tilt (rad)
#: LAPACK's symmetric positive definite solver, called directly: ``np.linalg.solve``'s overhead
#: is twice its arithmetic on the filter's few-row systems, at every increment
_POSV = get_lapack_funcs("posv", (np.zeros((1, 1)),))


@dataclass(frozen=True)
class FilterSettings:
    """Initial standard deviations and noise densities (SI units, rad).

    The defaults cover a consumer MEMS IMU of the MTi-1 and Xsens DOT class (gyro
    turn-on biases to a few deg/s) on a car wheel.
    """

    position: float = 1.0  #: m
    velocity: float = 0.05  #: m/s (at rest)
    tilt: float = 0.5 * DEG  #: roll and pitch after levelling
    heading: float = 1.0 * DEG  #: the given heading
    gyro_bias: float = 2.0 * DEG  #: across the axis, rad/s
    axis_gyro_bias: float = 0.05 * DEG  #: along the axis, after closure, rad/s
    accel_bias: float = 0.1  #: m/s^2
    axis_scale: float = 2e-5  #: closure takes the scale factor to about this
    #: the axis gyro's scale factor before closure has seen a revolution (closure's prior): the
    #: part's own, or closure's first revolutions take it for a bias and leave the frame tilted
    closure_scale: float = 1e-3
    spin_tilt: float = 2.0 * DEG  #: the spin axis off the sensor's z
    sensor_sums: float = 3e-3  #: rad, a revolution's cross-axis sensor-frame sum beyond bias and tilt
    radius_scale: float = 0.03
    # The noise densities stand for more than the sensors' white noise (0.007 deg/s/sqrt(Hz) and
    # 120 ug/sqrt(Hz) for the MTi-1): they carry what the model leaves out (scale factors and
    # misalignments across the axis, the mean sensor rotation of an uneven turn, vibration),
    # sized so that the position NEES sits near its 2 degrees of freedom on simulated drives.
    gyro_noise: float = 0.2 * DEG  #: angle random walk, rad/sqrt(s)
    accel_noise: float = 0.03  #: velocity random walk, m/s/sqrt(s)
    gyro_bias_walk: float = 0.01 * DEG  #: rad/s/sqrt(s)
    accel_bias_walk: float = 1e-3  #: m/s^2/sqrt(s)
    axis_scale_walk: float = 1e-8  #: 1/sqrt(s)
    radius_walk: float = 1e-6  #: 1/sqrt(s)
    nhc: float = 0.15  #: m/s, sideways and vertical velocity of the wheel centre
    odometry: float = 0.1  #: m/s, plus ``odometry_share`` of the speed
    odometry_share: float = 0.003
    zupt: float = 0.01  #: m/s
    zaru: float = 0.05 * DEG  #: rad/s, cross-axis rotation at a stop
    #: rad/sqrt(s): the tilt noise a merged increment (across lost frames) adds over its span: it is
    #: composed to first order only, without its sensor-frame sums
    merged_tilt_noise: float = 1.0 * DEG
    #: m/s^2: what the speed may have changed by across lost increments, per second (their odometry)
    merged_accel: float = 1.0
    #: s, the longest pulse-to-pulse chain odometry uses (a longer one's error is not the present one)
    odometry_chain: float = 2.0
    merged_chain: float = 30.0  #: s, the longest chain through lost increments used (as a mean speed)
    #: the axis gyro's scale uncertainty without an index sensor (no closure: MEMS are 1 to 2 % off)
    encoderless_axis_scale: float = 0.02
    gate_chi2: float = 100.0  #: a fix with its horizontal innovation beyond this (chi-square, 2 dof) jumped
    #: s: a fix older than this when its increment ends is not used (only a merged increment leaves it
    #: so far behind, and taking it back at the present velocity is then ``a t^2 / 2`` off)
    fix_max_age: float = 2.0
    course_distance: float = 5.0  #: m of GNSS track the heading is found over (``heading_from_gnss``)
    course_sigma: float = 5.0 * DEG  #: rad, the heading's uncertainty once found from the course
    #: across a restart's gap the vehicle may have moved at its speed, its velocity changed by at
    #: least this (m/s) ...
    coast_speed: float = 1.0
    coast_accel: float = 2.0  #: ... at up to this acceleration (m/s^2) ...
    coast_heading_rate: float = 0.3  #: ... and turned at this (rad/s), at most half a turn in all
    #: rad: an encoder-less wheel module's angle from gravity again after a restart, while the vehicle
    #: drives: off by the vehicle's tilt and its acceleration over g
    reacquired_angle: float = 0.1

    @property
    def start_angle(self) -> float:
        """rad: the first index pulse replaces a wheel's start angle from gravity, off by the
        accelerometer bias over g: a step about the axle the filter must allow for."""
        return self.accel_bias / G_TILT


def bias_map(angle0: float, turn: float) -> NDArray:
    """``M``: the mean of ``Rz(phi)`` (2 x 2) as the angle runs from ``angle0`` by ``turn`` (rad).

    Uniform rotation within the increment is assumed; ``Rz(angle0)`` when it did not turn.
    """
    return sensor_to_mount(angle0, turn)[:2, :2]


def sensor_to_mount(angle0: float, turn: float) -> NDArray:
    """``blockdiag(M, 1)`` (3 x 3, :func:`bias_map`'s ``M``): how a constant sensor-frame rate
    reaches the mount-frame increment, per second; in scalars (the filter's every increment)."""
    a1 = angle0 + turn
    if abs(turn) < 1e-9:
        c, s = math.cos(angle0), math.sin(angle0)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    ds, dc = (math.sin(a1) - math.sin(angle0)) / turn, (math.cos(a1) - math.cos(angle0)) / turn
    return np.array([[ds, dc, 0.0], [-dc, ds, 0.0], [0.0, 0.0, 1.0]])


def skew(v: NDArray) -> NDArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def kalman_update(P: NDArray, residual: NDArray, H: NDArray, R: NDArray) -> tuple[NDArray, NDArray]:
    """One Kalman update: the correction ``K residual`` and the covariance after it, ``P - K H P``
    symmetrised (the cheap form, exact for the optimal gain; pinned rows stay zero: their gain is)."""
    PHt = P @ H.T
    _, KT, info = _POSV(H @ PHt + R, PHt.T)  # S is symmetric positive definite: Cholesky (LAPACK posv)
    if info:
        raise np.linalg.LinAlgError(f"innovation covariance not positive definite (posv info {info})")
    K = KT.T
    P = P - K @ PHt.T
    return K @ residual, 0.5 * (P + P.T)


class JointCovariance:
    """One covariance over several filters' states (each filter a block of :data:`N`), and how to
    hand each filter its share of an update's correction."""

    def __init__(self, filters: list[ErrorStateFilter], apply: list) -> None:
        """``apply[i]`` takes filter ``i``'s part of a correction (its navigator's ``_apply``)."""
        self.P = np.zeros((N * len(filters), N * len(filters)))
        self.apply = apply
        for i, f in enumerate(filters):
            self.P[i * N:(i + 1) * N, i * N:(i + 1) * N] = f.P
            f.joint, f.block = self, slice(i * N, (i + 1) * N)

    def update(self, residual: NDArray, H: NDArray, R: NDArray, skip: int | None = None) -> list[NDArray]:
        """A measurement over the joint state (``H`` m x :attr:`P`'s size): each filter's part of the
        correction, applied through ``apply`` to all but filter ``skip`` (whose caller applies it)."""
        dx, self.P = kalman_update(self.P, residual, H, R)
        parts = [dx[i * N:(i + 1) * N] for i in range(len(self.apply))]
        for i, part in enumerate(parts):
            if i != skip and part.any():  # uncorrelated with the measurement: no correction at all
                self.apply[i](part)
        return parts


class ErrorStateFilter:
    """Covariance of the navigation errors; ``hold`` pins the vertical channel (a level road)."""

    def __init__(self, settings: FilterSettings = FilterSettings(), hold: bool = True) -> None:
        s = settings
        self.settings = s
        self.hold = hold
        self.joint: JointCovariance | None = None  #: a covariance shared with other filters
        self.block = slice(0, N)  #: this filter's states in it
        sig = np.concatenate([[s.position] * 3, [s.velocity] * 3, [s.tilt, s.tilt, s.heading],
                              [s.gyro_bias, s.gyro_bias, s.axis_gyro_bias], [s.accel_bias] * 3,
                              [s.axis_scale, s.radius_scale, s.spin_tilt, s.spin_tilt]])
        self._P = np.diag(sig**2)
        self._F = np.eye(N)
        self._K = np.zeros((3, N - BG.start))  #: the attitude rows' factor in :meth:`predict`
        self._velocity_h = False  #: whether ``_F``'s velocity rows hold a gyro error's map
        q = np.zeros(N)
        q[VEL], q[ATT] = s.accel_noise**2, s.gyro_noise**2
        q[BG], q[BA] = s.gyro_bias_walk**2, s.accel_bias_walk**2
        q[SCALE], q[RADIUS] = s.axis_scale_walk**2, s.radius_walk**2
        if hold:  # the pinned states' transition rows and noise zero: the prediction keeps them pinned
            self._F[PINNED] = 0.0
            q[PINNED] = 0.0
        self._q_rate = q  #: process noise per second of every state
        self._q_rate_fixed = q.copy()
        self._q_rate_fixed[RADIUS] = 0.0
        self.pin()

    @property
    def P(self) -> NDArray:  # noqa: N802 - the covariance's own name
        """This filter's covariance (N x N; its block of the joint one when shared: a view)."""
        return self._P if self.joint is None else self.joint.P[self.block, self.block]

    @P.setter
    def P(self, value: NDArray) -> None:  # noqa: N802
        if self.joint is None:
            self._P = value
        else:
            self.joint.P[self.block, self.block] = value

    @property
    def _whole(self) -> NDArray:
        """The covariance this filter's states are rows of: its own, or the joint one (offset by
        :attr:`block`)."""
        return self._P if self.joint is None else self.joint.P

    def pin(self) -> None:
        """Hold the vertical channel's rows and columns at zero where it is not estimated."""
        if self.hold:  # height and vertical velocity are not estimated
            P = self._whole
            for k in PINNED:  # a row and a column at a time: cheaper than fancy indexing, per increment
                k += self.block.start
                P[k] = 0.0
                P[:, k] = 0.0

    def reset(self, states: NDArray | list[int], sigma: NDArray | list[float]) -> None:
        """Start ``states`` again from the prior ``sigma``, uncorrelated with everything."""
        P, start = self._whole, self.block.start
        for k, sd in zip(states, sigma, strict=True):  # a state at a time: mostly one, at every revolution
            k = int(k) + start
            P[k] = 0.0
            P[:, k] = 0.0
            P[k, k] = sd * sd

    def predict(self, duration: float, dv_n: NDArray, c_nm: NDArray, gyro_h: NDArray, accel_h: NDArray,
                turn: float, on_wheel: bool, turn_h: NDArray | None = None,
                velocity_h: tuple[NDArray, NDArray] | None = None) -> None:
        """Propagate over one increment.

        ``dv_n`` the increment's velocity change from specific force, NED (m/s);
        ``c_nm`` mount to NED; ``gyro_h``, ``accel_h`` the 3 x 3 maps of sensor-frame
        biases to the mount-frame increment per second (``blockdiag(M, 1)``; the gyro's
        cross-axis rows zero where the attitude was held); ``turn`` (rad);
        ``on_wheel`` keeps the radius state (it only drifts otherwise); ``turn_h`` the map of the
        per-turn errors (spin tilt, axis scale) where it is not ``gyro_h``, ``velocity_h`` the maps of
        the rate and the per-turn errors to the velocity change where they reach it
        (:class:`rotmod.nav.sector_path.ErrorMaps`).
        """
        T = duration
        F = self._F
        x, y, z = dv_n.tolist()
        # POS, VEL: the identity times T; VEL, ATT: [dv_n x]; a pinned row stays zero
        F[0, 3] = F[1, 4] = T
        F[3, 7], F[3, 8], F[4, 6], F[4, 8] = -z, y, z, -x
        a = c_nm @ accel_h
        if self.hold:
            F[3:5, BA] = a[:2] * -T
        else:
            F[2, 5] = T
            F[5, 6], F[5, 7] = -y, x
            F[VEL, BA] = a * -T
        # ATT on BG..SPIN in one product, C_nm gyro_h [T I | 0 | turn e_z | 0 | turn e_x, e_y]
        # (gyro_h's third column is e_z: the axis's own)
        K = self._K
        K[0, 0] = K[1, 1] = K[2, 2] = T
        K[2, SCALE - BG.start] = K[0, SPIN.start - BG.start] = K[1, SPIN.start + 1 - BG.start] = turn
        F[ATT, BG.start:] = c_nm @ (gyro_h @ K)
        if turn_h is not None:
            F[ATT, SCALE] = c_nm @ turn_h[:, 2] * turn
            F[ATT, SPIN] = c_nm @ turn_h[:, :2] * turn
        if velocity_h is not None:  # a velocity error: -C_nm times the map (its pinned row zero)
            rate, per_turn = velocity_h
            k = 2 if self.hold else 3
            F[3:3 + k, BG] = -(c_nm @ rate)[:k]
            per_turn = -(c_nm @ per_turn)[:k]
            F[3:3 + k, SCALE] = per_turn[:, 2]
            F[3:3 + k, SPIN] = per_turn[:, :2]
            self._velocity_h = True
        elif self._velocity_h:  # these entries are zero otherwise
            F[VEL, BG] = F[VEL, SCALE] = F[VEL, SPIN] = 0.0
            self._velocity_h = False
        q = self._q_rate * T if on_wheel else self._q_rate_fixed * T
        if self.joint is not None:  # the cross-covariance with the other filters: F on this block's rows
            J, b = self.joint.P, self.block
            J[b] = F @ J[b]
            J[:, b] = J[:, b] @ F.T
            J[b, b] += np.diag(q)
            return
        P = F @ self.P @ F.T
        P.ravel()[::N + 1] += q  # the diagonal (a view: P is contiguous)
        self.P = P

    def coast(self, gap: float, speed: float, heading: bool = True) -> None:
        """Grow the uncertainty across ``gap`` s with no measurement of the motion (a module
        restart, a gap in its samples) by what a vehicle at ``speed`` (m/s) could have done
        meanwhile, accelerating at up to ``coast_accel``: in position, the distance at that speed
        plus what the acceleration adds; in velocity, the change it allows (at most the speed,
        at least ``coast_speed``); with ``heading``, ``coast_heading_rate`` of turning (at most
        half a turn). Without a heading to come (no GNSS), leave ``heading`` off: loosened, the
        heading only wanders with the other updates."""
        s, P = self.settings, self.P
        P[POS, POS] += np.eye(3) * (speed * gap + 0.5 * s.coast_accel * gap**2) ** 2
        P[VEL, VEL] += np.eye(3) * min(max(speed, s.coast_speed), s.coast_accel * gap) ** 2
        if heading:
            along = ATT.start + 2  # the attitude error about down
            P[along, along] += min(np.pi, s.coast_heading_rate * gap) ** 2
        self.pin()

    def update(self, residual: NDArray, H: NDArray, R: NDArray) -> NDArray:
        """One measurement (or several stacked): ``residual = h(x_est) - z`` (m,) is ``H dx + noise``
        (``H`` m x N, covariance ``R`` m x m).

        Returns the error estimate ``dx`` (estimated minus true, to be taken off the
        solution). ``P - K H P``, symmetrised: the cheap form, exact for the optimal gain. Sharing
        a covariance, the other filters' parts of the correction go to them (:class:`JointCovariance`).
        """
        if self.joint is not None:
            Hj = np.zeros((H.shape[0], self.joint.P.shape[0]))
            Hj[:, self.block] = H
            me = self.block.start // N
            return self.joint.update(residual, Hj, R, skip=me)[me]
        dx, self.P = kalman_update(self.P, residual, H, R)
        return dx
