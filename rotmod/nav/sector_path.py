"""The path within an increment from its sectors: the navigation between full revolutions.

Holds :class:`SectorPath` (the mount's rotation, velocity change and displacement at each sector's
end, in the mount frame at the increment's start) and :func:`sector_states` (the navigation states
at those ends from the state at the start); and :class:`ErrorMaps`, how constant sensor-frame gyro
errors reach a motor-turned platform's increment (:func:`increment_maps` from the whole increment,
:func:`error_maps` from its sectors, :func:`levelling_increments` the velocity changes to level on).

Over a whole revolution the increment itself is exact and its errors fixed in the sensor frame
cancel; within it they do not: a constant sensor-frame bias ``b`` reaches a piece that turned from
``phi`` by ``tau`` as ``M(phi, tau) b dt`` (:func:`rotmod.nav.ekf.sensor_to_mount`), which is taken
off each piece with the navigator's estimates. Each piece's state depends on the pieces up to it
only, so the host can write it as the piece arrives, a revolution before the increment that ends
it (:meth:`rotmod.nav.navigator.RevolutionNavigator.sector_state`). The displacement is the
trapezoid over each piece of the velocity at its ends:
its difference from the whole increment's trapezoid (``scroll``) is what a once-a-revolution
strapdown cannot see of a manoeuvre faster than the revolution (docs/design.md, "The physics").

Units: s, rad, m/s, m. Frames: m the mount frame at the increment's start, n NED.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from rotmod import earth
from rotmod.frames import cumulative_product
from rotmod.nav.ekf import sensor_to_mount
from rotmod.revolution.sectors import Sectors, vehicle_rotation
from rotmod.types import Increment, NavState


@dataclass
class SectorPath:
    """At each sector's end ``t`` (s from the increment's start): ``c_m0_m`` (m, 3, 3) the mount frame
    there in the one at the start, ``velocity`` (m, 3) the specific force's integral and
    ``displacement`` (m, 3) its double integral, both in the mount frame at the start."""

    t: NDArray
    c_m0_m: NDArray
    velocity: NDArray
    displacement: NDArray

    @property
    def scroll(self) -> NDArray:
        """The increment's double integral less its trapezoid ``v T / 2`` (m, mount frame at the start)."""
        return self.displacement[-1] - 0.5 * self.velocity[-1] * self.t[-1]


SUBSTEPS = 8  #: steps a piece is divided into where :func:`error_maps` follows the mount's turn within it


def _turn_maps(angle0: NDArray, turn: NDArray) -> NDArray:
    """:func:`rotmod.nav.ekf.sensor_to_mount` of many pieces at once, (..., 3, 3)."""
    a1 = angle0 + turn
    small = np.abs(turn) < 1e-9
    safe = np.where(small, 1.0, turn)
    ds = np.where(small, np.cos(angle0), (np.sin(a1) - np.sin(angle0)) / safe)
    dc = np.where(small, -np.sin(angle0), (np.cos(a1) - np.cos(angle0)) / safe)
    out = np.zeros((*np.shape(angle0), 3, 3))
    out[..., 0, 0] = out[..., 1, 1] = ds
    out[..., 0, 1], out[..., 1, 0] = dc, -dc
    out[..., 2, 2] = 1.0
    return out


def mean_wobble(angle0: NDArray, turn: NDArray, duration: NDArray) -> NDArray:
    """The mean over a piece of how far a constant sensor-frame rate has turned the frame so far:
    ``(1/T) int_0^T int_0^t Rz(phi(s)) ds dt`` (s; (..., 3, 3), the piece's start frame), ``phi``
    turning uniformly from ``angle0`` by ``turn`` (rad) over ``duration`` ``T`` (s): the tilt a
    rate ``b`` gives on average to the frame the piece's velocity change is summed in, per unit
    ``b`` (:func:`error_maps`). Arrays of pieces at once."""
    angle0, turn, duration = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                                   for x in (angle0, turn, duration)))
    small = np.abs(turn) < 1e-4
    safe = np.where(small, 1.0, turn)
    c0, s0, c1, s1 = np.cos(angle0), np.sin(angle0), np.cos(angle0 + turn), np.sin(angle0 + turn)
    k = duration / safe
    # (T / tau) [(C(phi_1) - C(phi_0)) / tau - S(phi_0)]: S = [[sin, cos], [-cos, sin]] integrates
    # Rz, C = [[-cos, sin], [-sin, -cos]] integrates S; for a small turn (T / 2) Rz(phi_0 + tau / 3)
    a = np.where(small, 0.5 * duration * np.cos(angle0 + turn / 3.0), k * ((c0 - c1) / safe - s0))
    b = np.where(small, -0.5 * duration * np.sin(angle0 + turn / 3.0), k * ((s1 - s0) / safe - c0))
    out = np.zeros((*angle0.shape, 3, 3))
    out[..., 0, 0] = out[..., 1, 1] = a
    out[..., 0, 1], out[..., 1, 0] = b, -b
    out[..., 2, 2] = 0.5 * duration
    return out


@dataclass(frozen=True)
class ErrorMaps:
    """How constant sensor-frame gyro errors reach an increment, mount frame at its start.

    A rate ``b`` (rad/s) adds ``rotation b T`` to its rotation (``T`` its duration) and
    ``velocity b`` to its velocity change; a spin tilt and axis scale ``m`` (rad/rad) add
    ``rotation_turn m turn`` and ``velocity_turn m``. The velocity change is summed in the frame
    the gyros integrate, which such an error turns on its way round: over a revolution turned
    uniformly the frame's mean tilt is ``b`` over the rate, fixed in the mount frame (at rest, a
    tilt the levelling would take for the vehicle's: :func:`levelling_increments`).
    :func:`increment_maps` gives them for a whole increment, :func:`error_maps` from its pieces."""

    rotation: NDArray  #: 3 x 3, per second of a sensor-frame rate
    rotation_turn: NDArray  #: 3 x 3, per rad of turn of a per-turn error
    velocity: NDArray  #: 3 x 3, m/s per rad/s
    velocity_turn: NDArray  #: 3 x 3, m/s per rad/rad


def increment_maps(angle0: float, turn: float, duration: float, dv_m: NDArray,
                   rotation: NDArray | None = None) -> ErrorMaps:
    """:class:`ErrorMaps` of an increment turned uniformly from ``angle0`` by ``turn`` (rad) over
    ``duration`` (s), its velocity change ``dv_m`` (m/s) taken as uniform over it; ``rotation`` its
    :func:`rotmod.nav.ekf.sensor_to_mount` where the caller has it. In scalars: every increment."""
    if abs(turn) < 1e-4:
        a = 0.5 * duration * math.cos(angle0 + turn / 3.0)
        b = -0.5 * duration * math.sin(angle0 + turn / 3.0)
    else:  # mean_wobble's
        c0, s0, a1 = math.cos(angle0), math.sin(angle0), angle0 + turn
        k = duration / turn
        a = k * ((c0 - math.cos(a1)) / turn - s0)
        b = k * ((math.sin(a1) - s0) / turn - c0)
    x, y, z = float(dv_m[0]), float(dv_m[1]), float(dv_m[2])
    # -[dv x] W with W = [[a, b, 0], [-b, a, 0], 0] (the axis's own column zero: _cross_axes)
    velocity = np.array([[-z * b, z * a, 0.0], [-z * a, -z * b, 0.0], [y * a + x * b, y * b - x * a, 0.0]])
    if rotation is None:
        rotation = sensor_to_mount(angle0, turn)
    return ErrorMaps(rotation, rotation, velocity, velocity * (turn / duration))


def _cross_axes(velocity_map: NDArray) -> NDArray:
    """A velocity map with the axis's own column zero: the axis gyro's error is closure's (not a
    filter state), and turns the frame about the axis by ``b T / 2`` on average, fixed in the mount
    frame: a tilt the levelling takes up, as it did before."""
    velocity_map[:, 2] = 0.0
    return velocity_map


def maps_of(inc: Increment) -> ErrorMaps:
    """:class:`ErrorMaps` of an increment: from its sectors where it has them, else as a whole."""
    if inc.sectors is not None:
        return error_maps(inc.sectors)
    return increment_maps(inc.angle1 - inc.turn, inc.turn, inc.duration, inc.dv_m)


def levelling_increments(incs: list[Increment]) -> NDArray:
    """The velocity changes (m/s, (n, 3), mount frame) of increments at rest to level on, each less
    what the gyros' cross-axis bias made of it (:class:`ErrorMaps`): that bias from the increments'
    own sensor-frame sums, over those that turned whole revolutions (there the modulation takes
    the vehicle's rotation out of the sums, and the spin tilt acts as a bias would). Without such
    increments, or without sums, as they are."""
    dv = np.array([x.dv_m for x in incs], dtype=float)
    whole = [k for k, x in enumerate(incs) if abs(x.turn) >= 2.0 * math.pi - 1e-6 and x.duration > 0.0
             and np.isfinite(x.sum_dtheta_s[:2]).all()]
    if not whole:
        return dv
    b = np.zeros(3)
    b[:2] = sum(np.asarray(incs[k].sum_dtheta_s[:2], dtype=float) for k in whole) / sum(incs[k].duration
                                                                                         for k in whole)
    for k, x in enumerate(incs):
        if x.duration > 0.0:
            dv[k] -= maps_of(x).velocity @ b
    return dv


def error_maps(s: Sectors) -> ErrorMaps:
    """:class:`ErrorMaps` of the pieces ``s``.

    Over a revolution the modulation cancels a constant sensor-frame error only where the mount
    did not rotate meanwhile: a vehicle that yaws at the revolution's own frequency (a weave, one a
    revolution) rectifies it, which the whole increment's ``M`` cannot show. Here the sensor's
    angle in each piece's start frame follows its whole rotation about the axis there (the turn
    and the mount's own), its rate interpolated between the pieces (:func:`_within`), in
    :data:`SUBSTEPS` steps a piece; the mount's rotation across the axis is carried halfway
    through each piece. In the velocity change the frame's tilt so far meets each step's share of
    its piece's velocity change (``-[dv x] W``)."""
    dt = np.asarray(s.t1 - s.t0, dtype=float)
    turn = np.asarray(s.turn, dtype=float)
    angle0 = np.asarray(s.angle1, dtype=float) - turn
    own = vehicle_rotation(s.dtheta_m, turn)
    across = own.copy()
    across[:, 2] = 0.0
    each = Rotation.from_rotvec(np.concatenate([own, 0.5 * across])).as_matrix().reshape(2, -1, 3, 3)
    before = np.empty_like(each[0])  # the mount frame at each piece's start (a few pieces: products in turn)
    before[0] = np.eye(3)
    for k in range(1, len(dt)):
        before[k] = before[k - 1] @ each[0, k - 1]
    halfway = before @ each[1]
    frac = np.arange(SUBSTEPS + 1) / SUBSTEPS
    # the sensor's angle in each piece's start frame: its rotation about the axis there is the turn and
    # the mount's own, smooth in time where each alone is not (a sector's angles are estimates, which
    # share a revolution's turn out among its sectors unevenly)
    angle = angle0[:, None] + _within(turn + own[:, 2], dt, frac)
    a0, swept = angle[:, :-1], np.diff(angle, axis=1)
    step = np.repeat(dt[:, None] / SUBSTEPS, SUBSTEPS, axis=1)
    carried = np.einsum("kij,knjl->knil", halfway, _turn_maps(a0, swept)).reshape(-1, 3, 3)
    local = np.einsum("kij,knjl->knil", halfway, mean_wobble(a0, swept, step)).reshape(-1, 3, 3)
    step, swept = step.ravel(), swept.ravel()
    dv0 = np.einsum("kij,kj->ki", before, np.asarray(s.dv_m, dtype=float))  # in the frame at the start
    dv_step = np.repeat(dv0 / SUBSTEPS, SUBSTEPS, axis=0)
    T, whole = float(dt.sum()), float(turn.sum())
    out = []
    for weight in (step, swept):  # a rate, and an error per turn of the sensor about its axis
        share = carried * weight[:, None, None]
        wobble = np.cumsum(share, axis=0) - share + local * (weight / step)[:, None, None]  # each step's mean
        out.append(-np.einsum("kij,kjl->il", _skew_stack(dv_step), wobble))
    velocity, velocity_turn = _cross_axes(out[0]), _cross_axes(out[1])
    return ErrorMaps(np.einsum("kij,k->ij", carried, step) / T,
                     np.einsum("kij,k->ij", carried, swept) / whole if abs(whole) > 1e-9 else carried[0],
                     velocity, velocity_turn)


def _within(about: NDArray, dt: NDArray, frac: NDArray) -> NDArray:
    """A rotation about the axis within each piece at fractions ``frac`` of it (rad,
    (m, len(frac))), from each piece's whole ``about`` (rad) over ``dt`` (s): a cubic in each piece
    that keeps its whole exact and takes at either end the rate there, interpolated to fourth order
    from the pieces' mean rates (``(7 (r_k + r_k+1) - r_k-1 - r_k+2) / 12``, the pieces beyond the
    ends extrapolated linearly)."""
    rate = about / dt
    if len(rate) < 2:
        return about[:, None] * frac
    d0, d1 = rate[1] - rate[0], rate[-1] - rate[-2]
    r = np.concatenate([[rate[0] - 2.0 * d0, rate[0] - d0], rate, [rate[-1] + d1, rate[-1] + 2.0 * d1]])
    ends = (7.0 * (r[1:-2] + r[2:-1]) - r[:-3] - r[3:]) / 12.0  # at the pieces' m + 1 ends
    s0, s1 = ends[:-1] * dt, ends[1:] * dt  # rad per piece: the slopes in f
    a, c = 0.5 * (s0 - s1), about - 0.5 * (s0 + s1)
    f = frac[None, :]
    return about[:, None] * f + a[:, None] * f * (1.0 - f) + c[:, None] * f * (1.0 - f) * (2.0 * f - 1.0)


def _skew_stack(v: NDArray) -> NDArray:
    """``[v x]`` of each row of ``v`` (n, 3): (n, 3, 3)."""
    out = np.zeros((len(v), 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return out


def sector_path(s: Sectors, t0: float, gyro_bias: NDArray, accel_bias: NDArray,
                axis_scale: float = 0.0, axis_bias: float = 0.0, per_turn: NDArray | None = None
                ) -> SectorPath:
    """The path of an increment starting at ``t0`` (s) from its sectors ``s`` (all of them, or the
    first few), their sensor-frame biases (rad/s, m/s^2) taken off each, and the axis component
    corrected by closure's estimate as the increment's is, ``(raw - b dt) / (1 + s)``; ``per_turn``
    (rad/rad, sensor frame) the filter's spin-axis tilt and axis scale, times each piece's turn."""
    dt = s.t1 - s.t0
    angle0 = s.angle1 - s.turn
    maps = np.array([sensor_to_mount(a, tau) for a, tau in zip(angle0, s.turn)])
    axis = (np.asarray(s.dtheta_m)[:, 2] - axis_bias * dt) / (1.0 + axis_scale)
    rot = vehicle_rotation(np.column_stack([np.asarray(s.dtheta_m)[:, :2], axis]), s.turn)
    rot -= (maps @ gyro_bias) * dt[:, None]
    if per_turn is not None:
        rot -= (maps @ per_turn) * np.asarray(s.turn)[:, None]
    dv = np.asarray(s.dv_m) - (maps @ accel_bias) * dt[:, None]
    prefix = cumulative_product(Rotation.from_rotvec(rot))
    before = Rotation.concatenate([Rotation.identity(), prefix])[:-1]
    step = before.apply(dv)  # each piece's velocity change in the frame at the start
    t = s.t1 - t0
    v_end = np.cumsum(step, axis=0)
    v_start = v_end - step
    displacement = np.cumsum(0.5 * (v_start + v_end) * dt[:, None], axis=0)
    return SectorPath(t, prefix.as_matrix().reshape(-1, 3, 3), v_end, displacement)


def sector_states(path: SectorPath, start: NavState, c_nb0: NDArray, c_bm: NDArray, hold_height: bool,
                  last: bool = False) -> list[NavState]:
    """The states at the ends of every sector but the last (whose end is the increment's; ``last``:
    that one too), from the ``start`` state with attitude matrix ``c_nb0``: ``r0 + v0 t + C_nm0 D +
    g t^2 / 2`` and ``v0 + C_nm0 V + g t`` (the Earth's rotation over a fraction of a revolution
    left out)."""
    rn, re, g = earth.radii_and_gravity_scalar(start.lat, start.alt)
    c_nm0 = c_nb0 @ c_bm
    v0 = np.asarray(start.velocity_n, dtype=float)
    gn = np.array([0.0, 0.0, g])
    out = []
    for k in range(len(path.t) - (0 if last else 1)):
        t = float(path.t[k])
        d = v0 * t + c_nm0 @ path.displacement[k] + 0.5 * gn * t * t
        v = v0 + c_nm0 @ path.velocity[k] + gn * t
        if hold_height:
            d[2], v[2] = 0.0, 0.0
        c_nb = c_nm0 @ path.c_m0_m[k] @ c_bm.T
        lon = start.lon + d[1] / (re * math.cos(start.lat))
        st = NavState.from_matrix(start.t + t, start.lat + d[0] / rn, lon, start.alt - d[2], v, c_nb)
        st.within = True
        if start.p_horizontal is not None:
            st.p_horizontal = start.p_horizontal
        out.append(st)
    return out
