"""A rotating platform simulated while it runs, following a rate setpoint that can change.

Holds :class:`LivePlatform`, which simulates the IMU on the platform in chunks, as time
goes by, so that a new setpoint (from the module's CANopen dictionary, given to its motor,
:meth:`rotmod.sim.rotation.MotorProfile.command`) changes the rotation from then on: the
index period the host sees follows it. The motor is the batch simulation's own model.

Units: s, rad, rad/s.
"""

from __future__ import annotations

import numpy as np

from rotmod.mount import Mount
from rotmod.sim.imu_errors import ImuErrorState, corrupt
from rotmod.sim.imu_sim import simulate_imu
from rotmod.sim.rotation import MotorProfile, captured, index_pulses
from rotmod.sim.servo import Servo
from rotmod.sim.trajectory import GroundTrajectory
from rotmod.types import ImuSamples, IndexPulses

EDGE_S = 1e-7  #: s, how far before a chunk's edge a pulse counts as the next chunk's (beyond capture)


class LivePlatform:
    """The IMU on a platform turned by ``motor`` (a :class:`~rotmod.sim.rotation.MotorProfile`),
    simulated one chunk at a time.

    :meth:`advance` simulates the samples up to a time and returns them with the
    index pulses that fell in them; the IMU's errors (``errors``) continue from chunk
    to chunk. The trajectory must cover the times asked for. With a :attr:`servo` (the
    two-position mechanism, set by :meth:`reorient`) the IMU is turned by it and the
    auxiliary IMU's samples (:attr:`aux`) come too.
    """

    def __init__(self, traj: GroundTrajectory, mount: Mount, motor: MotorProfile, errors: ImuErrorState,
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
        # a crossing on a chunk's edge is found a few ulp apart by the two searches, and the timer's
        # capture may move it across: with the edge moved by far more than that, exactly one chunk
        # keeps it, held within its samples (with the edge itself, a motor turning whole
        # revolutions in whole chunks lost every other pulse)
        caught = captured(all_pulses)
        keep = (caught.t >= t[0] - EDGE_S) & (caught.t < t[-1] - EDGE_S)
        self.t = float(t[-1])
        pulses = IndexPulses(np.maximum(caught.t[keep], t[0]), caught.direction[keep], caught.turn[keep])
        return ImuSamples(t, dth, dv, sat), pulses
