"""Revolution closure: calibrating the axis gyro on the modulation turn.

Holds :class:`ClosureCalibrator`, the online estimate of the axis gyro's
scale-factor error and bias from revolution closure; the navigator
(:mod:`rotmod.nav.navigator`) is the one place that applies it.

Why closure matters (DESIGN §2): the axis gyro's scale-factor error multiplies the
whole modulation rate, 0.1 % of 4 rev/s being 1.4 deg/s of false rotation. Between
two index pulses the rotating part turns exactly ``turn`` (2 pi) relative to the
vehicle, so the axis component of a full revolution measures

    dtheta_z = (1 + s) (turn + r) + b T + noise

with ``r`` the vehicle's own rotation about the axis in that revolution and ``T``
its duration. ``r`` is known when the vehicle stands still (Earth rate) and
averages out on a wheel axle (pitch); on a moving vertical axis it does not, and
there only the scale factor can be separated, through changes of ``T``.

Units: rad, s. Frame: m mount (z = rotation axis).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray


@dataclass
class ClosureCalibrator:
    """Recursive least squares for the axis gyro's scale factor ``s`` and bias ``b``.

    The state ``x = (s, b)`` has a Gaussian prior (``sigma_scale``, ``sigma_bias``
    rad/s); each full revolution gives ``y = dtheta_z - turn - r = s (turn + r) + b T``.
    With ``cumulative=True`` (the default) the observation is the running total of
    these since the first revolution: the error a revolution inherits from the
    attitude estimated at its two index instants (sub-sample interpolation) then
    cancels between neighbours instead of adding up, so it stays bounded instead of
    biasing the estimate; ``sigma_revolution`` (rad) is the noise of one
    observation (the vehicle's unmodelled rotation about the axis belongs here).
    With ``estimate_bias=False`` only ``s`` is estimated. With a constant rotation
    rate ``s`` and ``b`` are not separable, but their sum at that rate is, which is
    what the correction needs.
    """

    sigma_scale: float = 1e-3
    sigma_bias: float = np.deg2rad(1.0)
    sigma_revolution: float = 1e-3
    estimate_bias: bool = True
    cumulative: bool = True
    x: NDArray = field(default_factory=lambda: np.zeros(2))
    _totals: NDArray = field(default_factory=lambda: np.zeros(3), repr=False)  # y, h1, h2
    P: NDArray = field(init=False)

    def __post_init__(self) -> None:
        self.P = np.diag([self.sigma_scale**2, self.sigma_bias**2 if self.estimate_bias else 0.0])

    @property
    def scale(self) -> float:
        return float(self.x[0])

    @property
    def bias(self) -> float:
        return float(self.x[1])

    def restart(self, sigma_bias: float) -> None:
        """Go on after the axis gyro's error may have moved (by ``sigma_bias`` rad/s, 1 sigma):
        the estimate is kept, its bias uncertainty grown, and the running totals start again
        (they assume one constant error)."""
        self.P = self.P + np.diag([0.0, sigma_bias**2 if self.estimate_bias else 0.0])
        self._totals = np.zeros(3)

    def correct(self, dtheta_z: float, duration: float) -> float:
        """The axis component with the current estimate removed: ``(dtheta_z - b T) / (1 + s)``."""
        return (dtheta_z - self.x[1] * duration) / (1.0 + self.x[0])

    def update(self, dtheta_z: float, turn: float, duration: float, vehicle_rotation: float = 0.0) -> None:
        """Add one full revolution: measured axis component, exact turn, duration, known ``r``."""
        h = np.array([turn + vehicle_rotation, duration])
        y = dtheta_z - turn - vehicle_rotation
        if self.cumulative:
            self._totals += np.array([y, h[0], h[1]])
            y, h = self._totals[0], self._totals[1:].copy()
        ph = self.P @ h
        k = ph / (h @ ph + self.sigma_revolution**2)
        self.x = self.x + k * (y - h @ self.x)
        self.P = self.P - np.outer(k, ph)
