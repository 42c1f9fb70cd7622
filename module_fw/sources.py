"""Sample and index-pulse events for the module, in module time order.

Holds :class:`Sample` and :class:`Pulse` (the two event kinds), :func:`simulated`
(events from the core's simulator; a recorded wheel IMU's are
:func:`module_fw.recording.recorded_samples`), and the
live sources the running module draws from as its clock advances:
:class:`ReplaySource` (a precomputed or recorded stream) and :class:`PlatformSource`
(a platform simulated as it runs, its motor following the rate setpoint).

Times are seconds of the module's own clock; increments are in the sensor frame at
each sample's start (rad, m/s).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rotmod.reorientation import Reorientation
from rotmod.sim.imu_errors import ImuErrorState, preset
from rotmod.sim.live import LivePlatform
from rotmod.sim.scenario import AUX_PRESET, Scenario, aux_imu_errors, run_servo
from rotmod.types import TWO_PI, ImuSamples, IndexPulses


@dataclass
class Sample:
    """One IMU sample over ``[t0, t1]``."""

    t0: float
    t1: float
    dtheta: NDArray
    dv: NDArray
    saturated: bool = False
    corrupt: bool = False
    #: the auxiliary IMU's sample over the same interval, rotating frame (a reoriented module)
    aux_dtheta: NDArray | None = None
    aux_dv: NDArray | None = None
    aux_saturated: bool = False


@dataclass
class Pulse:
    """An index-sensor event at ``t`` crossing the mark in ``direction`` (+1/-1)."""

    t: float
    direction: int


Event = Sample | Pulse


def simulated(samples: ImuSamples, pulses: IndexPulses | None, aux: ImuSamples | None = None
              ) -> Iterator[Event]:
    """Events from simulated samples and index pulses, a pulse before the sample holding it;
    ``aux``: the auxiliary IMU's samples at the same instants."""
    pt = np.array([]) if pulses is None else pulses.t
    pd = np.array([], dtype=int) if pulses is None else pulses.direction
    j = 0
    for k in range(len(samples)):
        t1 = samples.t[k + 1]
        while j < len(pt) and pt[j] < t1:
            if pt[j] >= samples.t[0]:
                yield Pulse(float(pt[j]), int(pd[j]))
            j += 1
        yield Sample(float(samples.t[k]), float(t1), samples.dtheta[k], samples.dv[k],
                     bool(samples.saturated[k]), aux_dtheta=None if aux is None else aux.dtheta[k],
                     aux_dv=None if aux is None else aux.dv[k],
                     aux_saturated=aux is not None and bool(aux.saturated[k]))


def event_time(ev: Event) -> float:
    """When an event is available: a pulse at its instant, a sample at its end."""
    return ev.t if isinstance(ev, Pulse) else ev.t1


def moved(ev: Event, by: float) -> Event:
    """The event ``by`` s later."""
    if isinstance(ev, Pulse):
        return dataclasses.replace(ev, t=ev.t + by)
    return dataclasses.replace(ev, t0=ev.t0 + by, t1=ev.t1 + by)


class ReplaySource:
    """Events of a recorded or precomputed stream, served up to a module time as it passes.

    The rotation is the record's own: a rate setpoint cannot change it. With ``wait`` the record
    begins when :meth:`begin` says (a simulated car that drives off when the module is started),
    its events moved by that module time; until then there is none.
    """

    def __init__(self, events: Iterable[Event], end: float, wait: bool = False) -> None:
        self._it = iter(events)
        self._next: Event | None = next(self._it, None)
        self._end = end
        self._offset: float | None = None if wait else 0.0  #: s, module time of the record's time 0

    @property
    def end(self) -> float:
        """Module time of the last event, s (infinite while the record waits to begin)."""
        return math.inf if self._offset is None else self._end + self._offset

    def begin(self, t: float) -> None:
        """A waiting record begins at module time ``t`` (s); once begun, nothing changes."""
        if self._offset is None:
            self._offset = t

    def advance(self, t: float) -> list[Event]:
        """The events available by module time ``t`` (s)."""
        if self._offset is None:
            return []
        out, by = [], self._offset
        while self._next is not None and event_time(self._next) + by <= t:
            out.append(moved(self._next, by) if by else self._next)
            self._next = next(self._it, None)
        return out

    def set_rate(self, t: float, rev_s: float) -> bool:
        return False

    def set_preset(self, name: str) -> bool:
        return False

    def set_reorientation(self, schedule: Reorientation | None) -> bool:
        return False


class PlatformSource:
    """A powered platform: its motor follows the rate setpoint, its IMU model and two-position
    mechanism what the module is told.

    Given the scenario's own events (``recorded``), it serves them for as long as nothing changes
    (the setpoint, the IMU preset, the mechanism's schedule are the scenario's ``rate``,
    ``preset`` and ``schedule``): a live capture then equals ``rotmod simulate``'s traffic bit for
    bit. From the first change on, ``platform`` is simulated as time passes, from the last sample
    served, its motor (the scenario's own, commanded) carrying on from where it was.
    """

    def __init__(self, platform: LivePlatform, end: float = np.inf, recorded: Iterable[Event] | None = None,
                 rate: float | None = None, preset: str | None = None,
                 schedule: Reorientation | None = None) -> None:
        self.platform = platform
        self.end = end
        self.start = float(platform.t)  #: module time of the first sample, s
        self._recorded = ReplaySource(recorded, end) if recorded is not None else None
        self._served_to = self.start  #: the end of the last sample served from the record, s
        self._pulse_served = -np.inf  #: the last pulse served from the record, s
        self.rate, self.preset = rate, preset  #: rev/s and the preset's name as running now
        self._schedule = schedule_key(schedule)

    @property
    def live(self) -> bool:
        """True once the platform is simulated as it runs (something changed)."""
        return self._recorded is None

    def _go_live(self) -> None:
        if self._recorded is not None:
            self._recorded = None
            self.platform.t = self._served_to

    def advance(self, t: float) -> list[Event]:
        if self._recorded is not None:
            events = self._recorded.advance(t)
            for e in events:
                if isinstance(e, Sample):
                    self._served_to = e.t1
                else:
                    self._pulse_served = e.t
            return events
        samples, pulses = self.platform.advance(min(t, self.end))
        # a pulse served ahead of its sample comes again when that sample is simulated: once is enough
        return [e for e in simulated(samples, pulses, self.platform.aux)
                if not (isinstance(e, Pulse) and e.t <= self._pulse_served)] if len(samples) else []

    def set_rate(self, t: float, rev_s: float) -> bool:
        """A new setpoint (rev/s) from module time ``t`` (s) on; the same one changes nothing."""
        if rev_s == self.rate:
            return True
        self._go_live()
        self.platform.motor.command(max(t, self.platform.t), TWO_PI * rev_s)
        self.rate = rev_s
        return True

    def set_preset(self, name: str) -> bool:
        """Another IMU model from now on (its errors drawn anew, seeded by the preset's name)."""
        if name == self.preset:
            return True
        self._go_live()
        self.platform.errors = ImuErrorState.draw(preset(name), sum(map(ord, name)))
        self.preset = name
        return True

    def set_reorientation(self, schedule: Reorientation | None, seed: int = 0) -> bool:
        """The module commands the two-position mechanism to ``schedule`` (None: it stays in
        position 0); the auxiliary IMU (:data:`AUX_PRESET`) reads along; ``seed`` draws the
        servo's timing and the auxiliary IMU's errors."""
        if schedule is None:
            self.platform.reorient(None, None)
        else:
            self.platform.reorient(run_servo(schedule, seed), aux_imu_errors(preset(AUX_PRESET), seed))
        if schedule_key(schedule) != self._schedule:
            self._go_live()
            self._schedule = schedule_key(schedule)
        return True


def schedule_key(s: Reorientation | None) -> tuple | None:
    """What of a schedule the module's dictionary can change (its start is the module's)."""
    return None if s is None else (s.dwell_s, s.sequence, s.use_aux)


LiveSource = ReplaySource | PlatformSource


def platform_source(sc: Scenario, rev_s: float | None = None) -> PlatformSource:
    """The scenario's platform, live: its own samples while nothing changes, then simulated as it
    runs with the same trajectory, mount, motor and IMU errors; ``rev_s`` a setpoint from the start."""
    if not sc.mount.rotating or sc.mount.is_wheel:
        raise ValueError(f"mount {sc.mount.kind!r} has no motor: replay the scenario instead")
    live = LivePlatform(sc.traj, sc.mount, copy.deepcopy(sc.profile), ImuErrorState.draw(sc.spec, sc.seed),
                        sc.sample_rate_hz, float(sc.samples.t[0]))
    source = PlatformSource(live, float(sc.samples.t[-1]), simulated(sc.samples, sc.pulses, sc.aux_samples),
                            sc.rotation_hz, sc.spec.name, sc.reorientation)
    if sc.reorientation is not None:  # the scenario's mechanism, as the module commands it
        source.set_reorientation(sc.reorientation, sc.seed)
    if rev_s is not None:
        source.set_rate(source.start, rev_s)
    return source


def replay_source(sc: Scenario, wait: bool = False) -> ReplaySource:
    """The scenario's precomputed samples and pulses, served as module time passes (with ``wait``,
    from when :meth:`ReplaySource.begin` says)."""
    return ReplaySource(simulated(sc.samples, sc.pulses, sc.aux_samples), float(sc.samples.t[-1]), wait)
