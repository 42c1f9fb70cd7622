"""Every axis modulated: the main IMU's samples in the rotating frame across reorientations.

Holds :class:`SensorBiasEstimator` (each sensor's bias from its revolution sums while it
lay across the axis), :func:`rotor_samples` (a whole record: the main IMU's samples
mapped into the rotating frame for each position, the sensors corrected, the auxiliary
IMU standing in over each turn: :class:`ReorientedStream` driven over it),
:class:`ReorientedStream` (one sample at a time, the module's form) and
:func:`increment_flags` (what the frames say of an increment: the position, a turn in it,
auxiliary samples in it).

Along the axis a sensor is not modulated (docs/design.md, The physics); across it, its integral over a
full revolution isolates its own error. So each sensor's error is estimated while it lies
across the axis (revolution sums of clean revolutions: one position throughout, no
turn) and taken off: across, its own stay's mean; along, for the accelerometer, the mean
of its stays across (the gyro along the axis is left for the host's closure, see
:meth:`SensorBiasEstimator.corrections`). Per position only the latest stay counts (the
in-run bias wanders); with ``four`` an accelerometer's along-axis estimate waits until it
has lain across both ways, whose mean cancels what is fixed in the rotating frame (see
:mod:`rotmod.reorientation`).

The auxiliary IMU is calibrated against the main one in the rotating frame over the last
:data:`CALIBRATION_S` of the stay a turn ends (both turn with the rotating part; their
difference is constant there at a steady rate), then stands in for the main IMU from the
guard before the move until the first index pulse after the guard that follows it. The
revolution processing downstream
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
MIN_SAMPLES = 4  #: a revolution with fewer samples centred in it does not estimate


@dataclass
class _Dwell:
    """One stay in a position: its clean revolutions' sums and the mount-frame means at its ends."""

    step: int
    time: float = 0.0
    sums: NDArray = field(default_factory=lambda: np.zeros(6))  #: sensor frame: gyro (rad), accel (m/s)
    first: NDArray | None = None  #: mount x, y: mean gyro rate and specific force of the first revolution
    last: NDArray | None = None  #: the same of the latest
    rate: float = 0.0  #: the latest revolution's rotation rate, rad/s (signed)


@dataclass
class SensorBiasEstimator:
    """Each main-IMU sensor's error from its full-revolution sums while across the axis.

    ``_dwell[q]`` is position ``q``'s latest stay. A revolution's sum of a sensor across
    the axis is its bias times the period plus what the vehicle's own rotation and specific
    force leave when they change within the revolution: ``f(t)`` in the mount plane,
    seen by a sensor turning at ``W`` from ``phi0`` at the pulse, leaves
    ``(T / W) B(phi0) df/dt`` a revolution, ``B = [[sin, -cos], [cos, sin]](phi0)``; over
    a run of consecutive revolutions that sums to ``B (f_end - f_start) / W``, taken off
    with the mount-frame means of the run's first and last revolutions. (Left in, a corner
    or a pulling away leaves milli-g in a 20 s stay.) ``index_angle`` (rad) is ``phi0``.
    """

    index_angle: float = 0.0
    balanced: bool = False  #: wait for both ways across (the ``four`` sequence gives them)
    _dwell: dict[int, _Dwell] = field(default_factory=dict)

    def add_revolution(self, step: int, position: int, duration: float, sums_p: NDArray, mean_m: NDArray,
                       rate: float) -> None:
        """A clean revolution in ``position`` (held at schedule step ``step``): its length (s),
        the plain sums of the main IMU's samples (gyro then accelerometer: rad, m/s, sensor
        frame), the mount-frame means over it (gyro x, y in rad/s, accelerometer x, y in m/s^2)
        and its rotation rate (rad/s)."""
        d = self._dwell.get(position)
        if d is None or d.step != step:
            d = self._dwell[position] = _Dwell(step)
        d.time += duration
        d.sums = d.sums + sums_p
        d.first = mean_m if d.first is None else d.first
        d.last, d.rate = mean_m, rate

    def _mean(self, position: int) -> NDArray | None:
        """The stay's mean error of the three sensors (gyro, accelerometer), the vehicle's
        change taken off."""
        d = self._dwell.get(position)
        if d is None or d.time <= 0.0 or d.first is None or d.last is None:
            return None
        c, s = np.cos(self.index_angle), np.sin(self.index_angle)
        b = np.array([[s, -c], [c, s]]) / d.rate
        change = d.last - d.first
        p = position_matrix(position)
        left = np.concatenate([p.T @ np.array([*(b @ change[:2]), 0.0]),
                               p.T @ np.array([*(b @ change[2:]), 0.0])])
        return (d.sums - left) / d.time

    def along(self, axis: int) -> NDArray | None:
        """Gyro (rad/s) and accelerometer (m/s^2) bias of sensor ``axis`` along the axis, from
        its stays' means where it lay across (None before any). With ``balanced`` only once it
        has lain across both ways (+y and -y of the rotating frame): the mean of the two ways,
        in which what is fixed in the rotating frame cancels (the modulation rate coupled in
        through a misalignment; gravity seen through a motor's once-a-turn rate ripple ``e``,
        ``e g / 2``: 0.5 mg at 0.1 %)."""
        ways: dict[tuple, list] = {}
        for q in self._dwell:
            m = self._mean(q)
            if along_axis(q)[0] != axis and m is not None:
                ways.setdefault(tuple(position_matrix(q)[:, axis]), []).append((m[axis], m[3 + axis]))
        means = {k: np.mean(v, axis=0) for k, v in ways.items()}
        pairs = [means[k] + means[tuple(-np.array(k))] for k in means if tuple(-np.array(k)) in means]
        if pairs:
            return 0.5 * np.mean(pairs, axis=0)
        if self.balanced or not means:
            return None
        return np.mean(list(means.values()), axis=0)

    def across(self, position: int, axis: int) -> NDArray | None:
        """Gyro and accelerometer error of sensor ``axis`` across the axis in ``position``: its
        mean in that position's latest stay (None before any). It holds the modulation rate
        coupled in through the sensor's misalignment, which is really there."""
        m = self._mean(position)
        return None if m is None else np.array([m[axis], m[3 + axis]])

    def corrections(self) -> NDArray:
        """What to take off each sensor in each position: (4 positions, 3 axes, gyro and
        accelerometer), rad/s and m/s^2; zero where nothing is known yet. The gyro along the
        axis is left as it is: revolution closure in the host measures its whole error there
        (scale factor times the modulation rate included, which no across estimate sees), and
        an estimate taken off would only move it by the estimate's noise at every update (2e-5
        rad/s from a 20 s stay of an MTi-1; on a longitudinal axis 1e-6 rad/s of roll is already
        0.1 km over the lap)."""
        out = np.zeros((4, 3, 2))
        for q in range(4):
            j_along = along_axis(q)[0]
            for j in range(3):
                b = self.along(j) if j == j_along else self.across(q, j)
                if b is not None:
                    out[q, j] = b
            out[q, j_along, 0] = 0.0
        return out


@dataclass
class SampleTags:
    """What :func:`rotor_samples` tells of each rotating-frame sample, for the increments' flags."""

    position: NDArray  #: the position whose errors the sample carries (quarter turns)
    standin: NDArray  #: a turn's sample: the auxiliary IMU's, or the main IMU's through the servo's move
    aux: NDArray  #: the auxiliary IMU gave it


def increment_flags(t: NDArray, tags: SampleTags | None, t0: NDArray, t1: NDArray
                    ) -> tuple[NDArray, NDArray, NDArray]:
    """``(position, reoriented, aux)`` of increments ``[t0, t1]`` over samples with boundaries
    ``t`` and ``tags``: the position of the sample at its middle (an increment that ends at
    the pulse where the main IMU takes over again is the auxiliary IMU's but for a part of
    one sample), a stand-in sample within, an auxiliary one within. Zeros without tags (no
    reorientation)."""
    t0, t1 = np.atleast_1d(t0), np.atleast_1d(t1)
    if tags is None:
        zero = np.zeros(len(t1), dtype=bool)
        return np.zeros(len(t1), dtype=int), zero, zero.copy()
    n = len(tags.position)
    last = np.clip(np.searchsorted(t, t1, side="left") - 1, 0, n - 1)
    first = np.clip(np.searchsorted(t, t0, side="right") - 1, 0, n - 1)
    middle = np.clip(np.searchsorted(t, 0.5 * (t0 + t1), side="right") - 1, 0, n - 1)
    cum_in = np.concatenate([[0], np.cumsum(tags.standin)])
    cum_aux = np.concatenate([[0], np.cumsum(tags.aux)])
    return tags.position[middle], cum_in[last + 1] - cum_in[first] > 0, cum_aux[last + 1] - cum_aux[first] > 0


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


def mount_means(t_mid: NDArray, rotor: NDArray, t_a: float, t_b: float, index_angle: float = 0.0
                ) -> tuple[NDArray, float]:
    """The mount-frame means over one revolution ``[t_a, t_b]`` (pulse to pulse) of the
    rotating-frame samples centred at ``t_mid`` (``rotor``: gyro then accelerometer
    increments, (n, 6)): gyro x, y (rad/s) and specific force x, y (m/s^2), the angle taken
    as uniform between the pulses; and the rotation rate (rad/s, signed by the axis gyro).
    For :class:`SensorBiasEstimator`'s correction, which needs them roughly only."""
    rate = float(np.copysign(2.0 * np.pi, np.sum(rotor[:, 2]))) / (t_b - t_a)
    phi = index_angle + rate * (t_mid - t_a)
    c, s = np.cos(phi), np.sin(phi)
    out = np.empty(4)
    for i, k in enumerate((0, 3)):
        x, y = rotor[:, k], rotor[:, k + 1]
        out[2 * i] = np.sum(c * x - s * y)
        out[2 * i + 1] = np.sum(s * x + c * y)
    return out / (t_b - t_a), rate


def rotor_samples(main: ImuSamples, aux: ImuSamples | None, pulse_t: NDArray, schedule: Reorientation,
                  correct: bool = True, index_angle: float = 0.0,
                  estimator: SensorBiasEstimator | None = None) -> tuple[ImuSamples, SampleTags]:
    """The main IMU's record in the rotating frame (see the module docstring): the module's own
    :class:`ReorientedStream` driven over the record, each pulse before the sample holding it.

    ``aux``: the auxiliary IMU's samples at the same instants (rotating frame); ``pulse_t``
    the index pulses (s) at ``index_angle`` (rad); ``correct=False`` leaves the sensors as
    measured; ``estimator``, where given, is the one filled (to look at afterwards).
    Returns the rotating-frame samples and their :class:`SampleTags`. The auxiliary IMU
    stands in from the guard before a turn until the first index pulse after the guard that
    follows it, so that every increment's axis component is one position's sensor's (the
    main IMU in the new position, or the auxiliary one calibrated on the old).
    """
    t, n = main.t, len(main)
    if aux is not None and not np.array_equal(aux.t, t):
        raise ValueError("the auxiliary IMU's samples must share the main IMU's instants")
    stream = ReorientedStream(schedule, correct, index_angle, estimator)
    # the schedule's answers are functions of time alone: asked once for the whole record
    transit, step, position = (schedule.in_transit(t[:-1], t[1:]), schedule.step(t[:-1]),
                               schedule.position(t[:-1]))
    out_th, out_dv = np.empty_like(main.dtheta), np.empty_like(main.dv)
    sat = main.saturated.copy()
    tags = np.zeros((n, 3), dtype=int)
    j = 0
    for k in range(n):
        while j < len(pulse_t) and pulse_t[j] < t[k + 1]:
            stream.add_pulse(pulse_t[j])
            j += 1
        out_th[k], out_dv[k], tag = stream.add_sample(
            t[k], t[k + 1], main.dtheta[k], main.dv[k], None if aux is None else aux.dtheta[k],
            None if aux is None else aux.dv[k], (bool(transit[k]), int(step[k]), int(position[k])))
        tags[k] = tag
        if tag[2]:
            sat[k] = aux.saturated[k]
    return ImuSamples(t.copy(), out_th, out_dv, sat), SampleTags(tags[:, 0], tags[:, 1].astype(bool),
                                                                 tags[:, 2].astype(bool))


class ReorientedStream:
    """The mapping one sample at a time, in bounded memory: the module's form, which
    :func:`rotor_samples` drives over a whole record.

    Feed index pulses with :meth:`add_pulse` as they happen and samples of both IMUs with
    :meth:`add_sample`; each sample comes back in the rotating frame. A revolution's sums
    are complete with the sample holding its closing pulse, and its estimate applies from
    the next sample on, as in :func:`rotor_samples`. ``correct=False`` leaves the sensors
    as measured.
    """

    def __init__(self, schedule: Reorientation, correct: bool = True, index_angle: float = 0.0,
                 estimator: SensorBiasEstimator | None = None) -> None:
        self.schedule = schedule
        self.correct = correct
        self.index_angle = index_angle
        self.estimator = estimator or SensorBiasEstimator(index_angle, schedule.sequence == "four")
        #: the open revolution's samples: mid time, rotating frame
        self._window: list[tuple[float, NDArray]] = []
        self._corr = np.zeros((4, 3, 2))
        self._pulses: list[float] = []  #: pulses not yet closed (at most the last two)
        self._open: tuple[float, int, int] | None = None  #: the revolution's opening pulse, step, position
        self._clean = True
        self._sums = np.zeros(6)  #: the open revolution's sums so far (gyro, accelerometer)
        #: (t0, dt, aux - main, step) of the present stay's samples: they calibrate the next turn
        self._calibration: list[tuple[float, float, NDArray, int]] = []
        self._offset: NDArray | None = None  #: the auxiliary IMU's offset over the present turn
        self._was = 0  #: the position the auxiliary IMU was calibrated in

    def add_pulse(self, t: float) -> None:
        """An index pulse at ``t`` (s); the sample holding it comes next (or has just ended at it)."""
        self._pulses.append(float(t))

    def _close_revolutions(self, t0: float, t1: float, values: NDArray, step: int, position: int,
                           transit: bool) -> None:
        """Advance the open revolution over one sample, closing it at any pulse inside."""
        rest, start = values, t0
        for p in sorted(p for p in self._pulses if p <= t1):
            part = values * (max(p, t0) - start) / (t1 - t0)
            if self._open is not None:
                ts, st, pos = self._open
                inside = [w for w in self._window if ts <= w[0] < p]
                if self._clean and not transit and st == step and len(inside) >= MIN_SAMPLES:
                    mean_m, rate = mount_means(np.array([w[0] for w in inside]),
                                               np.array([w[1] for w in inside]), ts, p, self.index_angle)
                    self.estimator.add_revolution(st, pos, p - ts, self._sums + part, mean_m, rate)
                    self._corr = self.estimator.corrections()
            self._window = [w for w in self._window if w[0] >= p]
            # a revolution opened before the samples began has no whole sums
            self._open, self._clean, self._sums = (p, step, position), p >= t0, np.zeros(6)
            rest, start = rest - part, max(p, t0)
            self._pulses.remove(p)
        self._sums += rest
        self._clean &= not transit and (self._open is None or self._open[1] == step)

    def add_sample(self, t0: float, t1: float, dtheta: NDArray, dv: NDArray,
                   aux_dtheta: NDArray | None = None, aux_dv: NDArray | None = None,
                   where: tuple[bool, int, int] | None = None
                   ) -> tuple[NDArray, NDArray, tuple[int, bool, bool]]:
        """One sample of the main IMU (and the auxiliary one) over ``[t0, t1]`` (rad, m/s);
        returns it in the rotating frame and its tags ``(position, stand-in, auxiliary)``
        (:class:`SampleTags`). ``where`` is the schedule's ``(in transit, step, position)`` of
        the sample when the caller has them for a whole record already (they are functions of
        time only)."""
        s = self.schedule
        if where is None:
            where = bool(s.in_transit(t0, t1)), int(s.step(t0)), int(s.position(t0))
        transit, step, position = where
        have_aux = s.use_aux and aux_dtheta is not None and aux_dv is not None
        if transit and have_aux and self._offset is None:
            cal = [c for c in self._calibration if c[0] >= t0 - CALIBRATION_S]
            span = sum(c[1] for c in cal)
            self._offset = sum(c[2] for c in cal) / span if span > 0 else np.zeros(6)
            self._was = position
        # after a turn the auxiliary IMU goes on until the sample that holds the next pulse
        standin = transit or (self._offset is not None and not any(p <= t1 for p in self._pulses))
        dth, dv_ = np.array(dtheta, dtype=float), np.array(dv, dtype=float)
        corr = self._corr[position] if self.correct and not standin else np.zeros((3, 2))
        m = position_matrix(position)
        self._window.append((0.5 * (t0 + t1), np.concatenate([m @ dth, m @ dv_])))
        # the estimate in use is the one before this sample's revolutions close
        self._close_revolutions(t0, t1, np.concatenate([dth, dv_]), step, position, transit)
        dt = t1 - t0
        dth -= corr[:, 0] * dt
        dv_ -= corr[:, 1] * dt
        if standin and have_aux:
            assert self._offset is not None
            off = self._offset
            tag = (self._was, True, True)
            return np.asarray(aux_dtheta) - off[:3] * dt, np.asarray(aux_dv) - off[3:] * dt, tag
        self._offset = None
        if transit:
            a = s.commanded_angle(np.array([t0, t1]))
            r_th, r_dv = _map_commanded(a[:1], a[1:], dth[None], dv_[None])
            return r_th[0], r_dv[0], (position, True, False)
        r_th, r_dv = _map_hold(position, dth[None], dv_[None])
        if aux_dtheta is not None and aux_dv is not None:
            if self._calibration and self._calibration[-1][3] != step:
                self._calibration.clear()  # only the stay the next turn ends calibrates it
            self._calibration.append((t0, dt, np.concatenate([aux_dtheta - r_th[0], aux_dv - r_dv[0]]), step))
            while self._calibration and self._calibration[0][0] < t1 - CALIBRATION_S - 1.0:
                self._calibration.pop(0)
        return r_th[0], r_dv[0], (position, False, False)
