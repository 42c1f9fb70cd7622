"""GNSS positions in: a track CSV or an NMEA 0183 log, as fixes on module time.

Holds :func:`read_fixes`. A CSV has the reference-track columns
(``t_s,lat_deg,lon_deg,h_m``, module time; an optional ``sigma_h_m``); an NMEA file
(``.nmea``, or any file whose lines start with ``$``) gives GGA fixes (position,
height above the ellipsoid from the geoid separation, horizontal accuracy from HDOP)
and RMC fixes (position only, the date for crossing midnight), parsed with
``pynmea2``. NMEA times are UTC: module time is ``UTC seconds since the first fix +
time_offset`` (``--gnss-time-offset``). A fix without a valid position (GGA quality
0, RMC status V) is skipped and counted, and so is a line that does not parse or
fails its checksum.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pynmea2

from rotmod.sim.scenario import read_track_csv
from rotmod.types import PositionFix

UERE_M = 2.5  #: m, the user range error that turns HDOP into a horizontal sigma
CSV_SIGMA_H = 0.5  #: m, for a CSV without a sigma column


def _is_nmea(path: Path) -> bool:
    if path.suffix.lower() in (".nmea", ".gps"):
        return True
    with path.open(errors="replace") as f:
        first = next((line for line in f if line.strip()), "")
    return first.lstrip().startswith("$")


def read_fixes(path: str | Path, time_offset: float = 0.0) -> tuple[list[PositionFix], dict[str, int]]:
    """The fixes of a GNSS file, in time order, and counts (``fixes``, ``invalid``, ``unreadable``).

    ``ValueError`` names file and line for a file that cannot be read at all.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such GNSS file")
    if not _is_nmea(path):
        t, lat, lon, alt = read_track_csv(path)
        fixes = [PositionFix(float(t[i]) + time_offset, float(lat[i]), float(lon[i]), float(alt[i]),
                             CSV_SIGMA_H, 2 * CSV_SIGMA_H) for i in range(len(t))]
        return fixes, {"fixes": len(fixes), "invalid": 0, "unreadable": 0}
    counts = {"fixes": 0, "invalid": 0, "unreadable": 0}
    fixes: list[PositionFix] = []
    date = dt.date(2000, 1, 1)
    t_first: float | None = None
    last_utc: dt.datetime | None = None
    with path.open(errors="replace") as f:
        for line in f:
            text = line.strip()
            if not text.startswith("$"):
                continue
            try:
                msg = pynmea2.parse(text, check=True)
            except pynmea2.ParseError:
                counts["unreadable"] += 1
                continue
            kind = getattr(msg, "sentence_type", "")
            if kind == "RMC" and getattr(msg, "datestamp", None):
                date = msg.datestamp
            if kind not in ("GGA", "RMC") or getattr(msg, "timestamp", None) is None:
                continue
            valid = (int(msg.gps_qual or 0) > 0) if kind == "GGA" else msg.status == "A"
            if not valid or not msg.lat:
                counts["invalid"] += 1
                continue
            utc = dt.datetime.combine(date, msg.timestamp.replace(tzinfo=None))
            if last_utc is not None and utc < last_utc - dt.timedelta(hours=12):
                utc += dt.timedelta(days=1)  # past midnight without an RMC date
            last_utc = utc
            seconds = utc.timestamp()
            t_first = seconds if t_first is None else t_first
            if kind == "GGA":
                hdop = float(msg.horizontal_dil) if msg.horizontal_dil else 2.0
                h = float(msg.altitude or 0.0) + float(msg.geo_sep or 0.0)
                sigma = UERE_M * hdop
            else:  # RMC has no height: the last one known
                h, sigma = (fixes[-1].alt if fixes else 0.0), UERE_M * 2.0
            fixes.append(PositionFix(seconds - t_first + time_offset, float(np.deg2rad(msg.latitude)),
                                     float(np.deg2rad(msg.longitude)), h, sigma, 2 * sigma))
            counts["fixes"] += 1
    if not fixes:
        raise ValueError(f"{path}: no valid GGA or RMC fix")
    fixes.sort(key=lambda x: (round(x.t, 3), x.sigma_h))  # at one epoch, the best fix first
    merged = [fx for i, fx in enumerate(fixes) if i == 0 or abs(fx.t - fixes[i - 1].t) >= 1e-3]
    counts["fixes"] = len(merged)
    return merged, counts
