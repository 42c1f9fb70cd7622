"""The EDS's LowLimit/HighLimit, enforced on every SDO download (canopen's LocalNode does not)."""

from __future__ import annotations

import configparser
import math
from pathlib import Path

from canopen.sdo.exceptions import SdoAbortedError

import dbc
from dbc.cia301 import SdoAbort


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
