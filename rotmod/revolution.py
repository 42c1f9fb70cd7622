"""Revolution processing: the algorithm the module firmware runs, as functions on arrays.

Holds the cut schedule (:func:`make_cuts`: index pulses plus stall cuts), the
split of the sample that straddles a cut (:func:`split_sample`), the exact
composition of a run of increments (:func:`compose`), the per-revolution
demodulated increments (:func:`revolution_increments`), index pulses derived from
the axis gyro for modules without an index sensor (:func:`pulses_from_axis_gyro`),
and two methods kept for comparison: the source paper's point-sample mode
(:func:`point_sample_increments`) and the naive sum of rotated samples
(:func:`naive_increments`).

The demodulated increment of a revolution from cut a to cut b is, with ``R_S`` the
exactly composed sensor rotation and ``dv_S`` the velocity increment in the sensor
frame at cut a,

    R_M   = Rz(phi_a) R_S Rz(-phi_b)              (mount frame at the start)
    dtheta_m = rotvec(R_M) + (0, 0, phi_b - phi_a)   (axis component holds the turn)
    dv_m  = Rz(phi_a) dv_S

where ``phi`` is the modulation angle at the cut: exactly ``index_angle + 2 pi n``
at an index pulse. Composing sample by sample in the mount frame telescopes to the
same product, so within a revolution the per-sample angles cancel; they matter only
at cuts that are not index pulses (stall cuts) and for the two comparison methods.
Errors fixed in the sensor frame are rotated through a full turn by ``R_S`` and so
integrate to zero on the axes perpendicular to the rotation (DESIGN §2).

Units: s, rad, m/s. Frames: s sensor, m mount (z = rotation axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from rotmod.frames import cumulative_product, rotation_z
from rotmod.imu_sim import ImuSamples
from rotmod.rotation import IndexPulses

TWO_PI = 2.0 * np.pi


@dataclass
class Cuts:
    """Where the sample stream is cut into increments.

    ``t`` instants (s, increasing); ``angle`` the modulation angle there (rad);
    ``is_pulse`` True at index pulses (angle exact), False at stall cuts (angle
    estimated).
    """

    t: NDArray
    angle: NDArray
    is_pulse: NDArray

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class RevolutionIncrements:
    """Per-revolution (per-cut-interval) increments, arrays over increments."""

    t0: NDArray  #: start cut, s
    t1: NDArray  #: end cut, s
    dtheta_m: NDArray  #: demodulated rotation increment, mount frame at t0, rad; z holds the turn
    dv_m: NDArray  #: velocity increment, mount frame at t0, m/s
    turn: NDArray  #: modulation angle travelled phi1 - phi0, rad
    sum_dtheta_s: NDArray  #: plain sensor-frame sum of rotation increments, rad
    sum_dv_s: NDArray  #: plain sensor-frame sum of velocity increments, m/s
    n_samples: NDArray  #: samples (or parts of samples) contributing
    full: NDArray  #: both ends are index pulses
    end_pulse: NDArray  #: the increment ends at an index pulse
    saturated: NDArray  #: a contributing sample saturated

    def __len__(self) -> int:
        return len(self.t0)

    @property
    def duration(self) -> NDArray:
        return self.t1 - self.t0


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


def _split_stream(samples: ImuSamples, cut_t: NDArray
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


def revolution_increments(samples: ImuSamples, cuts: Cuts) -> RevolutionIncrements:
    """Demodulated increments between consecutive cuts (see the module docstring).

    Vectorised over the whole stream: one prefix product of all sub-sample rotations,
    then each revolution's rotation is ``P_a^-1 P_b`` (an exact relative product) and
    its velocity increment ``P_a^-1 (V_b - V_a)`` with ``V`` the running sum of
    ``P_k dv_k``.
    """
    th, dv, _times, src, cb = _split_stream(samples, cuts.t)
    prefix = cumulative_product(Rotation.from_rotvec(th))
    p = Rotation.concatenate([Rotation.identity(), prefix])  # attitude at each boundary
    v_cum = np.vstack([np.zeros(3), np.cumsum(p[:-1].apply(dv), axis=0)])
    th_cum = np.vstack([np.zeros(3), np.cumsum(th, axis=0)])
    dv_cum = np.vstack([np.zeros(3), np.cumsum(dv, axis=0)])
    a, b = cb[:-1], cb[1:]
    pa_inv = p[a].inv()
    r_s = pa_inv * p[b]
    dv_s = pa_inv.apply(v_cum[b] - v_cum[a])
    phi_a, phi_b = cuts.angle[:-1], cuts.angle[1:]
    r_m = rotation_z(phi_a) * r_s * rotation_z(-phi_b)
    turn = phi_b - phi_a
    dtheta_m = r_m.as_rotvec()
    dtheta_m[:, 2] += turn
    sat_cum = np.concatenate([[0], np.cumsum(samples.saturated[src])])
    return RevolutionIncrements(
        t0=cuts.t[:-1].copy(), t1=cuts.t[1:].copy(), dtheta_m=dtheta_m,
        dv_m=rotation_z(phi_a).apply(dv_s), turn=turn,
        sum_dtheta_s=th_cum[b] - th_cum[a], sum_dv_s=dv_cum[b] - dv_cum[a],
        n_samples=b - a, full=cuts.is_pulse[:-1] & cuts.is_pulse[1:], end_pulse=cuts.is_pulse[1:].copy(),
        saturated=(sat_cum[b] - sat_cum[a]) > 0)


def single_increment(samples: ImuSamples, t0: float, t1: float, phi0: float, phi1: float
                     ) -> RevolutionIncrements:
    """One increment from ``t0`` to ``t1`` composed sample by sample (streaming form).

    The firmware's form of :func:`revolution_increments`: it touches only the samples
    of one revolution and composes them with :func:`compose`.
    """
    t = samples.t
    k0 = int(np.searchsorted(t, t0, side="right") - 1)
    k1 = int(np.searchsorted(t, t1, side="right") - 1)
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
    r_m = rotation_z(phi0) * r_s * rotation_z(-phi1)
    dtheta_m = r_m.as_rotvec()
    dtheta_m[2] += phi1 - phi0
    return RevolutionIncrements(
        t0=np.array([t0]), t1=np.array([t1]), dtheta_m=dtheta_m[None],
        dv_m=rotation_z(phi0).apply(dv_s)[None], turn=np.array([phi1 - phi0]),
        sum_dtheta_s=th.sum(axis=0)[None], sum_dv_s=dvs.sum(axis=0)[None],
        n_samples=np.array([len(th)]), full=np.array([True]), end_pulse=np.array([True]),
        saturated=np.array([bool(samples.saturated[k0:k1 + 1].any())]))


def pulses_from_axis_gyro(samples: ImuSamples, phi0: float = 0.0, index_angle: float = 0.0
                          ) -> IndexPulses:
    """Index events for a module without an index sensor: one integrated turn of the axis gyro.

    ``phi0`` is the angle assumed at the first sample. The instant within a sample is
    interpolated linearly in the sample's rotation. Such cuts are defined by the gyro,
    so revolution closure cannot calibrate that gyro (DESIGN §2).
    """
    g = phi0 + np.concatenate([[0.0], np.cumsum(samples.dtheta[:, 2])])
    k = np.floor((g - index_angle) / TWO_PI)
    idx = np.nonzero(np.diff(k))[0]
    direction = np.sign(k[idx + 1] - k[idx]).astype(int)
    turn = np.where(direction > 0, k[idx + 1], k[idx]).astype(int)
    target = index_angle + TWO_PI * turn
    frac = (target - g[idx]) / (g[idx + 1] - g[idx])
    t = samples.t[idx] + frac * (samples.t[idx + 1] - samples.t[idx])
    return IndexPulses(t=t, direction=direction, turn=turn)


def make_cuts(samples: ImuSamples, pulses: IndexPulses, index_angle: float = 0.0,
              stall_timeout: float = np.inf, angle_source: str = "gyro",
              encoder: NDArray | None = None, standstill_rate: float = np.deg2rad(0.3),
              start: tuple[float, float] | None = None, angle_quantum: float = 0.0) -> Cuts:
    """The cut schedule: every index pulse, plus stall cuts when no pulse comes in time.

    After ``stall_timeout`` s without a pulse a stall cut is made, and again every
    ``stall_timeout`` s, so that partial increments keep flowing. Their angle comes
    from ``angle_source``: ``"encoder"`` (``encoder`` angles at the sample boundaries),
    ``"gyro"`` (the axis gyro integrated since the last cut, normalised by the last
    full revolution so that a revolution is one turn, and held when its mean rate over
    the stall interval is below ``standstill_rate``, rad/s) or ``"time"`` (the last
    revolution's mean rate, never beyond the next mark). All are causal: only data up
    to the cut are used, as in the firmware. Cuts are limited to the sample stream.
    ``start = (t, angle)`` opens the schedule before the first pulse with a known
    angle (for instance from :func:`angle_from_gravity`); the turn counts of the
    pulses are then re-based on it. ``angle_quantum`` (rad) rounds the stall-cut
    angles to the grid the module reports them on (index marks lie on it exactly).
    """
    t_lo, t_hi = samples.t[0], samples.t[-1]
    inside = (pulses.t > t_lo) & (pulses.t < t_hi)
    pt = pulses.t[inside]
    pang = index_angle + TWO_PI * pulses.turn[inside]
    start_pulse = True
    if start is not None and angle_quantum > 0.0:
        start = (start[0], round(start[1] / angle_quantum) * angle_quantum)
    if start is not None:
        if len(pt) and pt[0] <= start[0]:
            raise ValueError("start must come before the first index pulse")
        if len(pt):
            # the first mark reached from the start angle in the pulse's direction
            d = pulses.direction[inside][0]
            m = np.ceil((start[1] - index_angle) / TWO_PI) if d > 0 else \
                np.floor((start[1] - index_angle) / TWO_PI)
            pang = pang - pang[0] + index_angle + TWO_PI * m
        pt = np.concatenate([[start[0]], pt])
        pang = np.concatenate([[start[1]], pang])
        start_pulse = False
    if len(pt) == 0:
        raise ValueError("no index pulse within the sample stream")
    gyro_cum = np.concatenate([[0.0], np.cumsum(samples.dtheta[:, 2])])

    def gyro_at(tq: float) -> float:
        return float(np.interp(tq, samples.t, gyro_cum))

    min_gap = 2.0 * float(np.max(samples.dt))  # keep a stall cut out of the pulse's sample
    times, angles, is_pulse = [pt[0]], [pang[0]], [start_pulse]
    norm, rate = 1.0, 0.0  # gyro normaliser and mean rate of the last full revolution
    for j in range(1, len(pt) + 1):
        t_next = pt[j] if j < len(pt) else t_hi
        while t_next - (times[-1] + stall_timeout) > min_gap:
            tc = times[-1] + stall_timeout
            if angle_source == "encoder":
                if encoder is None:
                    raise ValueError("angle_source='encoder' needs encoder angles")
                ang = float(np.interp(tc, samples.t, encoder))
            elif angle_source == "gyro":
                turned = norm * (gyro_at(tc) - gyro_at(times[-1]))
                # standstill: below this rate the wheel or motor is taken as stopped, so
                # the gyro bias and the Earth rate are not mistaken for rotation
                ang = angles[-1] + (turned if abs(turned) > standstill_rate * stall_timeout else 0.0)
            elif angle_source == "time":
                step = np.clip(rate * stall_timeout, -0.999 * TWO_PI, 0.999 * TWO_PI)
                ang = angles[-1] + float(step)
            else:
                raise ValueError(f"unknown angle source {angle_source!r}")
            if angle_quantum > 0.0:
                ang = round(ang / angle_quantum) * angle_quantum
            times.append(tc)
            angles.append(ang)
            is_pulse.append(False)
        if j == len(pt):
            break
        if is_pulse[-1] and pang[j] != angles[-1]:
            turned = gyro_at(pt[j]) - gyro_at(times[-1])
            if turned != 0.0:
                norm = (pang[j] - angles[-1]) / turned
            rate = (pang[j] - angles[-1]) / (pt[j] - times[-1])
        times.append(pt[j])
        angles.append(pang[j])
        is_pulse.append(True)
    return Cuts(np.array(times), np.array(angles), np.array(is_pulse))


def angle_from_gravity(f_s: NDArray, f_m: NDArray) -> float:
    """Modulation angle (rad) from a mean specific force seen in the sensor frame.

    ``f_s`` is measured (m/s^2, sensor frame) and ``f_m`` the same force expected in
    the mount frame; on a horizontal axle their components perpendicular to the axis
    differ by the rotation ``Rz(phi)``. Off by the vehicle's tilt about the axis.
    """
    return float(np.arctan2(f_m[1], f_m[0]) - np.arctan2(f_s[1], f_s[0]))


def modulation_angle(samples: ImuSamples, cuts: Cuts, source: str = "gyro",
                     encoder: NDArray | None = None) -> NDArray:
    """The modulation angle at every sample boundary, between consecutive cuts.

    ``"encoder"``: the encoder angles; ``"gyro"``: the axis gyro integral scaled so
    that it runs exactly from one cut angle to the next; ``"time"``: linear in time
    between cuts. Boundaries outside the first and last cut take the nearest cut angle.
    Used by the comparison methods; the demodulation itself needs angles only at cuts.
    """
    t = samples.t
    if source == "encoder":
        if encoder is None:
            raise ValueError("source='encoder' needs encoder angles")
        return np.asarray(encoder, dtype=float)
    if source == "time":
        return np.interp(t, cuts.t, cuts.angle)
    if source != "gyro":
        raise ValueError(f"unknown angle source {source!r}")
    g = np.concatenate([[0.0], np.cumsum(samples.dtheta[:, 2])])
    gc = np.interp(cuts.t, t, g)
    j = np.clip(np.searchsorted(cuts.t, t, side="right") - 1, 0, len(cuts) - 2)
    span = gc[j + 1] - gc[j]
    frac = np.where(np.abs(span) > 0, (g - gc[j]) / np.where(span == 0, 1.0, span),
                    (t - cuts.t[j]) / (cuts.t[j + 1] - cuts.t[j]))
    frac = np.clip(frac, 0.0, 1.0)
    return cuts.angle[j] + frac * (cuts.angle[j + 1] - cuts.angle[j])


def naive_increments(samples: ImuSamples, cuts: Cuts, phi: NDArray) -> RevolutionIncrements:
    """The naive method: a plain sum of samples rotated into the mount frame.

    ``phi`` is the modulation angle at each sample boundary; each sample is rotated
    by ``Rz(phi)`` at its start and summed. Ignores the rotation of the frame within
    the revolution (no composition): kept to show why exact composition is needed.
    """
    th, dv, times, _src, cb = _split_stream(samples, cuts.t)
    phi_sub = np.interp(times[:-1], samples.t, phi)
    rz = rotation_z(phi_sub)
    th_cum = np.vstack([np.zeros(3), np.cumsum(rz.apply(th), axis=0)])
    dv_cum = np.vstack([np.zeros(3), np.cumsum(rz.apply(dv), axis=0)])
    a, b = cb[:-1], cb[1:]
    exact = revolution_increments(samples, cuts)
    exact.dtheta_m = th_cum[b] - th_cum[a]
    exact.dv_m = dv_cum[b] - dv_cum[a]
    return exact


def point_sample_increments(samples: ImuSamples, cuts: Cuts) -> RevolutionIncrements:
    """The source paper's point-sample mode, for comparison.

    For each full revolution: the sample at the index instant, corrected
    by the revolution-mean of the perpendicular axes (their bias estimate), rotated
    into the mount frame by the index angle and multiplied by the period. The axis
    component keeps the modulation turn, as in :func:`revolution_increments`.
    """
    exact = revolution_increments(samples, cuts)
    T = exact.duration[:, None]
    # the sample holding the index instant, read in the sensor frame at that instant:
    # a velocity increment is referred to its interval's start frame, so the force
    # is turned on by the rotation up to the instant (else it lags half a sample)
    k = np.clip(np.searchsorted(samples.t, exact.t0, side="right") - 1, 0, len(samples) - 1)
    g = ((exact.t0 - samples.t[k]) / samples.dt[k])[:, None]
    w_idx = samples.dtheta[k] / samples.dt[k][:, None]
    f_idx = Rotation.from_rotvec(g * samples.dtheta[k]).inv().apply(samples.dv[k]) / samples.dt[k][:, None]
    perp = np.array([1.0, 1.0, 0.0])
    w_c = w_idx - perp * exact.sum_dtheta_s / T
    f_c = f_idx - perp * exact.sum_dv_s / T
    rz = rotation_z(cuts.angle[:-1])
    exact.dtheta_m = rz.apply(w_c) * T
    exact.dv_m = rz.apply(f_c) * T
    return exact
