"""The module ECU on a recorded wheel IMU: the traffic a real drive would have put on CAN.

Holds :class:`Recording` (a wheel IMU recorded as rates, whatever logger wrote it, its defects
screened out by :mod:`module_fw.recording_defects`), :func:`recorded_samples` (its samples as
the module's events: rates to increments, saturated ones flagged), :func:`rest_period`,
:func:`wheel_distance`, :func:`wheel_side`, and :func:`recorded_traffic`: a recording (no index
sensor) through the encoder-less module (index events from the integrated axle gyro, the start
angle from gravity over the rest before the drive, as the firmware finds it at power-up; after
a gap, again from gravity while the wheel turns), as frames stamped in module time.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import can
import numpy as np
from numpy.typing import NDArray

from dbc.layout import TEMPLATE_NODE
from module_fw.ecu import EcuConfig, ModuleEcu
from module_fw.recording_defects import RATE_TOLERANCE, Defects
from module_fw.sources import Sample
from rotmod import earth
from rotmod.mount import Mount
from rotmod.rate_integration import from_rates
from rotmod.revolution.demodulation import angle_while_turning, start_angle_from_gravity
from rotmod.types import ImuSamples

LEVEL_MARGIN_S = 0.5  #: the levelling period ends this long before the first motion
STALL_S = 0.5  #: stall timeout, s
REACQUIRE_S = 0.5  #: s of samples a module taking up again after a gap finds its angle over


@dataclass
class Recording:
    """A wheel IMU recorded as rates, its defects screened out: times (s, from 0), rates, flags.

    Filled in by :func:`module_fw.recording_layout.read_layout` (any logger's file through its
    layout); every row kept is usable, and where the record had to be cut (a gap, a changed sample
    rate) ``pieces`` says so.
    """

    path: Path
    t: NDArray
    gyro: NDArray  #: rad/s, (n, 3), sensor frame; z the spin axis
    accel: NDArray  #: m/s^2, (n, 3), specific force
    saturated: NDArray  #: bool, (n,): the interval ending at this row spans a saturated (dropped) sample
    rate_hz: float  #: the logger's nominal sample rate
    #: ``[start, end)`` row ranges sampled evenly (the whole record when it has no gap)
    pieces: list[tuple[int, int]] = field(default_factory=list)
    defects: Defects = field(default_factory=Defects)

    def __post_init__(self) -> None:
        if not self.pieces:
            self.pieces = [(0, len(self.t))]

    def piece_rate(self, a: int, b: int) -> float:
        """The sample rate of rows ``[a, b)`` (Hz): the nominal one unless they moved away from it."""
        measured = 1.0 / float(np.median(np.diff(self.t[a:b])))
        return self.rate_hz if abs(measured / self.rate_hz - 1.0) <= RATE_TOLERANCE else measured


def recorded_samples(rec: Recording, a: int = 0, b: int | None = None) -> list[Sample]:
    """Sample events from rows ``[a, b)`` of a recording: rates to increments (coning and sculling
    terms); an interval that spans a saturated sample is flagged saturated."""
    b = len(rec.t) if b is None else b
    dth, dv = from_rates(rec.t[a:b], rec.gyro[a:b], rec.accel[a:b])
    sat = rec.saturated[a + 1:b]
    return [Sample(float(rec.t[a + k]), float(rec.t[a + k + 1]), dth[k], dv[k], bool(sat[k]))
            for k in range(len(dth))]


def wheel_distance(rec: Recording, radius: float) -> NDArray:
    """Distance rolled (m, cumulative) from the axle gyro of a wheel record at ``radius`` (m)."""
    dt = np.diff(rec.t, prepend=rec.t[0])
    w = np.where(rec.saturated, 0.0, np.abs(rec.gyro[:, 2]))
    return np.cumsum(w * dt) * radius


def rest_period(rec: Recording, rate: float = np.deg2rad(20.0)) -> float:
    """Seconds from the record's start until the axle first turns faster than ``rate`` (rad/s)."""
    moving = np.nonzero((np.abs(rec.gyro[:, 2]) > rate) & ~rec.saturated)[0]
    return float(rec.t[moving[0]] - rec.t[0]) if len(moving) else float(rec.t[-1] - rec.t[0])


def levelling_period(rec: Recording) -> float:
    """Seconds the module and the host level over: the rest before the drive, less
    :data:`LEVEL_MARGIN_S`, from 0.5 to 9 s."""
    return max(min(rest_period(rec) - LEVEL_MARGIN_S, 9.0), 0.5)


def wheel_side(rec: Recording) -> str:
    """The mount kind of a wheel record, from the data: over a drive forward the right wheel
    turns negatively about its outward axle (sensor z), the left one positively."""
    turned = float(np.sum(np.where(rec.saturated, 0.0, rec.gyro[:, 2]) * np.diff(rec.t, prepend=rec.t[0])))
    return "wheel-right" if turned < 0 else "wheel-left"


def recorded_traffic(rec: Recording, mount: Mount, node_id: int = TEMPLATE_NODE, key: bytes | None = None
                     ) -> Iterator[can.Message]:
    """The module's frames for a wheel recording, stamped in module time, under ``node_id``'s
    identifiers (authenticated under ``key`` when given).

    Each piece (the record cut at a gap or a changed rate) is what a module whose samples stopped
    would send: its increments up to the last sample, then a restart (the next boot count) with
    the angle from gravity again, while the wheel turns. The host coasts across.
    """
    rest = levelling_period(rec)
    pieces = []
    for boot, (a, b) in enumerate(rec.pieces):
        samples = recorded_samples(rec, a, b)
        t = np.array([samples[0].t0] + [s.t1 for s in samples])
        window = rest if boot == 0 else REACQUIRE_S
        n = max(int(np.searchsorted(t, t[0] + window)), 2)
        head = ImuSamples(t[:n], np.array([s.dtheta for s in samples[:n - 1]]),
                          np.array([s.dv for s in samples[:n - 1]]), np.zeros(n - 1, dtype=bool))
        angle = start_angle_from_gravity(head, mount.c_bm, earth.G0, window) if boot == 0 else \
            angle_while_turning(head, mount.c_bm, window)
        cfg = EcuConfig(sample_rate_hz=rec.piece_rate(a, b), index="axis_gyro", stall_timeout=STALL_S,
                        start_angle=angle, node_id=node_id)
        pieces.append((samples, cfg, boot))
    return _pieces_frames(pieces, key)


def _pieces_frames(pieces: list[tuple[list[Sample], EcuConfig, int]], key: bytes | None
                   ) -> Iterator[can.Message]:
    for samples, cfg, boot in pieces:
        ecu = ModuleEcu(cfg, boot, key, key_boot=boot)
        yield from ecu.run(iter(samples))
        if boot < len(pieces) - 1:  # the samples stop here: what the module has goes out
            yield from ecu.finish()
