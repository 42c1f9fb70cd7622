"""Demodulation: exact composition of a revolution's samples into the mount frame.

Holds the split of the sample that straddles a cut (:func:`split_sample`), the
exact composition of a run of increments (:func:`compose`), the one demodulation
formula (:func:`demodulate`), the increments between consecutive cuts of a whole
record (:func:`revolution_increments`, vectorised) and of one revolution
(:func:`single_increment`, the firmware's streaming form), and the wheel's angle at
rest from gravity (:func:`angle_from_gravity`).

The demodulated increment of a revolution from cut a to cut b is, with ``R_S`` the
exactly composed sensor rotation and ``dv_S`` the velocity increment in the sensor
frame at cut a,

    R_M   = Rz(phi_a) R_S Rz(-phi_b)              (mount frame at the start)
    dtheta_m = rotvec(R_M) + (0, 0, phi_b - phi_a)   (axis component holds the turn)
    dv_m  = Rz(phi_a) dv_S

where ``phi`` is the modulation angle at the cut: exactly ``index_angle + 2 pi n``
at an index pulse. Composing sample by sample in the mount frame telescopes to the
same product, so within a revolution the per-sample angles cancel; they matter only
at cuts that are not index pulses (stall cuts). Errors fixed in the sensor frame are
rotated through a full turn by ``R_S`` and so integrate to zero on the axes
perpendicular to the rotation (docs/design.md, The physics).

Units: s, rad, m/s. Frames: s sensor, m mount (z = rotation axis).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from rotmod.frames import cumulative_product, rotation_z
from rotmod.revolution.cuts import Cuts
from rotmod.types import ImuSamples, Increment, Increments


def split_sample(dtheta: NDArray, dv: NDArray, g: float | NDArray, slope: ArrayLike | None = None
                 ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Split a sample at fraction ``g`` of its interval.

    The body rate is modelled as linear over the sample, ``w(t) = a + b t``, with
    ``slope = b h^2`` (rad; by default zero: constant rate). Then the rotation up to
    the split is ``a gh + b (gh)^2 / 2 + (gh)^3 (a x b) / 12`` (Bortz, second order)
    with ``a h = dtheta - slope / 2``, and the rest is whatever recomposes the sample
    exactly. A constant-rate split misplaces the frame at the cut by ``~h^2``: on a
    wheel in a corner (spin plus yaw, a coning motion) that is 5e-6 rad a revolution
    at 100 Hz, which revolution closure would read as a bias.
    Returns ``(dtheta_before, dv_before, dtheta_after, dv_after)``: the first part in
    the sensor frame at the sample start, the second in the frame at the split
    instant. The parts recompose exactly to the sample:
    ``exp(before) exp(after) = exp(dtheta)`` and ``dv_before + R(before) dv_after = dv``.
    """
    g = np.asarray(g, dtype=float)[..., None]
    B = np.zeros_like(dtheta) if slope is None else np.asarray(slope, dtype=float)
    ah = dtheta - 0.5 * B
    th_b = g * ah + 0.5 * g**2 * B + g**3 / 12.0 * np.cross(ah, B)
    r_b = Rotation.from_rotvec(th_b)
    th_a = (r_b.inv() * Rotation.from_rotvec(dtheta)).as_rotvec()
    dv_b = g * dv
    dv_a = r_b.inv().apply((1.0 - g) * dv)
    return th_b, dv_b, th_a, dv_a


def compose(dtheta: NDArray, dv: NDArray) -> tuple[Rotation, NDArray]:
    """Exact composition of a run of increments.

    ``dtheta`` (n, 3) rotation vectors and ``dv`` (n, 3) velocity increments, each in
    the sensor frame at the start of its own interval. Returns the rotation from the
    frame at the start of the run to the frame at its end, and the velocity increment
    in the frame at the start of the run.
    """
    r = Rotation.from_rotvec(dtheta)
    prefix = cumulative_product(r)  # R_0 ... R_k
    attitude_before = Rotation.concatenate([Rotation.identity(), prefix[:-1]])
    return prefix[-1], attitude_before.apply(dv).sum(axis=0)


def demodulate(phi_a: ArrayLike, phi_b: ArrayLike, r_s: Rotation, dv_s: NDArray
               ) -> tuple[NDArray, NDArray]:
    """The mount-frame increment of a sensor rotation ``r_s`` and velocity ``dv_s`` between cuts.

    ``phi_a``, ``phi_b`` (rad) are the modulation angles at the two cuts (scalars or
    arrays matching ``r_s``); see the module docstring for the formula.
    """
    dtheta_m = (rotation_z(phi_a) * r_s * rotation_z(-np.asarray(phi_b))).as_rotvec()
    dtheta_m[..., 2] += np.asarray(phi_b) - np.asarray(phi_a)
    return dtheta_m, rotation_z(phi_a).apply(dv_s)


def _rate_slope(dtheta: NDArray, k: int) -> NDArray:
    """``b h^2`` of the linear rate model over sample ``k`` from its neighbours, rad.

    A central difference of the neighbouring increments (body-frame rates need no
    frame change); one-sided at the ends of the stream, zero for a lone sample.
    """
    n = len(dtheta)
    lo, hi = max(k - 1, 0), min(k + 1, n - 1)
    if hi == lo:
        return np.zeros(3)
    return (dtheta[hi] - dtheta[lo]) / (hi - lo)


def split_stream(samples: ImuSamples, cut_t: NDArray
                  ) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """Samples with every cut-straddling sample split in two.

    Returns sub-sample ``dtheta``, ``dv``, boundary times (len + 1), the sub-sample's
    source sample index, and for each cut the index of the sub-sample boundary at it.
    """
    t = samples.t
    if np.any(cut_t < t[0]) or np.any(cut_t > t[-1]):
        raise ValueError("a cut lies outside the sample stream")
    k = np.minimum(np.searchsorted(t, cut_t, side="right") - 1, len(samples) - 1)
    g = (cut_t - t[k]) / (t[k + 1] - t[k])
    end = g >= 1.0 - 1e-12
    k = np.where(end, k + 1, k)
    g = np.where(end, 0.0, g)
    on_edge = g <= 1e-12  # a cut on a sample boundary needs no split
    th_list, dv_list, src_list = [], [], []
    times = [t[:1]]
    start = 0
    n_cuts = len(cut_t)
    cut_boundary = np.empty(n_cuts, dtype=int)
    out_len = 0
    for i in range(n_cuts):
        ki = int(k[i])
        # whole samples before this one
        th_list.append(samples.dtheta[start:ki])
        dv_list.append(samples.dv[start:ki])
        src_list.append(np.arange(start, ki))
        times.append(t[start + 1:ki + 1])
        out_len += ki - start
        if on_edge[i]:
            cut_boundary[i] = out_len
            start = ki
            continue
        if i > 0 and k[i - 1] == ki and not on_edge[i - 1]:
            raise ValueError("two cuts fall within one sample; lower the stall rate")
        tb, vb, ta, va = split_sample(samples.dtheta[ki], samples.dv[ki], g[i],
                                      _rate_slope(samples.dtheta, ki))
        th_list += [tb[None], ta[None]]
        dv_list += [vb[None], va[None]]
        src_list.append(np.array([ki, ki]))
        times.append(np.array([cut_t[i], t[ki + 1]]))
        cut_boundary[i] = out_len + 1
        out_len += 2
        start = ki + 1
    th_list.append(samples.dtheta[start:])
    dv_list.append(samples.dv[start:])
    src_list.append(np.arange(start, len(samples)))
    times.append(t[start + 1:])
    return (np.concatenate(th_list), np.concatenate(dv_list), np.concatenate(times),
            np.concatenate(src_list), cut_boundary)


def revolution_increments(samples: ImuSamples, cuts: Cuts) -> Increments:
    """Demodulated increments between consecutive cuts (see the module docstring).

    Vectorised over the whole stream: one prefix product of all sub-sample rotations,
    then each revolution's rotation is ``P_a^-1 P_b`` (an exact relative product) and
    its velocity increment ``P_a^-1 (V_b - V_a)`` with ``V`` the running sum of
    ``P_k dv_k``.
    """
    th, dv, _times, src, cb = split_stream(samples, cuts.t)
    prefix = cumulative_product(Rotation.from_rotvec(th))
    p = Rotation.concatenate([Rotation.identity(), prefix])  # attitude at each boundary
    v_cum = np.vstack([np.zeros(3), np.cumsum(p[:-1].apply(dv), axis=0)])
    th_cum = np.vstack([np.zeros(3), np.cumsum(th, axis=0)])
    dv_cum = np.vstack([np.zeros(3), np.cumsum(dv, axis=0)])
    a, b = cb[:-1], cb[1:]
    pa_inv = p[a].inv()
    dv_s = pa_inv.apply(v_cum[b] - v_cum[a])
    dtheta_m, dv_m = demodulate(cuts.angle[:-1], cuts.angle[1:], pa_inv * p[b], dv_s)
    sat_cum = np.concatenate([[0], np.cumsum(samples.saturated[src])])
    turn = cuts.angle[1:] - cuts.angle[:-1]
    n = len(cuts) - 1
    return Increments(
        seq=np.arange(1, n + 1), t0=cuts.t[:-1].copy(), t1=cuts.t[1:].copy(), turn=turn,
        angle1=cuts.angle[1:].copy(), dtheta_m=dtheta_m, dv_m=dv_m,
        sum_dtheta_s=th_cum[b] - th_cum[a], sum_dv_s=dv_cum[b] - dv_cum[a], n_samples=b - a,
        full=cuts.is_pulse[:-1] & cuts.is_pulse[1:], end_pulse=cuts.is_pulse[1:].copy(),
        saturated=(sat_cum[b] - sat_cum[a]) > 0,
        stopped=~cuts.is_pulse[1:] & (turn == 0.0) & cuts.rotating, merged=np.ones(n, dtype=int))


def single_increment(samples: ImuSamples, t0: float, t1: float, phi0: float, phi1: float,
                     seq: int = 1) -> Increment:
    """One increment from ``t0`` to ``t1`` composed sample by sample (streaming form).

    The firmware's form of :func:`revolution_increments`: it touches only the samples
    of one revolution and composes them with :func:`compose`. The flags that depend
    on the cuts (``full``, ``end_pulse``, ``stopped``) are the caller's to set.
    """
    t = samples.t
    k0 = int(np.searchsorted(t, t0, side="right") - 1)
    k1 = min(int(np.searchsorted(t, t1, side="right") - 1), len(t) - 2)  # t1 may be the last boundary
    g0 = (t0 - t[k0]) / (t[k0 + 1] - t[k0])
    g1 = (t1 - t[k1]) / (t[k1 + 1] - t[k1])
    _, _, th_first, dv_first = split_sample(samples.dtheta[k0], samples.dv[k0], g0,
                                            _rate_slope(samples.dtheta, k0))
    if k1 == k0:
        raise ValueError("increment shorter than one sample")
    th_last, dv_last, _, _ = split_sample(samples.dtheta[k1], samples.dv[k1], g1,
                                          _rate_slope(samples.dtheta, k1))
    th = np.vstack([th_first[None], samples.dtheta[k0 + 1:k1], th_last[None]])
    dvs = np.vstack([dv_first[None], samples.dv[k0 + 1:k1], dv_last[None]])
    r_s, dv_s = compose(th, dvs)
    dtheta_m, dv_m = demodulate(phi0, phi1, r_s, dv_s)
    return Increment(
        seq=seq, t0=float(t0), t1=float(t1), turn=float(phi1 - phi0), angle1=float(phi1),
        dtheta_m=dtheta_m, dv_m=dv_m, sum_dtheta_s=th.sum(axis=0), sum_dv_s=dvs.sum(axis=0),
        n_samples=len(th), saturated=bool(samples.saturated[k0:k1 + 1].any()))


def angle_from_gravity(f_s: NDArray, f_m: NDArray) -> float:
    """Modulation angle (rad) from a mean specific force seen in the sensor frame.

    ``f_s`` is measured (m/s^2, sensor frame) and ``f_m`` the same force expected in
    the mount frame; on a horizontal axle their components perpendicular to the axis
    differ by the rotation ``Rz(phi)``. Off by the vehicle's tilt about the axis.
    """
    return float(np.arctan2(f_m[1], f_m[0]) - np.arctan2(f_s[1], f_s[0]))


def start_angle_from_gravity(samples: ImuSamples, c_bm: Rotation, gravity: float, period: float) -> float:
    """The modulation angle at rest (rad) from the mean specific force of the first ``period`` s.

    What a module on a horizontal axle does at power-up: the force expected in the
    mount frame is the gravity reaction ``(0, 0, -g)`` of a level vehicle turned into
    it by ``c_bm``. Off by the vehicle's tilt about the axis and by the accelerometer
    biases across it (``b / g`` rad).
    """
    t = samples.t
    n0 = min(max(int(np.searchsorted(t, t[0] + period)), 1), len(samples))
    f_s = samples.dv[:n0].sum(axis=0) / (t[n0] - t[0])
    f_m = c_bm.inv().apply(np.array([0.0, 0.0, -gravity]))
    return angle_from_gravity(f_s, f_m)


def angle_while_turning(samples: ImuSamples, c_bm: Rotation, period: float) -> float:
    """The modulation angle (rad) at the first sample of a wheel that may be turning (a module
    taking up its samples again after a gap): each sample's specific force over the first
    ``period`` s turned back into the first sample's axes by the axis gyro integrated since, then
    as :func:`start_angle_from_gravity`; off as it is, and by the vehicle's acceleration along
    its path over g (rad) on average over ``period``."""
    t = samples.t
    n0 = min(max(int(np.searchsorted(t, t[0] + period)), 1), len(samples))
    dz = samples.dtheta[:n0, 2]
    phi = np.cumsum(dz) - 0.5 * dz  # each sample's middle, from the first boundary
    f_s = Rotation.from_rotvec(np.outer(phi, [0.0, 0.0, 1.0])).apply(samples.dv[:n0]).sum(axis=0)
    return angle_from_gravity(f_s, c_bm.inv().apply(np.array([0.0, 0.0, -1.0])))
