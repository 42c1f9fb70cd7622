"""Compensate and navigate: host increments to a navigation solution.

Holds :class:`HostConfig` (mount, start position and heading, levelling period,
closure, standstill hold) and :class:`HostNavigator`, which levels from the first
increments at rest, then steps :class:`rotmod.navigator.RevolutionNavigator` on
every increment (merged increments included; those and saturated ones are kept
out of the closure estimate).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from host_stack.assemble import HostIncrement
from rotmod.alignment import align
from rotmod.modulation import ClosureCalibrator, mount_to_body, remove_turn
from rotmod.navigator import RevolutionNavigator
from rotmod.rotation import MOUNT_AXES, Mount
from rotmod.strapdown import NavState

QUALITY = {"aligning": 1, "navigating": 2, "degraded": 3}


@dataclass(frozen=True)
class HostConfig:
    """What the host must know: the mount, where it starts, how to level."""

    mount: str = "wheel-right"  #: a :data:`rotmod.rotation.MOUNT_AXES` kind
    lat: float = 0.0  #: rad
    lon: float = 0.0  #: rad
    alt: float = 0.0  #: m
    heading: float = 0.0  #: rad, given (a MEMS gyro cannot find north)
    align_s: float = 9.0  #: levelling period at rest from the first increment, s
    closure: bool = True
    vertical: str = "hold"

    @property
    def c_bm(self):
        return Mount(kind=self.mount).c_bm

    def __post_init__(self) -> None:
        if self.mount not in MOUNT_AXES:
            raise ValueError(f"unknown mount {self.mount!r}; choose one of {sorted(MOUNT_AXES)}")


@dataclass
class NavRecord:
    """One navigation output: module time, state, quality, increment flags."""

    t: float
    state: NavState
    quality: str
    merged: int
    seq: int


class HostNavigator:
    """Levelling, then per-increment navigation; yields :class:`NavRecord` as it goes."""

    def __init__(self, cfg: HostConfig) -> None:
        self.cfg = cfg
        self._buffer: list[HostIncrement] = []
        self.nav: RevolutionNavigator | None = None
        self.used = 0

    def _start(self) -> None:
        c_bm = self.cfg.c_bm
        th = np.array([i.dtheta_m for i in self._buffer])
        dth_b, dv_b = mount_to_body(remove_turn(th, [i.turn for i in self._buffer]),
                                    np.array([i.dv_m for i in self._buffer]), c_bm)
        c_nb = align(dth_b, dv_b, self.cfg.heading)
        st = NavState(self._buffer[0].t0, self.cfg.lat, self.cfg.lon, self.cfg.alt, np.zeros(3), c_nb)
        closure = ClosureCalibrator() if self.cfg.closure and self.cfg.mount not in ("none", "chassis") \
            else None
        self.nav = RevolutionNavigator(st, c_bm, closure, self.cfg.vertical,
                                       standstill_hold=self.cfg.mount.startswith("wheel"))

    def _step(self, inc: HostIncrement) -> NavRecord:
        assert self.nav is not None
        calibrate = (not inc.saturated) and inc.merged == 1
        if self.cfg.mount == "vertical":  # the yaw about the axis is only known at rest
            calibrate = calibrate and inc.stopped
        st = self.nav.feed(inc.duration, inc.dtheta_m, inc.dv_m, inc.turn, inc.full, calibrate,
                           inc.end_pulse)
        self.used += 1
        return NavRecord(inc.t1, st, "degraded" if inc.merged > 1 else "navigating", inc.merged, inc.seq)

    def add(self, inc: HostIncrement) -> Iterator[NavRecord]:
        """Take one increment; yields the navigation records it produces."""
        if self.nav is None:
            self._buffer.append(inc)
            if inc.t1 - self._buffer[0].t0 < self.cfg.align_s - 1e-6:
                return
            self._start()
            for b in self._buffer:
                yield self._step(b)
            self._buffer.clear()
            return
        yield self._step(inc)

    def finish(self) -> Iterator[NavRecord]:
        """Flush a record too short to finish levelling: level on what there is."""
        if self.nav is None and self._buffer:
            self._start()
            for b in self._buffer:
                yield self._step(b)
            self._buffer.clear()
