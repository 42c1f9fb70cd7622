"""A recorded wheel IMU as a drive the host can navigate: the module's log and its scenario file.

Holds :func:`write_recorded_drive` (``rotmod record``, and ``rotmod wid`` on the same path): a
:class:`module_fw.recording.Recording` through the encoder-less module
(:func:`module_fw.recording.recorded_traffic`) into ``module.log``, and beside it
``scenario.json``: the host's configuration (the wheel's side found from the data, no index
sensor, levelling on the rest before the drive) and the recording's defects by reason; and
:func:`write_recorded_axle`, the two wheels of one axle as two modules on one bus (one log, a
scenario file naming the axle). The start position and heading are not in a recording:
``rotmod navigate`` takes them as options.
"""

from __future__ import annotations

import heapq
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import can

from dbc import candump
from module_fw.recording import Recording, levelling_period, recorded_traffic, wheel_side
from module_fw.recording_defects import Defects
from rotmod.mount import Mount
from rotmod.nav.config import NavConfig, config_to_json
from rotmod.sim.scenario import axle_to_json


def recording_report(defects: Defects, pieces: int) -> dict:
    """A recording's part of a report: its defects by reason, where each first occurs, its pieces."""
    return {"recording_defects": dict(defects.counts), "recording_defects_first": dict(defects.first),
            "recording_pieces": pieces}


@dataclass(frozen=True)
class RecordedDrive:
    """What :func:`write_recorded_drive` wrote, and what it found."""

    log: Path
    scenario: Path
    frames: int
    cfg: NavConfig  #: the host's configuration (position and heading placeholders)
    defects: Defects
    pieces: int  #: stretches the record was cut into (1: no gap and no rate change)

    def report(self) -> dict:
        """The recording's part of a report: defects by reason, where each first occurs, the pieces."""
        return recording_report(self.defects, self.pieces)

    def lines(self) -> list[str]:
        """A summary for the terminal."""
        return [f"{self.cfg.mount}, {self.pieces} piece(s), {self.frames} frames; recording defects: "
                f"{self.defects.summary()}", f"wrote {self.log}", f"wrote {self.scenario}"]


def write_recorded_drive(rec: Recording, out: str | Path, wheel_radius: float = 0.3, imu: str | None = None,
                         key: bytes | None = None) -> RecordedDrive:
    """``rec`` as ``out/module.log`` (candump) and ``out/scenario.json``; ``wheel_radius`` (m) and
    ``imu`` (a :data:`rotmod.nav.imu_presets.HOST_PRESETS` name) go to the host's configuration;
    ``key`` the module's (its frames then authenticated)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    side = wheel_side(rec)
    frames = recorded_traffic(rec, Mount(kind=side), key=key)
    n = candump.write_log(frames, out / "module.log")
    cfg = NavConfig(mount=side, index_sensor=False, align_s=levelling_period(rec), wheel_radius=wheel_radius,
                    imu=imu)
    drive = RecordedDrive(out / "module.log", out / "scenario.json", n, cfg, rec.defects, len(rec.pieces))
    meta = {"name": rec.path.name, "frames": n, "host": config_to_json(cfg), "recording": drive.report()}
    drive.scenario.write_text(json.dumps(meta, indent=1, allow_nan=False) + "\n")
    return drive


@dataclass(frozen=True)
class RecordedAxle:
    """What :func:`write_recorded_axle` wrote: the log, the scenario file, each side's configuration
    (``left``, ``right``) and node-id, and each side's recording as :class:`RecordedDrive` has it."""

    log: Path
    scenario: Path
    frames: int
    cfgs: dict[str, NavConfig]
    nodes: dict[str, int]
    recordings: dict[str, dict]  #: by side: :meth:`RecordedDrive.report`


def _on_the_bus(frames: Iterator[can.Message], shift: float) -> Iterator[can.Message]:
    for m in frames:
        m.timestamp += shift
        yield m


def write_recorded_axle(recs: list[Recording], out: str | Path, wheel_radius: float = 0.3,
                        imu: str | None = None, nodes: tuple[int, int] = (34, 33), track: float = 1.5,
                        bus_shift: tuple[float, float] = (0.0, 0.0), key: bytes | None = None
                        ) -> RecordedAxle:
    """Two wheel recordings of one axle (their sides found from the data: one left, one right) as
    two encoder-less modules on one bus, ``nodes`` (left, right): ``out/module.log`` with both
    modules' frames, each stamped on the bus's clock (its module time plus its ``bus_shift``, s:
    where its clock stood against the bus's), and ``out/scenario.json`` with the axle (``track``, m);
    ``key`` the modules' (their frames then authenticated)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    by_side = {wheel_side(r).removeprefix("wheel-"): r for r in recs}
    if sorted(by_side) != ["left", "right"]:
        raise ValueError(f"{', '.join(r.path.name for r in recs)}: not a left and a right wheel (both turn "
                         "one way)")
    sides = ("left", "right")
    node = dict(zip(sides, nodes, strict=True))
    streams = [_on_the_bus(recorded_traffic(by_side[s], Mount(kind=f"wheel-{s}"), node[s], key), shift)
               for s, shift in zip(sides, bus_shift, strict=True)]
    n = candump.write_log(heapq.merge(*streams, key=lambda m: m.timestamp), out / "module.log")
    cfgs = {s: NavConfig(mount=f"wheel-{s}", index_sensor=False, align_s=levelling_period(by_side[s]),
                         wheel_radius=wheel_radius, imu=imu) for s in sides}
    recordings = {s: recording_report(by_side[s].defects, len(by_side[s].pieces)) for s in sides}
    meta = {"name": "+".join(by_side[s].path.name for s in sides), "frames": n,
            "host": config_to_json(cfgs["right"]), "axle": axle_to_json(node, cfgs, track)}
    (out / "scenario.json").write_text(json.dumps(meta, indent=1, allow_nan=False) + "\n")
    return RecordedAxle(out / "module.log", out / "scenario.json", n, cfgs, node, recordings)
