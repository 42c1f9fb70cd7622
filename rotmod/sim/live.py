"""A rotating platform simulated while it runs, following a rate setpoint that can change.

Holds :class:`SetpointMotor` (a motor that slews at a finite acceleration towards a
setpoint commanded at any time; its angle is piecewise quadratic, exact) and
:class:`LivePlatform`, which simulates the IMU on the platform in chunks, as time
goes by, so that a new setpoint (from the module's CANopen dictionary) changes the
rotation from then on: the index period the host sees follows it.

Units: s, rad, rad/s.
"""

from __future__ import annotations

import bisect

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rotmod.mount import Mount
from rotmod.sim.imu_errors import ImuErrorState, corrupt
from rotmod.sim.imu_sim import simulate_imu
from rotmod.sim.rotation import RotationProfile, index_pulses
from rotmod.sim.servo import Servo
from rotmod.sim.trajectory import GroundTrajectory
from rotmod.types import ImuSamples, IndexPulses


class SetpointMotor(RotationProfile):
    """A platform motor: the rate slews at ``max_accel`` (rad/s^2) towards the last setpoint.

    Segments ``(t_start, angle, rate, acceleration)`` hold the motion; a command at
    time ``t`` replaces everything after ``t``, so commands must come in time order.
    """

    def __init__(self, setpoint: float, max_accel: float = 8.0 * np.pi, rate0: float | None = None,
                 t0: float = 0.0) -> None:
        self.max_accel = max_accel
        w0 = setpoint if rate0 is None else rate0
        self._start = [t0]
        self._seg = [(0.0, w0, 0.0)]
        self.setpoint = w0
        self.command(t0, setpoint)

    def _state(self, t: float) -> tuple[float, float]:
        i = max(bisect.bisect_right(self._start, t) - 1, 0)
        phi, w, a = self._seg[i]
        dt = t - self._start[i]
        return phi + w * dt + 0.5 * a * dt * dt, w + a * dt

    def command(self, t: float, setpoint: float) -> None:
        """A new rate setpoint (rad/s) from ``t`` (s) on."""
        phi, w = self._state(t)
        i = bisect.bisect_right(self._start, t)
        del self._start[i:], self._seg[i:]
        self.setpoint = float(setpoint)
        if setpoint == w:
            self._start.append(t)
            self._seg.append((phi, w, 0.0))
            return
        a = np.copysign(self.max_accel, setpoint - w)
        t_reach = t + abs(setpoint - w) / self.max_accel
        self._start.append(t)
        self._seg.append((phi, w, a))
        dt = t_reach - t
        self._start.append(t_reach)
        self._seg.append((phi + w * dt + 0.5 * a * dt * dt, float(setpoint), 0.0))

    def _eval(self, t: ArrayLike, derivative: bool) -> NDArray:
        t = np.asarray(t, dtype=float)
        idx = np.clip(np.searchsorted(self._start, t, side="right") - 1, 0, len(self._start) - 1)
        seg = np.array(self._seg)[idx]
        dt = t - np.asarray(self._start)[idx]
        if derivative:
            return seg[..., 1] + seg[..., 2] * dt
        return seg[..., 0] + seg[..., 1] * dt + 0.5 * seg[..., 2] * dt * dt

    def angle(self, t: ArrayLike) -> NDArray:
        return self._eval(t, False)

    def rate(self, t: ArrayLike) -> NDArray:
        return self._eval(t, True)


class LivePlatform:
    """The IMU on a :class:`SetpointMotor` platform, simulated one chunk at a time.

    :meth:`advance` simulates the samples up to a time and returns them with the
    index pulses that fell in them; the IMU's errors (``errors``) continue from chunk
    to chunk. The trajectory must cover the times asked for. With a :attr:`servo` (the
    two-position mechanism, set by :meth:`reorient`) the IMU is turned by it and the
    auxiliary IMU's samples (:attr:`aux`) come too.
    """

    def __init__(self, traj: GroundTrajectory, mount: Mount, motor: SetpointMotor, errors: ImuErrorState,
                 rate_hz: float, t0: float = 0.0) -> None:
        self.traj, self.mount, self.motor, self.errors = traj, mount, motor, errors
        self.dt = 1.0 / rate_hz
        self.t = t0  #: simulated up to here, s
        self.servo: Servo | None = None
        self.aux_errors: ImuErrorState | None = None
        self.aux: ImuSamples | None = None  #: the auxiliary IMU's samples of the last chunk

    def reorient(self, servo: Servo | None, aux_errors: ImuErrorState | None) -> None:
        """The two-position mechanism from now on (None: the IMU stays where it is) and the
        auxiliary IMU's errors."""
        self.servo, self.aux_errors = servo, aux_errors

    def advance(self, t_end: float) -> tuple[ImuSamples, IndexPulses]:
        """Samples from the current time to ``t_end`` (whole samples), and their index pulses."""
        n = int(np.floor((t_end - self.t) / self.dt + 1e-9))
        t = self.t + np.arange(n + 1) * self.dt
        if n < 1:
            return ImuSamples(t, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=bool)), \
                IndexPulses(np.zeros(0), np.zeros(0, dtype=int), np.zeros(0, dtype=int))
        exact = simulate_imu(self.traj, self.mount, self.motor, t)
        self.aux = None
        if self.servo is not None and self.aux_errors is not None:
            self.aux = ImuSamples(t, *corrupt(self.aux_errors, exact.dt, exact.dtheta, exact.dv))
            exact = simulate_imu(self.traj, self.mount, self.motor, t, self.servo.sensor_turn)
        dth, dv, sat = corrupt(self.errors, exact.dt, exact.dtheta, exact.dv)
        # searched with a sample's overlap on both sides, so that no crossing near a chunk edge is missed
        all_pulses = index_pulses(self.motor, t[-1] + self.dt, self.mount.index_angle, search_dt=self.dt / 4,
                                  start=max(t[0] - self.dt, 0.0))
        keep = (all_pulses.t >= t[0]) & (all_pulses.t < t[-1])
        self.t = float(t[-1])
        return ImuSamples(t, dth, dv, sat), IndexPulses(all_pulses.t[keep], all_pulses.direction[keep],
                                                        all_pulses.turn[keep])
