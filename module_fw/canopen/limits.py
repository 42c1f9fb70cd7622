"""The EDS's LowLimit/HighLimit, enforced on every SDO download (canopen's LocalNode does not), and
the rotation rate the main IMU's gyro allows (:func:`max_rotation_rate`: the EDS's highest
setpoint is the largest of them, which a test holds)."""

from __future__ import annotations

import configparser
import math
from pathlib import Path

from canopen.sdo.exceptions import SdoAbortedError

import dbc
from dbc.cia301 import SdoAbort
from rotmod.sim.imu_errors import preset
from rotmod.types import TWO_PI

#: the setpoint leaves this share of the gyro's range: the vehicle's own turn and the motor's
#: ripple ride on it (0.9 of 2000 deg/s is 5 rev/s, 200 deg/s to spare)
GYRO_MARGIN = 0.9


def max_rotation_rate(imu: str) -> float:
    """rev/s: the highest setpoint whose rotation the IMU preset ``imu``'s gyro measures, with
    :data:`GYRO_MARGIN` (a faster one saturates every sample about the axis)."""
    return GYRO_MARGIN * preset(imu).gyro.range / TWO_PI


def eds_limits(path: Path = dbc.EDS_PATH) -> dict[tuple[int, int], tuple[float, float]]:
    """``(index, subindex) -> (low, high)`` from the EDS's LowLimit/HighLimit, any data type."""
    cp = configparser.ConfigParser()
    cp.optionxform = str
    cp.read(path)
    out = {}
    for sec in cp.sections():
        if "LowLimit" not in cp[sec] and "HighLimit" not in cp[sec]:
            continue
        idx, _, sub = sec.partition("sub")
        key = (int(idx, 16), int(sub) if sub else 0)
        out[key] = (float(cp[sec].get("LowLimit", "-inf")), float(cp[sec].get("HighLimit", "inf")))
    return out


def check(limits: tuple[float, float], value: float) -> None:
    """Raise the SDO abort for ``value`` outside ``limits``: too high, too low, or not a number."""
    lo, hi = limits
    if isinstance(value, float) and math.isnan(value):
        raise SdoAbortedError(SdoAbort.OUT_OF_RANGE)
    if value > hi:
        raise SdoAbortedError(SdoAbort.TOO_HIGH)
    if value < lo:
        raise SdoAbortedError(SdoAbort.TOO_LOW)
