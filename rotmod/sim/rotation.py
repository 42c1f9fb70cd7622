"""Rotation kinematics of the modulated IMU: platform motor, wheel, index pulses.

Holds the rotation profiles
:class:`MotorProfile` (a platform motor with finite acceleration, rate jitter and
a once-per-revolution rate ripple) and :class:`WheelProfile` (a wheel rolling
without slip), the index-pulse events (:func:`index_pulses`) and an optional
quantised encoder angle (:func:`encoder_angle`).

The mount geometry is :mod:`rotmod.mount`'s; the profile is the rotating frame's
angle about the mount z axis. Angles in rad, rates in rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import cumulative_trapezoid
from scipy.interpolate import CubicHermiteSpline
from scipy.signal import lfilter

from rotmod.mount import Mount
from rotmod.sim.trajectory import GroundTrajectory
from rotmod.types import IndexPulses


class RotationProfile:
    """Angle ``phi(t)`` of the rotating part about the mount z axis, and its rate."""

    def angle(self, t: ArrayLike) -> NDArray:  # pragma: no cover - interface
        raise NotImplementedError

    def rate(self, t: ArrayLike) -> NDArray:  # pragma: no cover - interface
        raise NotImplementedError


class FixedProfile(RotationProfile):
    """No rotation: ``phi = 0``."""

    def angle(self, t: ArrayLike) -> NDArray:
        return np.zeros_like(np.asarray(t, dtype=float))

    def rate(self, t: ArrayLike) -> NDArray:
        return np.zeros_like(np.asarray(t, dtype=float))


@dataclass
class MotorProfile(RotationProfile):
    """A platform motor following a rate setpoint with finite acceleration.

    ``setpoints`` rows are ``(time_s, rate_rad_s)``: from each time on the motor slews
    towards that rate at ``max_accel`` (rad/s^2). On top: rate jitter, a first-order
    Gauss-Markov fraction of the rate (``jitter`` std, ``jitter_tau`` s), and a
    ripple synchronous with the angle, ``rate * (1 + ripple * cos(phi + ripple_phase))``
    (eccentricity or cogging of a cheap mechanism). The angle is integrated on a
    ``grid_dt`` grid and interpolated with cubic Hermite splines.
    """

    setpoints: ArrayLike
    duration: float
    max_accel: float = 20.0
    jitter: float = 0.0
    jitter_tau: float = 0.2
    ripple: float = 0.0
    ripple_phase: float = 0.0
    phi0: float = 0.0
    seed: int | None = 0
    grid_dt: float = 5e-4
    _spline: CubicHermiteSpline = field(init=False, repr=False)

    def __post_init__(self) -> None:
        sp = np.atleast_2d(np.asarray(self.setpoints, dtype=float))
        rng = np.random.default_rng(self.seed)
        h = self.grid_dt
        t = np.arange(0.0, self.duration + 2 * h, h)
        motor = self._slewed_rate(sp, t)
        if self.jitter > 0.0:
            a = np.exp(-h / self.jitter_tau)
            drive = rng.normal(0.0, self.jitter * np.sqrt(1 - a**2), len(t))
            jit = lfilter([1.0], [1.0, -a], drive, zi=[a * rng.normal(0, self.jitter)])[0]
        else:
            jit = np.zeros(len(t))
        base = motor * (1.0 + jit)
        # d(phi)/dt = base (1 + ripple cos(phi + c)): fixed-point iteration, each pass a
        # trapezoidal cumulative integral; it converges like ripple^n.
        phi = self.phi0 + cumulative_trapezoid(base, dx=h, initial=0.0)
        for _ in range(20 if self.ripple else 0):
            rate = base * (1.0 + self.ripple * np.cos(phi + self.ripple_phase))
            phi_new = self.phi0 + cumulative_trapezoid(rate, dx=h, initial=0.0)
            converged = np.max(np.abs(phi_new - phi)) < 1e-12
            phi = phi_new
            if converged:
                break
        self._spline = CubicHermiteSpline(t, phi, np.gradient(phi, h, edge_order=2))

    def _slewed_rate(self, sp: NDArray, t: NDArray) -> NDArray:
        """Rate of a motor slewing at ``max_accel`` towards piecewise-constant setpoints."""
        out = np.empty(len(t))
        w = float(sp[0, 1]) if sp[0, 0] <= 0.0 else 0.0  # a setpoint at t <= 0: already at speed
        edges = np.concatenate([sp[:, 0], [np.inf]])
        out[t < edges[0]] = w
        for i in range(len(sp)):
            sel = (t >= edges[i]) & (t < edges[i + 1])
            tau = t[sel] - max(edges[i], 0.0)
            target = sp[i, 1]
            ramp = w + np.sign(target - w) * self.max_accel * tau
            out[sel] = np.minimum(ramp, target) if target >= w else np.maximum(ramp, target)
            if np.isfinite(edges[i + 1]):
                dt_i = edges[i + 1] - max(edges[i], 0.0)
                w = float(np.clip(w + np.sign(target - w) * self.max_accel * dt_i,
                                  min(w, target), max(w, target)))
        return out

    def angle(self, t: ArrayLike) -> NDArray:
        return self._spline(np.asarray(t, dtype=float))

    def rate(self, t: ArrayLike) -> NDArray:
        return self._spline(np.asarray(t, dtype=float), 1)


def constant_rate(rate_hz: float, duration: float, **kw: object) -> MotorProfile:
    """A motor spinning at ``rate_hz`` revolutions per second from t = 0."""
    return MotorProfile(setpoints=[(0.0, 2 * np.pi * rate_hz)], duration=duration, **kw)  # type: ignore[arg-type]


@dataclass
class WheelProfile(RotationProfile):
    """A wheel of effective ``radius`` (m) rolling without slip under a mount.

    The hub's distance along the body x axis is ``s - y_hub (psi - psi0)`` on a level
    road, so the wheel angle about the outward axle is ``-sign * that / radius`` with
    sign +1 for the right wheel (axle along +y) and -1 for the left.
    """

    trajectory: GroundTrajectory
    mount: Mount
    radius: float = 0.3

    def _hub(self, t: ArrayLike) -> tuple[NDArray, NDArray]:
        t = np.asarray(t, dtype=float)
        s, v, _ = self.trajectory.motion(t)
        psi, kappa, _ = self.trajectory.geometry(s)
        y = self.mount.axis_position_b[1]
        return s - y * (psi - self.trajectory.heading0), v - y * kappa * v

    def _sign(self) -> float:
        return 1.0 if self.mount.kind == "wheel-right" else -1.0

    def angle(self, t: ArrayLike) -> NDArray:
        return -self._sign() * self._hub(t)[0] / self.radius

    def rate(self, t: ArrayLike) -> NDArray:
        return -self._sign() * self._hub(t)[1] / self.radius


def index_pulses(profile: RotationProfile, duration: float, index_angle: float = 0.0,
                 jitter_s: float = 0.0, seed: int | None = 0, search_dt: float = 1e-3,
                 start: float = 0.0) -> IndexPulses:
    """Instants where ``phi - index_angle`` crosses a multiple of 2 pi, in (start, duration).

    Each crossing is bracketed on a ``search_dt`` grid and refined by Newton steps on
    the profile's own angle and rate; ``jitter_s`` adds white timing noise (1 sigma).
    A wheel that reverses through the mark gives pulses of both directions.
    """
    t = np.arange(start, duration, search_dt)
    k = np.floor((profile.angle(t) - index_angle) / (2 * np.pi))
    idx = np.nonzero(np.diff(k))[0]
    direction = np.sign(k[idx + 1] - k[idx])
    target = index_angle + 2 * np.pi * np.where(direction > 0, k[idx + 1], k[idx])
    tc = t[idx] + 0.5 * search_dt
    lo, hi = t[idx], t[idx + 1]
    for _ in range(30):
        w = profile.rate(tc)
        step = (profile.angle(tc) - target) / np.where(np.abs(w) > 1e-9, w, 1e-9)
        tc = np.clip(tc - step, lo, hi)
        if np.all(np.abs(step) < 1e-12):
            break
    if jitter_s > 0.0:
        tc = tc + np.random.default_rng(seed).normal(0.0, jitter_s, len(tc))
    turn = np.where(direction > 0, k[idx + 1], k[idx]).astype(int)
    return IndexPulses(t=tc, direction=direction.astype(int), turn=turn)


def encoder_angle(profile: RotationProfile, t: ArrayLike, counts_per_rev: int = 4096) -> NDArray:
    """The angle an incremental encoder would report, quantised to ``counts_per_rev``."""
    lsb = 2 * np.pi / counts_per_rev
    return np.floor(profile.angle(t) / lsb) * lsb
