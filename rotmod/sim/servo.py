"""The two-position mechanism's servo as it really moves, for the simulator.

Holds :class:`Servo`: the schedule's commanded moves (:class:`rotmod.reorientation.Reorientation`)
with the timing a hobby servo has, each move starting late or early by a random delay
and taking a random fraction longer or shorter, and :meth:`Servo.sensor_turn`, the
main IMU's frame relative to the rotating frame that :func:`rotmod.sim.imu_sim.simulate_imu`
composes. Between moves the servo sits on its end stops: the positions are exact.

Units: s, rad.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from rotmod.reorientation import Reorientation

TIMING_SIGMA_S = 0.01  #: the move's start against the command, s (1 sigma)
DURATION_SIGMA = 0.03  #: the move's duration against the command, fraction (1 sigma)


class Servo:
    """The servo of ``schedule``, its per-move timing errors drawn from ``seed``."""

    def __init__(self, schedule: Reorientation, seed: int, moves: int = 100_000,
                 timing_sigma: float = TIMING_SIGMA_S, duration_sigma: float = DURATION_SIGMA) -> None:
        self.schedule = schedule
        rng = np.random.default_rng(seed)
        self._delay = rng.normal(0.0, timing_sigma, moves)
        self._duration = schedule.turn_s * (1.0 + rng.normal(0.0, duration_sigma, moves))

    def _move(self, step: NDArray, t: NDArray) -> tuple[NDArray, NDArray]:
        """Angle (rad, unwrapped) along the move that ends ``step``, and its progress 0-1."""
        k = np.maximum(step, 0)
        return self.schedule.move(k, t, self._delay[k], self._duration[k])

    def angle(self, t: ArrayLike) -> NDArray:
        """The servo's angle at ``t`` (rad about the rotating x axis)."""
        t = np.asarray(t, dtype=float)
        k = self.schedule.step(t)
        late, u_late = self._move(k - 1, t)  # a move that ran past its window into this step
        now, _ = self._move(k, t)
        return np.where((k > 0) & (u_late < 1.0), late, now)

    def sensor_turn(self, t: ArrayLike) -> Rotation:
        """``C_rp(t)``: the main IMU's frame relative to the rotating frame."""
        a = self.angle(t)
        return Rotation.from_rotvec(np.stack([a, 0.0 * a, 0.0 * a], axis=-1))
