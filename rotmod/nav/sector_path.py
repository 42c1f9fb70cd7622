"""The path within an increment from its sectors: the navigation between full revolutions.

Holds :class:`SectorPath` (the mount's rotation, velocity change and displacement at each sector's
end, in the mount frame at the increment's start) and :func:`sector_states` (the navigation states
at those ends from the state at the start).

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
from rotmod.types import NavState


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
