"""Any logger's wheel IMU file: the layout of its columns, and the file read through it.

Holds :class:`CsvLayout` (which columns hold the time, the gyro and the accelerometer, their
units, the spin axis and its sign, the sample rate, the sensor's ranges; from a small TOML file
with :meth:`CsvLayout.from_toml`, ``docs/robustness.md`` shows one) and :func:`read_layout`: the
file's rows, in SI units and with the spin axis as the sensor's z, through
:func:`module_fw.recording_defects.screen` into a :class:`module_fw.recording.Recording`.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from module_fw.recording import Recording
from module_fw.recording_defects import screen
from rotmod.earth import G0

TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
GYRO_UNITS = {"rad/s": 1.0, "deg/s": math.pi / 180.0}
ACCEL_UNITS = {"m/s2": 1.0, "g": G0}
SPIN_AXES = ("+x", "-x", "+y", "-y", "+z", "-z")


@dataclass(frozen=True)
class CsvLayout:
    """Where a wheel IMU file keeps what the module needs, and in which units."""

    time: str  #: the time column
    gyro: tuple[str, str, str]  #: the rate columns, the sensor's x, y, z
    accel: tuple[str, str, str]  #: the specific-force columns, x, y, z
    time_unit: str = "s"  #: a :data:`TIME_UNITS` name
    gyro_unit: str = "rad/s"  #: a :data:`GYRO_UNITS` name
    accel_unit: str = "m/s2"  #: an :data:`ACCEL_UNITS` name
    spin_axis: str = "+z"  #: the sensor axis along the axle, outward (a :data:`SPIN_AXES` name)
    rate_hz: float | None = None  #: the logger's sample rate (None: measured from the times)
    delimiter: str = ","
    skip_lines: int = 0  #: lines before the header line
    time_wrap_bits: int = 0  #: the time is a counter that wraps at 2**bits (0: it does not)
    skip_leading_zeros: bool = False  #: rows before the sensor started (all values zero) are not samples
    gyro_range: float | None = None  #: the gyro's range, in ``gyro_unit`` (saturation)
    accel_range: float | None = None  #: the accelerometer's range, in ``accel_unit``

    def __post_init__(self) -> None:
        units = (("time_unit", TIME_UNITS), ("gyro_unit", GYRO_UNITS), ("accel_unit", ACCEL_UNITS))
        for name, table in units:
            if getattr(self, name) not in table:
                raise ValueError(f"{name} {getattr(self, name)!r}: one of {', '.join(table)}")
        if self.spin_axis not in SPIN_AXES:
            raise ValueError(f"spin_axis {self.spin_axis!r}: one of {', '.join(SPIN_AXES)}")
        if len(self.gyro) != 3 or len(self.accel) != 3:
            raise ValueError("gyro and accel name three columns each (x, y, z)")
        if self.rate_hz is not None and not 0.0 < self.rate_hz <= 1e5:
            raise ValueError(f"rate_hz {self.rate_hz}: above 0 and at most 100000")

    @classmethod
    def from_toml(cls, path: str | Path) -> CsvLayout:
        """A layout from a TOML file whose keys are this class's fields; ``ValueError`` names the
        file and the key."""
        path = Path(path)
        try:
            data = tomllib.loads(path.read_text())
        except (OSError, UnicodeDecodeError) as e:
            raise ValueError(f"{path}: cannot read ({getattr(e, 'strerror', None) or e})") from None
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"{path}: not TOML ({e})") from None
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{path}: unknown key(s) {', '.join(unknown)}; "
                             f"the keys are {', '.join(sorted(names))}")
        try:
            return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})
        except (TypeError, ValueError) as e:
            raise ValueError(f"{path}: {e}") from None

    def spin_rows(self) -> np.ndarray:
        """The 3x3 matrix (signed permutation) that turns the file's axes into the module's, whose
        z is the spin axis: ``v_module = M @ v_file``."""
        e3 = np.zeros(3)
        axis = "xyz".index(self.spin_axis[1])
        e3[axis] = 1.0 if self.spin_axis[0] == "+" else -1.0
        e1 = np.zeros(3)
        e1[(axis + 1) % 3] = 1.0
        return np.array([e1, np.cross(e3, e1), e3])


def _number(cell: str) -> float:
    try:
        return float(cell)
    except ValueError:
        return math.nan


def read_layout(path: str | Path, layout: CsvLayout) -> Recording:
    """A wheel IMU file read through ``layout``, its defects screened (none kept silently).

    ``ValueError`` names the file (and line) when its header lacks a column or nothing usable is left.
    """
    path = Path(path)
    rows, lines = [], []
    try:
        with path.open(newline="", encoding="utf-8") as f:
            for _ in range(layout.skip_lines):
                f.readline()
            reader = csv.reader(f, delimiter=layout.delimiter)
            header = [h.strip() for h in next(reader, [])]
            want = (layout.time, *layout.gyro, *layout.accel)
            missing = [c for c in want if c not in header]
            if missing:
                raise ValueError(f"{path}:{layout.skip_lines + 1}: no column(s) {', '.join(missing)} "
                                 f"(the header has {', '.join(h for h in header if h) or 'nothing'})")
            cols = [header.index(c) for c in want]
            for lineno, row in enumerate(reader, start=layout.skip_lines + 2):
                if not row or not any(c.strip() for c in row):
                    continue
                rows.append([_number(row[c]) if c < len(row) else math.nan for c in cols])
                lines.append(lineno)
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text file (a CSV of the wheel IMU is expected)") from None
    data = np.array(rows, dtype=float).reshape(-1, 7)
    line_no = np.array(lines, dtype=int)
    if layout.skip_leading_zeros:
        started = np.nonzero(np.any(data[:, 1:] != 0.0, axis=1))[0]
        first = started[0] if len(started) else len(data)
        data, line_no = data[first:], line_no[first:]
    t = data[:, 0] * TIME_UNITS[layout.time_unit]
    if layout.time_wrap_bits:
        span = (1 << layout.time_wrap_bits) * TIME_UNITS[layout.time_unit]
        ok = np.isfinite(t)
        step = np.diff(t[ok], prepend=t[ok][:1])
        t[ok] += np.cumsum(step < -0.5 * span) * span  # a wrap, not time going back
    m = layout.spin_rows()
    values = np.hstack([data[:, 1:4] * GYRO_UNITS[layout.gyro_unit] @ m.T,
                        data[:, 4:7] * ACCEL_UNITS[layout.accel_unit] @ m.T])
    ranges = (None if layout.gyro_range is None else layout.gyro_range * GYRO_UNITS[layout.gyro_unit],
              None if layout.accel_range is None else layout.accel_range * ACCEL_UNITS[layout.accel_unit])
    sc = screen(path, t, values, line_no, layout.rate_hz, ranges)
    k = sc.keep
    t0 = t[k[0]]
    return Recording(path, t[k] - t0, values[k, :3], values[k, 3:], sc.saturated,
                     layout.rate_hz or float(1.0 / np.median(np.diff(t[k]))), sc.pieces, sc.defects)
