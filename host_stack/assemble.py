"""Increments from the module's frames: assembly, ordering, differencing, resynchronisation.

Holds :class:`IncrementAssembler`, which emits :class:`rotmod.types.Increment`
records, with their sectors (:mod:`host_stack.sectors`). The ten frames of an increment
share a key (``RevSeq``, the sequence number's low 8 bits); the eight that carry the
navigation (rotation and velocity totals, time, state) make it complete; the layout, wraps and differences are
:class:`dbc.increment_codec.IncrementCodec`'s. Each increment is the difference of
its running totals from the previous one used, so when increments are lost the next
complete one spans them exactly: a merged increment, counted as a gap, whose
composition is corrected to first order (``(d - 1) / (2 d) theta x dv`` for ``d`` alike
increments). The totals do not alias within any plausible outage: the angle total
wraps at 65536 turns, the time at 2^32 us (beyond half of it, the frames' receive
times count the wraps), the sequence number at 4096.

Order and identity come from the module's own clock and boot count, never from a
sequence value alone: an increment whose end time lies before the last one used is
stale (``late_frame``: a late or re-sent increment) and changes nothing; a change of
the boot count in ``ROTMOD_REV_STATE`` is a module restart (``restarts``): the totals
start again from that increment, and the restarted module clock is mapped onto one
monotonic host timeline through the receive times (the motion during the restart is
unknown: the navigator coasts across it). A completed increment waits while an older
one is still incomplete, up to :data:`REORDER_DEPTH` completed ones, so swapped frames
cost nothing.

Detected and counted, never passed on: a repeated increment (``duplicate_increment``),
stale ones (``late_frame``), increments never completed (``incomplete_increment``),
values no module can produce (``implausible``); a repeated frame (``duplicate_frame``).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from dbc.increment_codec import (
    ESSENTIAL,
    KEY_MODULO,
    OPTIONAL,
    SEQ_MODULO,
    TIME_MODULO,
    IncrementCodec,
    Totals,
)
from host_stack.decode import Decoded
from host_stack.sectors import SECTOR_FRAMES, SectorCollector
from rotmod.frames import cross3
from rotmod.types import TWO_PI, Increment

MAX_PENDING = 8  #: incomplete increments held at most
REORDER_DEPTH = 2  #: completed increments that wait for an older incomplete one
STALE_SLOT_S = 1.0  #: s: frames with one key received further apart belong to different increments
HALF_TIME_S = TIME_MODULO // 2 * 1e-6
TIME_WRAP_S = TIME_MODULO * 1e-6
MAX_TURN_RATE = TWO_PI * 60.0  #: rad/s: no wheel or platform turns faster (60 rev/s)


@dataclass
class _State:
    totals: Totals
    t: float  #: end time on the host timeline, s
    angle: float  #: unwrapped angle, rad
    rx: float  #: receive time of the frame that completed it, s


@dataclass
class IncrementAssembler:
    """Collects frames by key, orders complete increments and emits :class:`Increment` records."""

    limit_rotation: float = 1.0  #: rad of vehicle rotation in one increment, beyond: implausible
    limit_rate: float = 2.0  #: rad/s of vehicle rotation over a long span (a gap), beyond: implausible
    limit_velocity: float = 60.0  #: m/s in one increment
    limit_duration: float = 30.0  #: s
    counts: Counter[str] = field(default_factory=Counter)
    codec: IncrementCodec = field(default_factory=IncrementCodec)
    _pending: dict[int, dict[str, Decoded]] = field(default_factory=dict)
    _opened: dict[int, float] = field(default_factory=dict)  # receive time of each pending slot's first frame
    _ready: list[tuple[Totals, float, int]] = field(default_factory=list)  # completed, waiting
    _last: _State | None = None
    _mean_duration: float = 0.0  #: s, of single increments (to count the lost ones of a long gap)
    _sectors: SectorCollector | None = None
    _sense: float = 1.0  #: the sense of the last increment's turn (a sector's, until its increment says)

    def __post_init__(self) -> None:
        self._sectors = SectorCollector(self.counts)

    def add(self, frame: Decoded) -> list[Increment]:
        """Take one checked frame; returns the increments it released, in order (0 or more), or the
        sector of the increment under way it made whole (``sector`` >= 0)."""
        if frame.name in SECTOR_FRAMES:
            part = self._sectors.add(frame)
            last = self._last
            if part is None or last is None:
                return []
            seq = (last.totals.seq + 1) % SEQ_MODULO
            piece = self._sectors.piece(part, seq, last.t, last.angle, self._sense)
            return [] if piece is None else [piece]
        if frame.name not in ESSENTIAL and frame.name not in OPTIONAL:
            return []
        key = frame.raw["RevSeq"]
        slot = self._pending.get(key)
        if slot is None:
            slot = self._pending[key] = {}
            self._opened[key] = frame.t
        elif frame.t - self._opened[key] > STALE_SLOT_S:
            # an increment's frames go out together: these are of an older one with the same key
            self.counts["incomplete_increment"] += 1
            slot.clear()
            self._opened[key] = frame.t
        if frame.name in slot:
            self.counts["duplicate_frame"] += 1
            return []
        slot[frame.name] = frame
        if not all(n in slot for n in ESSENTIAL):
            if len(self._pending) > MAX_PENDING:
                oldest = min(self._pending, key=self._age)
                del self._pending[oldest]
                self.counts["incomplete_increment"] += 1
            return self._release()
        del self._pending[key]
        rx = max(f.t for f in slot.values())
        self._ready.append((self.codec.read({name: f.raw for name, f in slot.items()}), rx,
                            int(slot["ROTMOD_REV_TIME"].raw["SampleCount"])))
        return self._release()

    def finish(self) -> list[Increment]:
        """The end of the stream: release what waits; what never completed is counted."""
        self.counts["incomplete_increment"] += len(self._pending)
        self._pending.clear()
        return self._release(force=True)

    def _age(self, key: int) -> int:
        """How far behind the last increment used a key lies (0: just after it)."""
        last = self._last.totals.seq % KEY_MODULO if self._last is not None else key
        return (key - last - 1) % KEY_MODULO

    def _release(self, force: bool = False) -> list[Increment]:
        out: list[Increment] = []
        while self._ready:
            self._ready.sort(key=lambda r: self._age(r[0].seq % KEY_MODULO))
            new, rx, n = self._ready[0]
            older = [k for k in self._pending if self._age(k) < self._age(new.seq % KEY_MODULO)]
            if older and not force and len(self._ready) <= REORDER_DEPTH:
                break  # an older increment is still arriving: wait for it
            self._ready.pop(0)
            for k in older:  # given up: the merged increment spans them
                del self._pending[k]
                self.counts["incomplete_increment"] += 1
            out += self._complete(new, rx, n)
        return out

    def _baseline(self, new: Totals, t: float, rx: float) -> None:
        self._last = _State(new, t, new.angle * self.codec.angle_lsb, rx)

    def _complete(self, new: Totals, rx: float, n_samples: int) -> list[Increment]:
        last = self._last
        if last is None:
            if new.seq != 0 or any(new.totals):
                self.counts["baseline_increment"] += 1  # joined late: this one only sets the totals
            self._baseline(new, new.time_us * 1e-6, rx)
            return []
        if new.boot != last.totals.boot:
            # the module restarted: its totals and clock start again; the host's timeline goes on
            # by the receive times (the module sends at once, so they follow its clock)
            self.counts["restarts"] += 1
            since_boot = new.time_us * 1e-6
            gap = rx - last.rx if np.isfinite(rx - last.rx) and rx >= last.rx else since_boot
            self._baseline(new, last.t + max(gap, 0.0), rx)
            return []
        dtheta, dv, turn, duration, d = self.codec.difference(new, last.totals)
        rx_gap = rx - last.rx
        if np.isfinite(rx_gap) and rx_gap > HALF_TIME_S:  # beyond half the clock's wrap: count the wraps
            duration += TIME_WRAP_S * round((rx_gap - duration) / TIME_WRAP_S)
        elif duration >= HALF_TIME_S:  # before the last one used: late, or re-sent
            self.counts["late_frame"] += 1
            return []
        if duration == 0.0:
            self.counts["duplicate_increment"] += 1
            return []
        if self._mean_duration > 0.0 and duration > 0.5 * SEQ_MODULO * self._mean_duration:
            d += SEQ_MODULO * max(0, round((duration / self._mean_duration - d) / SEQ_MODULO))
        d = max(d, 1)
        vehicle = dtheta - np.array([0.0, 0.0, turn])
        if (np.linalg.norm(vehicle) > self.limit_rotation * d + self.limit_rate * duration
                or np.linalg.norm(dv) > self.limit_velocity * d
                or duration > self.limit_duration * d or abs(turn) > MAX_TURN_RATE * duration + 2.0 * TWO_PI):
            self.counts["implausible"] += 1
            return []
        if d > 1:
            self.counts["gaps"] += 1
            self.counts["lost_increments"] += d - 1
            # the d increments' velocity changes, each in its own start frame, summed: composed in
            # the first one's they gain sum_{j<k} theta_j x dv_k, (d - 1) / (2 d) theta x dv for d alike
            # (a rotating module's axis component carries the gyro's scale error times the turns, not
            # the vehicle's rotation: only the cross-axis part of it is used then)
            rot = vehicle if turn == 0.0 else np.array([vehicle[0], vehicle[1], 0.0])
            dv = dv + (d - 1) / (2 * d) * cross3(rot, dv)
        else:
            self._mean_duration = duration if self._mean_duration == 0.0 else \
                0.95 * self._mean_duration + 0.05 * duration
        sums_dtheta, sums_dv = np.full(3, np.nan), np.full(3, np.nan)
        if d == 1 and new.sums is not None:
            sums_dtheta[:2], sums_dv[:2] = new.sums[:2], new.sums[2:]
        flags = new.flags
        hidden_turn = d > 1 and new.position != last.totals.position
        t1 = last.t + duration
        inc = Increment(seq=new.seq, t0=last.t, t1=t1, turn=turn, angle1=last.angle + turn, dtheta_m=dtheta,
                        dv_m=dv, sum_dtheta_s=sums_dtheta, sum_dv_s=sums_dv, n_samples=n_samples,
                        full=bool(flags["Full"]) and d == 1, end_pulse=bool(flags["EndPulse"]),
                        saturated=bool(flags["Saturated"]), stopped=bool(flags["Stopped"]) and d == 1,
                        merged=d, position=new.position,
                        # a turn may hide in lost increments: a changed position across them says so
                        reoriented=bool(flags["Reorientation"]) or hidden_turn,
                        aux=bool(flags["AuxImu"]))
        inc.sectors = self._sectors.take(inc, d)
        if turn != 0.0:
            self._sense = 1.0 if turn > 0.0 else -1.0
        self._last = _State(new, t1, last.angle + turn, rx)
        self.counts["increments"] += 1
        return [inc]
