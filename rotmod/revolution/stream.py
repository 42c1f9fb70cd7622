"""Revolution processing one sample at a time, in bounded memory (the firmware's form).

Holds :class:`RevolutionStream`, which takes IMU samples and index-pulse events as
they happen and emits :class:`~rotmod.types.Increment` records: the cuts come from
:class:`rotmod.revolution.cuts.CutSchedule` (the same schedule :func:`make_cuts`
drives over a record) and each increment from
:func:`rotmod.revolution.demodulation.single_increment`. It keeps only the samples
since the last cut (about one revolution) plus a short look-ahead.

Latency: a cut inside sample k is made once sample k + 2 has arrived. Module time is
in seconds here; the firmware quantises it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rotmod.revolution.cuts import STANDSTILL_RATE, Cut, CutSchedule
from rotmod.revolution.demodulation import single_increment
from rotmod.types import ImuSamples, Increment


class RevolutionStream:
    """Streaming cut schedule and exact composition.

    The parameters are those of :class:`~rotmod.revolution.cuts.CutSchedule`. Feed
    pulses with :meth:`add_pulse` (as soon as they happen) and samples with
    :meth:`add_sample`; each call returns the increments completed so far.
    """

    def __init__(self, sample_dt: float, index_angle: float = 0.0, stall_timeout: float = np.inf,
                 standstill_rate: float = STANDSTILL_RATE, start: tuple[float, float] | None = None,
                 angle_quantum: float = 0.0, rotating: bool = True) -> None:
        self.schedule = CutSchedule(sample_dt, index_angle, stall_timeout, standstill_rate, start,
                                    angle_quantum, rotating)
        self._th: list[NDArray] = []
        self._dv: list[NDArray] = []
        self._sat: list[bool] = []
        self.seq = 0

    @property
    def first_cut(self) -> Cut | None:
        """The cut that opened the stream, or None before it."""
        return self.schedule.first

    def set_stall_timeout(self, seconds: float) -> None:
        """A new stall timeout, from the next cut on (a configuration change)."""
        self.schedule.stall_timeout = float(seconds)

    def add_pulse(self, t: float, direction: int) -> None:
        """An index pulse at module time ``t`` (s), crossing the mark in ``direction``."""
        self.schedule.add_pulse(t, direction)

    def add_sample(self, t0: float, t1: float, dtheta: NDArray, dv: NDArray, saturated: bool = False
                   ) -> list[Increment]:
        """One sample over ``[t0, t1]`` (rad, m/s, sensor frame at t0); returns new increments."""
        self._th.append(np.asarray(dtheta, dtype=float))
        self._dv.append(np.asarray(dv, dtype=float))
        self._sat.append(bool(saturated))
        last = self.schedule.last
        out = self._increments(last, self.schedule.add_sample(t0, t1, float(dtheta[2]),
                                                              (float(dv[0]), float(dv[1]))))
        k = self.schedule.trim()
        if k:
            del self._th[:k], self._dv[:k], self._sat[:k]
        return out

    def close(self) -> list[Increment]:
        """The samples end: the increments still due, and a partial one up to the last sample."""
        last = self.schedule.last
        return self._increments(last, self.schedule.close())

    def _increments(self, last: Cut | None, cuts: list[Cut]) -> list[Increment]:
        """The increments from ``last`` (the cut before them) to each of ``cuts`` in turn."""
        out = []
        for cut in cuts:
            assert last is not None
            out.append(self._increment(last, cut))
            last = cut
        return out

    def _increment(self, a: Cut, b: Cut) -> Increment:
        window = ImuSamples(np.array(self.schedule.t), np.array(self._th), np.array(self._dv),
                            np.array(self._sat))
        self.seq += 1
        inc = single_increment(window, a.t, b.t, a.angle, b.angle, self.seq)
        inc.full = a.is_pulse and b.is_pulse
        inc.end_pulse = b.is_pulse
        inc.stopped = self.schedule.rotating and not b.is_pulse and b.angle == a.angle
        return inc

    @property
    def buffered_samples(self) -> int:
        """Samples held now (bounded by about one revolution plus the look-ahead)."""
        return len(self._th)
