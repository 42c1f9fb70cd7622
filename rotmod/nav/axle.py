"""Two wheels of one axle navigated as one vehicle: each wheel's navigator, one covariance.

Holds :class:`AxleSettings` and :class:`AxleNavigator`. Each wheel keeps its own navigator
(:class:`rotmod.nav.navigator.LevelledNavigator`: its levelling, closure, biases, scale factors
and rolling radius), and once both navigate their filters share one covariance
(:class:`rotmod.nav.ekf.JointCovariance`). After each wheel's increment the rigid axle is
measured across them, the other wheel's solution carried to the same instant along its velocity
and turn rate:

- the two hubs lie ``track`` apart along the axle, ``p_right - p_left = track a`` (``a`` the
  axle's direction in NED, horizontal part), whose attitude term makes a heading error show as
  soon as the wheels have rolled apart or turned: the differential odometry of the two wheels
  (each wheel's own rolled distance, its own radius) in position form;
- the two axles' headings are one heading (the toe and the axle's bend within ``heading_sigma``).

The car's one GNSS receiver gives each fix to both wheels. Its error is then the same in both, so
each wheel takes it with twice its variance (:data:`SHARED_FIX`): together they learn from it what
one fix says, not two (given to both as it is, the filters believe the axle's centre twice as
well as the fix gives it, and the fused solution leans on a heading it does not have).

Units: m, rad, s. Frames: NED; ``a`` points right.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rotmod import earth
from rotmod.nav import aiding
from rotmod.nav.config import NavConfig
from rotmod.nav.ekf import ATT, POS, VEL, JointCovariance, N, skew
from rotmod.nav.navigator import LevelledNavigator, RevolutionNavigator
from rotmod.types import Increment, NavState, PositionFix

SIDES = ("left", "right")
SHARED_FIX = math.sqrt(2.0)  #: a fix's sigma for each of the two wheels that take it
RIGHT = np.array([0.0, 1.0, 0.0])
DEG = math.pi / 180.0


@dataclass(frozen=True)
class AxleSettings:
    """The axle's geometry and how closely the wheels hold to it."""

    track: float = 1.5  #: m, hub centre to hub centre
    track_sigma: float = 0.03  #: m: the hubs' offset beyond the track (tyre deflection, play)
    heading_sigma: float = 0.3 * DEG  #: rad: the two axles' headings apart (toe, the axle's bend)
    max_apart: float = 1.0  #: s: the other wheel's solution is carried this far at most
    carry_accel: float = 1.0  #: m/s^2: the acceleration the carry leaves out, as noise


def _shared_fixes(cfg: NavConfig) -> NavConfig:
    """``cfg`` for a wheel that shares its fixes with the other: a fix's sigma set in it, larger."""
    if cfg.gnss_sigma_h is None:
        return cfg
    return dataclasses.replace(cfg, gnss_sigma_h=cfg.gnss_sigma_h * SHARED_FIX)


def _heading_row(nav: RevolutionNavigator) -> NDArray:
    """d(heading)/d(phi) of the vehicle heading the navigator gives (:func:`aiding.vehicle_heading`):
    an attitude error ``phi`` moves a vector ``u`` of the body by ``u x phi``; the heading is the
    body's x's azimuth, ``atan2(x_e, x_n)``, or that of the level direction across the axle ``a``,
    ``atan2(-a_n, a_e)``: either way ``(u_n u_d, u_e u_d, -h^2) / h^2``, ``h`` the horizontal norm."""
    u = nav.sins.C[:, 0] if nav._axle_b is None else nav.sins.C @ nav._axle_b
    h2 = float(u[0] ** 2 + u[1] ** 2)
    return np.array([u[0] * u[2] / h2, u[1] * u[2] / h2, -1.0])


def _axle_n(nav: RevolutionNavigator) -> NDArray:
    """The axle (pointing right) in NED: the body's y, or the navigator's own axle where its body
    frame is not the vehicle's (:attr:`RevolutionNavigator._axle_b`)."""
    return nav.sins.C @ (nav._axle_b if nav._axle_b is not None else RIGHT)


class AxleNavigator:
    """The two wheels of an axle, one increment of either at a time, each wheel navigated on its own
    clock; :attr:`clock_shift` puts them on one timeline (the right wheel's when it is 0 there).
    The vehicle's solution is the axle's centre (:meth:`centre`)."""

    def __init__(self, left: NavConfig, right: NavConfig, settings: AxleSettings = AxleSettings()) -> None:
        self.settings = settings
        cfgs = zip(SIDES, (left, right), strict=True)
        self.wheels = {k: LevelledNavigator(_shared_fixes(c)) for k, c in cfgs}
        self.joint: JointCovariance | None = None
        self.constraints = 0  #: rigid-axle updates made
        self.clock_shift = dict.fromkeys(SIDES, 0.0)  #: s added to each wheel's times: one timeline

    def time(self, side: str) -> float:
        """s: the wheel's solution's time on the axle's timeline."""
        return self.wheels[side].nav.sins.t + self.clock_shift[side]  # type: ignore[union-attr]

    def add_fix(self, fix: PositionFix, side: str | None = None) -> bool:
        """A GNSS position for both wheels (each takes it at its own lever arm, with the variance of
        a fix shared: :data:`SHARED_FIX`), or for the wheel on ``side`` alone (a host feeding each
        wheel's fixes as its increments pass them); whether a wheel took it."""
        shared = dataclasses.replace(fix, sigma_h=fix.sigma_h * SHARED_FIX, sigma_v=fix.sigma_v * SHARED_FIX)
        return any([self.wheels[k].add_fix(shared) for k in ((side,) if side else SIDES)])

    def _navs(self) -> dict[str, RevolutionNavigator] | None:
        navs = {k: w.nav for k, w in self.wheels.items()}
        return navs if all(n is not None for n in navs.values()) else None  # type: ignore[return-value]

    def add(self, side: str, inc: Increment) -> list[NavState]:
        """One increment of the wheel on ``side``; that wheel's states it produced.

        An increment that ends more than ``max_apart`` after the wheel's last solution (its frames
        were lost, or its module restarted) leaves the wheel's position to the other wheel: the
        rotation and the velocity change across it are the module's totals, the path is not known."""
        before = self.wheels[side].nav
        silent = inc.t1 - before.sins.t if before is not None else 0.0
        states = self.wheels[side].add(inc)
        navs = self._navs()
        if navs is None or not states:
            return states
        if self.joint is None:
            filters = [navs[s].filter for s in SIDES]
            if any(f is None for f in filters):
                return states
            self.joint = JointCovariance(filters, [navs[s]._apply for s in SIDES])
        if silent > self.settings.max_apart and self.fresh(side):
            spread = 0.5 * self.settings.carry_accel * silent**2  # m: where it may have gone
            navs[side].filter.P[POS.start:POS.start + 2, POS.start:POS.start + 2] += spread**2 * np.eye(2)
        self._constrain(navs, side)
        return [*states[:-1], navs[side].state()]  # the last as the axle measured it

    def finish(self, side: str) -> list[NavState]:
        return self.wheels[side].finish()

    def fresh(self, side: str) -> bool:
        """Whether the other wheel's solution is recent enough for ``side``'s to be measured against it
        (both navigating, at most ``max_apart`` apart): False, the axle rests on ``side`` alone."""
        apart = abs(self.time("left") - self.time("right")) if self._navs() is not None else math.inf
        return apart <= self.settings.max_apart

    def centre(self, side: str, state: NavState) -> NavState:
        """The axle's centre from the hub state ``state`` of the wheel on ``side``: half the track
        along the level axle towards the other hub (its attitude, velocity and covariance the hub's)."""
        nav = self.wheels[side].nav
        axle_b = nav._axle_b if nav is not None and nav._axle_b is not None else RIGHT
        a = state.c_nb.apply(axle_b)
        a = np.array([a[0], a[1], 0.0]) / math.hypot(a[0], a[1])
        to_centre = (0.5 if side == "left" else -0.5) * self.settings.track * a
        rn, re = earth.principal_radii(state.lat, state.alt)  # plus the height
        return dataclasses.replace(state, lat=state.lat + float(to_centre[0] / rn),
                                   lon=state.lon + float(to_centre[1] / (re * math.cos(state.lat))))

    def _constrain(self, navs: dict[str, RevolutionNavigator], side: str) -> None:
        """The rigid axle measured at the end of ``side``'s increment."""
        if not self.fresh(side):
            return
        assert self.joint is not None
        self.joint.update(*self.measurement(navs, side))
        self.constraints += 1

    def measurement(self, navs: dict[str, RevolutionNavigator], side: str
                    ) -> tuple[NDArray, NDArray, NDArray]:
        """The rigid axle at ``side``'s present instant: residual (m, m, rad), ``H`` over the joint
        state (3 x 2N, left block first) and its noise covariance."""
        s, me = self.settings, navs[side]
        other_side = "right" if side == "left" else "left"
        other = navs[other_side]
        dt = self.time(side) - self.time(other_side)
        o_sd, m_sd = other.sins, me.sins
        # the other hub at this instant, from this one (NED, m): carried along an arc at its velocity and
        # turn rate (a chord's error in a bend would be decimetres)
        ahead, _, turn = other.arc(dt)
        carried = earth.lla_difference_ned(o_sd.lat, o_sd.lon, 0.0, m_sd.lat, m_sd.lon, 0.0) + ahead
        apart = carried if side == "left" else -carried  # right minus left
        axle = {side: _axle_n(me), other_side: _axle_n(other)}
        heading = {side: aiding.vehicle_heading(me.sins.C, me._axle_b),
                   other_side: aiding.vehicle_heading(other.sins.C, other._axle_b) + turn}
        turned = (heading["right"] - heading["left"] + math.pi) % (2.0 * math.pi) - math.pi
        residual = np.concatenate([apart[:2] - s.track * axle[side][:2], [turned]])
        H = np.zeros((3, 2 * N))
        for k, sign in (("right", 1.0), ("left", -1.0)):
            o = SIDES.index(k) * N
            H[0:2, o + POS.start:o + POS.start + 2] = sign * np.eye(2)
            if k == other_side:  # carried along its velocity
                H[0:2, o + VEL.start:o + VEL.start + 2] = sign * dt * np.eye(2)
            H[2, o + ATT.start:o + ATT.stop] = sign * _heading_row(navs[k])
        o = SIDES.index(side) * N + ATT.start
        H[0:2, o:o + 3] = -s.track * skew(axle[side])[:2]
        apart_var = s.track_sigma**2 + (0.5 * s.carry_accel * dt**2) ** 2  # and what the carry leaves out
        return residual, H, np.diag([apart_var, apart_var, s.heading_sigma**2])
