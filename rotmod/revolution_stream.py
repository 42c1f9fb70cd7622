"""Revolution processing one sample at a time, in bounded memory (the firmware's form).

Holds :class:`Increment` (one demodulated increment with its flags) and
:class:`RevolutionStream`, which takes IMU samples and index-pulse events as they
happen and emits increments. It makes the same cuts as
:func:`rotmod.revolution.make_cuts` (index pulses, stall cuts after a timeout,
standstill hold, the gyro-normalised angle) and the same increments as
:func:`rotmod.revolution.revolution_increments`, which the tests check; it keeps
only the samples since the last cut (about one revolution) plus a short look-ahead.

Latency: a cut inside sample k is made once sample k + 2 has arrived (the split
needs the rate slope over k, and a stall cut must not fall within two samples of
an index pulse). Module time is in seconds here; the firmware quantises it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rotmod.imu_sim import ImuSamples
from rotmod.revolution import TWO_PI, single_increment


@dataclass
class Increment:
    """One increment between two cuts (see :class:`rotmod.revolution.RevolutionIncrements`)."""

    seq: int  #: running number of the increment
    t0: float  #: start cut, s
    t1: float  #: end cut, s
    angle0: float  #: modulation angle at t0, rad (absolute, unwrapped)
    angle1: float  #: modulation angle at t1, rad
    dtheta_m: NDArray  #: rad, mount frame at t0; z holds the turn angle1 - angle0
    dv_m: NDArray  #: m/s, mount frame at t0
    sum_dtheta_s: NDArray  #: rad, plain sensor-frame sums
    sum_dv_s: NDArray  #: m/s
    n_samples: int
    full: bool  #: index pulse to index pulse
    end_pulse: bool  #: ends at an index pulse
    saturated: bool
    stopped: bool  #: no rotation within it (standstill hold)

    @property
    def turn(self) -> float:
        return self.angle1 - self.angle0

    @property
    def turns(self) -> int:
        """Whole turns made: +-1 for a full revolution, 0 for a partial or a reversal."""
        return round(self.turn / TWO_PI) if self.full else 0


class RevolutionStream:
    """Streaming cut schedule and exact composition.

    ``sample_dt`` is the nominal sample interval, s; the other parameters are those
    of :func:`rotmod.revolution.make_cuts`. Feed pulses with :meth:`add_pulse` (as
    soon as they happen) and samples with :meth:`add_sample`; each call returns the
    increments completed so far.
    """

    def __init__(self, sample_dt: float, index_angle: float = 0.0, stall_timeout: float = np.inf,
                 standstill_rate: float = np.deg2rad(0.3), start: tuple[float, float] | None = None,
                 angle_quantum: float = 0.0) -> None:
        self.angle_quantum = angle_quantum
        if start is not None and angle_quantum > 0.0:
            start = (start[0], round(start[1] / angle_quantum) * angle_quantum)
        self.dt = sample_dt
        self.index_angle = index_angle
        self.stall_timeout = stall_timeout
        self.standstill_rate = standstill_rate
        self.min_gap = 2.0 * sample_dt
        self._t: list[float] = []  # sample boundaries held
        self._th: list[NDArray] = []
        self._dv: list[NDArray] = []
        self._sat: list[bool] = []
        self._gyro: list[float] = []  # cumulative axis gyro at the boundaries held
        self._pulses: list[tuple[float, int]] = []  # (time, direction) not yet cut
        self._last: tuple[float, float, bool] | None = None  # (t, angle, is_pulse)
        self._mark: float | None = None  # angle of the last mark crossed
        self._side = 0  # +1 above it (crossed upwards), -1 below
        self._norm = 1.0
        self.seq = 0
        self._start = start
        self.first_cut: tuple[float, float, bool] | None = None  #: (time, angle, is_pulse)

    # -- inputs -----------------------------------------------------------------
    def add_pulse(self, t: float, direction: int) -> None:
        """An index pulse at module time ``t`` (s), crossing the mark in ``direction``."""
        self._pulses.append((float(t), int(direction)))

    def add_sample(self, t0: float, t1: float, dtheta: NDArray, dv: NDArray, saturated: bool = False
                   ) -> list[Increment]:
        """One sample over ``[t0, t1]`` (rad, m/s, sensor frame at t0); returns new increments."""
        if not self._t:
            self._t.append(float(t0))
            self._gyro.append(0.0)
            if self._start is not None:
                self._last = (float(self._start[0]), float(self._start[1]), False)
                self.first_cut = self._last
        self._t.append(float(t1))
        self._th.append(np.asarray(dtheta, dtype=float))
        self._dv.append(np.asarray(dv, dtype=float))
        self._sat.append(bool(saturated))
        self._gyro.append(self._gyro[-1] + float(dtheta[2]))
        return self._process()

    # -- cut logic (mirrors rotmod.revolution.make_cuts) -------------------------
    def _gyro_at(self, tq: float) -> float:
        return float(np.interp(tq, self._t, self._gyro))

    def _pulse_angle(self, direction: int) -> float:
        """Absolute angle of the mark crossed now, counted from the marks crossed before.

        After crossing a mark upwards the rotating part is above it: the next upward
        crossing is the next mark, a downward one the same mark (a reversal through
        it). The first mark after a start angle is the nearest one in the direction of
        travel. Estimated stall-cut angles never decide which mark it is.
        """
        if self._mark is None:
            assert self._last is not None
            a = self._last[1]
            m = np.ceil((a - self.index_angle) / TWO_PI) if direction > 0 else \
                np.floor((a - self.index_angle) / TWO_PI)
            mark = float(self.index_angle + TWO_PI * m)
        elif direction > 0:
            mark = self._mark + (TWO_PI if self._side > 0 else 0.0)
        else:
            mark = self._mark - (TWO_PI if self._side < 0 else 0.0)
        self._mark, self._side = mark, direction
        return mark

    def _process(self) -> list[Increment]:
        out: list[Increment] = []
        horizon = self._t[-1] - self.min_gap  # cuts before this can be decided now
        while True:
            if self._last is None:  # waiting for the first pulse
                if self._pulses and self._pulses[0][0] <= horizon:
                    tp, d = self._pulses.pop(0)
                    if tp > self._t[0]:
                        self._last = (tp, self.index_angle, True)
                        self.first_cut = self._last
                        self._mark, self._side = self.index_angle, d
                        self._trim()
                    continue
                if len(self._th) > 4:  # nothing to keep before the first cut
                    del self._t[:-4], self._th[:-3], self._dv[:-3], self._sat[:-3], self._gyro[:-4]
                break
            t_last, a_last, p_last = self._last
            next_pulse = self._pulses[0][0] if self._pulses else None
            tc = t_last + self.stall_timeout
            if next_pulse is not None and next_pulse - tc <= self.min_gap:
                if next_pulse > horizon:
                    break
                tp, d = self._pulses.pop(0)
                ang = self._pulse_angle(d)
                if p_last and ang != a_last:
                    turned = self._gyro_at(tp) - self._gyro_at(t_last)
                    if turned != 0.0:
                        self._norm = (ang - a_last) / turned
                out.append(self._cut(tp, ang, True))
                continue
            # a stall cut at tc is due once no pulse can come within min_gap of it
            if tc + self.min_gap > self._t[-1] or not np.isfinite(tc):
                break
            turned = self._norm * (self._gyro_at(tc) - self._gyro_at(t_last))
            ang = a_last + (turned if abs(turned) > self.standstill_rate * self.stall_timeout else 0.0)
            if self.angle_quantum > 0.0:
                ang = round(ang / self.angle_quantum) * self.angle_quantum
            out.append(self._cut(tc, ang, False))
        return out

    def _cut(self, t: float, angle: float, is_pulse: bool) -> Increment:
        assert self._last is not None
        t0, a0, p0 = self._last
        window = ImuSamples(np.array(self._t), np.array(self._th), np.array(self._dv),
                            np.array(self._sat))
        inc = single_increment(window, t0, t, a0, angle)
        self.seq += 1
        result = Increment(
            seq=self.seq, t0=t0, t1=t, angle0=a0, angle1=angle, dtheta_m=inc.dtheta_m[0],
            dv_m=inc.dv_m[0], sum_dtheta_s=inc.sum_dtheta_s[0], sum_dv_s=inc.sum_dv_s[0],
            n_samples=int(inc.n_samples[0]), full=p0 and is_pulse, end_pulse=is_pulse,
            saturated=bool(inc.saturated[0]), stopped=(not is_pulse) and angle == a0)
        self._last = (t, angle, is_pulse)
        self._trim()
        return result

    def _trim(self) -> None:
        """Drop samples before the one holding the last cut, keeping one before it."""
        assert self._last is not None
        k = int(np.searchsorted(self._t, self._last[0], side="right")) - 2
        if k > 0:
            del self._t[:k], self._th[:k], self._dv[:k], self._sat[:k], self._gyro[:k]

    @property
    def last_cut(self) -> tuple[float, float, bool] | None:
        """``(time, angle, is_pulse)`` of the last cut made, or None before the first."""
        return self._last

    @property
    def buffered_samples(self) -> int:
        """Samples held now (bounded by about one revolution plus the look-ahead)."""
        return len(self._th)


class AxisGyroIndex:
    """Index events for a module without an index sensor, one sample at a time.

    The streaming form of :func:`rotmod.revolution.pulses_from_axis_gyro`: the axis
    gyro is integrated and an event is made where the integral crosses
    ``index_angle + 2 pi n``, interpolated within the sample.
    """

    def __init__(self, phi0: float = 0.0, index_angle: float = 0.0) -> None:
        self.g = phi0
        self.index_angle = index_angle

    def add_sample(self, t0: float, t1: float, dtheta_z: float) -> list[tuple[float, int]]:
        """Events ``(time, direction)`` within ``[t0, t1]``."""
        g0, g1 = self.g, self.g + float(dtheta_z)
        self.g = g1
        k0 = np.floor((g0 - self.index_angle) / TWO_PI)
        k1 = np.floor((g1 - self.index_angle) / TWO_PI)
        if k0 == k1:
            return []
        d = 1 if k1 > k0 else -1
        out = []
        for k in (np.arange(k0 + 1, k1 + 1) if d > 0 else np.arange(k0, k1, -1)):
            target = self.index_angle + TWO_PI * k
            out.append((t0 + (target - g0) / (g1 - g0) * (t1 - t0), d))
        return out
