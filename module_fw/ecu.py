"""The module ECU: revolution processing, stall handling, encoding, pacing, output.

Holds :class:`EcuConfig`, :class:`ModuleEcu` (events in, CAN frames out, in module
time order) and the sinks: :func:`send_on_bus` (any python-can bus, paced in real
time or as fast as possible) and :func:`write_candump_log` (a candump ``-L`` log
stamped in module time).

Encoder-less mode (``index="axis_gyro"``): index events are made where the
integrated axis gyro completes a turn (:class:`rotmod.revolution_stream.AxisGyroIndex`);
the WID recordings need it. Stall: without a pulse for ``stall_timeout`` s flagged
partial increments go out every ``stall_timeout`` s, marked ``Stopped`` when the
module holds the angle (standstill), and the status says ``stalled`` or ``stopped``.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np

import dbc
from module_fw.encoder import FrameEncoder
from module_fw.sources import Event, Pulse
from rotmod.revolution_stream import AxisGyroIndex, Increment, RevolutionStream


@dataclass(frozen=True)
class EcuConfig:
    """The module's configuration (what the CANopen object dictionary will hold)."""

    sample_rate_hz: float = 100.0
    index: str = "sensor"  #: "sensor" (index pulses given) or "axis_gyro" (encoder-less)
    index_angle: float = 0.0  #: rad
    stall_timeout: float = 0.5  #: s
    standstill_rate: float = np.deg2rad(0.3)  #: rad/s
    status_period: float = 0.1  #: s
    start_angle: float | None = None  #: known angle at the first sample (e.g. from gravity), rad
    rotating: bool = True  #: False: a fixed (chassis) IMU, increments every stall_timeout
    sensor_sums: bool = True  #: send the sensor-frame sum frames (ROTMOD_SUM_ROT/VEL)


class ModuleEcu:
    """Turns sample and pulse events into the module's CAN frames."""

    def __init__(self, config: EcuConfig = EcuConfig()) -> None:
        self.cfg = config
        self.encoder = FrameEncoder()
        self.stream: RevolutionStream | None = None
        self.indexer = AxisGyroIndex(config.start_angle or 0.0, config.index_angle) \
            if config.index == "axis_gyro" else None
        self.increments: list[Increment] = []
        self._last_pulse: float | None = None
        self._next_status: float | None = None
        self.saturations = 0
        self.stalls = 0
        self.corrupt_samples = 0
        self._opened = False
        self._sum_ids = {dbc.database().get_message_by_name(n).frame_id
                         for n in ("ROTMOD_SUM_ROT", "ROTMOD_SUM_VEL")}

    def _make_stream(self, t0: float) -> RevolutionStream:
        start = None
        if not self.cfg.rotating:
            start = (t0, 0.0)
        elif self.cfg.start_angle is not None:
            start = (t0, self.cfg.start_angle)
        return RevolutionStream(1.0 / self.cfg.sample_rate_hz, self.cfg.index_angle,
                                self.cfg.stall_timeout,
                                np.inf if not self.cfg.rotating else self.cfg.standstill_rate, start,
                                self.encoder.angle_quantum)

    def _state(self) -> str:
        if not self.increments:
            return "init"
        last = self.increments[-1]
        if last.full or last.end_pulse:
            return "rotating"
        return "stopped" if last.stopped else "stalled"

    def _pulse_frame(self, t: float, direction: int, from_gyro: bool) -> can.Message:
        t = round(t * 1e6) * 1e-6  # the module timestamps pulses on its microsecond clock
        period = None if self._last_pulse is None else t - self._last_pulse
        self._last_pulse = t
        assert self.stream is not None
        self.stream.add_pulse(t, direction)
        return self.encoder.pulse(t, direction, period, from_gyro)

    def _increment_frames(self, inc: Increment, t: float) -> Iterator[can.Message]:
        for msg in self.encoder.increment(inc, t):
            if self.cfg.sensor_sums or msg.arbitration_id not in self._sum_ids:
                yield msg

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
            self.saturations += int(ev.saturated)
            self.corrupt_samples += int(getattr(ev, "corrupt", False))
            if self.indexer is not None:
                for tp, d in self.indexer.add_sample(ev.t0, ev.t1, ev.dtheta[2]):
                    yield self._pulse_frame(tp, d, True)
            new = self.stream.add_sample(ev.t0, ev.t1, ev.dtheta, ev.dv, ev.saturated)
            if not self._opened and self.stream.first_cut is not None:
                # increment 0: zero totals at the first cut, so the host knows where they start
                t_c, a_c, p_c = self.stream.first_cut
                yield from self._increment_frames(Increment(
                    0, t_c, t_c, a_c, a_c, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), 0,
                    False, p_c, False, False), ev.t1)
                self._opened = True
            for inc in new:
                if not self.cfg.rotating:
                    inc.stopped = False  # a fixed IMU has no modulation to stop
                if not inc.end_pulse:
                    self.stalls += 1
                self.increments.append(inc)
                yield from self._increment_frames(inc, ev.t1)
            while self._next_status is not None and ev.t1 >= self._next_status:
                last = self.increments[-1] if self.increments else None
                rate = 0.0 if last is None else last.turn / (last.t1 - last.t0)
                yield self.encoder.status(self._next_status, self._state(), rate, self.saturations,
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


def candump_line(msg: can.Message, channel: str) -> str:
    """One line of ``candump -L`` format: ``(seconds) channel ID#DATA``.

    Written here rather than with python-can's writer, which appends a direction
    marker (`` R``/`` T``) that candump's own format does not have.
    """
    ident = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
    return f"({msg.timestamp:.6f}) {channel} {ident}#{bytes(msg.data).hex().upper()}\n"


def write_candump_log(frames: Iterable[can.Message], path: str | Path, channel: str = "can0") -> int:
    """Write frames to a candump ``-L`` log stamped in module time; returns the count.

    Flushed line by line: a crash leaves a valid log up to the last frame.
    """
    n = 0
    with open(path, "w", buffering=1) as f:
        for msg in frames:
            f.write(candump_line(msg, channel))
            n += 1
    return n
