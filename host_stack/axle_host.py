"""The host navigating one vehicle from the two modules of one axle.

Holds :class:`AxleModules` (which module is on which hub, each one's configuration, the
axle) and :class:`AxleHostNavigator`: each module's increments through its own
:class:`~host_stack.navigate.HostNavigator` (levelling, coasting, GNSS fixes, records), both
wheels in one :class:`rotmod.nav.axle.AxleNavigator`. Every record is the axle's centre, from
the wheel whose increment made it, on the right module's clock (the other's aligned to it from
when the increments arrive: :class:`host_stack.clocks.ClockAlignment`). While the other
module is silent (lost, restarting, or not yet levelled) the axle rests on one wheel: its
records are ``degraded`` and name one module, and the report counts them; nothing is reset,
and the two are measured together again as soon as both navigate within ``max_apart`` of each
other, the returning wheel's position then the other's to give
(:meth:`rotmod.nav.axle.AxleNavigator.add`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from host_stack.clocks import ClockAlignment
from host_stack.navigate import HostNavigator, NavRecord
from rotmod.nav.axle import SIDES, AxleNavigator, AxleSettings
from rotmod.nav.config import NavConfig
from rotmod.nav.navigator import RevolutionNavigator
from rotmod.types import Increment, NavState, PositionFix


@dataclass(frozen=True)
class AxleModules:
    """The modules of one axle: ``nodes`` and ``configs`` by side (``left``, ``right``)."""

    nodes: dict[str, int]  #: node-id by side
    configs: dict[str, NavConfig]  #: by side
    settings: AxleSettings = field(default_factory=AxleSettings)

    def __post_init__(self) -> None:
        if sorted(self.nodes) != sorted(SIDES) or sorted(self.configs) != sorted(SIDES):
            raise ValueError(f"an axle has a left and a right module, not {sorted(self.nodes)}")
        if self.nodes["left"] == self.nodes["right"]:
            raise ValueError(f"the axle's two modules need two node-ids, not {self.nodes['left']} twice")

    @property
    def fuse(self) -> tuple[int, int]:
        """The node-ids, left first (the right one's clock is the run's timeline)."""
        return self.nodes["left"], self.nodes["right"]


class _Wheel:
    """One wheel of the axle navigator, as a :class:`HostNavigator` drives a navigator."""

    def __init__(self, axle: AxleNavigator, side: str) -> None:
        self.axle, self.side = axle, side

    @property
    def nav(self) -> RevolutionNavigator | None:
        return self.axle.wheels[self.side].nav

    def add(self, inc: Increment) -> list[NavState]:
        return self.axle.add(self.side, inc)

    def sector_state(self, piece: Increment) -> None:
        """A wheel's sectors are not written: the axle's records are its centre's."""
        return None

    def add_fix(self, fix: PositionFix) -> bool:
        return self.axle.add_fix(fix, self.side)

    def finish(self) -> list[NavState]:
        return self.axle.finish(self.side)


class AxleHostNavigator:
    """Both modules' increments in (each with its node-id), the axle centre's records out."""

    def __init__(self, modules: AxleModules, fixes: Iterable[PositionFix] = ()) -> None:
        self.modules = modules
        self.axle = AxleNavigator(modules.configs["left"], modules.configs["right"], modules.settings)
        fixes = list(fixes)
        self.side = {node: side for side, node in modules.nodes.items()}
        self.hosts = {node: HostNavigator(modules.configs[side], fixes, nav=_Wheel(self.axle, side))
                      for side, node in modules.nodes.items()}
        self.records = dict.fromkeys(self.hosts, 0)  #: records made from each module's increments
        self.alone = {n: {"records": 0, "seconds": 0.0} for n in self.hosts}  #: of those, on one wheel
        self._last_t: dict[int, float | None] = dict.fromkeys(self.hosts, None)
        self.clocks = ClockAlignment(reference=modules.nodes["right"])

    def _centred(self, node: int, recs: Iterable[NavRecord]) -> Iterator[NavRecord]:
        side = self.side[node]
        shift = self.axle.clock_shift[side]
        for rec in recs:
            rec.t += shift
            rec.state = dataclasses.replace(self.axle.centre(side, rec.state), t=rec.t)
            self.records[node] += 1
            last, self._last_t[node] = self._last_t[node], rec.t
            if self.axle.fresh(side):
                rec.modules = "+".join(str(n) for n in self.modules.fuse)
            else:
                rec.modules, rec.quality = str(node), "degraded"
                self.alone[node]["records"] += 1
                self.alone[node]["seconds"] += rec.t - last if last is not None else 0.0
            yield rec

    def add(self, inc: Increment, node: int, rx: float) -> Iterator[NavRecord]:
        """One increment of module ``node``, complete at host time ``rx`` (s); the records it produces."""
        self.clocks.observe(node, inc.t1, rx)
        for n, side in self.side.items():
            self.axle.clock_shift[side] = self.hosts[n].clock_shift = self.clocks.shift(n)
        yield from self._centred(node, self.hosts[node].add(inc, node))

    def finish(self) -> Iterator[NavRecord]:
        for node, host in self.hosts.items():
            yield from self._centred(node, host.finish())

    @property
    def coasted(self) -> dict:
        return {"gaps": sum(h.coasted["gaps"] for h in self.hosts.values()),
                "seconds": sum(h.coasted["seconds"] for h in self.hosts.values())}

    @property
    def gnss_fixes(self) -> dict[str, int]:
        """The fixes ``given`` (once: both wheels take each), and what each wheel's filter did with
        them, summed."""
        per = [h.gnss_fixes for h in self.hosts.values()]
        out = {k: sum(p[k] for p in per) for k in per[0] if k != "given"}
        return {"given": per[0]["given"], **out}

    def report(self) -> dict:
        """The fusion's part of ``report.json``."""
        return {"left": self.modules.nodes["left"], "right": self.modules.nodes["right"],
                "track_m": self.modules.settings.track, "axle_constraints": self.axle.constraints,
                "records": {str(n): k for n, k in self.records.items()},
                "alone": {str(n): {"records": a["records"], "seconds": round(a["seconds"], 3)}
                          for n, a in self.alone.items()},
                "wheels": {str(n): h.wheel_estimates for n, h in self.hosts.items()},
                # s added to each module's times to put them on the right one's
                "clock_shift_s": {str(n): self.clocks.shift(n) for n in self.hosts}}
