"""The cut schedule: where the sample stream is cut into increments.

Holds :class:`Cuts` (a record's cut instants and angles), :class:`CutSchedule` (the
one schedule, one sample and one pulse at a time, as the firmware runs it),
:func:`make_cuts` (the same schedule driven over a whole record),
:func:`is_standstill` (the one rule for "the rotating part did not turn"). A module
without an index sensor makes its pulses itself (:mod:`rotmod.revolution.encoderless_index`).

Cuts are made at every index pulse, plus a stall cut when no pulse comes within
``stall_timeout`` s (and again every ``stall_timeout`` s), so that partial increments
keep flowing. A stall cut's angle is the axis gyro integrated since the last cut,
normalised by the last full revolution so that a revolution is one turn, and held
when it turned less than ``standstill_rate`` allows (the gyro's bias and the Earth
rate are then not mistaken for rotation). All of it is causal: only data up to the
cut are used.

Units: s, rad.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rotmod.types import TWO_PI, ImuSamples, IndexPulses

STANDSTILL_RATE = np.deg2rad(0.3)  #: rad/s, below which a stall interval is standstill (gyro alone)
#: with the accelerometers' evidence the gyro may read this much at standstill before its bias is
#: known: over three sigma of a DOT-class part's turn-on bias (1.5 deg/s; the WID's DOTs read 0.3
#: to 1.2 deg/s on the axle at rest), and under what a wheel stopping turns while the released
#: deceleration turns the force back against it (docs/design.md, section 5)
STANDSTILL_RATE_WITH_FORCE = np.deg2rad(5.0)
FORCE_STEADY_RAD = 0.02  #: rad, how far the cross-axis specific force may turn at standstill
FORCE_MIN = 3.0  #: m/s^2, the cross-axis force needed for its direction to tell (a horizontal axle)


def is_standstill(turned: float, duration: float, standstill_rate: float,
                  force_turn: float | None = None, axis_bias: float | None = None) -> bool:
    """The one rule for "the rotating part did not turn" over a stall interval.

    ``turned`` (rad) is the axis gyro's integral over ``duration`` s, ``axis_bias``
    (rad/s) that gyro's bias as learnt at earlier stops (None: not yet). ``force_turn``
    (rad), where known, is how far the direction of the cross-axis specific force
    turned: on a horizontal axle gravity turns with the wheel, so a steady direction
    says standstill whatever the gyro's bias. Before the bias is known the force alone
    decides (with the gyro under :data:`STANDSTILL_RATE_WITH_FORCE`); once it is, the
    bias-compensated gyro must also be under ``standstill_rate``, so that a creeping
    wheel (a fraction of a degree a second, below the force's noise) still counts as
    turning. Without the force the gyro alone decides.
    """
    rate = turned / duration - (axis_bias or 0.0)
    if force_turn is None:
        return abs(rate) <= standstill_rate
    limit = standstill_rate if axis_bias is not None else max(standstill_rate, STANDSTILL_RATE_WITH_FORCE)
    return force_turn <= FORCE_STEADY_RAD and abs(rate) <= limit


@dataclass
class Cuts:
    """Where a record is cut into increments.

    ``t`` instants (s, increasing); ``angle`` the modulation angle there (rad);
    ``is_pulse`` True at index pulses (angle exact), False at stall cuts (angle
    estimated); ``rotating`` False for a fixed IMU (cut on time alone, never stopped).
    """

    t: NDArray
    angle: NDArray
    is_pulse: NDArray
    rotating: bool = True

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class Cut:
    """One cut: instant (s), modulation angle there (rad), whether at an index pulse."""

    t: float
    angle: float
    is_pulse: bool


class CutSchedule:
    """The cut schedule, streaming: boundaries of samples and index pulses in, cuts out.

    ``sample_dt`` is the nominal sample interval, s. ``start = (t, angle)`` opens the
    schedule before the first pulse with a known angle (for instance from gravity);
    without it the first index pulse opens it (at ``index_angle``). ``angle_quantum``
    (rad) rounds stall-cut angles to the grid the module reports them on (the index
    marks lie on it exactly). ``rotating=False`` (a fixed IMU): cuts every
    ``stall_timeout`` s at angle zero.

    A cut inside sample k is decided once the stream has reached ``2 sample_dt``
    beyond it: a stall cut must not fall within two samples of an index pulse (and
    the demodulation's split needs the rate slope over k). Pulses must be added
    before the sample that holds them.
    """

    def __init__(self, sample_dt: float, index_angle: float = 0.0, stall_timeout: float = np.inf,
                 standstill_rate: float = STANDSTILL_RATE, start: tuple[float, float] | None = None,
                 angle_quantum: float = 0.0, rotating: bool = True) -> None:
        self.index_angle = index_angle
        self.stall_timeout = stall_timeout
        self.standstill_rate = standstill_rate if rotating else np.inf
        self.angle_quantum = angle_quantum
        self.rotating = rotating
        self.min_gap = 2.0 * sample_dt
        self.t: list[float] = []  #: sample boundaries held (since about the last cut)
        self._gyro: list[float] = []  # cumulative axis gyro at those boundaries
        self._force: list[complex] = []  # cross-axis specific force of each sample (x + iy), m/s
        self._pulses: deque[tuple[float, int]] = deque()
        self._start = None if start is None else (float(start[0]), self._quantise(float(start[1])))
        self.last: Cut | None = None  #: the last cut made
        self.first: Cut | None = None  #: the cut that opened the schedule
        self._mark: float | None = None  # angle of the last mark crossed
        self._side = 0  # +1: crossed upwards (above it), -1: below
        self._norm = 1.0  # gyro normaliser from the last full revolution
        self.axis_bias: float | None = None  #: rad/s, the axis gyro's bias as learnt at standstill

    def _quantise(self, angle: float) -> float:
        q = self.angle_quantum
        return round(angle / q) * q if q > 0.0 else angle

    def add_pulse(self, t: float, direction: int) -> None:
        """An index pulse at ``t`` (s) crossing the mark in ``direction`` (+1/-1)."""
        self._pulses.append((float(t), int(direction)))

    def add_sample(self, t0: float, t1: float, gyro_z: float, dv_xy: tuple[float, float] | None = None
                   ) -> list[Cut]:
        """One sample over ``[t0, t1]`` with axis rotation ``gyro_z`` (rad) and cross-axis velocity
        increment ``dv_xy`` (m/s, for the standstill rule); returns new cuts."""
        if not self.t:
            self.t.append(float(t0))
            self._gyro.append(0.0)
            if self._start is not None:
                self.last = self.first = Cut(self._start[0], self._start[1], False)
        self.t.append(float(t1))
        self._gyro.append(self._gyro[-1] + float(gyro_z))
        self._force.append(complex(*dv_xy) / (t1 - t0) if dv_xy is not None else complex("nan"))
        return self._process(self.t[-1] - self.min_gap)

    def finish(self) -> list[Cut]:
        """The cuts still due at the end of the record (pulses up to its last boundary)."""
        return self._process(self.t[-1]) if self.t else []

    def close(self) -> list[Cut]:
        """:meth:`finish`, then a last cut at the record's last boundary (the module stops, or its
        samples do: a partial increment), unless the last cut lies within its last sample."""
        out = self.finish()
        last = self.last
        if last is not None and len(self.t) >= 3 and last.t < self.t[-2]:
            turned = self._norm * (self._gyro_at(self.t[-1]) - self._gyro_at(last.t))
            self.last = Cut(self.t[-1], self._quantise(last.angle + turned), False)
            out.append(self.last)
        return out

    def trim(self) -> int:
        """Drop boundaries before the sample holding the last cut, keeping one before it.

        Returns how many were dropped (the caller drops as many samples).
        """
        if self.last is None:
            k = len(self.t) - 4  # nothing to keep before the first cut
        else:
            k = int(np.searchsorted(self.t, self.last.t, side="right")) - 2
        if k <= 0:
            return 0
        del self.t[:k], self._gyro[:k], self._force[:k]
        return k

    def turned_since(self, t0: float, t1: float) -> tuple[NDArray, NDArray]:
        """The boundaries held in ``(t0, t1]`` (s) and the axis angle turned since ``t0`` at each
        (rad): the axis gyro normalised by the last full revolution, as stall cuts estimate it."""
        t, g = np.array(self.t), np.array(self._gyro)
        keep = (t > t0) & (t <= t1)
        return t[keep], self._norm * (g[keep] - self._gyro_at(t0))

    def ends_near(self, t: float) -> bool:
        """True when the increment under way ends within ``min_gap`` of ``t`` (s): at a pulse
        already held, or at its stall cut."""
        if self.last is not None and self.last.t + self.stall_timeout - t <= self.min_gap:
            return True
        return any(tp - t <= self.min_gap for tp, _ in self._pulses)

    def _gyro_at(self, tq: float) -> float:
        return float(np.interp(tq, self.t, self._gyro))

    def _force_turn(self, t0: float, t1: float) -> float | None:
        """How far the cross-axis force's direction turned over ``[t0, t1]`` (rad): the mean of
        its second half against the mean of its first (a car at idle shakes the direction of
        single samples by several hundredths of a radian). None where it cannot tell (no
        accelerometer data, or too little force across the axis)."""
        i0 = max(int(np.searchsorted(self.t, t0, side="right")) - 1, 0)
        i1 = int(np.searchsorted(self.t, t1, side="left"))
        f = np.array(self._force[i0:i1])
        if len(f) < 4 or not np.all(np.isfinite(f)):
            return None
        a, b = f[: len(f) // 2].mean(), f[len(f) // 2:].mean()
        if min(abs(a), abs(b)) < FORCE_MIN:
            return None
        return float(abs(np.angle(b / a)))

    def _pulse_angle(self, direction: int) -> float:
        """Absolute angle of the mark crossed now, counted from the marks crossed before.

        After crossing a mark upwards the rotating part is above it: the next upward
        crossing is the next mark, a downward one the same mark (a reversal through
        it). The first mark after a start angle is the nearest one in the direction of
        travel. Estimated stall-cut angles never decide which mark it is.
        """
        if self._mark is None:
            assert self.last is not None
            a = self.last.angle
            m = np.ceil((a - self.index_angle) / TWO_PI) if direction > 0 else \
                np.floor((a - self.index_angle) / TWO_PI)
            mark = float(self.index_angle + TWO_PI * m)
        elif direction > 0:
            mark = self._mark + (TWO_PI if self._side > 0 else 0.0)
        else:
            mark = self._mark - (TWO_PI if self._side < 0 else 0.0)
        self._mark, self._side = mark, direction
        return mark

    def _process(self, horizon: float) -> list[Cut]:
        out: list[Cut] = []
        while True:
            if self.last is None:  # waiting for the first pulse
                if self._pulses and self._pulses[0][0] <= horizon:
                    tp, d = self._pulses.popleft()
                    if tp > self.t[0]:
                        self.last = self.first = Cut(tp, self.index_angle, True)
                        self._mark, self._side = self.index_angle, d
                    continue
                break
            last = self.last
            next_pulse = self._pulses[0][0] if self._pulses else None
            tc = last.t + self.stall_timeout
            if next_pulse is not None and next_pulse - tc <= self.min_gap:
                if next_pulse > horizon or next_pulse >= self.t[-1]:
                    break
                tp, d = self._pulses.popleft()
                ang = self._pulse_angle(d)
                if last is self.first and not last.is_pulse and tp - last.t < self.min_gap:
                    continue  # a mark just after a start angle (taking up while turning): counted, not cut
                if last.is_pulse and ang != last.angle:
                    turned = self._gyro_at(tp) - self._gyro_at(last.t)
                    if turned != 0.0:
                        self._norm = (ang - last.angle) / turned
                self.last = Cut(tp, ang, True)
                out.append(self.last)
                continue
            # a stall cut at tc is due once no pulse can come within min_gap of it
            if not np.isfinite(tc) or tc + self.min_gap > self.t[-1]:
                break
            turned = self._norm * (self._gyro_at(tc) - self._gyro_at(last.t))
            force_turn = self._force_turn(last.t, tc) if self.rotating else None
            raw = self._gyro_at(tc) - self._gyro_at(last.t)
            hold = is_standstill(raw, self.stall_timeout, self.standstill_rate, force_turn, self.axis_bias)
            if hold and force_turn is not None:
                rate = raw / self.stall_timeout  # learn the bias where the force says the wheel is still
                self.axis_bias = rate if self.axis_bias is None else 0.8 * self.axis_bias + 0.2 * rate
            self.last = Cut(tc, self._quantise(last.angle + (0.0 if hold else turned)), False)
            out.append(self.last)
        return out


def make_cuts(samples: ImuSamples, pulses: IndexPulses | None, index_angle: float = 0.0,
              stall_timeout: float = np.inf, standstill_rate: float = STANDSTILL_RATE,
              start: tuple[float, float] | None = None, angle_quantum: float = 0.0,
              rotating: bool = True) -> Cuts:
    """The cut schedule of a whole record: :class:`CutSchedule` driven sample by sample.

    ``pulses`` may be None for a fixed IMU (``rotating=False``, which needs ``start``).
    Raises ``ValueError`` when nothing opens the schedule (no pulse and no start) or
    the start lies after the first pulse.
    """
    t = samples.t
    pt = np.array([]) if pulses is None else np.asarray(pulses.t, dtype=float)
    pd = np.array([], dtype=int) if pulses is None else np.asarray(pulses.direction)
    keep = (pt > t[0]) & (pt < t[-1])
    pt, pd = pt[keep], pd[keep]
    if start is not None and len(pt) and pt[0] <= start[0]:
        raise ValueError("start must come before the first index pulse")
    if start is None and not len(pt):
        raise ValueError("no index pulse within the sample stream")
    dt = samples.dt
    sched = CutSchedule(float(np.max(dt)), index_angle, stall_timeout, standstill_rate, start,
                        angle_quantum, rotating)
    cuts: list[Cut] = []
    j = 0
    gz = samples.dtheta[:, 2]
    for k in range(len(samples)):
        while j < len(pt) and pt[j] < t[k + 1]:
            sched.add_pulse(pt[j], pd[j])
            j += 1
        cuts += sched.add_sample(t[k], t[k + 1], gz[k], (samples.dv[k, 0], samples.dv[k, 1]))
        sched.trim()
    cuts += sched.finish()
    assert sched.first is not None
    every = [sched.first, *cuts]
    return Cuts(np.array([c.t for c in every]), np.array([c.angle for c in every]),
                np.array([c.is_pulse for c in every]), rotating)
