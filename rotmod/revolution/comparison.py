"""Two revolution methods kept for comparison with exact composition.

Holds the source paper's point-sample mode (:func:`point_sample_increments`), the
naive sum of rotated samples (:func:`naive_increments`) and the modulation angle at
every sample that they need (:func:`modulation_angle`). Neither is used by the
module or the host: they show what the paper measured, and why exact composition is
needed (:mod:`rotmod.revolution.demodulation`).

Units: s, rad, m/s. Frames: s sensor, m mount (z = rotation axis).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from rotmod.frames import rotation_z
from rotmod.revolution.cuts import Cuts
from rotmod.revolution.demodulation import revolution_increments, split_stream
from rotmod.types import ImuSamples, Increments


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


def naive_increments(samples: ImuSamples, cuts: Cuts, phi: NDArray) -> Increments:
    """The naive method: a plain sum of samples rotated into the mount frame.

    ``phi`` is the modulation angle at each sample boundary; each sample is rotated
    by ``Rz(phi)`` at its start and summed. Ignores the rotation of the frame within
    the revolution (no composition): kept to show why exact composition is needed.
    """
    th, dv, times, _src, cb = split_stream(samples, cuts.t)
    phi_sub = np.interp(times[:-1], samples.t, phi)
    rz = rotation_z(phi_sub)
    th_cum = np.vstack([np.zeros(3), np.cumsum(rz.apply(th), axis=0)])
    dv_cum = np.vstack([np.zeros(3), np.cumsum(rz.apply(dv), axis=0)])
    a, b = cb[:-1], cb[1:]
    exact = revolution_increments(samples, cuts)
    exact.dtheta_m = th_cum[b] - th_cum[a]
    exact.dv_m = dv_cum[b] - dv_cum[a]
    return exact


def point_sample_increments(samples: ImuSamples, cuts: Cuts) -> Increments:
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
