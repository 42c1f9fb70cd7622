"""Every axis modulated: the main IMU's samples in the rotating frame across reorientations.

Holds :class:`SensorBiasEstimator` (each sensor's bias from its revolution sums while it
lay across the axis), :func:`rotor_samples` (a whole record: the main IMU's samples
mapped into the rotating frame for each position, the along-axis sensor corrected, the
auxiliary IMU standing in over each turn), :class:`ReorientedStream` (the same one
sample at a time, the module's form) and :func:`increment_flags` (what the frames say
of an increment: the position, a turn in it, auxiliary samples in it).

Along the axis a sensor is not modulated (DESIGN §2); across it, its integral over a
full revolution isolates its own error. So each sensor's bias is estimated while it lies
across the axis (revolution sums of clean revolutions: one position throughout, no
turn) and taken off while it lies along it. Per position only the latest dwell counts
(the in-run bias wanders); a sensor across the axis in two positions (``four``: +z and
-z along the axis) gets the mean of both, which cancels the modulation rate coupled in
through its misalignment (see :mod:`rotmod.reorientation`).

The auxiliary IMU is calibrated against the main one in the rotating frame over the
``calibration_s`` before each turn (both turn with the rotating part; their
difference is constant there at a steady rate), then stands in for the main IMU from
the guard before the turn to the guard after it. The revolution processing downstream
(:mod:`rotmod.revolution.demodulation`, :mod:`rotmod.revolution.stream`) then sees one
rotating-frame IMU and needs no change.

Units: s, rad, m/s. Frames: p the main IMU's sensor frame, r the rotating frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from rotmod.reorientation import Reorientation, along_axis, position_matrix
from rotmod.types import ImuSamples

CALIBRATION_S = 5.0  #: s of both IMUs before a turn that calibrate the auxiliary one


@dataclass
class SensorBiasEstimator:
    """Each main-IMU sensor's error from its full-revolution sums while across the axis.

    ``_dwell[q]`` holds, for position ``q``, the step it was last held in and the sums
    (time, gyro (3), accelerometer (3)) of its clean revolutions in that step.
    """

    _dwell: dict[int, list] = field(default_factory=dict)

    def add_revolution(self, step: int, position: int, duration: float, sum_dtheta_p: NDArray,
                       sum_dv_p: NDArray) -> None:
        """A clean revolution in ``position`` (held at schedule step ``step``): its length (s)
        and the plain sums of the main IMU's samples (rad, m/s, sensor frame)."""
        d = self._dwell.get(position)
        if d is None or d[0] != step:
            d = self._dwell[position] = [step, 0.0, np.zeros(3), np.zeros(3)]
        d[1] += duration
        d[2] += sum_dtheta_p
        d[3] += sum_dv_p

    def along(self, axis: int) -> NDArray | None:
        """Gyro (rad/s) and accelerometer (m/s^2) bias of sensor ``axis`` along the axis: the
        mean of its revolution means in the positions where it lay across (None before any)."""
        rates = [(d[2][axis] / d[1], d[3][axis] / d[1]) for q, d in self._dwell.items()
                 if d[1] > 0.0 and along_axis(q)[0] != axis]
        return np.mean(rates, axis=0) if rates else None

    def across(self, position: int, axis: int) -> NDArray | None:
        """Gyro and accelerometer error of sensor ``axis`` across the axis in ``position``: its
        revolution mean in that position's latest dwell (None before any). It holds the
        modulation rate coupled in through the sensor's misalignment, which is really there."""
        d = self._dwell.get(position)
        return None if d is None or d[1] <= 0.0 else np.array([d[2][axis] / d[1], d[3][axis] / d[1]])

    def corrections(self) -> NDArray:
        """What to take off each sensor in each position: (4 positions, 3 axes, gyro and
        accelerometer), rad/s and m/s^2; zero where nothing is known yet."""
        out = np.zeros((4, 3, 2))
        for q in range(4):
            j_along = along_axis(q)[0]
            for j in range(3):
                b = self.along(j) if j == j_along else self.across(q, j)
                if b is not None:
                    out[q, j] = b
        return out


def increment_flags(schedule: Reorientation | None, t0: NDArray, t1: NDArray
                    ) -> tuple[NDArray, NDArray, NDArray]:
    """``(position, reoriented, aux)`` of increments ``[t0, t1]``: the position held at the
    end (quarter turns), a turn (with its guard) within, the auxiliary IMU used within."""
    t0, t1 = np.atleast_1d(t0), np.atleast_1d(t1)
    if schedule is None:
        zero = np.zeros(len(t1), dtype=bool)
        return np.zeros(len(t1), dtype=int), zero, zero.copy()
    turned = schedule.in_transit(t0, t1)
    return schedule.position(t1), turned, turned & schedule.use_aux


def _map_hold(position: int, dtheta: NDArray, dv: NDArray) -> tuple[NDArray, NDArray]:
    m = position_matrix(position)
    return dtheta @ m.T, dv @ m.T


def _map_commanded(angle0: NDArray, angle1: NDArray, dtheta: NDArray, dv: NDArray
                   ) -> tuple[NDArray, NDArray]:
    """Samples through a turn mapped with the commanded servo angle at their ends (rad)."""
    def rx(a: NDArray) -> Rotation:
        return Rotation.from_rotvec(np.stack([a, 0 * a, 0 * a], axis=-1))

    r0 = rx(angle0)
    return (r0 * Rotation.from_rotvec(dtheta) * rx(angle1).inv()).as_rotvec(), r0.apply(dv)


def _revolution_sums(t: NDArray, values: NDArray, t_a: NDArray, t_b: NDArray) -> NDArray:
    """Plain sums of per-sample ``values`` over ``[t_a, t_b]``, the end samples pro rata."""
    cum = np.vstack([np.zeros(values.shape[1]), np.cumsum(values, axis=0)])
    at = np.stack([np.interp(np.concatenate([t_a, t_b]), t, cum[:, i]) for i in range(cum.shape[1])], axis=1)
    return at[len(t_a):] - at[:len(t_a)]


def rotor_samples(main: ImuSamples, aux: ImuSamples | None, pulse_t: NDArray, schedule: Reorientation,
                  correct: bool = True) -> tuple[ImuSamples, NDArray]:
    """The main IMU's record in the rotating frame (see the module docstring).

    ``aux``: the auxiliary IMU's samples at the same instants (rotating frame); ``pulse_t``
    the index pulses (s); ``correct=False`` leaves the along-axis sensors as measured.
    Returns the rotating-frame samples and per sample whether the auxiliary IMU gave it.
    """
    t, n = main.t, len(main)
    if aux is not None and not np.array_equal(aux.t, t):
        raise ValueError("the auxiliary IMU's samples must share the main IMU's instants")
    trans = schedule.in_transit(t[:-1], t[1:])
    pos = schedule.position(t[:-1])
    step = schedule.step(t[:-1])
    dth, dv = main.dtheta.copy(), main.dv.copy()
    if correct:
        # clean revolutions: one position, one step, no turn between two pulses
        ka = np.searchsorted(t, pulse_t[:-1], side="right") - 1
        kb = np.minimum(np.searchsorted(t, pulse_t[1:], side="left"), n) - 1
        ok = (ka >= 0) & (kb < n) & (ka <= kb)
        cum_trans = np.concatenate([[0], np.cumsum(trans)])
        ka, kb = np.clip(ka, 0, n - 1), np.clip(kb, 0, n - 1)
        ok &= (cum_trans[kb + 1] - cum_trans[ka] == 0) & (step[ka] == step[kb])
        sums_th = _revolution_sums(t, main.dtheta, pulse_t[:-1], pulse_t[1:])
        sums_dv = _revolution_sums(t, main.dv, pulse_t[:-1], pulse_t[1:])
        est = SensorBiasEstimator()
        rows = np.nonzero(ok)[0]
        series = np.zeros((len(rows) + 1, 4, 3, 2))  # the corrections after each clean revolution
        for i, r in enumerate(rows):
            est.add_revolution(int(step[ka[r]]), int(pos[ka[r]]), float(pulse_t[r + 1] - pulse_t[r]),
                               sums_th[r], sums_dv[r])
            series[i + 1] = est.corrections()
        # the corrections known when each sample starts (the revolutions complete by then)
        c = series[np.searchsorted(pulse_t[1:][ok], t[:-1], side="right"), pos]  # (n, 3, 2)
        c[trans] = 0.0
        dth -= c[:, :, 0] * main.dt[:, None]
        dv -= c[:, :, 1] * main.dt[:, None]
    out_th, out_dv = np.empty_like(dth), np.empty_like(dv)
    for q in range(4):
        sel = (pos == q) & ~trans
        out_th[sel], out_dv[sel] = _map_hold(q, dth[sel], dv[sel])
    sat = main.saturated.copy()
    from_aux = np.zeros(n, dtype=bool)
    if np.any(trans):
        if schedule.use_aux and aux is not None:
            _stand_in(t, trans, out_th, out_dv, sat, aux, from_aux)
        else:
            a = schedule.commanded_angle(t)
            out_th[trans], out_dv[trans] = _map_commanded(a[:-1][trans], a[1:][trans], dth[trans], dv[trans])
    return ImuSamples(t.copy(), out_th, out_dv, sat), from_aux


def _stand_in(t: NDArray, trans: NDArray, out_th: NDArray, out_dv: NDArray, sat: NDArray, aux: ImuSamples,
              from_aux: NDArray) -> None:
    """Put the calibrated auxiliary samples in over every run of transit samples (in place)."""
    edges = np.diff(np.concatenate([[0], trans.astype(int), [0]]))
    starts, stops = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    for a, b in zip(starts, stops):
        cal = (t[:-1] >= t[a] - CALIBRATION_S) & (np.arange(len(trans)) < a) & ~trans
        span = float(np.sum(np.diff(t)[cal]))
        off_th = (aux.dtheta[cal] - out_th[cal]).sum(axis=0) / span if span > 0 else np.zeros(3)
        off_dv = (aux.dv[cal] - out_dv[cal]).sum(axis=0) / span if span > 0 else np.zeros(3)
        dt = np.diff(t)[a:b, None]
        out_th[a:b] = aux.dtheta[a:b] - off_th * dt
        out_dv[a:b] = aux.dv[a:b] - off_dv * dt
        sat[a:b] = aux.saturated[a:b]
        from_aux[a:b] = True
