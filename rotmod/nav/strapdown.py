"""Strapdown inertial navigation on increments of any step length.

Holds :class:`NavState`, :class:`Strapdown` (the NED mechanisation, one step at a
time, as the host runs it live) and :func:`integrate_batch` (the same navigation
equations solved in the inertial frame for a whole record at once, vectorised; a
second, independent method and the fast path for offline work).

Input increments are exact in the sense of :mod:`rotmod.revolution`: ``dtheta_b``
is the rotation vector of the body attitude change over the step and ``dv_b`` the
integral of specific force in the body frame at the start of the step (coning and
sculling already inside; raw rate integrals are converted by
:mod:`rotmod.increments`). Steps may be 1 ms or 2 s long.

NED step (Savage's split, Groves 2nd ed. §5.5 with exact increments):

    C_nb+ = exp(-w_in h) C_nb exp(dtheta_b)
    v+    = v + (I - [w_in h / 2 x]) C_nb dv_b + (g - (2 w_ie + w_en) x v_mid) h
    position by the trapezoid of v less j h^3 / 12 (j: the jerk from successive
    steps), Earth terms at the predicted mid-step

The inertial solver integrates ``dv_i/dt = C_ib f + G(r_i)``, ``dr_i/dt = v_i``
with the attitude ``C_ib = C_ib0 prod exp(dtheta_b)`` exact; the coupling through
gravitation (the Schuler loop) is solved by fixed-point iteration over short
windows. Vertical channel: ``"free"`` or ``"hold"`` (height held at its initial
value, as a barometer or a road map would; the free channel diverges with a time
constant of about 10 minutes).

References: P. G. Savage, *Strapdown Analytics*, 2000; Groves 2nd ed. ch. 5;
pyins ``strapdown.py``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from rotmod import earth
from rotmod.frames import cumulative_product, matrix_quat, quat_multiply, rotation_z, rotvec_matrix
from rotmod.types import NavState, NavTrack


def earth_rates(lat: float, alt: float, vn: float, ve: float) -> tuple[float, ...]:
    """The Earth terms of the NED mechanisation at one point, in scalars:
    ``(w_ie north, w_ie down, w_en north, east, down, g, R_N + h, R_E + h)`` (rad/s, m/s^2, m)
    at ``lat`` (rad), ``alt`` (m) and north and east velocity (m/s); ``w_ie`` has no east part."""
    rn, re, g = earth.radii_and_gravity_scalar(lat, alt)
    return (earth.RATE * math.cos(lat), -earth.RATE * math.sin(lat),
            ve / re, -vn / rn, -ve * math.tan(lat) / re, g, rn, re)


class Strapdown:
    """NED strapdown mechanisation stepping on body-frame increments."""

    def __init__(self, state: NavState, vertical: str = "free") -> None:
        if vertical not in ("free", "hold"):
            raise ValueError(f"vertical must be 'free' or 'hold', not {vertical!r}")
        self.t = float(state.t)
        self.lat = float(state.lat)
        self.lon = float(state.lon)
        self.alt = float(state.alt)
        self.v = np.array(state.velocity_n, dtype=float)
        self.C = state.c_nb.as_matrix()  # C_nb as a matrix inside the loop
        self.vertical = vertical
        self._alt_hold = self.alt
        if vertical == "hold":
            self.v[2] = 0.0
        self._rates_key: tuple[float, ...] = ()
        self._rates: tuple[float, ...] = ()
        self._accel_prev: tuple[float, float, float] | None = None  #: m/s^2, NED, over the last step
        self._dt_prev = 0.0

    @property
    def c_nb(self) -> Rotation:
        """The attitude ``C_nb``."""
        return Rotation.from_quat(matrix_quat(self.C))  # C is orthonormal by construction

    @c_nb.setter
    def c_nb(self, value: Rotation) -> None:
        self.C = value.as_matrix()

    @property
    def state(self) -> NavState:
        return NavState.from_matrix(self.t, self.lat, self.lon, self.alt, self.v.copy(), self.C)

    def rates_now(self) -> tuple[float, ...]:
        """:func:`earth_rates` at the solution now; kept while the solution does not change (the
        navigator asks for them before a step, which starts from them)."""
        key = (self.lat, self.alt, float(self.v[0]), float(self.v[1]))
        if key != self._rates_key:
            self._rates_key, self._rates = key, earth_rates(*key)
        return self._rates

    def correct(self, d_ned: NDArray, dv_n: NDArray, phi: NDArray) -> None:
        """Take estimated errors off the solution: position (NED m), velocity (m/s), attitude.

        All "estimated minus true"; ``phi`` (rad) as ``C_nb_est = (I - [phi x]) C_nb_true``.
        """
        rn, re, _ = earth.radii_and_gravity_scalar(self.lat, self.alt)
        self.lat -= d_ned[0] / rn
        self.lon -= d_ned[1] / (re * math.cos(self.lat))
        self.v = self.v - dv_n
        if self.vertical == "hold":
            self.v[2] = 0.0
        else:
            self.alt += d_ned[2]
        self.C = rotvec_matrix(np.asarray(phi, dtype=float)) @ self.C
        self._accel_prev = None  # a corrected velocity is no acceleration

    def step(self, dt: float, dtheta_b: ArrayLike, dv_b: ArrayLike, scroll_b: ArrayLike | None = None
             ) -> None:
        """Advance by ``dt`` s with increments over that step (rad, m/s, body frame).

        ``scroll_b`` (m, body frame at the start), where the step's specific force is known within
        it (sector increments, :mod:`rotmod.nav.sector_path`): its double integral less the
        trapezoid's ``dv_b dt / 2``, added to the displacement in place of the jerk term's guess.
        The new solution is in :attr:`state` (built on demand: it costs more than the step).
        """
        dtheta_b = np.asarray(dtheta_b, dtype=float)
        dv_b = np.asarray(dv_b, dtype=float)
        lat, alt, v = self.lat, self.alt, self.v
        vx, vy, vz = float(v[0]), float(v[1]), float(v[2])
        fx, fy, fz = (self.C @ dv_b).tolist()
        hold = self.vertical == "hold"

        def velocity(rates: tuple[float, ...], ux: float, uy: float, uz: float) -> tuple:
            """``v + f_n - (w_in h / 2) x f_n + (g - (2 w_ie + w_en) x u) h``, the Earth terms
            ``rates`` (:func:`earth_rates`) at a point where the velocity is ``u``, in scalars:
            numpy's per-call cost on 3-vectors is many times their arithmetic."""
            ie_x, ie_z, en_x, en_y, en_z, g, rn, re = rates
            wx, wy, wz = ie_x + en_x, en_y, ie_z + en_z  # w_in
            cx, cy, cz = 2.0 * ie_x + en_x, en_y, 2.0 * ie_z + en_z  # 2 w_ie + w_en
            h = 0.5 * dt
            nx = vx + fx - h * (wy * fz - wz * fy) - (cy * uz - cz * uy) * dt
            ny = vy + fy - h * (wz * fx - wx * fz) - (cz * ux - cx * uz) * dt
            nz = 0.0 if hold else vz + fz - h * (wx * fy - wy * fx) + (g - (cx * uy - cy * ux)) * dt
            return nx, ny, nz, rn, re, (wx, wy, wz)

        # predictor: Earth terms at the start
        px, py, pz, rn, re, _ = velocity(self.rates_now(), vx, vy, vz)
        mx, my, mz = 0.5 * (vx + px), 0.5 * (vy + py), 0.5 * (vz + pz)
        lat_mid = lat + 0.5 * dt * mx / rn
        alt_mid = alt - 0.5 * dt * mz
        # corrector: Earth terms at mid-step
        nx, ny, nz, rn, re, (wx, wy, wz) = velocity(earth_rates(lat_mid, alt_mid, mx, my), mx, my, mz)
        h = 0.5 * dt
        dr = [h * (vx + nx), h * (vy + ny), h * (vz + nz)]
        accel = ((nx - vx) / dt, (ny - vy) / dt, (nz - vz) / dt)
        if scroll_b is not None:
            sx, sy, sz = (self.C @ np.asarray(scroll_b, dtype=float)).tolist()
            dr = [dr[0] + sx, dr[1] + sy, dr[2] + (0.0 if hold else sz)]
        elif self._accel_prev is not None:
            # trapezoid plus the jerk term -j h^3/12 (exact for linear acceleration);
            # it matters for long per-revolution steps at low speed
            span, cube = 0.5 * (dt + self._dt_prev), dt**3 / 12.0
            for k in range(3):
                dr[k] -= (accel[k] - self._accel_prev[k]) / span * cube
        self._accel_prev, self._dt_prev = accel, dt
        self.lat = lat + dr[0] / rn
        self.lon = self.lon + dr[1] / (re * math.cos(lat_mid))
        self.alt = self._alt_hold if hold else alt - dr[2]
        self.v = np.array([nx, ny, nz])
        self.C = rotvec_matrix((-wx * dt, -wy * dt, -wz * dt)) @ self.C @ rotvec_matrix(dtheta_b)
        self.t += dt


def integrate(state: NavState, t: ArrayLike, dtheta_b: NDArray, dv_b: NDArray,
              vertical: str = "free") -> NavTrack:
    """Run :class:`Strapdown` over a record: ``t`` (n + 1,) step boundaries, increments (n, 3)."""
    t = np.asarray(t, dtype=float)
    sd = Strapdown(replace(state, t=float(t[0])), vertical)
    n = len(dtheta_b)
    lat = np.empty(n + 1)
    lon = np.empty(n + 1)
    alt = np.empty(n + 1)
    vel = np.empty((n + 1, 3))
    quat = np.empty((n + 1, 4))
    dts = np.diff(t)

    def record(i: int) -> None:
        lat[i], lon[i], alt[i] = sd.lat, sd.lon, sd.alt
        vel[i] = sd.v
        quat[i] = sd.c_nb.as_quat()

    record(0)
    for i in range(n):
        sd.step(dts[i], dtheta_b[i], dv_b[i])
        record(i + 1)
    return NavTrack(t, lat, lon, alt, vel, Rotation.from_quat(quat))


def integrate_batch(state: NavState, t: ArrayLike, dtheta_b: NDArray, dv_b: NDArray,
                    vertical: str = "free", window: float = 20.0, iterations: int = 4,
                    gravity_stride: int = 10) -> NavTrack:
    """Navigate a whole record in the inertial frame, vectorised.

    Same inputs and output as :func:`integrate`. The record is cut into ``window``
    s pieces; in each, the inertial velocity and position are cumulative sums given
    the gravitation along the previous iterate's path (``iterations`` passes; the
    Schuler coupling over 20 s is ~1e-4, so three passes reach rounding). Gravitation
    is evaluated every ``gravity_stride`` steps and interpolated (it changes by parts
    in 1e9 over that span). ``vertical="hold"`` removes the vertical component of
    each window's solution relative to the held height, once per iteration.
    """
    t = np.asarray(t, dtype=float)
    n = len(dtheta_b)
    h = np.diff(t)
    t0 = t[0]
    r_e0 = earth.lla_to_ecef(state.lat, state.lon, state.alt)
    c_en0 = earth.ned_to_ecef_rotation(state.lat, state.lon)
    w_ie = np.array([0.0, 0.0, earth.RATE])
    # ECI axes coincide with ECEF at t = 0 (as in imu_sim)
    c_ie0 = rotation_z(earth.RATE * t0)
    c_ib0 = c_ie0 * c_en0 * state.c_nb
    prefix = cumulative_product(Rotation.from_rotvec(dtheta_b)).as_quat()
    q_ib = quat_multiply(np.broadcast_to(c_ib0.as_quat(), (n + 1, 4)),
                         np.vstack([[0.0, 0.0, 0.0, 1.0], prefix]))
    c_ib = Rotation.from_quat(q_ib)
    f_i = c_ib[:-1].apply(dv_b)  # specific-force increments in ECI
    r_i = np.empty((n + 1, 3))
    v_i = np.empty((n + 1, 3))
    r_i[0] = c_ie0.apply(r_e0)
    v_i[0] = c_ie0.apply(c_en0.apply(state.velocity_n) + np.cross(w_ie, r_e0))
    t_mid = 0.5 * (t[:-1] + t[1:])
    edges = np.searchsorted(t, np.arange(t0, t[-1], window), side="left")
    edges = np.unique(np.concatenate([edges, [n]]))
    accel_prev = np.zeros(3)  # mean acceleration of the step before the window
    for a, b in zip(edges[:-1], edges[1:]):
        ra, va = r_i[a].copy(), v_i[a].copy()
        hh = h[a:b]
        tm = t_mid[a:b]
        r_guess = ra + np.outer(tm - t[a], va)
        for _ in range(iterations):
            g = _gravitation_i(r_guess, tm, gravity_stride)
            dv = f_i[a:b] + g * hh[:, None]
            v = va + np.vstack([np.zeros(3), np.cumsum(dv, axis=0)])
            dr = 0.5 * (v[:-1] + v[1:]) * hh[:, None]
            accel = dv / hh[:, None]
            jerk = np.zeros_like(accel)
            jerk[1:] = np.diff(accel, axis=0) / (0.5 * (hh[1:] + hh[:-1]))[:, None]
            if a > 0:
                jerk[0] = (accel[0] - accel_prev) / (0.5 * (hh[0] + h[a - 1]))
            dr -= jerk * (hh**3 / 12.0)[:, None]
            r = ra + np.vstack([np.zeros(3), np.cumsum(dr, axis=0)])
            if vertical == "hold":
                r, v = _hold_height(r, v, t[a:b + 1], state.alt)
            r_guess = 0.5 * (r[:-1] + r[1:])
        r_i[a:b + 1] = r
        v_i[a:b + 1] = v
        accel_prev = accel[-1]
    c_ei = rotation_z(-earth.RATE * t)
    r_e = c_ei.apply(r_i)
    v_e = c_ei.apply(v_i) - np.cross(w_ie, r_e)
    lat, lon, alt = earth.ecef_to_lla(r_e)
    c_ne = earth.ned_to_ecef_rotation(lat, lon).inv()
    q_nb = quat_multiply(quat_multiply(c_ne.as_quat(), c_ei.as_quat()), q_ib)
    return NavTrack(t, lat, lon, alt, c_ne.apply(v_e), Rotation.from_quat(q_nb))


def _gravitation_i(r_i: NDArray, t: NDArray, stride: int) -> NDArray:
    """Gravitation at inertial positions ``r_i`` and times ``t``, every ``stride``-th exactly."""
    n = len(t)
    idx = np.unique(np.concatenate([np.arange(0, n, stride), [n - 1]]))
    c = rotation_z(earth.RATE * t[idx])
    g_idx = c.apply(earth.gravitation_ecef(c.inv().apply(r_i[idx])))
    if len(idx) == n:
        return g_idx
    return np.stack([np.interp(t, t[idx], g_idx[:, k]) for k in range(3)], axis=-1)


def _hold_height(r_i: NDArray, v_i: NDArray, t: NDArray, alt: float) -> tuple[NDArray, NDArray]:
    """Project inertial positions onto the held height and remove the vertical velocity."""
    c_ei = rotation_z(-earth.RATE * t)
    r_e = c_ei.apply(r_i)
    lat, lon, h = earth.ecef_to_lla(r_e)
    r_e_fixed = earth.lla_to_ecef(lat, lon, np.full_like(h, alt))
    up = -earth.down_ecef(lat, lon)
    w_ie = np.array([0.0, 0.0, earth.RATE])
    v_e = c_ei.apply(v_i) - np.cross(w_ie, r_e)
    v_e -= up * np.sum(v_e * up, axis=1)[:, None]
    c_ie = c_ei.inv()
    return c_ie.apply(r_e_fixed), c_ie.apply(v_e + np.cross(w_ie, r_e_fixed))
