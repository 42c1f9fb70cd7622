"""Outputs of the host, each written so that a crash leaves it valid to the last record.

Holds :class:`NavCsvWriter` (time, lat, lon, h, vN, vE, vD, roll, pitch, yaw,
quality, merged, the horizontal accuracy estimate and the aiding; flushed per row),
:class:`GpxWriter` (the closing tags rewritten after
every point, so the file is well-formed XML at all times), :func:`write_json`
(atomic replace) and :func:`plot_track` (map and error growth against a reference).
Units in the files: degrees, metres, m/s, seconds of module time.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from host_stack.navigate import NavRecord
from rotmod.frames import euler_from_attitude

CSV_HEADER = ("t_s,lat_deg,lon_deg,h_m,vn_mps,ve_mps,vd_mps,roll_deg,pitch_deg,yaw_deg,quality,merged,"
              "sigma_h_m,aiding,modules\n")


class NavCsvWriter:
    """The navigation CSV, one flushed row per record."""

    def __init__(self, path: str | Path) -> None:
        self.f = open(path, "w", buffering=1)  # noqa: SIM115 - kept open across records
        self.f.write(CSV_HEADER)

    def write(self, r: NavRecord) -> None:
        s = r.state
        roll, pitch, yaw = np.rad2deg(euler_from_attitude(s.c_nb))
        v = s.velocity_n
        self.f.write(f"{r.t:.6f},{np.rad2deg(s.lat):.9f},{np.rad2deg(s.lon):.9f},{s.alt:.3f},"
                     f"{v[0]:.4f},{v[1]:.4f},{v[2]:.4f},{roll:.4f},{pitch:.4f},{yaw:.4f},"
                     f"{r.quality},{r.merged},{s.sigma_h:.3f},{r.aiding},{r.modules}\n")

    def close(self) -> None:
        self.f.close()


class GpxWriter:
    """A GPX 1.1 track; valid XML after every point."""

    TAIL = "</trkseg></trk></gpx>\n"

    def __init__(self, path: str | Path, name: str = "rotmod") -> None:
        self.f = open(path, "w+")  # noqa: SIM115 - kept open across records
        self.f.write('<?xml version="1.0" encoding="UTF-8"?>\n'
                     '<gpx version="1.1" creator="rotmod" xmlns="http://www.topografix.com/GPX/1/1">'
                     f"<trk><name>{name}</name><trkseg>\n")
        self._body_end = self.f.tell()
        self.f.write(self.TAIL)
        self.f.flush()

    def write(self, r: NavRecord) -> None:
        s = r.state
        self.f.seek(self._body_end)
        self.f.write(f'<trkpt lat="{np.rad2deg(s.lat):.8f}" lon="{np.rad2deg(s.lon):.8f}">'
                     f"<ele>{s.alt:.2f}</ele><desc>t={r.t:.3f}</desc></trkpt>\n")
        self._body_end = self.f.tell()
        self.f.write(self.TAIL)
        self.f.flush()

    def close(self) -> None:
        self.f.close()


def strict_json(data):
    """``data`` with every non-finite number (NaN, infinity: not JSON) as ``None``, numpy scalars as
    Python ones."""
    if isinstance(data, dict):
        return {k: strict_json(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [strict_json(v) for v in data]
    if isinstance(data, (float, np.floating)):
        return float(data) if math.isfinite(data) else None
    if isinstance(data, np.integer):
        return int(data)
    return data


def write_json(path: str | Path, data: dict) -> None:
    """Write ``data`` as strict JSON (:func:`strict_json`) atomically (temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(strict_json(data), indent=1, allow_nan=False))
    os.replace(tmp, path)


def plot_track(path: str | Path, nav: np.ndarray, ref: np.ndarray | None, errors: np.ndarray | None,
               t: np.ndarray) -> None:
    """Map (north/east metres from the start) and, with a reference, horizontal error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2 if errors is not None else 1, figsize=(13 if errors is not None else 7, 6))
    ax = axs[0] if errors is not None else axs
    if ref is not None:
        ax.plot(ref[:, 1], ref[:, 0], "k-", lw=2, label="reference")
    ax.plot(nav[:, 1], nav[:, 0], "-", color="tab:blue", lw=1, label="host navigation")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend()
    if errors is not None:
        axs[1].semilogy(t, np.maximum(errors, 1e-3))
        axs[1].set_xlabel("module time (s)")
        axs[1].set_ylabel("horizontal error (m)")
        axs[1].grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
