"""Increments from the module's frames: assembly by sequence number and differencing.

Holds :class:`IncrementAssembler`, which emits :class:`rotmod.types.Increment`
records. The ten frames of an increment share a sequence number (RevSeq); the eight
that carry the navigation (rotation and velocity totals, time, state) make it
complete; the layout, wraps and differences are :class:`dbc.increment_codec.IncrementCodec`'s.
Each increment is the difference of its running totals from the previous complete one's, so when
increments are lost the next complete one spans them: a merged increment, counted
as a gap, whose rotation and velocity are exact sums and whose composition is
corrected to first order (``f (1 - f) theta x dv`` with the duration split ``f``).

Detected and counted, never passed on: a repeated sequence number
(``duplicate_increment``), frames of an increment older than the last one used
(``late_frame``), increments left incomplete when a newer one completed
(``incomplete_increment``), values no module can produce (``implausible``). A
module restart (increment 0 again, or its time going back) resynchronises the
totals (``restarts``).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from dbc.increment_codec import ESSENTIAL, OPTIONAL, SEQ_MODULO, IncrementCodec, Totals
from host_stack.decode import Decoded
from rotmod.frames import cross3
from rotmod.types import TWO_PI, Increment

MAX_PENDING = 8
HALF_SEQ = SEQ_MODULO // 2


@dataclass
class _State:
    totals: Totals
    t: float  # unwrapped seconds
    angle: float  # unwrapped angle, rad


@dataclass
class IncrementAssembler:
    """Collects frames by sequence number and emits :class:`HostIncrement` records."""

    limit_rotation: float = 1.0  #: rad of vehicle rotation in one increment, beyond: implausible
    limit_velocity: float = 60.0  #: m/s in one increment
    limit_duration: float = 30.0  #: s
    counts: Counter[str] = field(default_factory=Counter)
    codec: IncrementCodec = field(default_factory=IncrementCodec)
    _pending: dict[int, dict[str, Decoded]] = field(default_factory=dict)
    _last: _State | None = None
    _late_run: int = 0

    def add(self, frame: Decoded) -> list[Increment]:
        """Take one checked frame; returns the increments it completed (0 or 1)."""
        if frame.name not in ESSENTIAL and frame.name not in OPTIONAL:
            return []
        seq = frame.raw["RevSeq"]
        if self._last is not None and frame.name in ESSENTIAL:
            d = (seq - self._last.totals.seq) % SEQ_MODULO
            if d >= HALF_SEQ and seq != 0 and self._late_run < 3:
                self.counts["late_frame"] += 1
                return []
        slot = self._pending.setdefault(seq, {})
        if frame.name in slot:
            self.counts["duplicate_frame"] += 1
            return []
        slot[frame.name] = frame
        if not all(n in slot for n in ESSENTIAL):
            if len(self._pending) > MAX_PENDING:
                oldest = next(iter(self._pending))
                del self._pending[oldest]
                self.counts["incomplete_increment"] += 1
            return []
        del self._pending[seq]
        return self._complete(seq, slot)

    def _complete(self, seq: int, slot: dict[str, Decoded]) -> list[Increment]:
        new = self.codec.read(seq, {name: f.raw for name, f in slot.items()})
        last = self._last
        # the module opens with increment 0 carrying zero totals: that, not a sequence number that
        # happens to be 0 after a loss at the wrap, is a restart
        restart = seq == 0 and last is not None and not any(new.totals)
        if restart or last is None:
            if last is not None:
                self.counts["restarts"] += 1
            if seq != 0:
                self.counts["baseline_increment"] += 1  # joined late: this one only sets the totals
            self._last = _State(new, new.time_us * 1e-6, new.angle * self.codec.angle_lsb)
            self._drop_older(seq)
            return []
        dtheta, dv, turn, duration, d = self.codec.difference(new, last.totals)
        if d == 0:
            self.counts["duplicate_increment"] += 1
            return []
        if d >= HALF_SEQ or duration >= 2147.483648:  # behind the last one (half the time counter)
            self._late_run += 1
            if self._late_run < 3:
                self.counts["late_frame"] += 1
                return []
            # three complete increments in a row behind the last one: the module
            # restarted and its increment 0 was missed; start again from this one
            self.counts["restarts"] += 1
            self._late_run = 0
            self._last = _State(new, last.t, last.angle)
            self._drop_older(seq)
            return []
        self._late_run = 0
        vehicle = dtheta - np.array([0.0, 0.0, turn])
        if (np.linalg.norm(vehicle) > self.limit_rotation * d or np.linalg.norm(dv) > self.limit_velocity * d
                or not 0.0 < duration <= self.limit_duration * d or abs(turn) > 2.0 * TWO_PI * d):
            self.counts["implausible"] += 1
            return []
        if d > 1:
            self.counts["gaps"] += 1
            self.counts["lost_increments"] += d - 1
            f = 0.5  # the lost part's share of the span is unknown: take half
            dv = dv + f * (1 - f) * cross3(vehicle, dv)
        sums_dtheta, sums_dv = np.full(3, np.nan), np.full(3, np.nan)
        if d == 1 and new.sums is not None:
            sums_dtheta[:2], sums_dv[:2] = new.sums[:2], new.sums[2:]
        flags = new.flags
        t1 = last.t + duration
        inc = Increment(seq=seq, t0=last.t, t1=t1, turn=turn, angle1=last.angle + turn, dtheta_m=dtheta,
                        dv_m=dv, sum_dtheta_s=sums_dtheta, sum_dv_s=sums_dv,
                        n_samples=int(slot["ROTMOD_REV_TIME"].raw["SampleCount"]),
                        full=bool(flags["Full"]) and d == 1, end_pulse=bool(flags["EndPulse"]),
                        saturated=bool(flags["Saturated"]), stopped=bool(flags["Stopped"]) and d == 1,
                        merged=d)
        self._last = _State(new, t1, last.angle + turn)
        self._drop_older(seq)
        self.counts["increments"] += 1
        return [inc]

    def _drop_older(self, seq: int) -> None:
        for s in list(self._pending):
            if (seq - s) % SEQ_MODULO < HALF_SEQ:
                del self._pending[s]
                self.counts["incomplete_increment"] += 1
