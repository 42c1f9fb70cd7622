"""Sector increments: a revolution cut into ``N`` pieces that compose exactly to it.

Holds :class:`Sectors` (the pieces of one increment, array form), :func:`compose_sectors` (their
exact composition, which is the increment's own), :func:`vehicle_rotation` (a piece's rotation
with its modulation turn taken off) and :class:`SectorClock` (where the next sector boundary of a
revolution falls, the one rule the firmware's stream follows).

A revolution that starts at an index pulse at angle ``phi_0`` is cut where the modulation angle
reaches ``phi_0 + k 2 pi / N`` (k = 1 .. N-1): the angle is estimated, from the axis gyro
integrated since the pulse and normalised by the last revolution (``gyro``: a wheel, whose axle
gyro sees the wheel's spin and only the vehicle's pitch), or from the time since the pulse over
the last revolution's period (``motor``: a powered platform, whose motor holds its rate; its
axis gyro also sees the vehicle's yaw, which would otherwise be taken for modulation). Each piece
is demodulated with the angles at its ends (:mod:`rotmod.revolution.demodulation`): the per-sample
angles telescope away, so the pieces compose exactly to the revolution whatever the estimates'
errors, which only decide how the revolution's motion is shared out among its pieces. Within a
piece the sensor-frame errors are not cancelled: a constant one leaves the integral of a partial
turn (:func:`rotmod.nav.ekf.sensor_to_mount`), which the navigation takes off as it does for a
partial increment.

Units: s, rad, m/s. Frame: the mount frame at the start of each piece (z = the rotation axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from rotmod.frames import cumulative_product
from rotmod.mount import Mount
from rotmod.types import TWO_PI
from rotmod.vocabulary import MAX_SECTORS

SECTOR_ANGLES = ("gyro", "motor")  #: how the angle of a sector boundary is found


@dataclass
class Sectors:
    """The pieces of one increment, in order; the last one ends at the increment's end.

    ``t0``/``t1`` (m,) their ends (s, the increment's clock); ``turn`` (m,) the modulation angle
    each travelled (rad) and ``angle1`` the angle at its end; ``dtheta_m`` (m, 3) the demodulated
    rotation, z holding the turn as an increment's does; ``dv_m`` (m, 3) the velocity increment.
    """

    t0: NDArray
    t1: NDArray
    turn: NDArray
    angle1: NDArray
    dtheta_m: NDArray
    dv_m: NDArray

    def __len__(self) -> int:
        return len(self.t1)

    @classmethod
    def from_pieces(cls, pieces: list) -> Sectors:
        """Stack :class:`~rotmod.types.Increment` pieces (what the stream demodulates)."""
        return cls(np.array([p.t0 for p in pieces]), np.array([p.t1 for p in pieces]),
                   np.array([p.turn for p in pieces]), np.array([p.angle1 for p in pieces]),
                   np.array([p.dtheta_m for p in pieces]), np.array([p.dv_m for p in pieces]))


def mount_sector_angle(mount: Mount) -> str:
    """How a module on ``mount`` finds its sector boundaries: a motor-turned platform from its
    motor's period (its axis gyro sees the vehicle's yaw as well), a wheel from its axle gyro."""
    return "motor" if mount.rotating and not mount.is_wheel else "gyro"


def vehicle_rotation(dtheta_m: NDArray, turn: NDArray) -> NDArray:
    """The mount's own rotation over each piece (rad): ``dtheta_m`` with its turn off z."""
    out = np.array(dtheta_m, dtype=float)
    out[..., 2] -= turn
    return out


def compose_sectors(s: Sectors) -> tuple[NDArray, NDArray]:
    """``(dtheta_m, dv_m)`` of the increment the pieces make, z holding the whole turn.

    ``R = R_0 R_1 ... R_m-1`` of the pieces' own rotations and ``dv = sum_k R_<k dv_k``: the
    frame of each piece is the mount frame at its start.
    """
    prefix = cumulative_product(Rotation.from_rotvec(vehicle_rotation(s.dtheta_m, s.turn)))
    before = Rotation.concatenate([Rotation.identity(), prefix])[:-1]
    dtheta = prefix[-1].as_rotvec()
    dtheta[2] += float(np.sum(s.turn))
    return dtheta, before.apply(s.dv_m).sum(axis=0)


@dataclass
class SectorClock:
    """Where the sector boundaries of the revolution under way fall.

    ``sectors`` per revolution (1: none), ``angle`` one of :data:`SECTOR_ANGLES`. :meth:`start`
    opens a revolution at a cut; :meth:`due` gives the next boundary ``(t, angle)`` once the
    data show it, or None.
    """

    sectors: int = 1
    angle: str = "gyro"
    period: float | None = None  #: s, the last full revolution (the ``motor`` rule's clock)
    direction: int = 1  #: the sense of the last full revolution
    _t0: float = 0.0
    _phi0: float = 0.0
    _k: int = 1  # the next boundary's number
    _n: int = 1  # sectors of the revolution under way
    _open: bool = False  # the revolution began at an index pulse: it is cut

    def __post_init__(self) -> None:
        if self.angle not in SECTOR_ANGLES:
            raise ValueError(f"sector angle must be one of {SECTOR_ANGLES}, not {self.angle!r}")
        if not 1 <= self.sectors <= MAX_SECTORS:
            raise ValueError(f"sectors per revolution must be 1 to {MAX_SECTORS}, not {self.sectors}")

    @property
    def in_force(self) -> int:
        """The sectors per revolution of the revolution under way."""
        return self._n

    def start(self, t: float, angle: float, at_pulse: bool) -> None:
        """A revolution opens at the cut ``(t, angle)``; the sector count in force is taken now."""
        self._t0, self._phi0, self._k, self._n = t, angle, 1, self.sectors
        self._open = at_pulse and self._n > 1 and (self.angle == "gyro" or self.period is not None)

    def ended(self, t: float, turn: float, full: bool) -> None:
        """The revolution under way ended at ``t`` having turned ``turn`` (rad): its period and
        sense are the next one's (a partial one leaves no period)."""
        if full:
            self.period, self.direction = t - self._t0, 1 if turn > 0 else -1
        else:
            self.period = None

    def due(self, after: float, horizon: float, min_gap: float, angle_at) -> tuple[float, float] | None:
        """The next boundary, at least ``min_gap`` after ``after`` (s, the last boundary) and no
        later than ``horizon`` (s, what the data decide), or None. ``angle_at(t0, t1)`` returns
        the boundaries' instants and the gyro-estimated angle turned since ``t0`` at each."""
        if not self._open:
            return None
        while self._k < self._n:
            turned = self.direction * self._k * TWO_PI / self._n
            if self.angle == "motor":
                assert self.period is not None
                t = self._t0 + self._k / self._n * self.period
            else:
                t = _crossing(*angle_at(self._t0, horizon), turned)
                if t is None:
                    return None
            if t > horizon:
                return None
            self._k += 1
            if t - after >= min_gap:
                return t, self._phi0 + turned
        return None


def _crossing(t: NDArray, turned: NDArray, target: float) -> float | None:
    """The first instant at which ``turned`` (rad at instants ``t``) reaches ``target``, linearly
    interpolated; None before it does."""
    s = np.sign(target)
    past = np.nonzero(s * turned >= s * target)[0]
    if not len(past):
        return None
    i = int(past[0])
    if i == 0:
        return float(t[0])
    f = (target - turned[i - 1]) / (turned[i] - turned[i - 1])
    return float(t[i - 1] + f * (t[i] - t[i - 1]))
