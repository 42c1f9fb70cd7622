"""A recorded wheel IMU as a drive the host can navigate: the module's log and its scenario file.

Holds :func:`write_recorded_drive` (``rotmod record``, and ``rotmod wid`` on the same path): a
:class:`module_fw.recording.Recording` through the encoder-less module
(:func:`module_fw.recording.recorded_traffic`) into ``module.log``, and beside it
``scenario.json``: the host's configuration (the wheel's side found from the data, no index
sensor, levelling on the rest before the drive) and the recording's defects by reason. The
start position and heading are not in a recording: ``rotmod navigate`` takes them as options.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from dbc import candump
from module_fw.recording import Recording, levelling_period, recorded_traffic, wheel_side
from module_fw.recording_defects import Defects
from rotmod.mount import Mount
from rotmod.nav.config import NavConfig, config_to_json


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
        return {"recording_defects": dict(self.defects.counts),
                "recording_defects_first": dict(self.defects.first), "recording_pieces": self.pieces}

    def lines(self) -> list[str]:
        """A summary for the terminal."""
        return [f"{self.cfg.mount}, {self.pieces} piece(s), {self.frames} frames; recording defects: "
                f"{self.defects.summary()}", f"wrote {self.log}", f"wrote {self.scenario}"]


def write_recorded_drive(rec: Recording, out: str | Path, wheel_radius: float = 0.3, imu: str | None = None
                         ) -> RecordedDrive:
    """``rec`` as ``out/module.log`` (candump) and ``out/scenario.json``; ``wheel_radius`` (m) and
    ``imu`` (a :data:`rotmod.nav.imu_presets.HOST_PRESETS` name) go to the host's configuration."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    side = wheel_side(rec)
    frames = recorded_traffic(rec, Mount(kind=side))
    n = candump.write_log(frames, out / "module.log")
    cfg = NavConfig(mount=side, index_sensor=False, align_s=levelling_period(rec), wheel_radius=wheel_radius,
                    imu=imu)
    drive = RecordedDrive(out / "module.log", out / "scenario.json", n, cfg, rec.defects, len(rec.pieces))
    meta = {"name": rec.path.name, "frames": n, "host": config_to_json(cfg), "recording": drive.report()}
    drive.scenario.write_text(json.dumps(meta, indent=1, allow_nan=False) + "\n")
    return drive
