"""The WID dataset's files: the wheel and chassis IMUs (``IMUk.csv``, ``CAR.csv``) and the GNSS-RTK.

Holds :data:`WID_LAYOUT` and :func:`read_wid` (an Xsens DOT file as a
:class:`module_fw.recording.Recording` through the product's importer: the leading all-zero rows
skipped, the 32-bit microsecond clock unwrapped, the defects screened by reason) and
:func:`read_wid_gnss` (``GNSS.csv``: the fixes where the position changes, and
every row's distance from the first, for aligning the clocks). The layout is the dataset's
README's (``shared/data/wid/README.md`` beside the repository, summarised in ``docs/design.md``).

Units: s, rad, m/s^2, m.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from module_fw.recording import Recording
from module_fw.recording_layout import CsvLayout, read_layout
from rotmod import earth
from rotmod.earth import G0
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


#: an Xsens DOT file as WID records it (its README): a ``sep=,`` line, then the header; the
#: 32-bit microsecond clock; deg/s and m/s^2; the axle along z; all-zero rows before the sensor
#: starts; the DOT's ranges (+-2000 deg/s, +-16 g)
WID_LAYOUT = CsvLayout(time="SampleTimeFine", gyro=("Gyr_X", "Gyr_Y", "Gyr_Z"),
                       accel=("Acc_X", "Acc_Y", "Acc_Z"),
                       time_unit="us", gyro_unit="deg/s", accel_unit="m/s2", rate_hz=RATE_HZ, skip_lines=1,
                       time_wrap_bits=32, skip_leading_zeros=True, gyro_range=2000.0, accel_range=16 * G0)


def read_wid(path: str | Path) -> Recording:
    """Read a WID ``IMU*.csv`` or ``CAR.csv`` through :data:`WID_LAYOUT`, its defects screened.

    ``ValueError`` names the file (and line) when it is not a WID IMU file or nothing is usable.
    """
    path = Path(path)
    try:
        with path.open(encoding="utf-8") as f:
            first = f.readline()
    except UnicodeDecodeError:
        first = ""
    if not first.startswith("sep="):
        raise ValueError(f"{path}:1: expected 'sep=,' (a WID IMU file)")
    return read_layout(path, WID_LAYOUT)
