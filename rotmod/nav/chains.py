"""What the navigator accumulates from one index pulse to the next: odometry and closure chains.

Holds :class:`OdometryChain` (the turn, time and navigated forward distance since the last
pulse: a pulse-to-pulse turn is exact whatever the module's angle estimates between pulses, so
the distance rolled is compared over the chain) and :class:`ClosureChain` (the axis gyro's
raw measurement, the turn, the time and the vehicle's own predicted rotation about the axis
since the last pulse: one closure measurement, :class:`rotmod.nav.closure.ClosureCalibrator`;
and the running sums, per position of a reoriented module's main IMU, that its
retro-correction takes back). Either chain may open between pulses (the record starts there)
or be broken (a stop, a restart, a reposition): then it measures nothing when it ends.

Units: rad, s, m. Frame: n NED.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from rotmod.frames import rotvec_matrix


@dataclass
class OdometryChain:
    """Turn (rad), time (s) and navigated forward distance (m) since the last index pulse."""

    turn: float = 0.0
    time: float = 0.0
    nav: float = 0.0  #: the navigation's forward speed integrated over the chain, m
    ok: bool = True  #: no stop and no restart in it
    started: bool = False  #: it began at a pulse (the record may open between pulses)
    merged: bool = False  #: it runs through lost increments (a merged one)

    def add(self, turn: float, duration: float, forward_speed: float, stopped: bool, merged: bool) -> None:
        """One increment: its turn (rad), duration (s), the mean forward speed (m/s), its flags."""
        self.turn += turn
        self.time += duration
        self.nav += forward_speed * duration
        self.ok &= not stopped
        self.merged = self.merged or merged

    def usable(self, limit: float) -> bool:
        """True when the chain measures the distance rolled: whole, started at a pulse, at most
        ``limit`` s long."""
        return self.ok and self.started and 0.0 < self.time <= limit

    def restart(self) -> None:
        """A new chain at an index pulse."""
        self.turn = self.time = self.nav = 0.0
        self.ok, self.started, self.merged = True, True, False


@dataclass
class ClosureChain:
    """The closure measurement since the last pulse, and the sums its retro-correction needs."""

    slots: int  #: positions of a reoriented module's main IMU (one closure estimate each)
    raw: float = 0.0  #: the axis gyro's measured rotation, rad
    turn: float = 0.0  #: the module's turn, rad
    time: float = 0.0  #: s
    r: float = 0.0  #: the vehicle's own predicted rotation about the axis, rad
    ok: bool = True  #: every increment in it may calibrate
    started: bool = False  #: it began at a pulse
    #: per slot, in the navigation frame: the axis direction times the measured axis component, and
    #: times the duration; and the axis component as corrected
    raw_sum: NDArray = field(init=False)
    time_sum: NDArray = field(init=False)
    applied_sum: NDArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        self.raw_sum = np.zeros((self.slots, 3))
        self.time_sum = np.zeros((self.slots, 3))

    def add(self, raw: float, turn: float, duration: float, r: float, may_calibrate: bool) -> None:
        """One increment's axis rotation ``raw`` (rad), turn, duration (s), predicted ``r`` (rad)."""
        self.raw += raw
        self.turn += turn
        self.time += duration
        self.r += r
        self.ok &= may_calibrate

    def add_sums(self, slot: int, axis_n: NDArray, raw: float, duration: float, applied: float) -> None:
        """The retro-correction's sums: the axis (NED) times the raw and the corrected component."""
        self.raw_sum[slot] += axis_n * raw
        self.time_sum[slot] += axis_n * duration
        self.applied_sum += axis_n * applied

    def measures(self) -> bool:
        """True when the chain is one closure measurement: whole, started at a pulse, and turning
        (a chain that made no net turn, a reversal through the mark, measures nothing)."""
        return self.ok and self.started and abs(self.turn) > np.pi

    def restart(self) -> None:
        """A new chain at an index pulse."""
        self.raw = self.turn = self.time = self.r = 0.0
        self.ok, self.started = True, True

    def break_off(self) -> None:
        """The chain in progress ends unused (the main IMU changed position)."""
        self.raw = self.turn = self.time = self.r = 0.0
        self.ok = False

    def retro_correction(self, x: NDArray) -> NDArray:
        """The attitude correction (a rotation matrix, to premultiply ``C_nb``) that takes back what
        the earlier revolutions were under- or over-corrected by, with closure's estimate ``x``
        (per slot: scale, bias); the sums then stand for the ideal.

        Closure is linear in the measurement, so the total axis rotation the SINS should have
        integrated so far is ``(sum raw - b sum T) / (1 + s)`` with today's estimate, each term
        along the axis as it pointed in the navigation frame then; the difference from what it
        did integrate is an attitude error in the navigation frame. The early revolutions and
        the initial standstill, before the estimate settles, would otherwise leave a permanent
        tilt (0.08 deg/s of axle-gyro bias over a 10 s stop is 0.8 deg).
        """
        ideal = (self.raw_sum[0] - x[1] * self.time_sum[0]) / (1.0 + x[0])
        for k in range(1, len(x) // 2):  # a slot at a time: mostly one, at every revolution
            ideal = ideal + (self.raw_sum[k] - x[2 * k + 1] * self.time_sum[k]) / (1.0 + x[2 * k])
        delta_n = self.applied_sum - ideal
        self.applied_sum = ideal
        return rotvec_matrix(-delta_n)
