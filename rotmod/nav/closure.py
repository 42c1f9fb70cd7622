"""Revolution closure: calibrating the axis gyro on the modulation turn.

Holds :class:`ClosureCalibrator`, the online estimate of the axis gyro's
scale-factor error and bias from revolution closure; the navigator
(:mod:`rotmod.nav.navigator`) is the one place that applies it.

Why closure matters (docs/design.md, The physics): the axis gyro's scale-factor error multiplies the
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

from rotmod.frames import rotation_z


@dataclass
class ClosureCalibrator:
    """Recursive least squares for the axis gyro's scale factor ``s`` and bias ``b``.

    The state ``x = (s, b)`` has a Gaussian prior (``sigma_scale``, ``sigma_bias``
    rad/s); each full revolution gives ``y = dtheta_z - turn - r = s (turn + r) + b T``.
    With ``cumulative=True`` (the default) the observation is the running total of
    these since the first revolution: the error a revolution inherits from the
    attitude estimated at its two index instants (sub-sample interpolation), and the
    vehicle's own rotation about the axis that ``r`` leaves out (a body's roll in a
    corner), then cancel between neighbours instead of adding up, so they stay bounded
    instead of biasing the estimate; ``sigma_revolution`` (rad) is the noise of one
    observation. With ``estimate_bias=False`` only ``s`` is estimated. With a constant
    rotation rate ``s`` and ``b`` are not separable, but their sum at that rate is, which
    is what the correction needs.

    ``slots`` (a reoriented module: one per position of the main IMU, another sensor along
    the axis in each) gives each slot its own ``(s, b)``, all observed through the one
    running total, so the cancellation between neighbours holds across the changes of
    position; ``slot`` picks the one an increment belongs to.
    """

    sigma_scale: float = 1e-3
    sigma_bias: float = np.deg2rad(1.0)
    sigma_revolution: float = 1e-3
    estimate_bias: bool = True
    cumulative: bool = True
    slots: int = 1
    x: NDArray = field(init=False)
    _totals: NDArray = field(init=False, repr=False)  # y, then h per slot (turn, T)
    P: NDArray = field(init=False)

    def __post_init__(self) -> None:
        n = 2 * self.slots
        self.x = np.zeros(n)
        self._totals = np.zeros(1 + n)
        prior = [self.sigma_scale**2, self.sigma_bias**2 if self.estimate_bias else 0.0]
        self.P = np.diag(prior * self.slots)

    @property
    def scale(self) -> float:
        return float(self.x[0])

    @property
    def bias(self) -> float:
        return float(self.x[1])

    def of(self, slot: int) -> tuple[float, float]:
        """``(s, b)`` of ``slot``."""
        return float(self.x[2 * slot]), float(self.x[2 * slot + 1])

    def correct(self, dtheta_z: float, duration: float, slot: int = 0) -> float:
        """The axis component with the current estimate removed: ``(dtheta_z - b T) / (1 + s)``."""
        s, b = self.of(slot)
        return (dtheta_z - b * duration) / (1.0 + s)

    def update(self, dtheta_z: float, turn: float, duration: float, vehicle_rotation: float = 0.0,
               slot: int = 0) -> None:
        """Add one full revolution: measured axis component, exact turn, duration, known ``r``."""
        y = dtheta_z - turn - vehicle_rotation
        if self.cumulative:  # element by element: a revolution's few numbers, at every revolution
            tot = self._totals
            tot[0] += y
            tot[1 + 2 * slot] += turn + vehicle_rotation
            tot[2 + 2 * slot] += duration
            y, h = float(tot[0]), tot[1:]
        else:
            h = np.zeros(2 * self.slots)
            h[2 * slot:2 * slot + 2] = turn + vehicle_rotation, duration
        ph = self.P @ h
        k = ph / (h @ ph + self.sigma_revolution**2)
        self.x = self.x + k * (y - h @ self.x)
        self.P = self.P - k[:, None] * ph


def within_turn_corrected(dv_m: NDArray, axis_error: float) -> NDArray:
    """An increment's velocity change (m/s, mount frame) with the axis gyro's error taken off the
    angles it was composed through: the module turns each sample's specific force by its own
    integrated angle, which the axis gyro's scale factor and bias put ``axis_error`` (rad, the
    raw axis component less closure's corrected one) ahead by the increment's end and, at a
    uniform turn, half that on average; so the change comes out turned by ``axis_error / 2``
    about the axis, a tilt of the mount frame while the wheel turns and none while it stands.
    Taken back to first order: ``Rz(-axis_error / 2) dv_m``."""
    return rotation_z(-0.5 * axis_error).apply(dv_m)
