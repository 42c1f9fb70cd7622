"""Vehicle trajectories (truth) and simulated GNSS.

Holds :class:`GroundTrajectory`, a land vehicle on a level road whose path is a
sequence of clothoid segments (curvature linear in arc length) and whose motion
along it is a sequence of smooth speed ramps (continuous acceleration), so that
position, velocity, attitude and their rates are known in closed form or to
integrator precision at any instant; the constructors :func:`static`,
:func:`straight`, :func:`circle`, :func:`figure_eight`, :func:`field_route`
(the source paper's ~2 km route with curves, stops and a reversing manoeuvre) and
:func:`weave_route` (a sinusoidal weave faster than a slow platform's revolutions), the
field routes by name in :data:`ROUTES`; and :func:`simulate_gnss`.

The reference point is the centre of the rear axle at hub height; the body frame
is FRD with zero roll and pitch (level road). Heading ``psi`` is from north,
clockwise positive; a negative curvature turns left. Units: SI and radians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from rotmod import earth
from rotmod.frames import attitude_from_euler
from rotmod.vocabulary import FIELD_ROUTES

KMH = 1.0 / 3.6


@dataclass
class TrajectoryState:
    """Truth of the reference point at a set of instants (arrays over time)."""

    t: NDArray  #: time, s, (n,)
    lat: NDArray  #: geodetic latitude, rad
    lon: NDArray  #: longitude, rad
    alt: NDArray  #: height above the ellipsoid, m
    velocity_n: NDArray  #: NED velocity, m/s, (n, 3)
    c_nb: Rotation  #: attitude, body FRD to NED
    omega_nb_b: NDArray  #: body rate relative to NED, in body, rad/s, (n, 3)
    distance: NDArray  #: signed distance along the path, m
    heading: NDArray  #: heading, rad (unwrapped)
    heading_rate: NDArray  #: rad/s


class GroundTrajectory:
    """A level-road trajectory: clothoid path geometry and smooth speed ramps.

    ``segments`` rows are ``(length_m, curvature_start, curvature_end)`` in 1/m;
    ``phases`` rows are ``(duration_s, distance_start, speed_start, speed_end)``
    with ``speed(tau) = v0 + (v1 - v0) (tau/T - sin(2 pi tau/T) / (2 pi))``.
    """

    def __init__(self, lat0: float, lon0: float, alt0: float, heading0: float,
                 segments: ArrayLike, phases: ArrayLike, name: str = "trajectory") -> None:
        self.name = name
        self.lat0, self.lon0, self.alt0, self.heading0 = lat0, lon0, alt0, heading0
        seg = np.atleast_2d(np.asarray(segments, dtype=float))
        self.seg_len = seg[:, 0]
        self.seg_k0 = seg[:, 1]
        self.seg_k1 = seg[:, 2]
        self.seg_s0 = np.concatenate([[0.0], np.cumsum(self.seg_len)[:-1]])
        dpsi = self.seg_k0 * self.seg_len + 0.5 * (self.seg_k1 - self.seg_k0) * self.seg_len
        self.seg_psi0 = heading0 + np.concatenate([[0.0], np.cumsum(dpsi)[:-1]])
        ph = np.atleast_2d(np.asarray(phases, dtype=float))
        self.ph_T = ph[:, 0]
        self.ph_s0 = ph[:, 1]
        self.ph_v0 = ph[:, 2]
        self.ph_v1 = ph[:, 3]
        self.ph_t0 = np.concatenate([[0.0], np.cumsum(self.ph_T)[:-1]])
        self.duration = float(np.sum(self.ph_T))
        self.path_length = float(np.sum(self.seg_len))
        self._solve_position()

    # -- motion along the path -------------------------------------------------
    def _phase(self, t: NDArray) -> tuple[NDArray, NDArray]:
        i = np.clip(np.searchsorted(self.ph_t0, t, side="right") - 1, 0, len(self.ph_T) - 1)
        tau = np.clip(t - self.ph_t0[i], 0.0, self.ph_T[i])
        return i, tau

    def motion(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Distance along the path (m), speed (m/s) and acceleration (m/s^2) at ``t``."""
        t = np.asarray(t, dtype=float)
        i, tau = self._phase(t)
        T, v0, dv = self.ph_T[i], self.ph_v0[i], self.ph_v1[i] - self.ph_v0[i]
        w = 2.0 * np.pi / T
        s = self.ph_s0[i] + v0 * tau + dv * (tau**2 / (2 * T) + (np.cos(w * tau) - 1.0) / (w**2 * T))
        v = v0 + dv * (tau / T - np.sin(w * tau) / (2 * np.pi))
        a = dv / T * (1.0 - np.cos(w * tau))
        return s, v, a

    # -- path geometry ----------------------------------------------------------
    def geometry(self, s: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Heading (rad), curvature (1/m) and its derivative along the path at distance ``s``."""
        s = np.asarray(s, dtype=float)
        i = np.clip(np.searchsorted(self.seg_s0, s, side="right") - 1, 0, len(self.seg_len) - 1)
        u = s - self.seg_s0[i]
        dk = (self.seg_k1[i] - self.seg_k0[i]) / self.seg_len[i]
        psi = self.seg_psi0[i] + self.seg_k0[i] * u + 0.5 * dk * u**2
        return psi, self.seg_k0[i] + dk * u, dk

    def _velocity_n(self, t: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        s, v, _ = self.motion(t)
        psi, kappa, _ = self.geometry(s)
        vn = np.stack([v * np.cos(psi), v * np.sin(psi), np.zeros_like(v)], axis=-1)
        return vn, s, psi, kappa * v

    def _solve_position(self) -> None:
        def rhs(t: float, y: NDArray) -> NDArray:
            vn, *_ = self._velocity_n(np.array([t]))
            rn, re = earth.principal_radii(y[0], self.alt0)
            return np.array([vn[0, 0] / rn, vn[0, 1] / (re * np.cos(y[0]))])

        breaks = np.concatenate([self.ph_t0, [self.duration]])
        self._pieces = []
        if not np.any(self.ph_v0) and not np.any(self.ph_v1):  # at rest throughout
            y = np.array([[self.lat0], [self.lon0]])
            self._pieces = [lambda t, y=y: np.repeat(y, np.size(t), axis=1)] * (len(breaks) - 1)
            self._breaks = breaks
            return
        y0 = np.array([self.lat0, self.lon0])
        for ta, tb in zip(breaks[:-1], breaks[1:]):
            sol = solve_ivp(rhs, (ta, tb), y0, method="DOP853", rtol=1e-13, atol=1e-16,
                            dense_output=True, max_step=2.0)
            self._pieces.append(sol.sol)
            y0 = sol.y[:, -1]
        self._breaks = breaks

    def state(self, t: ArrayLike) -> TrajectoryState:
        """Truth of the reference point at times ``t`` (s, clipped to the trajectory)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        vn, s, psi, psi_rate = self._velocity_n(t)
        latlon = np.empty((len(t), 2))
        piece = np.clip(np.searchsorted(self._breaks, t, side="right") - 1, 0, len(self._pieces) - 1)
        for j in np.unique(piece):
            sel = piece == j
            latlon[sel] = self._pieces[j](np.clip(t[sel], self._breaks[j], self._breaks[j + 1])).T
        zeros = np.zeros_like(t)
        omega = np.stack([zeros, zeros, psi_rate], axis=-1)
        return TrajectoryState(t=t, lat=latlon[:, 0], lon=latlon[:, 1], alt=zeros + self.alt0,
                               velocity_n=vn, c_nb=attitude_from_euler(zeros, zeros, psi),
                               omega_nb_b=omega, distance=s, heading=psi, heading_rate=psi_rate)


class _MotionPlanner:
    """Builds the ``phases`` table from distance targets along the path."""

    def __init__(self) -> None:
        self.s = 0.0
        self.v = 0.0
        self.rows: list[tuple[float, float, float, float]] = []

    def to(self, s_target: float, v_target: float) -> _MotionPlanner:
        d = s_target - self.s
        if abs(self.v + v_target) < 1e-9:
            raise ValueError("a ramp needs a non-zero mean speed; use wait() to stand still")
        T = 2.0 * d / (self.v + v_target)
        if T <= 0:
            raise ValueError(f"ramp to s={s_target} at v={v_target} goes backwards in time")
        self.rows.append((T, self.s, self.v, v_target))
        self.s, self.v = s_target, v_target
        return self

    def wait(self, duration: float) -> _MotionPlanner:
        if self.v != 0.0:
            raise ValueError("wait() needs the vehicle at rest")
        self.rows.append((duration, self.s, 0.0, 0.0))
        return self

    def reverse(self, distance: float, speed: float) -> _MotionPlanner:
        start = self.s
        self.to(start - distance / 2, -speed).to(start - distance, 0.0)
        return self


# Haifa, where the WID recordings were made (docs/design.md, Evaluation)
DEFAULT_SITE = (np.deg2rad(32.7675), np.deg2rad(35.0495), 42.0)


def static(duration: float, heading: float = 0.0, site: tuple[float, float, float] = DEFAULT_SITE
           ) -> GroundTrajectory:
    """A vehicle at rest for ``duration`` s with the given heading (rad)."""
    return GroundTrajectory(*site, heading, [(1.0, 0.0, 0.0)], [(duration, 0.0, 0.0, 0.0)],
                            name="static")


def straight(length: float = 500.0, speed: float = 10.0, heading: float = 0.0,
             site: tuple[float, float, float] = DEFAULT_SITE) -> GroundTrajectory:
    """Start at rest, accelerate, cruise and stop on a straight road of ``length`` m."""
    ramp = min(100.0, length / 4)
    p = _MotionPlanner().wait(5.0).to(ramp, speed).to(length - ramp, speed).to(length, 0.0).wait(5.0)
    return GroundTrajectory(*site, heading, [(length + 1.0, 0.0, 0.0)], p.rows, name="straight")


def circle(radius: float = 50.0, speed: float = 8.0, laps: float = 2.0,
           site: tuple[float, float, float] = DEFAULT_SITE) -> GroundTrajectory:
    """A straight lead-in, a clothoid, then ``laps`` turns of a right-hand circle."""
    lead, clo = 30.0, 20.0
    k = 1.0 / radius
    arc = laps * 2 * np.pi * radius
    segs = [(lead, 0.0, 0.0), (clo, 0.0, k), (arc, k, k), (clo, k, 0.0), (lead, 0.0, 0.0)]
    total = sum(s[0] for s in segs)
    p = _MotionPlanner().wait(5.0).to(lead, speed).to(total - lead, speed).to(total, 0.0).wait(5.0)
    return GroundTrajectory(*site, 0.0, segs, p.rows, name="circle")


def figure_eight(radius: float = 40.0, speed: float = 8.0,
                 site: tuple[float, float, float] = DEFAULT_SITE) -> GroundTrajectory:
    """Two opposite circles joined by clothoids: right-hand loop then left-hand loop."""
    clo = 15.0
    k = 1.0 / radius
    arc = 2 * np.pi * radius - clo
    segs = [(20.0, 0.0, 0.0), (clo, 0.0, k), (arc, k, k), (2 * clo, k, -k), (arc, -k, -k),
            (clo, -k, 0.0), (20.0, 0.0, 0.0)]
    total = sum(s[0] for s in segs)
    p = _MotionPlanner().wait(5.0).to(20.0, speed).to(total - 20.0, speed).to(total, 0.0).wait(5.0)
    return GroundTrajectory(*site, 0.0, segs, p.rows, name="figure-eight")


_FIELD_CORNER_R = 25.0
_FIELD_CLOTHOID = 20.0
_FIELD_CORNER_LEN = _FIELD_CORNER_R * np.pi / 2 + _FIELD_CLOTHOID  # clothoid-arc-clothoid


def _field_half() -> list[tuple[float, float, float]]:
    """Half of the field loop: a straight with an S-bend, a left corner, a side, a corner.

    Its heading change is exactly -pi, so two identical halves close the loop.
    """
    r, clo = _FIELD_CORNER_R, _FIELD_CLOTHOID
    k = -1.0 / r
    arc = r * np.pi / 2 - clo
    ks = 1.0 / 120.0  # S-bend curvature
    s_bend = [(30.0, 0.0, ks), (30.0, ks, 0.0), (30.0, 0.0, -ks), (30.0, -ks, 0.0)]
    corner = [(clo, 0.0, k), (arc, k, k), (clo, k, 0.0)]
    return [(100.0, 0.0, 0.0)] + s_bend + [(190.0, 0.0, 0.0)] + corner + [(400.0, 0.0, 0.0)] \
        + corner + [(90.0, 0.0, 0.0)]


def field_route(laps: int = 1, site: tuple[float, float, float] = DEFAULT_SITE) -> GroundTrajectory:
    """The source paper's field test (docs/design.md, Evaluation): a ~2 km closed loop at up to 50 km/h.

    Each lap: start from rest heading east, a straight with an S-bend, four left
    corners taken at 25 km/h, a stop at a junction on the second side, a 15 m
    reversing manoeuvre on the fourth side, and a stop where it began. ``laps``
    repeats the loop (a longer drive).
    """
    half = _field_half()
    hl = sum(s[0] for s in half)
    lap = 2 * hl
    cl = _FIELD_CORNER_LEN
    c1 = 100.0 + 120.0 + 190.0  # first corner starts
    c2 = c1 + cl + 400.0  # second corner starts
    vmax, vc = 50 * KMH, 25 * KMH
    p = _MotionPlanner().wait(10.0)
    for n in range(laps):
        b = n * lap
        p.to(b + 80, vmax).to(b + c1 - 80, vmax).to(b + c1, vc).to(b + c1 + cl + 20, vc)
        p.to(b + c1 + cl + 100, vmax).to(b + c1 + cl + 200, 0.0).wait(8.0)  # junction stop
        p.to(b + c2 - 100, vmax).to(b + c2, vc).to(b + c2 + cl + 20, vc)
        p.to(b + hl + 60, vmax).to(b + hl + c1 - 80, vmax).to(b + hl + c1, vc)
        p.to(b + hl + c1 + cl + 20, vc).to(b + hl + c1 + cl + 120, 0.0).wait(3.0)
        p.reverse(15.0, 2.0).wait(3.0)  # reversing manoeuvre
        p.to(b + hl + c2 - 100, vmax).to(b + hl + c2, vc).to(b + hl + c2 + cl + 20, vc)
        p.to(b + lap, 0.0).wait(10.0 if n == laps - 1 else 5.0)
    return GroundTrajectory(*site, np.pi / 2, half * 2 * laps, p.rows, name=f"field-{laps}lap")


WEAVE_SPEED = 30 * KMH  #: m/s
WEAVE_HZ = 0.5  #: weaves a second at that speed: one a revolution of the paper's 0.5 rev/s platform
WEAVE_AMPLITUDE = 0.5  #: m, lateral: about 0.5 g at the weave's peaks
WEAVES_PER_LAP = 30  #: a minute of weaving
#: s at rest before the drive: the levelling's 9 s (:data:`rotmod.sim.scenario.ALIGN_S`) after a
#: 0.5 rev/s platform's first index pulse, in whole revolutions, with no motion in them
WEAVE_REST_S = 14.0
WEAVE_NODES = 16  #: curvature nodes a weave (the clothoids follow the sine between them)


def _weave_curvature(weaves: int) -> list[tuple[float, float, float]]:
    """Clothoid segments whose curvature follows ``-A k^2 sin(k s)`` (``k = 2 pi / wavelength``),
    the curvature of a sine ``A`` wide, linearly between :data:`WEAVE_NODES` nodes a weave: half a
    weave at half the curvature first (into the heading ``-A k``, where the full weaves start, so
    that they swing the heading about the road's), ``weaves`` full ones, and half a weave out."""
    wavelength = WEAVE_SPEED / WEAVE_HZ
    k = 2.0 * np.pi / wavelength
    peak = WEAVE_AMPLITUDE * k * k
    step = wavelength / WEAVE_NODES
    half = WEAVE_NODES // 2

    def run(nodes: int, scale: float, phase: float) -> list[tuple[float, float, float]]:
        kappa = -scale * peak * np.sin(phase + k * step * np.arange(nodes + 1))
        kappa[np.abs(kappa) < 1e-12 * peak] = 0.0  # the sine's zeros: straight where a weave joins a road
        return [(step, float(a), float(b)) for a, b in zip(kappa[:-1], kappa[1:])]

    return run(half, 0.5, 0.0) + run(weaves * WEAVE_NODES, 1.0, np.pi) + run(half, 0.5, np.pi)


def weave_route(laps: int = 1, site: tuple[float, float, float] = DEFAULT_SITE) -> GroundTrajectory:
    """A level road at 30 km/h with a sinusoidal weave at 0.5 Hz, about 0.5 m to either side (about
    0.5 g lateral at its peaks): a manoeuvre faster than a 0.5 rev/s module's revolutions.

    :data:`WEAVE_REST_S` at rest heading east, 80 m to reach the speed and 20 m on,
    :data:`WEAVES_PER_LAP` weaves a lap (``laps`` of them, one after the other), 20 m and 80 m to
    stop, and 10 s at rest.
    """
    lead = 100.0
    weave = _weave_curvature(WEAVES_PER_LAP * laps)
    segs = [(lead, 0.0, 0.0)] + weave + [(lead, 0.0, 0.0)]
    total = sum(seg[0] for seg in segs)
    p = _MotionPlanner().wait(WEAVE_REST_S).to(lead - 20.0, WEAVE_SPEED).to(total - lead + 20.0, WEAVE_SPEED)
    p.to(total, 0.0).wait(10.0)
    return GroundTrajectory(*site, np.pi / 2, segs, p.rows, name=f"weave-{laps}lap")


WID_SPEED, WID_CORNER_SPEED = 4.0, 3.0  #: m/s: the WID trials' top speed, and through their bend
WID_CORNER_R = 30.0  #: m, the radius of the WID-like drive's bend


def wid_route(laps: int = 1, site: tuple[float, float, float] = DEFAULT_SITE) -> GroundTrajectory:
    """A drive the length and shape of a WID trial (docs/design.md, Evaluation): about 190 m in
    about a minute and a half at up to 4 m/s, mostly away from where it starts.

    10 s at rest heading east, 50 m straight, a gentle S-bend (8 deg either way), a 90 deg right
    bend of :data:`WID_CORNER_R` taken at 3 m/s, 20 m straight to a stop, and 10 s at rest: a short
    open drive, on which the error a start leaves (heading, radius) shows in full, where the field
    loop's return to its start hides much of it. One drive: ``laps`` must be 1.
    """
    if laps != 1:
        raise ValueError(f"the WID-like route is one drive, not {laps} laps")
    ks, s_clo = 0.14 / 15.0, 15.0  # the S-bend's curvature (1/m) and its clothoids' length (m)
    k = 1.0 / WID_CORNER_R
    arc = WID_CORNER_R * np.pi / 2 - s_clo
    segs = [(50.0, 0.0, 0.0), (s_clo, 0.0, ks), (s_clo, ks, 0.0), (s_clo, 0.0, -ks), (s_clo, -ks, 0.0),
            (s_clo, 0.0, k), (arc, k, k), (s_clo, k, 0.0), (20.0, 0.0, 0.0)]
    corner = 50.0 + 4 * s_clo
    total = sum(seg[0] for seg in segs)
    p = _MotionPlanner().wait(10.0).to(16.0, WID_SPEED).to(corner - 10.0, WID_SPEED)
    p.to(corner, WID_CORNER_SPEED).to(total - 20.0, WID_CORNER_SPEED).to(total, 0.0).wait(10.0)
    return GroundTrajectory(*site, np.pi / 2, segs, p.rows, name="wid")


#: the field routes by name (``rotmod simulate field --route``)
ROUTES = dict(zip(FIELD_ROUTES, (field_route, weave_route, wid_route), strict=True))


def simulate_gnss(traj: GroundTrajectory, rate_hz: float = 5.0, sigma_h: float = 0.5,
                  sigma_v: float = 1.0, seed: int | None = 0) -> dict[str, NDArray]:
    """GNSS position fixes: times (s), lat, lon (rad), alt (m) with white noise (m, 1 sigma)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, traj.duration, 1.0 / rate_hz)
    st = traj.state(t)
    rn, re = earth.principal_radii(st.lat, st.alt)
    return {
        "t": t,
        "lat": st.lat + rng.normal(0.0, sigma_h, len(t)) / rn,
        "lon": st.lon + rng.normal(0.0, sigma_h, len(t)) / (re * np.cos(st.lat)),
        "alt": st.alt + rng.normal(0.0, sigma_v, len(t)),
    }
