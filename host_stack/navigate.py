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

from host_stack.assemble import HostIncrement
from rotmod.navigator import LevelledNavigator, Step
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
    """Levelling, then per-increment navigation; yields :class:`NavRecord` as it goes.

    A thin layer over :class:`rotmod.navigator.LevelledNavigator` (the core pipeline
    uses the same class): merged and saturated increments are kept out of the closure
    estimate, and on a vertical axis closure learns only at standstill.
    """

    def __init__(self, cfg: HostConfig) -> None:
        self.cfg = cfg
        wheel = cfg.mount.startswith("wheel")
        self.nav = LevelledNavigator(cfg.lat, cfg.lon, cfg.alt, cfg.heading, cfg.c_bm, cfg.align_s,
                                     cfg.closure and cfg.mount not in ("none", "chassis"), cfg.vertical,
                                     standstill_hold=wheel)
        self._pending: list[HostIncrement] = []

    def _step(self, inc: HostIncrement) -> Step:
        calibrate = (not inc.saturated) and inc.merged == 1
        if self.cfg.mount == "vertical":  # the yaw about the axis is only known at rest
            calibrate = calibrate and inc.stopped
        return Step(inc.duration, inc.dtheta_m, inc.dv_m, inc.turn, inc.full, inc.end_pulse, calibrate,
                    inc.t0)

    def _records(self, states: list[NavState]) -> Iterator[NavRecord]:
        for st in states:
            inc = self._pending.pop(0)
            yield NavRecord(inc.t1, st, "degraded" if inc.merged > 1 else "navigating", inc.merged, inc.seq)

    def add(self, inc: HostIncrement) -> Iterator[NavRecord]:
        """Take one increment; yields the navigation records it produces."""
        self._pending.append(inc)
        yield from self._records(self.nav.add(self._step(inc)))

    def finish(self) -> Iterator[NavRecord]:
        """Flush a record too short to finish levelling: level on what there is."""
        yield from self._records(self.nav.finish())
