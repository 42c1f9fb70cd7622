"""Increments, index pulses and status to CAN frames, through the DBC.

Holds :class:`FrameEncoder`. Rotation and velocity increments go out as running
totals wrapping at 2^40 LSB (the LSB is the DBC's scale): each total is the rounded
exact sum of all increments so far, so the host's differences never stray more than
one LSB from the true sum and a lost frame loses no increment. Every frame gets its
alive counter and CRC (AUTOSAR E2E profile 1, :mod:`dbc`).

Module time goes out in microseconds, wrapping at 2^32.
"""

from __future__ import annotations

import can
import numpy as np

import dbc
from rotmod.revolution_stream import Increment

AXES = ("X", "Y", "Z")
STATE = {"init": 0, "rotating": 1, "stalled": 2, "stopped": 3, "fault": 4, "preoperational": 5}


def module_time_us(t: float) -> int:
    """Module time (s) as the 32-bit microsecond counter carried in the frames."""
    return round(t * 1e6) & 0xFFFFFFFF


class FrameEncoder:
    """Builds the module's frames; keeps the running totals and the alive counters."""

    def __init__(self) -> None:
        self._e2e = dbc.E2EEncoder()
        self._msg = {m.name: m for m in dbc.database().messages}
        self._theta = np.zeros(3)  # exact running totals, rad and m/s
        self._vel = np.zeros(3)
        self._lsb_theta = self._msg["ROTMOD_ROT_X"].get_signal_by_name("DThetaTotal").scale
        self._lsb_vel = self._msg["ROTMOD_VEL_X"].get_signal_by_name("DVTotal").scale
        self._wrap = 1 << self._msg["ROTMOD_ROT_X"].get_signal_by_name("DThetaTotal").length
        angle = self._msg["ROTMOD_REV_STATE"].get_signal_by_name("AngleTotal")
        self._angle_lsb, self._angle_wrap = angle.scale, 1 << angle.length

    @property
    def angle_quantum(self) -> float:
        """The grid of the reported angles, rad (cut angles are made on it)."""
        return float(self._angle_lsb)

    @property
    def frames_sent(self) -> int:
        return self._e2e.frames

    def _frame(self, name: str, values: dict, t: float, scaling: bool = True) -> can.Message:
        frame_id, data = self._e2e.encode(name, values, scaling)
        return can.Message(arbitration_id=frame_id, data=data, is_extended_id=False, timestamp=t)

    def increment(self, inc: Increment, t_send: float) -> list[can.Message]:
        """The ten frames of one increment, stamped ``t_send`` (s, module time)."""
        self._theta += inc.dtheta_m
        self._vel += inc.dv_m
        seq = inc.seq & 0xFF
        out = []
        for i, a in enumerate(AXES):
            raw = int(np.round(self._theta[i] / self._lsb_theta)) % self._wrap
            out.append(self._frame(f"ROTMOD_ROT_{a}", {"RevSeq": seq, "DThetaTotal": raw}, t_send, False))
        for i, a in enumerate(AXES):
            raw = int(np.round(self._vel[i] / self._lsb_vel)) % self._wrap
            out.append(self._frame(f"ROTMOD_VEL_{a}", {"RevSeq": seq, "DVTotal": raw}, t_send, False))
        out.append(self._frame("ROTMOD_SUM_ROT", {"RevSeq": seq, "SumThetaX": inc.sum_dtheta_s[0],
                                                  "SumThetaY": inc.sum_dtheta_s[1]}, t_send))
        out.append(self._frame("ROTMOD_SUM_VEL", {"RevSeq": seq, "SumDvX": inc.sum_dv_s[0],
                                                  "SumDvY": inc.sum_dv_s[1]}, t_send))
        out.append(self._frame("ROTMOD_REV_TIME", {"RevSeq": seq, "EndTime": module_time_us(inc.t1),
                                                   "SampleCount": min(inc.n_samples, 1023),
                                                   "Turns": inc.turns}, t_send, False))
        angle_raw = int(np.round(inc.angle1 / self._angle_lsb)) % self._angle_wrap
        out.append(self._frame("ROTMOD_REV_STATE", {
            "RevSeq": seq, "AngleTotal": angle_raw, "Full": int(inc.full), "EndPulse": int(inc.end_pulse),
            "Saturated": int(inc.saturated), "Stopped": int(inc.stopped),
            "Reverse": int(inc.turn < 0 if inc.full else False), "Reorientation": 0, "AuxImu": 0},
            t_send, False))
        return out

    def pulse(self, t: float, direction: int, period: float | None, from_gyro: bool) -> can.Message:
        """The index-pulse frame for a pulse at ``t`` (s)."""
        p_max = self._msg["ROTMOD_INDEX_PULSE"].get_signal_by_name("Period").maximum
        valid = period is not None and period < p_max
        return self._frame("ROTMOD_INDEX_PULSE", {
            "Direction": int(direction < 0), "Source": int(from_gyro), "PeriodValid": int(valid),
            "PulseTime": module_time_us(t), "Period": period if valid else p_max}, t)

    def status(self, t: float, state: str, rate: float, errors: int, stalls: int) -> can.Message:
        """The 10 Hz status frame."""
        return self._frame("ROTMOD_STATUS", {
            "State": STATE[state], "RotationRate": rate, "Temperature": 25.0,
            "ErrorCount": errors % 256, "StallCount": stalls % 256, "TxOverflow": 0}, t)
