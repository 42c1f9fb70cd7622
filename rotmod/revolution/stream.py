"""Revolution processing one sample at a time, in bounded memory (the firmware's form).

Holds :class:`RevolutionStream`, which takes IMU samples and index-pulse events as
they happen and emits :class:`~rotmod.types.Increment` records: the cuts come from
:class:`rotmod.revolution.cuts.CutSchedule` (the same schedule :func:`make_cuts`
drives over a record) and each increment from
:func:`rotmod.revolution.demodulation.single_increment`. It keeps only the samples
since the last cut (about one revolution) plus a short look-ahead. With ``sectors`` above 1 it
also cuts each revolution into sectors (:mod:`rotmod.revolution.sectors`): each sector is ready as
soon as it ends (:meth:`RevolutionStream.take_sectors`), and the increment that ends the revolution
carries all of them (``Increment.sectors``).

Latency: a cut inside sample k is made once sample k + 2 has arrived. Module time is
in seconds here; the firmware quantises it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rotmod.revolution.cuts import STANDSTILL_RATE, Cut, CutSchedule
from rotmod.revolution.demodulation import single_increment
from rotmod.revolution.sectors import SectorClock, Sectors
from rotmod.types import ImuSamples, Increment


class RevolutionStream:
    """Streaming cut schedule and exact composition.

    The parameters are those of :class:`~rotmod.revolution.cuts.CutSchedule`, and ``sectors``
    per revolution with their ``sector_angle`` (:class:`~rotmod.revolution.sectors.SectorClock`).
    Feed pulses with :meth:`add_pulse` (as soon as they happen) and samples with
    :meth:`add_sample`; each call returns the increments completed so far.
    """

    def __init__(self, sample_dt: float, index_angle: float = 0.0, stall_timeout: float = np.inf,
                 standstill_rate: float = STANDSTILL_RATE, start: tuple[float, float] | None = None,
                 angle_quantum: float = 0.0, rotating: bool = True, sectors: int = 1,
                 sector_angle: str = "gyro") -> None:
        self.schedule = CutSchedule(sample_dt, index_angle, stall_timeout, standstill_rate, start,
                                    angle_quantum, rotating)
        self._th: list[NDArray] = []
        self._dv: list[NDArray] = []
        self._sat: list[bool] = []
        self.seq = 0
        self.clock = SectorClock(sectors, sector_angle)
        self._pieces: list[Increment] = []  # sectors of the increment under way
        self._ready: list[tuple[Increment, int]] = []  # sectors ended (and their count), not yet taken
        self._begun = False

    @property
    def first_cut(self) -> Cut | None:
        """The cut that opened the stream, or None before it."""
        return self.schedule.first

    def set_sectors(self, n: int) -> None:
        """Sectors per revolution from the next revolution on (a configuration change)."""
        self.clock.sectors = int(n)

    def take_sectors(self) -> list[tuple[Increment, int]]:
        """The sectors ended since the last call, each as an increment piece whose ``seq`` is the
        increment it belongs to, with the sectors per revolution it was cut for; the last sector
        of an increment comes with the increment only."""
        out, self._ready = self._ready, []
        return out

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
        cuts = self.schedule.add_sample(t0, t1, float(dtheta[2]), (float(dv[0]), float(dv[1])))
        out = self._increments(last, cuts, self.schedule.t[-1] - self.schedule.min_gap)
        k = self.schedule.trim()
        if k:
            del self._th[:k], self._dv[:k], self._sat[:k]
        return out

    def close(self) -> list[Increment]:
        """The samples end: the increments still due, and a partial one up to the last sample."""
        last = self.schedule.last
        return self._increments(last, self.schedule.close(), -np.inf)

    def _increments(self, last: Cut | None, cuts: list[Cut], horizon: float) -> list[Increment]:
        """The increments from ``last`` (the cut before them) to each of ``cuts`` in turn, and the
        sectors that end before them or by ``horizon`` (s)."""
        out: list[Increment] = []
        cuts = list(cuts)
        if last is not None and not self._begun:
            self._begun = True
            self.clock.start(last.t, last.angle, last.is_pulse)
        while last is not None:
            after = self._pieces[-1].t1 if self._pieces else last.t
            bound = min(horizon, cuts[0].t - self.schedule.min_gap) if cuts else horizon
            nxt = self.clock.due(after, bound, self.schedule.min_gap, self.schedule.turned_since)
            if nxt is not None and not cuts and self.schedule.ends_near(nxt[0]):
                nxt = None  # the increment ends at once: its last sector is the rest of it
            if nxt is not None:
                a_angle = self._pieces[-1].angle1 if self._pieces else last.angle
                piece = self._piece(after, nxt[0], a_angle, nxt[1], self.seq + 1)
                piece.sector = len(self._pieces)
                self._pieces.append(piece)
                self._ready.append((piece, self.clock.in_force))
                continue
            if not cuts:
                break
            cut = cuts.pop(0)
            out.append(self._increment(last, cut))
            last = cut
        return out

    def _piece(self, t0: float, t1: float, phi0: float, phi1: float, seq: int) -> Increment:
        window = ImuSamples(np.array(self.schedule.t), np.array(self._th), np.array(self._dv),
                            np.array(self._sat))
        return single_increment(window, t0, t1, phi0, phi1, seq)

    def _increment(self, a: Cut, b: Cut) -> Increment:
        self.seq += 1
        inc = self._piece(a.t, b.t, a.angle, b.angle, self.seq)
        inc.full = a.is_pulse and b.is_pulse
        inc.end_pulse = b.is_pulse
        inc.stopped = self.schedule.rotating and not b.is_pulse and b.angle == a.angle
        if self._pieces:
            p = self._pieces[-1]
            inc.sectors = Sectors.from_pieces([*self._pieces, self._piece(p.t1, b.t, p.angle1, b.angle,
                                                                          self.seq)])
            self._pieces = []
        self.clock.ended(b.t, inc.turn, inc.full)
        self.clock.start(b.t, b.angle, b.is_pulse)
        return inc

    @property
    def buffered_samples(self) -> int:
        """Samples held now (bounded by about one revolution plus the look-ahead)."""
        return len(self._th)
