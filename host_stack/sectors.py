"""Sector frames back into the sectors of an increment.

Holds :class:`SectorCollector`: the three frames of each sector (``ROTMOD_SECTOR_ROT``, ``_VEL``,
``_TIME``, sent together, so with equal alive counters) are matched by sector number and counter;
each sector of the increment under way is passed on as soon as it is whole (a piece, for the
output between revolutions, :meth:`SectorCollector.piece`), and all of them are given to the
increment their ``RevSeq`` names when it is assembled; its last sector is what the
increment's own (exact) totals leave of it after the others, so the sectors compose to the
increment exactly (:func:`rotmod.revolution.sectors.compose_sectors`). The k-th boundary's angle
is the index angle plus ``k 2 pi / Sectors`` (:mod:`rotmod.revolution.sectors`).

Detected and counted, never navigated: the sectors of an increment with one of them missing or
out of order, clipped, or timed outside their increment (``sectors_dropped``: the increment is then
navigated whole, as without sectors), and sector frames left without their increment
(``incomplete_sector``).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from dbc.increment_codec import KEY_MODULO
from host_stack.decode import Decoded
from rotmod.revolution.sectors import Sectors, compose_sectors, vehicle_rotation
from rotmod.types import TWO_PI, Increment

SECTOR_FRAMES = ("ROTMOD_SECTOR_ROT", "ROTMOD_SECTOR_VEL", "ROTMOD_SECTOR_TIME")


def _values(part: dict[str, Decoded]) -> tuple[NDArray, NDArray]:
    """A sector's rotation (rad, its turn off) and velocity increment (m/s), mount frame at its start."""
    return (np.array([part["ROTMOD_SECTOR_ROT"].value(f"DTheta{a}") for a in "XYZ"]),
            np.array([part["ROTMOD_SECTOR_VEL"].value(f"Dv{a}") for a in "XYZ"]))


@dataclass
class SectorCollector:
    """The sector frames heard since the increments they belong to; see the module docstring."""

    counts: Counter[str] = field(default_factory=Counter)
    _parts: dict[tuple[int, int], dict[str, Decoded]] = field(default_factory=dict)
    _born: dict[tuple[int, int], int] = field(default_factory=dict)  # the generation each part began in
    _generation: int = 0
    _live: dict[int, tuple[int, float]] = field(default_factory=dict)  # the last piece passed on: number, end

    def add(self, frame: Decoded) -> dict[str, Decoded] | None:
        """One checked sector frame; the sector's frames when it made them whole."""
        key = (int(frame.raw["Sector"]), int(frame.raw["Counter"]))
        part = self._parts.setdefault(key, {})
        self._born.setdefault(key, self._generation)
        if frame.name in part:
            self.counts["duplicate_frame"] += 1
            return None
        part[frame.name] = frame
        return part if len(part) == len(SECTOR_FRAMES) else None

    def piece(self, part: dict[str, Decoded], seq: int, t0: float, angle0: float, sense: float
              ) -> Increment | None:
        """The whole sector ``part`` as a piece of increment ``seq`` (the one under way, which began at
        ``t0`` s on the host's timeline at angle ``angle0`` rad, turning in ``sense``), or None when it
        is not that increment's next sector (its ``sector`` the number, ``t0``/``t1`` its ends)."""
        time = part["ROTMOD_SECTOR_TIME"]
        number, n = int(time.raw["Sector"]), int(time.value("Sectors"))
        if int(time.raw["RevSeq"]) != seq % KEY_MODULO or int(time.raw["Clipped"]) or number >= n - 1:
            return None
        last = self._live.get(seq)
        if number != (0 if last is None else last[0] + 1):
            return None
        end = t0 + time.raw["EndOffset"] * 1e-6
        start = t0 if last is None else last[1]
        if end <= start:
            return None
        self._live = {seq: (number, end)}
        turn = sense * TWO_PI / n
        rot, dv = _values(part)
        rot[2] += turn
        return Increment(seq=seq, t0=start, t1=end, turn=turn, angle1=angle0 + (number + 1) * turn,
                         dtheta_m=rot, dv_m=dv, sector=number)

    def take(self, inc: Increment, merged: int) -> Sectors | None:
        """The sectors of ``inc`` (just assembled, ``merged`` increments spanned), or None."""
        key = inc.seq % KEY_MODULO
        mine = []
        for k, part in list(self._parts.items()):
            time = part.get("ROTMOD_SECTOR_TIME")
            if time is not None and int(time.raw["RevSeq"]) == key and len(part) == len(SECTOR_FRAMES):
                mine.append(part)
                del self._parts[k], self._born[k]
            elif self._born[k] < self._generation or (time is not None
                                                      and not _newer(time.raw["RevSeq"], key)):
                self.counts["incomplete_sector"] += 1
                del self._parts[k], self._born[k]
        self._generation += 1
        if not mine:
            return None
        mine.sort(key=lambda p: int(p["ROTMOD_SECTOR_TIME"].raw["Sector"]))
        out = self._sectors(inc, mine, merged)
        if out is None:
            self.counts["sectors_dropped"] += 1
        return out

    def _sectors(self, inc: Increment, parts: list[dict[str, Decoded]], merged: int) -> Sectors | None:
        times = [p["ROTMOD_SECTOR_TIME"] for p in parts]
        numbers = [int(t.raw["Sector"]) for t in times]
        n = int(times[0].value("Sectors"))
        offsets = np.array([t.raw["EndOffset"] * 1e-6 for t in times])
        if (merged > 1 or numbers != list(range(len(parts))) or len(parts) >= n
                or any(int(t.raw["Clipped"]) or int(t.value("Sectors")) != n for t in times)
                or np.any(np.diff(offsets) <= 0.0) or offsets[0] <= 0.0 or offsets[-1] >= inc.duration):
            return None
        rot, dv = (np.array(v) for v in zip(*map(_values, parts)))
        sense = 1.0 if inc.turn >= 0.0 else -1.0
        turn = np.full(len(parts), sense * TWO_PI / n)
        rot[:, 2] += turn
        t1 = inc.t0 + offsets
        angle0 = inc.angle1 - inc.turn
        first = Sectors(np.concatenate([[inc.t0], t1[:-1]]), t1, turn, angle0 + np.cumsum(turn), rot, dv)
        # the last sector: what the increment's exact totals leave after the others
        before_th, before_dv = compose_sectors(first)
        before = Rotation.from_rotvec(vehicle_rotation(before_th, turn.sum()))
        whole = Rotation.from_rotvec(vehicle_rotation(inc.dtheta_m, inc.turn))
        last_turn = inc.turn - turn.sum()
        last_rot = (before.inv() * whole).as_rotvec()
        last_rot[2] += last_turn
        last_dv = before.inv().apply(np.asarray(inc.dv_m) - before_dv)
        return Sectors(np.append(first.t0, t1[-1]), np.append(t1, inc.t1), np.append(turn, last_turn),
                       np.append(first.angle1, inc.angle1), np.vstack([rot, last_rot]),
                       np.vstack([dv, last_dv]))


def _newer(seq: int, key: int) -> bool:
    """True when increment key ``seq`` lies after ``key`` (within half the key's range)."""
    return 0 < (int(seq) - key) % KEY_MODULO < KEY_MODULO // 2
