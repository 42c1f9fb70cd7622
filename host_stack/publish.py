"""The navigation solution on the bus, for the vehicle's other ECUs.

Holds :class:`NavPublisher`: the six ``HOST_NAV_*`` frames of the DBC (position at
1e-7 deg, velocity at 0.01 m/s, attitude at 0.01 deg, status, the horizontal accuracy
estimate at 0.01 m) with E2E protection.
"""

from __future__ import annotations

import can
import numpy as np

import dbc
from host_stack.navigate import AIDING, QUALITY, NavRecord
from rotmod.frames import euler_from_attitude

SIGMA_NONE = dbc.database().get_message_by_name("HOST_NAV_ACCURACY") \
    .get_signal_by_name("SigmaHorizontal").maximum  #: m, "not estimated"


def _sigmas(p: np.ndarray | None) -> dict[str, float]:
    """1-sigma horizontal, north and east (m) from the position covariance; the maximum if none."""
    if p is None or not np.all(np.isfinite(p)):
        return {"SigmaHorizontal": SIGMA_NONE, "SigmaNorth": SIGMA_NONE, "SigmaEast": SIGMA_NONE}
    return {"SigmaHorizontal": float(np.sqrt(np.trace(p))), "SigmaNorth": float(np.sqrt(p[0, 0])),
            "SigmaEast": float(np.sqrt(p[1, 1]))}


class NavPublisher:
    """Encodes navigation records into frames and sends them on ``bus`` (if given)."""

    def __init__(self, bus: can.BusABC | None = None) -> None:
        self.bus = bus
        self._e2e = dbc.E2EEncoder()

    def frames(self, r: NavRecord, revolutions: int, rejected: int, gaps: int) -> list[can.Message]:
        s = r.state
        q = QUALITY.get(r.quality, 0)
        roll, pitch, yaw = np.rad2deg(euler_from_attitude(s.c_nb))
        vals = {
            "HOST_NAV_LAT": {"Quality": q, "Latitude": np.rad2deg(s.lat), "SolutionTime": r.t % 65.536},
            "HOST_NAV_LON": {"Quality": q, "Longitude": np.rad2deg(s.lon), "Height": s.alt},
            "HOST_NAV_VEL": {"Quality": q, "VelNorth": s.velocity_n[0], "VelEast": s.velocity_n[1],
                             "VelDown": s.velocity_n[2]},
            "HOST_NAV_ATT": {"Quality": q, "Roll": roll, "Pitch": pitch, "Yaw": yaw % 360.0},
            "HOST_NAV_STATUS": {"Mode": q, "Revolutions": revolutions % 65536,
                                "Rejected": min(rejected, 65535), "Gaps": min(gaps, 65535)},
            "HOST_NAV_ACCURACY": {"Aiding": AIDING[r.aiding], **_sigmas(s.p_horizontal)},
        }
        out = []
        for name, v in vals.items():
            fid, data = self._e2e.encode(name, v)
            out.append(can.Message(arbitration_id=fid, data=data, is_extended_id=False, timestamp=r.t))
        return out

    def publish(self, r: NavRecord, revolutions: int, rejected: int, gaps: int) -> None:
        if self.bus is not None:
            for m in self.frames(r, revolutions, rejected, gaps):
                self.bus.send(m)
