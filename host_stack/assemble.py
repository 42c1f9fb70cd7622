"""Increments from the module's frames: assembly by sequence number and differencing.

Holds :class:`HostIncrement` and :class:`IncrementAssembler`. The ten frames of an
increment share a sequence number (RevSeq); the eight that carry the navigation
(rotation and velocity totals, time, state) make it complete. Each increment is
the difference of its running totals from the previous complete one's, so when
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
from numpy.typing import NDArray

import dbc
from host_stack.decode import Decoded
from rotmod.frames import cross3

AXES = ("X", "Y", "Z")
ESSENTIAL = tuple([f"ROTMOD_ROT_{a}" for a in AXES] + [f"ROTMOD_VEL_{a}" for a in AXES]
                  + ["ROTMOD_REV_TIME", "ROTMOD_REV_STATE"])
OPTIONAL = ("ROTMOD_SUM_ROT", "ROTMOD_SUM_VEL")
MAX_PENDING = 8
TWO_PI = 2.0 * np.pi


@dataclass
class HostIncrement:
    """One increment as the host uses it (module time, mount frame at t0)."""

    seq: int
    t0: float  #: s, module time, unwrapped
    t1: float
    dtheta_m: NDArray  #: rad; z holds the turn
    dv_m: NDArray  #: m/s
    turn: float  #: rad
    full: bool
    end_pulse: bool
    saturated: bool
    stopped: bool
    merged: int = 1  #: increments it stands for (more than 1 after a loss)
    sums: NDArray | None = None  #: sensor-frame sums (rad, rad, m/s, m/s) when received

    @property
    def duration(self) -> float:
        return self.t1 - self.t0


@dataclass
class _State:
    seq: int
    totals: list[int]  # six raw totals
    angle: int  # raw angle total
    time_raw: int  # raw 32-bit microseconds
    t: float  # unwrapped seconds


@dataclass
class IncrementAssembler:
    """Collects frames by sequence number and emits :class:`HostIncrement` records."""

    limit_rotation: float = 1.0  #: rad of vehicle rotation in one increment, beyond: implausible
    limit_velocity: float = 60.0  #: m/s in one increment
    limit_duration: float = 30.0  #: s
    counts: Counter[str] = field(default_factory=Counter)
    _pending: dict[int, dict[str, Decoded]] = field(default_factory=dict)
    _last: _State | None = None
    _late_run: int = 0

    def __post_init__(self) -> None:
        db = dbc.database()
        rot = db.get_message_by_name("ROTMOD_ROT_X").get_signal_by_name("DThetaTotal")
        vel = db.get_message_by_name("ROTMOD_VEL_X").get_signal_by_name("DVTotal")
        ang = db.get_message_by_name("ROTMOD_REV_STATE").get_signal_by_name("AngleTotal")
        self._lsb = np.array([rot.scale] * 3 + [vel.scale] * 3)
        self._wrap = 1 << rot.length
        self._angle_lsb, self._angle_wrap = ang.scale, 1 << ang.length

    @staticmethod
    def _signed(delta: int, wrap: int) -> int:
        delta %= wrap
        return delta - wrap if delta >= wrap // 2 else delta

    def add(self, frame: Decoded) -> list[HostIncrement]:
        """Take one checked frame; returns the increments it completed (0 or 1)."""
        if frame.name not in ESSENTIAL and frame.name not in OPTIONAL:
            return []
        seq = frame.raw["RevSeq"]
        if self._last is not None and frame.name in ESSENTIAL:
            d = (seq - self._last.seq) % 256
            if d >= 128 and seq != 0 and self._late_run < 3:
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

    def _complete(self, seq: int, slot: dict[str, Decoded]) -> list[HostIncrement]:
        totals = [slot[f"ROTMOD_ROT_{a}"].raw["DThetaTotal"] for a in AXES] + \
                 [slot[f"ROTMOD_VEL_{a}"].raw["DVTotal"] for a in AXES]
        rt, st = slot["ROTMOD_REV_TIME"], slot["ROTMOD_REV_STATE"]
        time_raw, angle = rt.raw["EndTime"], st.raw["AngleTotal"]
        last = self._last
        restart = seq == 0 and last is not None and (seq - last.seq) % 256 != 1  # not a wrap 255 -> 0
        if restart or last is None:
            if last is not None:
                self.counts["restarts"] += 1
            if seq != 0:
                self.counts["baseline_increment"] += 1  # joined late: this one only sets the totals
            self._last = _State(seq, totals, angle, time_raw, time_raw * 1e-6)
            self._drop_older(seq)
            return []
        d = (seq - last.seq) % 256
        dt_us = (time_raw - last.time_raw) % (1 << 32)
        if d == 0:
            self.counts["duplicate_increment"] += 1
            return []
        if d >= 128 or dt_us >= 1 << 31:
            self._late_run += 1
            if self._late_run < 3:
                self.counts["late_frame"] += 1
                return []
            # three complete increments in a row behind the last one: the module
            # restarted and its increment 0 was missed; start again from this one
            self.counts["restarts"] += 1
            self._late_run = 0
            self._last = _State(seq, totals, angle, time_raw, last.t)
            self._drop_older(seq)
            return []
        self._late_run = 0
        t1 = last.t + dt_us * 1e-6
        delta = np.array([self._signed(a - b, self._wrap) for a, b in zip(totals, last.totals)]) * self._lsb
        turn = self._signed(angle - last.angle, self._angle_wrap) * self._angle_lsb
        dtheta, dv = delta[:3].copy(), delta[3:].copy()
        vehicle = dtheta - np.array([0.0, 0.0, turn])
        if (np.linalg.norm(vehicle) > self.limit_rotation * d or np.linalg.norm(dv) > self.limit_velocity * d
                or not 0.0 < t1 - last.t <= self.limit_duration * d or abs(turn) > 2.0 * TWO_PI * d):
            self.counts["implausible"] += 1
            return []
        full = bool(st.raw["Full"]) and d == 1
        if d > 1:
            self.counts["gaps"] += 1
            self.counts["lost_increments"] += d - 1
            f = 0.5  # the lost part's share of the span is unknown: take half
            dv = dv + f * (1 - f) * cross3(vehicle, dv)
        sums = None
        if d == 1 and all(n in slot for n in OPTIONAL):
            sr, sv = slot["ROTMOD_SUM_ROT"], slot["ROTMOD_SUM_VEL"]
            sums = np.array([sr.value("SumThetaX"), sr.value("SumThetaY"),
                             sv.value("SumDvX"), sv.value("SumDvY")])
        inc = HostIncrement(seq=seq, t0=last.t, t1=t1, dtheta_m=dtheta, dv_m=dv, turn=turn, full=full,
                            end_pulse=bool(st.raw["EndPulse"]),
                            saturated=bool(st.raw["Saturated"]),
                            stopped=bool(st.raw["Stopped"]) and d == 1, merged=d, sums=sums)
        self._last = _State(seq, totals, angle, time_raw, t1)
        self._drop_older(seq)
        self.counts["increments"] += 1
        return [inc]

    def _drop_older(self, seq: int) -> None:
        for s in list(self._pending):
            if (seq - s) % 256 < 128:
                del self._pending[s]
                self.counts["incomplete_increment"] += 1
