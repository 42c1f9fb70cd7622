"""The two-position mechanism: when the main IMU is turned, and where each sensor then points.

Holds :data:`SEQUENCES`, :class:`Reorientation` (the schedule the module commands and
everyone else reads: dwell, turn time, position sequence), and the axis maps of the
positions (:func:`position_rotation`, :func:`along_axis`). The simulator's servo
(:mod:`rotmod.sim.servo`), the module's processing (:mod:`rotmod.revolution.reoriented`)
and the host (through the frames' ``Position`` signal) share it, so it lives here.

Geometry (docs/design.md, The physics): the mechanism turns the main IMU about the rotating frame's x
axis, which lies in the rotation plane. At servo angle ``a`` the sensor frame is
``C_rp = Rx(a)`` from the rotating frame: at 0 deg sensor z is the rotation axis, at
90 deg sensor y is, at 180 deg sensor z again but pointing the other way, at 270 deg
sensor y the other way. Sensor x always lies in the rotation plane (always modulated).

Sequences: ``two`` alternates 0 and 90 deg (the paper's two-position mechanism);
``four`` steps through 0, 90, 180, 270 deg (a servo that keeps turning one way), so each
along-axis sensor also changes sign. The sign change matters for the gyros: while
sensor y lies across the axis, its cross-axis misalignment ``m_yz`` couples the
modulation rate ``W`` into it, a constant ``m_yz W`` its revolution sums take for bias
(0.05 deg of misalignment at 0.5 rev/s is 0.16 deg/s, above the MTi-1's bias); with the
rotation axis along +z and then -z that coupling changes sign and averages out of the
estimate, with the two-position sequence it does not.

Timeline: the main IMU holds position ``k`` from ``start + k (dwell + turn)`` for
``dwell`` s, then turns for ``turn`` s. Units: s, rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

SEQUENCES = {"two": (0, 1), "four": (0, 1, 2, 3)}  #: servo angles, in quarter turns, per step
QUARTER = np.pi / 2


@dataclass(frozen=True)
class Reorientation:
    """The main IMU's reorientation schedule.

    ``dwell_s`` (s) in each position, ``turn_s`` (s) the servo's transit, ``sequence``
    one of :data:`SEQUENCES`, ``start_s`` (s, module time) when position 0 begins;
    ``startup_s`` (s) the dwell of the first pass through the sequence (0: none), short, so
    that every sensor has lain across the axis (both ways, with ``four``) before the
    vehicle moves: until then the sensor along the axis keeps its bias;
    ``guard_s`` (s) either side of a transit where the main IMU is not trusted (servo
    settling, timing); ``use_aux``: the auxiliary IMU stands in over the transit
    (otherwise the main IMU's samples are mapped through the commanded servo angle).
    """

    dwell_s: float = 20.0
    turn_s: float = 0.5
    sequence: str = "four"
    start_s: float = 0.0
    guard_s: float = 0.05
    use_aux: bool = True
    startup_s: float = 2.0

    def __post_init__(self) -> None:
        if self.sequence not in SEQUENCES:
            raise ValueError(f"reorientation sequence must be one of {sorted(SEQUENCES)}, "
                             f"not {self.sequence!r}")
        if not (self.dwell_s > 0.0 and self.turn_s > 0.0 and np.isfinite(self.dwell_s)
                and self.startup_s >= 0.0):
            raise ValueError(f"reorientation needs a dwell and a turn time above 0 s, not "
                             f"{self.dwell_s:g} and {self.turn_s:g}")

    @property
    def period(self) -> float:
        """Seconds from one position's start to the next one's (after the start-up pass)."""
        return self.dwell_s + self.turn_s

    @property
    def _startup_steps(self) -> int:
        return len(SEQUENCES[self.sequence]) if self.startup_s > 0.0 else 0

    def step_start(self, step: ArrayLike) -> NDArray:
        """When position step ``step`` begins (s)."""
        k = np.asarray(step)
        n0 = self._startup_steps
        return (self.start_s + np.minimum(k, n0) * (self.startup_s + self.turn_s)
                + np.maximum(k - n0, 0) * self.period)

    def step(self, t: ArrayLike) -> NDArray:
        """The index of the position held (or being left) at ``t``: 0 before the start."""
        tau = np.asarray(t, dtype=float) - self.start_s
        n0 = self._startup_steps
        first = n0 * (self.startup_s + self.turn_s)
        k = np.where(tau < first, np.floor(tau / (self.startup_s + self.turn_s)),
                     n0 + np.floor((tau - first) / self.period))
        return np.maximum(k, 0).astype(int)

    def position(self, t: ArrayLike) -> NDArray:
        """The sequence entry (quarter turns, 0-3) of the position held or being left at ``t``."""
        seq = np.array(SEQUENCES[self.sequence])
        return seq[self.step(t) % len(seq)]

    def turn_window(self, step: ArrayLike) -> tuple[NDArray, NDArray]:
        """Start and end (s) of the transit that ends position step ``step``."""
        s = self.step_start(np.asarray(step) + 1) - self.turn_s
        return s, s + self.turn_s

    def in_transit(self, t0: ArrayLike, t1: ArrayLike, guard: bool = True) -> NDArray:
        """True where ``[t0, t1]`` overlaps a transit (widened by the guard, if asked)."""
        t0, t1 = np.asarray(t0, dtype=float), np.asarray(t1, dtype=float)
        g = self.guard_s if guard else 0.0
        out = np.zeros(np.broadcast(t0, t1).shape, dtype=bool)
        # the transits that can meet an interval: those of the steps at its ends and between
        first, last = np.broadcast_arrays(self.step(t0 - self.turn_s - g), self.step(t1 + g))
        for offset in range(int(np.max(last - first, initial=0)) + 1):
            k = first + offset
            a, b = self.turn_window(k)
            out |= (k <= last) & (t1 > a - g) & (t0 < b + g)
        return out

    def move(self, step: ArrayLike, t: ArrayLike, delay: ArrayLike = 0.0, duration: ArrayLike | None = None
             ) -> tuple[NDArray, NDArray]:
        """The servo angle (rad about the rotating x axis, unwrapped for ``four``: 0 -> 90 ->
        180 -> 270 -> 360) along the raised-cosine move that ends position step ``step``, at
        ``t``, the move starting ``delay`` s after its window and taking ``duration`` s (the
        turn time by default); and its progress, 0 to 1."""
        k = np.maximum(np.asarray(step), 0)
        seq = np.array(SEQUENCES[self.sequence])
        here, nxt = seq[k % len(seq)], seq[(k + 1) % len(seq)]
        delta = np.ones_like(here) if self.sequence == "four" else nxt - here
        a, _ = self.turn_window(k)
        length = self.turn_s if duration is None else duration
        u = np.clip((np.asarray(t, dtype=float) - a - delay) / length, 0.0, 1.0)
        return QUARTER * (here + delta * 0.5 * (1.0 - np.cos(np.pi * u))), u

    def commanded_angle(self, t: ArrayLike) -> NDArray:
        """The servo angle the module commands at ``t`` (rad, about the rotating x axis): the
        position's, and within a transit the move to the next (:meth:`move`)."""
        return self.move(self.step(t), t)[0]


def position_rotation(quarter_turns: int) -> Rotation:
    """``C_rp`` of a position: sensor frame to rotating frame, ``Rx(quarter_turns * 90 deg)``."""
    return Rotation.from_rotvec([QUARTER * quarter_turns, 0.0, 0.0])


def position_matrix(quarter_turns: int) -> NDArray:
    """:func:`position_rotation` as an exact signed permutation matrix (no rounding residue;
    read-only, shared: the module asks for it at every sample)."""
    return _POSITION_MATRICES[int(quarter_turns) % 4]


_POSITION_MATRICES = [np.rint(position_rotation(q).as_matrix()) for q in range(4)]
for _m in _POSITION_MATRICES:
    _m.flags.writeable = False


def along_axis(quarter_turns: int) -> tuple[int, float]:
    """The sensor axis (0 x, 1 y, 2 z) along the rotation axis in a position, and its sign."""
    col = position_matrix(quarter_turns)[2]  # the rotating z axis in sensor axes
    j = int(np.argmax(np.abs(col)))
    return j, float(col[j])
