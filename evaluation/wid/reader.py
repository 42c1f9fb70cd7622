"""The WID dataset's files: the wheel and chassis IMUs (``IMUk.csv``, ``CAR.csv``) and the GNSS-RTK.

Holds :func:`read_wid` (an Xsens DOT file as a :class:`module_fw.recording.Recording`:
the leading all-zero rows skipped, the 32-bit microsecond clock unwrapped, corrupt rows
flagged) and :func:`read_wid_gnss` (``GNSS.csv``: the fixes where the position changes, and
every row's distance from the first, for aligning the clocks). The layout is the dataset's
README's (``shared/data/wid/README.md`` beside the repository, summarised in ``docs/design.md``).

Units: s, rad, m/s^2, m.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from module_fw.recording import Recording
from rotmod import earth
from rotmod.types import PositionFix

RATE_HZ = 120.0  #: the DOTs' sample rate
WID_ROW_S = 0.01  #: a WID GNSS.csv row is 1/100 s whatever its Timestamp column says (its README)


def read_wid_gnss(path: str | Path, sigma_h: float = 0.05
                  ) -> tuple[list[PositionFix], np.ndarray, np.ndarray]:
    """A WID ``GNSS.csv`` (GNSS-RTK): the fixes where the position changes, and the track.

    Returns the fixes (time = row time, the file's own clock) and, for aligning, every
    row's time and its distance (m) from the first fix (a displacement: the receiver's
    jitter at rest does not add up as a path would). ``ValueError`` names the file and
    what is wrong.
    """
    path = Path(path)
    try:
        g = np.genfromtxt(path, delimiter=",", names=True)
    except (OSError, ValueError) as e:
        raise ValueError(f"{path}: cannot read ({e})") from None
    if g.dtype.names is None or not {"Lat_GNSS", "Long_GNSS", "Height_GNSS"} <= set(g.dtype.names):
        raise ValueError(f"{path}:1: expected Lat_GNSS, Long_GNSS, Height_GNSS columns (a WID GNSS file)")
    lat, lon, h = np.deg2rad(g["Lat_GNSS"]), np.deg2rad(g["Long_GNSS"]), g["Height_GNSS"]
    ok = np.isfinite(lat) & np.isfinite(lon) & np.isfinite(h)
    t = np.arange(len(lat)) * WID_ROW_S
    new = np.nonzero(ok & np.concatenate([[True], (np.diff(lat) != 0) | (np.diff(lon) != 0)]))[0]
    fixes = [PositionFix(float(t[i]), float(lat[i]), float(lon[i]), float(h[i]), sigma_h, 2 * sigma_h)
             for i in new]
    i0 = new[0]
    d = earth.lla_difference_ned(lat, lon, h, lat[i0], lon[i0], h[i0])
    return fixes, t, np.nan_to_num(np.hypot(d[:, 0], d[:, 1]))


def read_wid(path: str | Path) -> Recording:
    """Read a WID ``IMU*.csv``: skip the leading all-zero rows, flag corrupt ones.

    Raises ``ValueError`` naming the file and line for a line that cannot be parsed.
    """
    path = Path(path)
    t, gyro, accel, bad = [], [], [], []
    wrap = 0
    last_raw = None
    with path.open(newline="") as f:
        first = f.readline()
        if not first.startswith("sep="):
            raise ValueError(f"{path}:1: expected 'sep=,' (a WID IMU file)")
        reader = csv.reader(f)
        header = [h.strip() for h in next(reader)]
        try:
            col = {name: header.index(name) for name in
                   ("SampleTimeFine", "Acc_X", "Acc_Y", "Acc_Z", "Gyr_X", "Gyr_Y", "Gyr_Z")}
        except ValueError as e:
            raise ValueError(f"{path}:2: missing column ({e})") from None
        status_col = header.index("Status") if "Status" in header else None
        for lineno, row in enumerate(reader, start=3):
            if not row or not any(c.strip() for c in row):
                continue
            try:
                raw = int(row[col["SampleTimeFine"]])
                a = [float(row[col[k]]) for k in ("Acc_X", "Acc_Y", "Acc_Z")]
                w = [float(row[col[k]]) for k in ("Gyr_X", "Gyr_Y", "Gyr_Z")]
                cell = row[status_col].strip() if status_col is not None else ""
                status = int(float(cell)) if cell else 0
            except (ValueError, IndexError) as e:
                raise ValueError(f"{path}:{lineno}: unreadable sample ({e})") from None
            if not t and not any(a) and not any(w):
                continue  # leading all-zero rows
            if last_raw is not None and raw < last_raw:
                wrap += 1 << 32  # SampleTimeFine is a 32-bit microsecond counter
            last_raw = raw
            vals = np.array(a + w)
            tiny = (np.abs(vals) < 1e-30) & (vals != 0.0)
            bad.append(bool(status != 0 or not np.all(np.isfinite(vals)) or tiny.any()
                            or np.abs(vals).max() > 1e5))
            t.append((raw + wrap) * 1e-6)
            accel.append(a)
            gyro.append(w)
    if not t:
        raise ValueError(f"{path}: no samples")
    t_arr = np.array(t)
    return Recording(path, t_arr - t_arr[0], np.deg2rad(np.array(gyro)), np.array(accel), np.array(bad),
                     RATE_HZ)
