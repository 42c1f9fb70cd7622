"""Increments, index pulses and status to CAN frames, through the DBC.

Holds :class:`FrameEncoder`: the increment frames through :class:`dbc.increment_codec.IncrementCodec`
(running totals, so a lost frame loses no increment), a sector's three frames, the
index-pulse and status frames, every frame with its alive counter and CRC (AUTOSAR E2E profile 1,
:mod:`dbc`), and given a key the authenticator of an increment's or a sector's frames
(:mod:`dbc.secoc`). Module states are named in :data:`STATE`, the DBC's value table of
``ROTMOD_STATUS.State``.
"""

from __future__ import annotations

import can
import numpy as np

import dbc
from dbc.increment_codec import KEY_MODULO, IncrementCodec, module_time_us
from dbc.secoc import Authenticator, Freshness
from rotmod.revolution.sectors import vehicle_rotation
from rotmod.types import Increment


def _state_codes() -> dict[str, int]:
    sig = dbc.database().get_message_by_name("ROTMOD_STATUS").get_signal_by_name("State")
    return {str(name).lower(): int(code) for code, name in sig.choices.items()}


STATE = _state_codes()  #: module state name -> code, from the DBC


def _range(name: str, signal: str) -> tuple[float, float]:
    """The range shared by the value signals of a sector frame (the DBC's, of ``signal``)."""
    sig = dbc.database().get_message_by_name(name).get_signal_by_name(signal)
    return float(sig.minimum), float(sig.maximum)


class FrameEncoder:
    """Builds the module's frames; keeps the running totals and the alive counters."""

    def __init__(self, boot: int = 0, node: int | None = None, key: bytes | None = None,
                 key_boot: int = 0) -> None:
        self.boot = boot  #: the module's boot count: the increment frames carry it (modulo 8)
        #: the authenticator under the module's key (None: no key, no authenticator frames)
        self.auth = None if key is None else Authenticator(key)
        self.key_boot = key_boot  #: boots since the key was provisioned: the freshness value's high part
        self._e2e = dbc.E2EEncoder(node)  #: node-id: the identifiers its frames go under
        self.codec = IncrementCodec()
        self._theta = np.zeros(3)  # exact running totals, rad and m/s
        self._vel = np.zeros(3)
        self._sector_range = {"ROTMOD_SECTOR_ROT": _range("ROTMOD_SECTOR_ROT", "DThetaX"),
                              "ROTMOD_SECTOR_VEL": _range("ROTMOD_SECTOR_VEL", "DvX")}
        self._period_max = dbc.database().get_message_by_name("ROTMOD_INDEX_PULSE") \
            .get_signal_by_name("Period").maximum

    @property
    def angle_quantum(self) -> float:
        """The grid of the reported angles, rad (cut angles are made on it)."""
        return self.codec.angle_lsb

    def _frame(self, name: str, values: dict, t: float, scaling: bool = True) -> can.Message:
        frame_id, data = self._e2e.encode(name, values, scaling)
        return can.Message(arbitration_id=frame_id, data=data, is_extended_id=False, timestamp=t)

    def increment(self, inc: Increment, t_send: float) -> list[can.Message]:
        """The ten frames of one increment, stamped ``t_send`` (s, module time)."""
        self._theta += inc.dtheta_m
        self._vel += inc.dv_m
        return [self._frame(name, values, t_send, scaled)
                for name, values, scaled in self.codec.encode(inc, self._theta, self._vel, self.boot)]

    def sector(self, piece: Increment, sectors: int, start: float, t_send: float) -> list[can.Message]:
        """The three frames of sector ``piece.sector`` (0 first) of the increment under way (sequence
        number ``piece.seq``), which began at ``start`` (s, module time) with ``sectors`` per revolution
        in force. A value beyond its frame's range is clipped, and the frames say so."""
        rot = vehicle_rotation(piece.dtheta_m, piece.turn)
        values = {"ROTMOD_SECTOR_ROT": dict(zip(("DThetaX", "DThetaY", "DThetaZ"), rot.tolist())),
                  "ROTMOD_SECTOR_VEL": dict(zip(("DvX", "DvY", "DvZ"), np.asarray(piece.dv_m).tolist()))}
        clipped = any(not self._sector_range[name][0] <= v <= self._sector_range[name][1]
                      for name, vals in values.items() for v in vals.values())
        values["ROTMOD_SECTOR_TIME"] = {"RevSeq": piece.seq % KEY_MODULO, "Sectors": sectors,
                                        "EndOffset": round((piece.t1 - start) * 1e6), "Clipped": int(clipped)}
        return [self._frame(name, {"Sector": piece.sector, **v}, t_send) for name, v in values.items()]

    def authenticate(self, frames: list[can.Message], seq: int, part: int, t_send: float) -> can.Message:
        """The ``ROTMOD_AUTH`` frame of ``frames`` (an increment's as sent, ``part``
        :data:`dbc.secoc.INCREMENT_PART`, or sector ``part``'s), of increment ``seq``."""
        fv = Freshness(self.key_boot, seq, part)
        covered = ((m.arbitration_id, bytes(m.data)) for m in frames)
        mac = self.auth.mac(self._e2e.frame_id("ROTMOD_AUTH"), fv, covered)
        return self._frame("ROTMOD_AUTH", {"Part": part, "RevSeq": seq % KEY_MODULO,
                                           "FreshnessBoot": self.key_boot, "Mac": mac}, t_send, False)

    def pulse(self, t: float, direction: int, period: float | None, from_gyro: bool) -> can.Message:
        """The index-pulse frame for a pulse at ``t`` (s)."""
        valid = period is not None and period < self._period_max
        return self._frame("ROTMOD_INDEX_PULSE", {
            "Direction": int(direction < 0), "Source": int(from_gyro), "PeriodValid": int(valid),
            "PulseTime": module_time_us(t), "Period": period if valid else self._period_max}, t)

    def status(self, t: float, state: str, rate: float, errors: int, stalls: int) -> can.Message:
        """The status frame; ``rate`` in rad/s."""
        return self._frame("ROTMOD_STATUS", {
            "State": STATE[state], "RotationRate": rate, "Temperature": 25.0,
            "ErrorCount": errors % 256, "StallCount": stalls % 256, "TxOverflow": 0}, t)
