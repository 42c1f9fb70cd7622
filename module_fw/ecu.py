"""The module ECU: revolution processing, stall handling, encoding, pacing, output.

Holds :class:`EcuConfig`, :class:`ModuleEcu` (events in, CAN frames out, in module
time order; its configuration can change while it runs, as the CANopen device
applies it) and :func:`send_on_bus` (any python-can bus, paced in real time or as
fast as possible). Logs are written with :func:`dbc.candump.write_log`.

Encoder-less mode (``index="axis_gyro"``): index events are made where the
integrated axis gyro completes a turn (:class:`rotmod.revolution.encoderless_index.AxisGyroIndex`);
the WID recordings need it. Stall: without a pulse for ``stall_timeout`` s flagged
partial increments go out every ``stall_timeout`` s, marked ``Stopped`` when the
module holds the angle (standstill), and the status says ``stalled`` or ``stopped``.

Given a key (:mod:`dbc.secoc`), each increment's frames and each sector's are followed by their
authenticator frame (``ROTMOD_AUTH``), over the frames as sent (the sums' only when sent).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace

import can
import numpy as np

import dbc
from dbc import layout
from dbc.secoc import INCREMENT_PART
from module_fw.encoder import FrameEncoder
from module_fw.sources import Event, Pulse
from rotmod.reorientation import Reorientation
from rotmod.revolution.cuts import STANDSTILL_RATE
from rotmod.revolution.encoderless_index import AxisGyroIndex
from rotmod.revolution.reoriented import ReorientedStream, SampleTags, increment_flags
from rotmod.revolution.sectors import mount_sector_angle
from rotmod.revolution.stream import RevolutionStream
from rotmod.sim.scenario import Scenario
from rotmod.types import Increment

INDEX_MODES = ("sensor", "axis_gyro")


@dataclass(frozen=True)
class EcuConfig:
    """The module's configuration (what the CANopen object dictionary will hold)."""

    sample_rate_hz: float = 100.0
    index: str = "sensor"  #: "sensor" (index pulses given) or "axis_gyro" (encoder-less)
    index_angle: float = 0.0  #: rad
    stall_timeout: float = 0.5  #: s
    standstill_rate: float = STANDSTILL_RATE  #: rad/s
    status_period: float = 0.1  #: s
    start_angle: float | None = None  #: known angle at the first sample (e.g. from gravity), rad
    rotating: bool = True  #: False: a fixed (chassis) IMU, increments every stall_timeout
    sensor_sums: bool = True  #: send the sensor-frame sum frames (ROTMOD_SUM_ROT/VEL)
    #: the two-position mechanism's schedule (None: the main IMU stays in position 0)
    reorientation: Reorientation | None = None
    node_id: int = layout.TEMPLATE_NODE  #: CANopen node-id; its frames' identifiers follow (dbc.layout)
    sectors: int = 1  #: sectors per revolution (1: increments only), from the next revolution on
    #: how a sector boundary's angle is found (:data:`rotmod.revolution.sectors.SECTOR_ANGLES`)
    sector_angle: str = "gyro"

    def __post_init__(self) -> None:
        if self.index not in INDEX_MODES:
            raise ValueError(f"index must be one of {INDEX_MODES}, not {self.index!r}")
        if self.reorientation is not None and (self.index != "sensor" or not self.rotating):
            raise ValueError("reorientation needs a rotating module with an index sensor")

    @classmethod
    def for_scenario(cls, sc: Scenario, **changes: object) -> EcuConfig:
        """The module's configuration for a simulated scenario (its rate, stall timeout, start, sectors)."""
        return replace(cls(sample_rate_hz=sc.sample_rate_hz, stall_timeout=sc.stall_timeout,
                           start_angle=sc.start_angle, rotating=sc.mount.rotating,
                           reorientation=sc.reorientation, sectors=sc.sectors,
                           sector_angle=mount_sector_angle(sc.mount)), **changes)


class ModuleEcu:
    """Turns sample and pulse events into the module's CAN frames."""

    def __init__(self, config: EcuConfig = EcuConfig(), boot: int = 0, key: bytes | None = None,
                 key_boot: int = 0) -> None:
        """``boot`` is the module's boot count; ``key`` its 128-bit key (None: frames not
        authenticated) and ``key_boot`` its boots since that key was provisioned."""
        self.cfg = config
        self.encoder = FrameEncoder(boot, config.node_id, key, key_boot)
        self.stream: RevolutionStream | None = None
        #: the main IMU into the rotating frame across its turns (a reoriented module)
        self.front = None if config.reorientation is None else ReorientedStream(config.reorientation)
        self.aux_samples = 0  #: samples the auxiliary IMU gave
        self._tags: list[tuple[float, float, tuple[int, bool, bool]]] = []  #: samples since the last cut
        self.indexer = AxisGyroIndex(config.start_angle or 0.0, config.index_angle) \
            if config.index == "axis_gyro" else None
        self.last: Increment | None = None  #: the last increment sent
        self._last_pulse: float | None = None
        self.pulse_period: float | None = None  #: s between the last two index pulses
        self.pulses = 0
        self._next_status: float | None = None
        self.saturations = 0
        self.stalls = 0
        self.corrupt_samples = 0
        self._sectors: list[tuple[Increment, int]] = []  #: sectors ended (and their count), not yet sent
        self._sector_start = 0.0  #: s, where the increment of the sectors being sent began
        self._opened = False
        sums = (dbc.database().get_message_by_name(n).frame_id for n in ("ROTMOD_SUM_ROT", "ROTMOD_SUM_VEL"))
        self._sum_ids = {layout.module_frame_id(config.node_id, fid) for fid in sums}

    def _make_stream(self, t0: float) -> RevolutionStream:
        start = None
        if not self.cfg.rotating:
            start = (t0, 0.0)
        elif self.cfg.start_angle is not None:
            start = (t0, self.cfg.start_angle)
        return RevolutionStream(1.0 / self.cfg.sample_rate_hz, self.cfg.index_angle,
                                self.cfg.stall_timeout, self.cfg.standstill_rate, start,
                                self.encoder.angle_quantum, self.cfg.rotating, self.cfg.sectors,
                                self.cfg.sector_angle)

    def apply(self, config: EcuConfig) -> None:
        """A new configuration while running: stall timeout, status period and output
        options take effect at once; the index mode from the next sample (an encoder-less
        index starts counting turns from the angle the stream last cut at). A new
        reorientation schedule takes a new ECU (a restart: the servo homes), so it raises
        ``ValueError`` here."""
        if config.reorientation != self.cfg.reorientation:
            raise ValueError("a new reorientation schedule needs a restart of the module, not apply()")
        if config.node_id != self.cfg.node_id:
            raise ValueError("a new node-id needs a restart of the module, not apply()")
        if config.index != self.cfg.index:
            start = self.stream.schedule.last.angle if self.stream and self.stream.schedule.last else 0.0
            self.indexer = AxisGyroIndex(start, config.index_angle) if config.index == "axis_gyro" else None
        if self.stream is not None and config.sectors != self.cfg.sectors:
            self.stream.set_sectors(config.sectors)
        if self.stream is not None and config.stall_timeout != self.cfg.stall_timeout:
            self.stream.set_stall_timeout(config.stall_timeout)
        if self._next_status is not None and config.status_period != self.cfg.status_period:
            self._next_status += config.status_period - self.cfg.status_period
        self.cfg = config

    @property
    def state(self) -> str:
        """The module state as the status frame reports it (a :data:`module_fw.encoder.STATE` name)."""
        last = self.last
        if last is None:
            return "init"
        if last.full or last.end_pulse:
            return "rotating"
        return "stopped" if last.stopped else "stalled"

    @property
    def rotation_rate(self) -> float:
        """Mean rotation rate of the last increment, rad/s."""
        last = self.last
        return 0.0 if last is None or last.duration <= 0 else last.turn / last.duration

    def _pulse_frame(self, t: float, direction: int, from_gyro: bool) -> can.Message:
        period = None if self._last_pulse is None else t - self._last_pulse
        self._last_pulse = t
        self.pulse_period = period
        self.pulses += 1
        assert self.stream is not None
        self.stream.add_pulse(t, direction)
        if self.front is not None:
            self.front.add_pulse(t)
        return self.encoder.pulse(t, direction, period, from_gyro)

    def _flag(self, inc: Increment) -> None:
        """The increment's position, turn and auxiliary flags from its samples' tags."""
        tg = self._tags
        t = np.array([tg[0][0]] + [x[1] for x in tg])
        tags = SampleTags(np.array([x[2][0] for x in tg]), np.array([x[2][1] for x in tg]),
                          np.array([x[2][2] for x in tg]))
        q, turned, aux = increment_flags(t, tags, inc.t0, inc.t1)
        inc.position, inc.reoriented, inc.aux = int(q[0]), bool(turned[0]), bool(aux[0])
        while tg and tg[0][1] <= inc.t1:  # the sample holding the cut stays for the next increment
            tg.pop(0)

    def _increment_frames(self, inc: Increment, t: float) -> Iterator[can.Message]:
        frames = [m for m in self.encoder.increment(inc, t)
                  if self.cfg.sensor_sums or m.arbitration_id not in self._sum_ids]
        yield from self._authenticated(frames, inc.seq, INCREMENT_PART, t)

    def _authenticated(self, frames: list[can.Message], seq: int, part: int, t: float) -> list[can.Message]:
        """``frames`` and, given a key, their authenticator after them."""
        if self.encoder.auth is not None:
            frames.append(self.encoder.authenticate(frames, seq, part, t))
        return frames

    def _sector_frames(self, upto: float, t: float) -> Iterator[can.Message]:
        """The frames of the sectors ended, of increments up to sequence number ``upto``."""
        assert self.stream is not None
        while self._sectors and self._sectors[0][0].seq <= upto:
            piece, n = self._sectors.pop(0)
            if piece.sector == 0:
                self._sector_start = piece.t0
            yield from self._authenticated(self.encoder.sector(piece, n, self._sector_start, t),
                                           piece.seq, piece.sector, t)

    def _emit(self, new: list[Increment], t: float) -> Iterator[can.Message]:
        """The frames of increments completed by module time ``t`` (s), each after its sectors."""
        if self.stream is not None:
            self._sectors += self.stream.take_sectors()
        for inc in new:
            yield from self._sector_frames(inc.seq, t)
            if self.indexer is not None and inc.stopped:
                # the wheel stood still: what the axis gyro integrated meanwhile is its bias,
                # not rotation, and must not bring the next index event forward
                self.indexer.take_back(float(inc.dtheta_m[2]))
            if not inc.end_pulse:
                self.stalls += 1
            if self._tags:
                self._flag(inc)
            self.last = inc
            yield from self._increment_frames(inc, t)
        yield from self._sector_frames(np.inf, t)

    def finish(self) -> Iterator[can.Message]:
        """The samples stop (the record ends, or a gap in it begins): the increments still due and
        a partial one up to the last sample, sent at its end."""
        if self.stream is not None and self.stream.schedule.t:
            yield from self._emit(self.stream.close(), self.stream.schedule.t[-1])

    def run(self, events: Iterable[Event]) -> Iterator[can.Message]:
        """Frames in module time order for a stream of events."""
        for ev in events:
            if isinstance(ev, Pulse):
                if self.stream is None:
                    continue  # before the first sample: nothing to cut yet
                if self.cfg.index == "sensor" and self.cfg.rotating:
                    yield self._pulse_frame(ev.t, ev.direction, False)
                continue
            if self.stream is None:
                self.stream = self._make_stream(ev.t0)
                self._next_status = ev.t0 + self.cfg.status_period
            dtheta, dv, saturated = ev.dtheta, ev.dv, ev.saturated
            if self.front is not None:
                dtheta, dv, tag = self.front.add_sample(ev.t0, ev.t1, dtheta, dv, ev.aux_dtheta, ev.aux_dv)
                self._tags.append((ev.t0, ev.t1, tag))
                if tag[2]:
                    saturated = ev.aux_saturated
                    self.aux_samples += 1
            self.saturations += int(saturated)
            self.corrupt_samples += int(getattr(ev, "corrupt", False))
            if self.indexer is not None:
                for tp, d in self.indexer.add_sample(ev.t0, ev.t1, dtheta[2]):
                    yield self._pulse_frame(tp, d, True)
            new = self.stream.add_sample(ev.t0, ev.t1, dtheta, dv, saturated)
            first = self.stream.first_cut
            if not self._opened and first is not None:
                # increment 0: zero totals at the first cut, so the host knows where they start
                yield from self._increment_frames(Increment(
                    seq=0, t0=first.t, t1=first.t, turn=0.0, angle1=first.angle, dtheta_m=np.zeros(3),
                    dv_m=np.zeros(3), sum_dtheta_s=np.zeros(3), sum_dv_s=np.zeros(3),
                    end_pulse=first.is_pulse), ev.t1)
                self._opened = True
            yield from self._emit(new, ev.t1)
            while self._next_status is not None and ev.t1 >= self._next_status:
                yield self.encoder.status(self._next_status, self.state, self.rotation_rate, self.saturations,
                                          self.stalls)
                self._next_status += self.cfg.status_period


def send_on_bus(frames: Iterable[can.Message], bus: can.BusABC, realtime: bool = False) -> int:
    """Send frames on ``bus``; ``realtime`` paces them by their module-time stamps."""
    n = 0
    wall0 = t0 = None
    for msg in frames:
        if realtime:
            if t0 is None:
                wall0, t0 = time.monotonic(), msg.timestamp
            delay = (msg.timestamp - t0) - (time.monotonic() - wall0)
            if delay > 0:
                time.sleep(delay)
        bus.send(msg)
        n += 1
    return n
