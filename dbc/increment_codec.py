"""The increment frames, both directions: running totals out, differences back in.

Holds :class:`IncrementCodec`, which the module's encoder and the host's assembler
both use, so the layout, the wrap and the signed difference cannot drift apart. The
ten frames of an increment share a sequence number (``RevSeq``, its low 8 bits; ROT_X
carries bits 8-11): the running totals
of the demodulated rotation and velocity (``ROTMOD_ROT_X/Y/Z``, ``ROTMOD_VEL_X/Y/Z``,
wrapping at 2^40 LSB, the LSB the DBC's scale), the sensor-frame sums of the
perpendicular axes (``ROTMOD_SUM_ROT/VEL``, optional), the end time and turns
(``ROTMOD_REV_TIME``) and the angle total (34 bits: 65536 turns) with the flags and the
module's boot count (``ROTMOD_REV_STATE``).
Each total is the rounded exact sum of all increments so far, so the host's
differences never stray more than one LSB from the true sum and a lost frame loses
no increment. Scales, lengths and names come from the DBC.

Units: rad, m/s, s (module time in microseconds on the wire, wrapping at 2^32).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dbc import database
from rotmod.types import Increment

AXES = ("X", "Y", "Z")
TOTAL_FRAMES = tuple([f"ROTMOD_ROT_{a}" for a in AXES] + [f"ROTMOD_VEL_{a}" for a in AXES])
ESSENTIAL = (*TOTAL_FRAMES, "ROTMOD_REV_TIME", "ROTMOD_REV_STATE")  #: make an increment complete
OPTIONAL = ("ROTMOD_SUM_ROT", "ROTMOD_SUM_VEL")  #: the sensor-frame sums
FLAGS = ("Full", "EndPulse", "Saturated", "Stopped", "Reverse", "Reorientation", "AuxImu")
KEY_MODULO = 256  #: the shared ``RevSeq`` that groups one increment's frames
SEQ_MODULO = 4096  #: the whole sequence number (``RevSeqHigh`` above ``RevSeq``)
TIME_MODULO = 1 << 32
BOOT_MODULO = 8


def module_time_us(t: float) -> int:
    """Module time (s) as the 32-bit microsecond counter carried in the frames."""
    return round(t * 1e6) % TIME_MODULO


@dataclass(frozen=True)
class Totals:
    """What an increment's frames carry: raw, wrapped counts, and the flags."""

    seq: int  #: 12-bit sequence number
    totals: tuple[int, ...]  #: rotation x, y, z then velocity x, y, z, LSB counts
    angle: int  #: angle total, LSB counts (34 bits)
    time_us: int  #: end time, 32-bit microseconds
    flags: dict[str, int]
    sums: NDArray | None = None  #: sensor-frame sums (rot x, y in rad; vel x, y in m/s) when received
    boot: int = 0  #: the module's boot count, modulo 8
    position: int = 0  #: the main IMU's position (quarter turns) at the end


def _total_signal(frame: str) -> str:
    return "DThetaTotal" if frame.startswith("ROTMOD_ROT") else "DVTotal"


def signed_difference(delta: int, modulo: int) -> int:
    """``delta`` wrapped into ``[-modulo/2, modulo/2)``."""
    delta %= modulo
    return delta - modulo if delta >= modulo // 2 else delta


class IncrementCodec:
    """Encodes increments as frames of running totals and differences received totals."""

    def __init__(self) -> None:
        db = database()
        self._msg = {m.name: m for m in db.messages}
        rot = self._msg["ROTMOD_ROT_X"].get_signal_by_name("DThetaTotal")
        vel = self._msg["ROTMOD_VEL_X"].get_signal_by_name("DVTotal")
        ang = self._msg["ROTMOD_REV_STATE"].get_signal_by_name("AngleTotal")
        self.lsb = np.array([rot.scale] * 3 + [vel.scale] * 3)  #: rad then m/s per count
        self.total_modulo = 1 << rot.length
        high = self._msg["ROTMOD_REV_STATE"].get_signal_by_name("AngleTotalHigh")
        self.angle_lsb = float(ang.scale)  #: rad per count: the grid of the reported angles
        self._angle_low_bits = ang.length
        self.angle_modulo = 1 << (ang.length + high.length)
        self._count_max = self._msg["ROTMOD_REV_TIME"].get_signal_by_name("SampleCount").maximum
        self._sum_theta = self._msg["ROTMOD_SUM_ROT"].get_signal_by_name("SumThetaX")
        self._sum_dv = self._msg["ROTMOD_SUM_VEL"].get_signal_by_name("SumDvX")

    # -- the module's side -------------------------------------------------------
    def encode(self, inc: Increment, rotation_total: NDArray, velocity_total: NDArray, boot: int = 0
               ) -> list[tuple[str, dict, bool]]:
        """``(message name, values, scaled)`` of the ten frames of ``inc``.

        ``rotation_total`` and ``velocity_total`` are the exact running sums including
        ``inc`` (rad, m/s); the counts are their rounded values, wrapped. ``boot`` is the
        module's boot count.
        """
        whole = inc.seq % SEQ_MODULO
        seq = whole % KEY_MODULO
        raw = np.round(np.concatenate([rotation_total, velocity_total]) / self.lsb).astype(np.int64)
        out = [(name, {"RevSeq": seq, _total_signal(name): int(raw[i]) % self.total_modulo}, False)
               for i, name in enumerate(TOTAL_FRAMES)]
        out[0][1]["RevSeqHigh"] = whole // KEY_MODULO
        out[1][1]["Position"] = inc.position
        out.append(("ROTMOD_SUM_ROT", {"RevSeq": seq, "SumThetaX": inc.sum_dtheta_s[0],
                                       "SumThetaY": inc.sum_dtheta_s[1]}, True))
        out.append(("ROTMOD_SUM_VEL", {"RevSeq": seq, "SumDvX": inc.sum_dv_s[0], "SumDvY": inc.sum_dv_s[1]},
                    True))
        out.append(("ROTMOD_REV_TIME", {"RevSeq": seq, "EndTime": module_time_us(inc.t1),
                                        "SampleCount": min(inc.n_samples, int(self._count_max)),
                                        "Turns": inc.turns}, False))
        angle = int(np.round(inc.angle1 / self.angle_lsb)) % self.angle_modulo
        flags = {"Full": inc.full, "EndPulse": inc.end_pulse, "Saturated": inc.saturated,
                 "Stopped": inc.stopped, "Reverse": inc.full and inc.turn < 0,
                 "Reorientation": inc.reoriented, "AuxImu": inc.aux}
        low = (1 << self._angle_low_bits) - 1
        out.append(("ROTMOD_REV_STATE", {"RevSeq": seq, "AngleTotal": angle & low,
                                         "AngleTotalHigh": angle >> self._angle_low_bits,
                                         "BootCount": boot % BOOT_MODULO,
                                         **{k: int(bool(v)) for k, v in flags.items()}}, False))
        return out

    # -- the host's side ---------------------------------------------------------
    def read(self, raw: dict[str, dict[str, int]]) -> Totals:
        """The totals of one complete increment from its frames' raw signal values.

        ``raw`` maps message names (at least :data:`ESSENTIAL`) to their raw signals.
        """
        seq = raw["ROTMOD_ROT_X"].get("RevSeqHigh", 0) * KEY_MODULO + raw["ROTMOD_ROT_X"]["RevSeq"]
        totals = tuple(raw[n][_total_signal(n)] for n in TOTAL_FRAMES)
        st = raw["ROTMOD_REV_STATE"]
        sums = None
        if all(n in raw for n in OPTIONAL):
            sr, sv = raw["ROTMOD_SUM_ROT"], raw["ROTMOD_SUM_VEL"]
            th, dv = self._sum_theta, self._sum_dv
            sums = np.array([sr["SumThetaX"] * th.scale + th.offset, sr["SumThetaY"] * th.scale + th.offset,
                             sv["SumDvX"] * dv.scale + dv.offset, sv["SumDvY"] * dv.scale + dv.offset])
        angle = (st.get("AngleTotalHigh", 0) << self._angle_low_bits) | st["AngleTotal"]
        return Totals(seq, totals, angle, raw["ROTMOD_REV_TIME"]["EndTime"], {k: st[k] for k in FLAGS},
                      sums, st.get("BootCount", 0), raw["ROTMOD_ROT_Y"].get("Position", 0))

    def difference(self, new: Totals, old: Totals) -> tuple[NDArray, NDArray, float, float, int]:
        """``(dtheta_m, dv_m, turn, duration, increments)`` from ``old`` to ``new``.

        Rotation (rad) and velocity (m/s) as the signed differences of the totals; the
        turn (rad) likewise; the duration (s) from the wrapped microsecond counter; the
        number of increments spanned from the sequence numbers (more than 1: some were lost).
        """
        d = np.array([signed_difference(a - b, self.total_modulo) for a, b in zip(new.totals, old.totals)])
        d = d * self.lsb
        turn = signed_difference(new.angle - old.angle, self.angle_modulo) * self.angle_lsb
        duration = ((new.time_us - old.time_us) % TIME_MODULO) * 1e-6
        return d[:3], d[3:], turn, duration, (new.seq - old.seq) % SEQ_MODULO
