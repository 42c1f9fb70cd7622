"""Authenticated increments on the host: a module's frames reach the navigation only once verified.

Holds :class:`IncrementVerifier`, between the decoder and a module's assembler when the host has
the module's key (:mod:`dbc.secoc`). It holds each increment's frames (by ``RevSeq``) and each
sector's (by sector number and alive counter) until an authenticator frame (``ROTMOD_AUTH``) of
that increment or sector verifies them, then passes them on in the order they came. Several
frames of one name may wait in a group: another node can send frames under the module's
identifiers with the same ``RevSeq`` (E2E cannot tell them apart: its CRC and counter are
public), so the verifier tries the combinations, those received nearest the authenticator first,
up to :data:`MACS_PER_ATTEMPT` MACs an attempt; the frames that lose are counted.

Rejected and counted by frame, never navigated:

- ``unauthenticated``: frames whose group no authenticator verified (a bad or missing MAC), or
  that lost to the frames it did verify, and authenticators that verified nothing;
- ``stale_freshness``: frames whose authenticator verifies only with a freshness value at or
  before the last one accepted (a replay), and that authenticator.

A module restart (a new boot count in ``ROTMOD_REV_STATE``) reaches the assembler only with a
fresh, authenticated boot. :func:`save_freshness` and :func:`load_freshness` keep the last values
accepted across a host's runs (``rotmod host --freshness FILE``), as a module keeps its boot count.
Index-pulse and status frames are not authenticated: the navigation does not use them.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from dbc.increment_codec import ESSENTIAL, KEY_MODULO, OPTIONAL, SEQ_MODULO
from dbc.secoc import INCREMENT_PART, Authenticator, Freshness, sequence_candidates
from host_stack.decode import Decoded
from host_stack.sectors import SECTOR_FRAMES

MAX_GROUPS = 32  #: groups of frames waiting for their authenticator, at most
STALE_GROUP_S = 1.0  #: s: a group's frames left unverified this long after its first are given up
EXPIRY_STEP_S = 0.1  #: s of receive time between looks for expired groups (given up that much late at most)
MACS_PER_ATTEMPT = 4096  #: MACs one verification may compute (a flood of look-alike frames is bounded)
REASONS = ("unauthenticated", "stale_freshness")
#: the frames an authenticator covers, by name: True a sector's, False an increment's
_SECTOR = {**dict.fromkeys(ESSENTIAL + OPTIONAL, False), **dict.fromkeys(SECTOR_FRAMES, True)}


@dataclass
class _Group:
    """Frames of one increment or one sector, as received: the candidates for each name."""

    opened: float  #: receive time of its first frame, s
    sector: bool
    frames: dict[str, list[Decoded]] = field(default_factory=dict)
    arrival: dict[int, int] = field(default_factory=dict)  #: id() of each frame: its arrival number
    count: int = 0  #: frames held

    def auth_keys(self) -> set[tuple[int, int]]:
        """The ``(Part, RevSeq)`` an authenticator of this group carries."""
        if self.sector:
            times = self.frames.get("ROTMOD_SECTOR_TIME", ())
            return {(int(f.raw["Sector"]), int(f.raw["RevSeq"])) for f in times}
        return {(INCREMENT_PART, int(f.raw["RevSeq"])) for f in self.frames.get("ROTMOD_ROT_X", ())}


@dataclass
class IncrementVerifier:
    """One module's frames, held until authenticated; see the module docstring.

    Its frames carry their data bytes (a decoder with ``keep_data``, as the front end's with a key):
    the MAC covers them as received. ``auth_id`` is the module's ``ROTMOD_AUTH`` identifier,
    ``counts`` where the rejections are counted (the module's assembler's).
    """

    key: bytes
    auth_id: int
    counts: Counter[str] = field(default_factory=Counter)
    last: Freshness | None = None  #: the freshness value last accepted
    _auth: Authenticator | None = None
    _groups: dict[tuple, _Group] = field(default_factory=dict)
    _auths: dict[tuple[int, int], list[Decoded]] = field(default_factory=dict)
    _arrivals: int = 0
    _next_expiry: float = float("-inf")

    def __post_init__(self) -> None:
        self._auth = Authenticator(self.key)

    def add(self, frame: Decoded) -> list[Decoded]:
        """One checked frame of the module; the frames it verified (often none), in arrival order."""
        if frame.t >= self._next_expiry:
            self._expire(frame.t)
            self._next_expiry = frame.t + EXPIRY_STEP_S
        if frame.name == "ROTMOD_AUTH":
            key = (int(frame.raw["Part"]), int(frame.raw["RevSeq"]))
            self._auths.setdefault(key, []).append(frame)
            if key[0] == INCREMENT_PART:  # an increment's group is keyed by the sequence number it carries
                groups = [("i", key[1])] if ("i", key[1]) in self._groups else []
            else:
                groups = [k for k, g in self._groups.items() if g.sector and key in g.auth_keys()]
        else:
            sector = _SECTOR.get(frame.name)
            if sector is None:
                return [frame]  # not an increment's or a sector's: nothing the navigation uses
            raw = frame.raw
            gkey = ("s", raw["Sector"], raw["Counter"]) if sector else ("i", raw["RevSeq"])
            group = self._groups.get(gkey)
            if group is None:
                group = self._groups[gkey] = _Group(frame.t, sector)
            same = group.frames.setdefault(frame.name, [])
            if same and any(f.raw == raw for f in same):
                self.counts["duplicate_frame"] += 1
                return []
            same.append(frame)
            group.arrival[id(frame)] = self._arrivals
            group.count += 1
            self._arrivals += 1
            groups = [gkey] if self._auths else []  # a module sends its authenticator last
        out: list[Decoded] = []
        for gkey in groups:
            out += self._attempt(gkey)
        if len(self._groups) > MAX_GROUPS:
            self._drop(min(self._groups, key=lambda k: self._groups[k].opened))
        return out

    def finish(self) -> None:
        """The end of the input: what still waits was never authenticated."""
        for gkey in list(self._groups):
            self._drop(gkey)
        self._expire(float("inf"))

    def _expire(self, now: float) -> None:
        for gkey in [k for k, g in self._groups.items() if now - g.opened > STALE_GROUP_S]:
            self._drop(gkey)
        for akey in list(self._auths):
            keep = [a for a in self._auths[akey] if now - a.t <= STALE_GROUP_S]
            self.counts["unauthenticated"] += len(self._auths[akey]) - len(keep)
            if keep:
                self._auths[akey] = keep
            else:
                del self._auths[akey]

    def _drop(self, gkey: tuple) -> None:
        group = self._groups.pop(gkey)
        self.counts["unauthenticated"] += group.count

    def _attempt(self, gkey: tuple) -> list[Decoded]:
        """Verify group ``gkey`` against the authenticators waiting for it; its frames when one does."""
        group = self._groups[gkey]
        needed = SECTOR_FRAMES if group.sector else ESSENTIAL
        if any(n not in group.frames for n in needed):
            return []
        for akey in sorted(group.auth_keys()):
            for auth in self._auths.get(akey, ()):
                found = self._verify(group, needed, auth)
                if found is None:
                    continue
                chosen, fv, fresh = found
                del self._groups[gkey]
                self._auths[akey].remove(auth)
                if not self._auths[akey]:
                    del self._auths[akey]
                used = len(chosen) + 1
                if not fresh:
                    self.counts["stale_freshness"] += used
                    self.counts["unauthenticated"] += group.count - len(chosen)
                    return []
                self.counts["unauthenticated"] += group.count - len(chosen)
                self.last = fv
                return sorted(chosen, key=lambda f: group.arrival[id(f)])
        return []

    def _combinations(self, group: _Group, needed: tuple[str, ...], auth: Decoded) -> Iterator[list[Decoded]]:
        """The sets of ``group``'s frames ``auth`` may cover, the likeliest first. A module sends the
        frames of an increment (or a sector) together, each identifier once, so their alive
        counters are equal: candidates are combined only within one counter value (the sums' own),
        those received nearest the authenticator first."""
        optional = [n for n in OPTIONAL if n in group.frames] if not group.sector else []
        if all(len(c) == 1 for c in group.frames.values()):  # the usual case: one frame of each name
            main = [group.frames[n][0] for n in needed]
            if len(optional) == len(OPTIONAL):
                yield main + [group.frames[n][0] for n in optional]
            yield main
            return
        near = {n: sorted(c, key=lambda f: abs(f.t - auth.t)) for n, c in group.frames.items()}

        def alike(names: list[str]) -> Iterator[tuple[Decoded, ...]]:
            values = dict.fromkeys(f.raw["Counter"] for f in near[names[0]])
            for c in values:
                yield from itertools.product(*([f for f in near[n] if f.raw["Counter"] == c] for n in names))

        if len(optional) == len(OPTIONAL):
            for main in alike(list(needed)):
                for sums in alike(optional):
                    yield [*main, *sums]
        for main in alike(list(needed)):
            yield list(main)

    def _verify(self, group: _Group, needed: tuple[str, ...], auth: Decoded
                ) -> tuple[list[Decoded], Freshness, bool] | None:
        """``(frames, freshness, fresh)`` of the first set of ``group``'s frames ``auth`` verifies,
        the fresh values tried before the stale ones; None when none does."""
        mac, boot, part = int(auth.raw["Mac"]), int(auth.raw["FreshnessBoot"]), int(auth.raw["Part"])
        budget = MACS_PER_ATTEMPT
        for fresh_pass in (True, False):
            for combo in self._combinations(group, needed, auth):
                if group.sector:
                    if int(combo[needed.index("ROTMOD_SECTOR_TIME")].raw["RevSeq"]) != auth.raw["RevSeq"]:
                        continue
                    low, modulo = int(auth.raw["RevSeq"]), KEY_MODULO
                else:
                    rx = combo[needed.index("ROTMOD_ROT_X")].raw
                    low, modulo = rx.get("RevSeqHigh", 0) * KEY_MODULO + rx["RevSeq"], SEQ_MODULO
                covered = [(f.frame_id, f.data) for f in combo]
                for fv, fresh in sequence_candidates(low, modulo, part, boot, self.last):
                    if fresh != fresh_pass:
                        if fresh_pass:
                            break  # the fresh values come first
                        continue
                    if budget <= 0:
                        return None
                    budget -= 1
                    if self._auth.mac(self.auth_id, fv, covered) == mac:
                        return combo, fv, fresh
        return None


def _key_id(key: bytes) -> str:
    """Names ``key`` in a freshness file without giving it away (a hash of it)."""
    return hashlib.sha256(b"rotmod freshness " + key).hexdigest()[:16]


def load_freshness(path: str | Path, key: bytes) -> dict[int, Freshness]:
    """The last freshness value a host accepted under ``key`` from each module, by node-id, as
    :func:`save_freshness` wrote them to ``path``; none when there is no such file yet, or when it
    was kept under another key (a module given a new key counts its boots from zero again).
    ``ValueError`` names a file that is not one."""
    path = Path(path)
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
        if data["key_id"] != _key_id(key):
            return {}
        return {int(n): Freshness(int(v["boot"]), int(v["seq"]), int(v["part"]))
                for n, v in data["modules"].items()}
    except (ValueError, KeyError, TypeError, AttributeError) as e:
        raise ValueError(f"{path}: not a freshness file of rotmod host ({type(e).__name__}: {e})") from None


def save_freshness(path: str | Path, values: dict[int, Freshness], key: bytes) -> None:
    """Write ``values`` (by node-id), accepted under ``key``, to ``path`` for :func:`load_freshness`,
    atomically (a crash leaves the file as it was)."""
    from host_stack.outputs import write_json

    modules = {str(n): {"boot": f.boot, "seq": f.seq, "part": f.part} for n, f in sorted(values.items())}
    write_json(path, {"key_id": _key_id(key), "modules": modules})
