"""Compensate and navigate: the host's increments to a navigation solution.

The host's configuration is :class:`rotmod.nav.config.NavConfig`. Holds
:class:`NavRecord` (one output) and :class:`HostNavigator`, a thin layer over
:class:`rotmod.nav.navigator.LevelledNavigator`, the navigator the evaluation
protocols run too: it levels from the first increments at rest, then navigates
every increment, merged ones included (what may calibrate is the mount policy's to
say), and tags each state with the increment it came from.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from rotmod.nav.config import NavConfig
from rotmod.nav.ekf import RADIUS
from rotmod.nav.navigator import LevelledNavigator
from rotmod.types import Increment, NavState, PositionFix

QUALITY = {"aligning": 1, "navigating": 2, "degraded": 3}
AIDING = {"none": 0, "constraints": 1, "odometry": 2, "gnss": 3}  #: the DBC's HOST_NAV_ACCURACY.Aiding


def aiding_level(cfg: NavConfig, ups: frozenset[str], t: float, fixes_used: bool) -> str:
    """What aids the solution at module time ``t``: the strongest of the updates ``ups`` still in use."""
    if "gnss" in ups and fixes_used and cfg.in_gnss_window(t):
        return "gnss"
    if "odometry" in ups:
        return "odometry"
    return "constraints" if ups & {"zupt", "nhc"} else "none"

@dataclass
class NavRecord:
    """One navigation output: module time, state, quality, increment flags."""

    t: float
    state: NavState
    quality: str
    merged: int
    seq: int
    aiding: str = "none"  #: an :data:`AIDING` name
    modules: str = ""  #: the node-ids of the modules in it, joined by ``+`` (empty: not known)


class HostNavigator:
    """Levelling, then per-increment navigation; yields :class:`NavRecord` as it goes.

    ``nav`` is what navigates (a :class:`LevelledNavigator` of ``cfg`` unless given: one wheel of
    an axle, :mod:`host_stack.axle_host`). :attr:`clock_shift` is what the module's times lack to
    be on the GNSS fixes' timeline (another module's, :mod:`host_stack.clocks`; 0 with one)."""

    def __init__(self, cfg: NavConfig, fixes: Iterable[PositionFix] = (), nav: LevelledNavigator | None = None
                 ) -> None:
        self.cfg = cfg
        self.nav = LevelledNavigator(cfg) if nav is None else nav
        self._pending: deque[Increment] = deque()
        self._fixes = deque(sorted(fixes, key=lambda f: f.t)) if "gnss" in cfg.updates else deque()
        self._fixes_used = False
        self._fixes_given = len(self._fixes)
        self._t_end: float | None = None  #: end of the last increment navigated, s
        self.coasted = {"gaps": 0, "seconds": 0.0}  #: stretches of unknown motion coasted across
        self._updates = cfg.policy.updates
        self.clock_shift = 0.0  #: s added to the module's times to put them on the fixes' timeline
        self._sent: dict[int, int] = {}  #: records written as sectors came in, by increment

    def _records(self, states: list[NavState], node: int | None = None) -> Iterator[NavRecord]:
        for st in states:
            if st.within and self._sent.get(self._pending[0].seq, 0) > 0:
                self._sent[self._pending[0].seq] -= 1  # written as its sector came in
                continue
            if st.within:  # a sector's end: the increment it lies in is the next one pending
                aiding = aiding_level(self.cfg, self._updates, st.t + self.clock_shift, self._fixes_used)
                seq = self._pending[0].seq
                yield NavRecord(st.t, st, "navigating", 1, seq, aiding, str(node) if node else "")
                continue
            inc = self._pending.popleft()
            self._sent.pop(inc.seq, None)
            # degraded: across lost increments, or after a stretch of unknown motion (a module restart)
            after_gap = self._t_end is not None and inc.t0 > self._t_end + self.cfg.restart_tolerance
            if after_gap:
                self.coasted["gaps"] += 1
                self.coasted["seconds"] += inc.t0 - self._t_end
            self._t_end = inc.t1
            quality = "degraded" if inc.merged > 1 or after_gap else "navigating"
            aiding = aiding_level(self.cfg, self._updates, inc.t1 + self.clock_shift, self._fixes_used)
            yield NavRecord(inc.t1, st, quality, inc.merged, inc.seq, aiding, str(node) if node else "")

    def add(self, inc: Increment, node: int | None = None) -> Iterator[NavRecord]:
        """Take one increment (of the module ``node``, named in the records); yields the navigation
        records it produces. A sector of the increment under way (``inc.sector`` >= 0) yields the
        record at its end at once; the increment's own records then skip it."""
        if inc.sector >= 0:
            st = self.nav.sector_state(inc)
            if st is not None:
                self._sent[inc.seq] = self._sent.get(inc.seq, 0) + 1
                aiding = aiding_level(self.cfg, self._updates, st.t + self.clock_shift, self._fixes_used)
                yield NavRecord(st.t, st, "navigating", 1, inc.seq, aiding, str(node) if node else "")
            return
        while self._fixes and self._fixes[0].t <= inc.t1 + self.clock_shift:
            fix = self._fixes.popleft()
            if self.clock_shift:
                fix = dataclasses.replace(fix, t=fix.t - self.clock_shift)
            self._fixes_used |= self.nav.add_fix(fix)
        self._pending.append(inc)
        yield from self._records(self.nav.add(inc), node)

    @property
    def gnss_fixes(self) -> dict[str, int]:
        """GNSS fixes ``given``, ``used`` by the filter, ``rejected`` by its innovation test
        (jumps) and ``stale`` (more than two seconds old when their increment ended: inside a
        stretch of lost frames), ``for_heading`` those that only found the heading
        (``heading_from_gnss``); the rest fell after the GNSS window or the drive."""
        nav = self.nav.nav
        counts = nav.gnss.counts() if nav is not None else dict.fromkeys(("used", "for_course", "rejected",
                                                                         "stale"), 0)
        out = {"given": self._fixes_given, "used": counts["used"], "rejected": counts["rejected"],
               "stale": counts["stale"]}
        if self.cfg.heading_from_gnss:
            out["for_heading"] = counts["for_course"]
        return out

    @property
    def wheel_estimates(self) -> dict[str, float]:
        """What the filter learnt of the wheel so far: ``rolling_radius_m`` (the nominal radius
        times ``1 + k``) with its relative ``rolling_radius_sigma``, ``axis_gyro_scale`` (the axle
        gyro's scale-factor error ``s``, what closure left or, without an index sensor, all of
        it); empty without a filter."""
        nav = self.nav.nav
        if nav is None or nav.filter is None:
            return {}
        return {"rolling_radius_m": nav.wheel_radius * (1.0 + nav.radius_scale),
                "rolling_radius_sigma": float(np.sqrt(nav.filter.P[RADIUS, RADIUS])),
                "axis_gyro_scale": float(nav.axis_scale)}

    def finish(self, node: int | None = None) -> Iterator[NavRecord]:
        """Flush a record too short to finish levelling: level on what there is."""
        yield from self._records(self.nav.finish(), node)
