"""Streaming navigation on per-revolution increments: compensation and SINS in one loop.

Holds :class:`RevolutionNavigator`, which takes demodulated increments one at a time (as
the host receives them), removes the modulation turn, calibrates the axis gyro by
revolution closure with the vehicle's rotation about the axis predicted from its
own attitude, and steps the NED strapdown; :class:`LevelledNavigator`, levelling at
rest and then the navigator, the one entry the host and the evaluation protocols
share; and :func:`navigate`, which runs the navigator over a record. What may
calibrate and when the attitude is held is :class:`rotmod.nav.policy.MountPolicy`'s
to say. Its parts: the GNSS fixes (:class:`rotmod.nav.gnss_aiding.GnssAiding`), the
pulse-to-pulse chains of odometry and closure (:mod:`rotmod.nav.chains`), the filter
(:class:`rotmod.nav.ekf.ErrorStateFilter`) and its measurement models
(:mod:`rotmod.nav.aiding`); every tunable is ``NavConfig``'s or ``FilterSettings``'.

Closure needs the vehicle's own rotation ``r`` about the axis during each
revolution (see :mod:`rotmod.nav.closure`). The rotation of the navigation frame
(Earth rate plus transport rate, ~6e-5 rad/s) is known from the attitude and is
always included: left out, it is learnt as a bias that changes with heading, and
on a wheel that is a pitch error of ~1e-5 rad/s. The vehicle's rotation relative to
the navigation frame about the axis is taken as zero: true on average for a wheel
axle (pitch) and a longitudinal axis (roll) on a road, and for any axis at rest;
not for a vertical axis while moving (see the policy).

Units: s, rad, m/s. Frames: m mount, b body FRD, n NED.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from rotmod import earth
from rotmod.mount import Mount
from rotmod.nav import aiding
from rotmod.nav.alignment import align
from rotmod.nav.chains import ClosureChain, OdometryChain
from rotmod.nav.closure import ClosureCalibrator, within_turn_corrected
from rotmod.nav.config import NavConfig
from rotmod.nav.ekf import (
    ATT,
    BA,
    BG,
    POS,
    RADIUS,
    SCALE,
    SPIN,
    VEL,
    ErrorStateFilter,
    FilterSettings,
    sensor_to_mount,
)
from rotmod.nav.gnss_aiding import GnssAiding
from rotmod.nav.imu_presets import preset_settings
from rotmod.nav.policy import MountPolicy
from rotmod.nav.sector_path import (
    ErrorMaps,
    SectorPath,
    error_maps,
    increment_maps,
    levelling_increments,
    sector_path,
    sector_states,
)
from rotmod.nav.strapdown import Strapdown
from rotmod.reorientation import SEQUENCES
from rotmod.revolution.sectors import Sectors
from rotmod.types import Increment, Increments, NavState, NavTrack, PositionFix

DEFAULT_SETTINGS = FilterSettings()
#: closure estimates, one per position a reoriented module's main IMU can take
CLOSURE_SLOTS = max(len(positions) for positions in SEQUENCES.values())


def filter_settings(cfg: NavConfig, settings: FilterSettings = DEFAULT_SETTINGS) -> FilterSettings:
    """The filter's settings for ``cfg``: its IMU's preset, heading, radius and noise, and without an
    index sensor the axis gyro's scale and bias left to the filter (no closure finds them)."""
    settings = dataclasses.replace(preset_settings(cfg.imu, settings), heading=cfg.heading_sigma,
                                   radius_scale=cfg.wheel_radius_sigma)
    if cfg.odometry_sigma is not None:
        settings = dataclasses.replace(settings, odometry=cfg.odometry_sigma)
    if cfg.gyro_noise is not None:
        settings = dataclasses.replace(settings, gyro_noise=cfg.gyro_noise)
    if not cfg.index_sensor:
        settings = dataclasses.replace(settings, axis_scale=settings.encoderless_axis_scale,
                                       axis_gyro_bias=settings.gyro_bias)
    return settings


class RevolutionNavigator:
    """Per-increment compensation, closure calibration and NED strapdown."""

    def __init__(self, state: NavState, c_bm: Rotation, policy: MountPolicy,
                 vertical: str = "free", closure: ClosureCalibrator | None = None,
                 cfg: NavConfig | None = None, settings: FilterSettings | None = None) -> None:
        self.sins = Strapdown(state, vertical)
        #: what the filter needs beyond the policy: the wheel, the GNSS antenna and window
        self.cfg = cfg or NavConfig()
        self.settings = settings or filter_settings(self.cfg)
        self.wheel_radius = self.cfg.wheel_radius  #: nominal, m
        self.rolling_sign = Mount(kind=self.cfg.mount).rolling_sign
        #: the aiding filter (None: the plain SINS of the paper)
        self.filter = ErrorStateFilter(self.settings, vertical == "hold") if policy.filtering else None
        self.gyro_bias = np.zeros(3)  #: rad/s, sensor frame (x, y across the axis, z the axis)
        self.accel_bias = np.zeros(3)  #: m/s^2, sensor frame
        self.axis_scale = 0.0  #: what closure left of the axis gyro's scale factor
        self.radius_scale = 0.0  #: the wheel's rolling radius is nominal times (1 + this)
        self.spin_tilt = np.zeros(2)  #: rad, the spin axis in the sensor frame is (x, y, 1)
        self.odometry = OdometryChain()  #: since the last index pulse
        self._pulse_seen = False
        #: the attitude before and after the last increment's step, and its duration: its turn rate, should
        #: a coast need it (found there, not on every increment)
        self._last_step: tuple[NDArray, NDArray, float] | None = None
        self._queued: list[tuple[NDArray, NDArray, NDArray]] = []
        #: the vehicle-frame velocity and its H at this increment's end, while its updates are made
        self._vehicle: tuple[NDArray, NDArray] | None = None
        self.c_bm = c_bm
        self._c_bm = c_bm.as_matrix()
        self._axis_b = self._c_bm[:, 2].copy()
        #: the axle, pointing right, that the vehicle frame is built from where the mount frame
        #: is not the vehicle's (the left wheel's axis points left)
        self._axle_b = np.copysign(1.0, self._axis_b[1]) * self._axis_b if policy.vehicle_from_axle else None
        self.policy = policy
        #: one slot per position of a reoriented module's main IMU (:mod:`rotmod.reorientation`)
        self.closure = None if not policy.closure else (
            closure or ClosureCalibrator(sigma_scale=self.settings.closure_scale, slots=CLOSURE_SLOTS))
        if self.closure is not None and self.filter is not None and not policy.platform:
            # until closure has measured a revolution a wheel's axle-gyro bias is the part's, the
            # filter's to learn at the first rest (gravity turning about the axle); closure's then
            self.filter.reset([BG.start + 2], [self.settings.gyro_bias])
        self.chain = ClosureChain(self.closure.slots if self.closure is not None else CLOSURE_SLOTS)
        #: closure's updates take back what the earlier revolutions integrated
        #: (:meth:`ClosureChain.retro_correction`); on a wheel with the filter its own bias state
        #: gives way instead (:meth:`_closure_replaces_axle_bias`)
        self._retro = self.closure is not None and not (self.filter is not None and policy.standstill_hold)
        self.position = 0  #: the main IMU's position (a reoriented module), the closure slot in use
        self.gnss = GnssAiding(self.cfg, self.settings, self._axle_b)
        #: the states at the sector ends within the last increment fed (:mod:`rotmod.nav.sector_path`)
        self.sector_states: list[NavState] = []
        self._pieces: list[Increment] = []  # the sectors of the increment under way, as they came

    def frame_rotation_m(self, c_nm: NDArray | None = None) -> NDArray:
        """Rotation rate of the navigation frame (Earth + transport) in the mount frame, rad/s;
        ``c_nm`` the mount-to-NED matrix now, where the caller has it."""
        sd = self.sins
        ie_x, ie_z, en_x, en_y, en_z, *_ = sd.rates_now()
        c_nm = sd.C @ self._c_bm if c_nm is None else c_nm
        return np.array([ie_x + en_x, en_y, ie_z + en_z]) @ c_nm  # C_mn w_in

    def expected_axis_rotation(self, duration: float, dtheta_m: NDArray, turn: float,
                               frame_rotation_m: NDArray | None = None) -> float:
        """The vehicle's rotation about the axis over one revolution, rad.

        The mount turns with the navigation frame, ``a = w_in T``, and relative to it
        by ``c`` with no axis component (see the module docstring); composed,
        ``rotvec(exp(a) exp(c)) = a + c + (a x c) / 2 + ...``, whose axis component is
        ``a_z + (a x c)_z / 2`` with ``c`` taken from the measurement itself. The
        cross term is ~5e-7 rad a revolution in a corner: left out, it is learnt as a
        bias. ``frame_rotation_m`` is :meth:`frame_rotation_m`, where the caller has it.
        """
        w = self.frame_rotation_m() if frame_rotation_m is None else frame_rotation_m
        ax, ay, az = float(w[0]) * duration, float(w[1]) * duration, float(w[2]) * duration
        cx, cy = float(dtheta_m[0]) - ax, float(dtheta_m[1]) - ay  # c's z does not enter (a x c)_z
        return az + 0.5 * (ax * cy - ay * cx)

    def feed(self, inc: Increment, at_rest: bool = False) -> NavState:
        """One increment (mount frame, axis component holding the turn); returns the new state.
        ``at_rest``: the vehicle is known to stand still over it (a levelling increment), so that a
        vertical axis's closure may calibrate on it.

        Every increment's axis component is corrected, ``(raw - b T) / (1 + s)``, before
        the turn comes off: a chain of partial increments between two pulses then sums
        to the corrected whole, whatever the module's intermediate angle estimates
        (they hide the gyro's bias in the angle; the pulse that ends the chain gives it
        back). A chain, or a single revolution, from pulse to pulse is one closure
        measurement; the policy says which increments may take part.
        """
        if inc.t0 - self.sins.t > self.cfg.restart_tolerance:
            self.coast(inc.t0 - self.sins.t)
        if inc.position != self.position:
            self._reposition(inc.position, inc.t0)
        duration, turn = inc.duration, inc.turn
        dtheta = np.array(inc.dtheta_m, dtype=float)
        dv = np.array(inc.dv_m, dtype=float)
        kf = self.filter
        held = self.policy.holds(inc)
        c_nm = self.sins.C @ self._c_bm
        w_frame = self.frame_rotation_m(c_nm)  # the navigation frame's rotation, mount axes, rad/s
        maps = None
        if kf is not None:
            bias_h = turn_h = sensor_to_mount(inc.angle1 - turn, turn)
            per_turn = np.array([self.spin_tilt[0], self.spin_tilt[1], self.axis_scale])
            if duration > 0.0 and self.policy.platform:
                if inc.sectors is not None and self.policy.sector_maps:  # the mount's rotation within it too
                    maps = error_maps(inc.sectors)
                    bias_h, turn_h = maps.rotation, maps.rotation_turn
                else:
                    maps = increment_maps(inc.angle1 - turn, turn, duration, dv, bias_h)
                dv -= maps.velocity @ self.gyro_bias + maps.velocity_turn @ per_turn
            dv -= bias_h @ self.accel_bias * duration
        if self.closure is not None:
            raw = float(dtheta[2])
            dtheta[2] = self.closure.correct(raw, duration, self.position)
            if not self.policy.platform and inc.merged <= 1:  # a merged span's dv is no one turn's
                dv = within_turn_corrected(dv, raw - dtheta[2])
            if self._retro:
                self.chain.add_sums(self.position, self.sins.C @ self._axis_b, raw, duration, dtheta[2])
            self.chain.add(raw, turn, duration, self.expected_axis_rotation(duration, dtheta, turn, w_frame),
                           self.policy.may_calibrate(inc, at_rest))
        if kf is not None:
            # the biases over the duration, and the spin axis's tilt and the axis scale over the turn
            # (bias_h's third row and column are the axis's own: M m turn on x, y and s turn on z)
            if turn_h is bias_h:
                dtheta -= bias_h @ (self.gyro_bias * duration + per_turn * turn)
            else:  # from the sectors: a rate and an error per turn of the sensor about its axis differ
                dtheta -= bias_h @ (self.gyro_bias * duration) + turn_h @ (per_turn * turn)
            vehicle_xy = dtheta[:2].copy()  # the vehicle's cross-axis rotation, biases taken off
            still_residual = dtheta - w_frame * duration
            still_residual[2] -= turn
        dtheta[2] -= turn
        if held:
            # the module reports the wheel stopped: a stopped wheel is a stopped car, so
            # the axes across the axle turn with the Earth only (a zero angular rate
            # update): their unmodulated biases would otherwise act at every stop. The
            # axle component is kept (closure-corrected): it carries any error in the
            # module's held angle, which the next index pulse takes back exactly. Without an
            # index sensor no pulse takes anything back, and the module's angle stays held
            # while the wheel may creep: the axle component (bias taken off) is the mount
            # frame's true turn about the axle, the filter's to correct.
            dtheta[:2] = w_frame[:2] * duration
        v0 = self.sins.v.copy()
        lat0, lon0, c0 = self.sins.lat, self.sins.lon, self.sins.C
        scroll = None
        self.sector_states, self._pieces = [], []
        if inc.sectors is not None and not held and duration > 0.0:
            path = self._sector_path(inc.sectors, inc.t0)
            scroll = self._c_bm @ path.scroll if self.policy.sector_position else None
            self.sector_states = sector_states(path, self.state(), c0, self._c_bm,
                                               self.sins.vertical == "hold")
        self.sins.step(duration, self._c_bm @ dtheta, self._c_bm @ dv, scroll)
        if duration > 0.0:
            self._last_step = (c0, self.sins.C, duration)  # references: the strapdown replaces its C
        if inc.merged > 1 and self.policy.rolled(inc):
            self._span_rolled(lat0, lon0, c0, turn)
        if kf is not None:
            self._predict(inc, c_nm, dv, bias_h, held, turn_h, maps)
            self._aid(inc, bias_h, still_residual, v0, vehicle_xy)
        if self.closure is not None and inc.end_pulse:
            self._close_chain()
        return self.state()

    def sector_state(self, piece: Increment) -> NavState:
        """The state at the end of ``piece``, a sector of the increment under way sent as it ended
        (``piece.sector`` its number, ``piece.seq`` the increment's), from the solution now and the
        sectors of that increment so far: what :meth:`feed` will write there when the increment
        comes (:mod:`rotmod.nav.sector_path`), flagged ``within``."""
        if self._pieces and (self._pieces[-1].seq != piece.seq or self._pieces[-1].sector >= piece.sector):
            self._pieces = []
        self._pieces.append(piece)
        path = self._sector_path(Sectors.from_pieces(self._pieces), self._pieces[0].t0)
        return sector_states(path, self.state(), self.sins.C, self._c_bm, self.sins.vertical == "hold",
                             last=True)[-1]

    def _sector_path(self, sectors: Sectors, t0: float) -> SectorPath:
        """:func:`sector_path` with the biases and closure's estimate as they stand."""
        scale, bias = self.closure.of(self.position) if self.closure is not None else (0.0, 0.0)
        per_turn = np.array([self.spin_tilt[0], self.spin_tilt[1], self.axis_scale]) if self.filter else None
        return sector_path(sectors, t0, self.gyro_bias, self.accel_bias, scale, bias, per_turn)

    def state(self) -> NavState:
        """The solution now, with the filter's horizontal position covariance when it has one."""
        state = self.sins.state
        if self.filter is not None:
            state.p_horizontal = self.filter.P[:2, :2].copy()
        return state

    def _predict(self, inc: Increment, c_nm: NDArray, dv: NDArray, bias_h: NDArray, held: bool,
                 turn_h: NDArray, maps: ErrorMaps | None) -> None:
        """The filter over ``inc``: ``dv`` its velocity increment (mount frame, biases off),
        ``bias_h`` and ``turn_h`` the sensor-to-mount maps of a rate and of a per-turn error,
        ``maps`` all of them on a motor-turned platform (:class:`rotmod.nav.sector_path.ErrorMaps`),
        ``held`` the cross-axis attitude held."""
        kf, duration, turn = self.filter, inc.duration, inc.turn
        assert kf is not None
        if inc.end_pulse and not self._pulse_seen:
            self._pulse_seen = True
            if self.policy.standstill_hold:
                # the first pulse replaces the wheel's start angle (from gravity, off by the
                # accelerometer bias over g): a step about the axle the filter must allow for
                axle_n = c_nm[:, 2]
                kf.P[ATT, ATT] += np.outer(axle_n, axle_n) * self.settings.start_angle**2
        gyro_h = bias_h
        if held:  # a wheel's (whose per-turn map is its rate's)
            gyro_h = bias_h.copy()
            gyro_h[:2] = 0.0  # the held attitude was not integrated
        velocity_h = None if maps is None else (maps.velocity, maps.velocity_turn)
        kf.predict(duration, c_nm @ dv, c_nm, gyro_h, bias_h, turn, self.policy.standstill_hold,
                   None if turn_h is bias_h else turn_h, velocity_h)
        if inc.merged > 1:
            # composed to first order only, and without its sensor-frame sums: the tilt, which
            # gravity shows to the odometry and the NHC, may be off by more (not the heading,
            # which they do not observe: loosened, it would only wander)
            q = self.settings.merged_tilt_noise**2 * duration
            kf.P[ATT.start, ATT.start] += q
            kf.P[ATT.start + 1, ATT.start + 1] += q

    def _close_chain(self) -> None:
        """An index pulse ends the closure chain: one closure measurement when it is whole."""
        assert self.closure is not None
        ch = self.chain
        if ch.measures():
            self.closure.update(ch.raw, ch.turn, ch.time, ch.r, self.position)
            if self._retro:
                self.sins.C = ch.retro_correction(self.closure.x) @ self.sins.C
            else:
                self._closure_replaces_axle_bias()
        ch.restart()

    def _span_rolled(self, lat0: float, lon0: float, c0: NDArray, turn: float) -> None:
        """A merged increment's horizontal displacement from the distance the wheel rolled.

        Across lost increments the speed profile is unknown (a stop in the gap, a pulling
        away), the distance is not: the turn total is exact. The vehicle drove an arc of
        ``|turn| r (1 + k)`` (without an index sensor ``/ (1 + s)``, :func:`aiding.odometry`)
        from its heading at the start of the span to the one at the end: the displacement is
        that arc's chord, along the mean of the two headings.
        """
        sd = self.sins
        h0, h1 = aiding.vehicle_heading(c0, self._axle_b), aiding.vehicle_heading(sd.C, self._axle_b)
        dpsi = (h1 - h0 + np.pi) % (2.0 * np.pi) - np.pi
        mean = h0 + 0.5 * dpsi
        arc = abs(turn) * self.wheel_radius * (1.0 + self.radius_scale)
        if not self.policy.index_sensor:  # the turn is the module's axis gyro, 1 + s times the true one
            arc /= 1.0 + self.axis_scale
        chord = arc * np.sinc(dpsi / (2.0 * np.pi))  # sin(dpsi / 2) / (dpsi / 2)
        sense = np.sign(self.rolling_sign * turn) or 1.0  # -1: the wheel rolled backwards
        want = np.array([np.cos(mean), np.sin(mean), 0.0]) * chord * sense
        d = earth.lla_difference_ned(sd.lat, sd.lon, 0.0, lat0, lon0, 0.0)
        d[2] = 0.0
        sd.correct(d - want, np.zeros(3), np.zeros(3))

    def _reposition(self, position: int, t: float) -> None:
        """The main IMU holds ``position`` from ``t`` (s): another sensor (or the same, reversed)
        lies along the axis, so closure goes on in that position's slot of the one calibrator
        (each position's error is constant: the module leaves the axis gyro as it is; the one
        running total keeps the vehicle's own roll or pitch cancelling between neighbours
        across the changes, which separate estimates per stay would take for bias). A chain in
        progress ends unused (the module changes position at an index pulse, so there is
        none); the filter's rotating-frame y and z biases (other sensors now) start again from
        their prior."""
        if self.closure is not None:
            if position >= self.closure.slots:
                raise ValueError(f"increment at {t:.3f} s in position {position}: closure has "
                                 f"{self.closure.slots} slot(s)")
            if self.chain.time > 0.0:
                self.chain.break_off()
        if self.filter is not None:
            s = self.settings
            for states, values, sigma in ((BG, self.gyro_bias, (s.gyro_bias, s.axis_gyro_bias)),
                                          (BA, self.accel_bias, (s.accel_bias, s.accel_bias))):
                self.filter.reset(np.arange(states.start, states.stop)[1:], sigma)
                values[1:] = 0.0
        self.position = position

    def closure_estimates(self) -> list[tuple[float, float]]:
        """``(scale, bias)`` of closure's estimate for each position of the main IMU (without
        reorientation all is in position 0's; the others stay at zero)."""
        assert self.closure is not None
        return [self.closure.of(q) for q in range(self.closure.slots)]

    def _yaw_rate(self) -> float:
        """The vehicle's turn rate about down over the last increment's step, rad/s (0 before one)."""
        if self._last_step is None:
            return 0.0
        c0, c1, duration = self._last_step
        turned = aiding.vehicle_heading(c1, self._axle_b) - aiding.vehicle_heading(c0, self._axle_b)
        return ((turned + math.pi) % (2.0 * math.pi) - math.pi) / duration

    def arc(self, dt: float) -> tuple[NDArray, NDArray, float]:
        """Where the solution goes in ``dt`` s at its velocity and its last turn rate, along an arc:
        the displacement (NED, m), the rotation about down by half the turn (3 x 3) and the turn (rad)."""
        dpsi = self._yaw_rate() * dt
        half = Rotation.from_rotvec([0.0, 0.0, 0.5 * dpsi]).as_matrix()
        return (half @ self.sins.v) * dt * float(np.sinc(dpsi / (2.0 * math.pi))), half, dpsi

    def coast(self, gap: float) -> None:
        """Cross ``gap`` s with no increments (a module restart, a gap in its samples: the motion
        is unknown).

        Dead reckoning at the last speed and turn rate (along an arc); with the filter, the
        uncertainty grows by what the vehicle could have done meanwhile
        (:meth:`ErrorStateFilter.coast`), its heading only when GNSS is to come. The chains in
        progress (odometry, closure) end unused.
        """
        sd = self.sins
        ahead, half, _ = self.arc(gap)
        sd.correct(-ahead, np.zeros(3), np.zeros(3))
        turn = half @ half
        sd.C, sd.v = turn @ sd.C, turn @ sd.v
        sd.t += gap
        self.odometry.ok = False
        self.chain.ok = False
        if self.filter is not None:
            self.filter.coast(gap, float(np.linalg.norm(sd.v)), heading=self.gnss.expected(sd.t))
        if self.policy.vehicle_from_axle:
            self._level_about_axle()

    def _level_about_axle(self) -> None:
        """An encoder-less wheel module that restarts takes its angle from gravity again, as if the
        vehicle were level: its mount frame turns about the axle by what its angle had drifted.
        The attitude is turned about the axle to level, and the filter allows for the vehicle's
        tilt and acceleration over g (``FilterSettings.reacquired_angle``)."""
        sd = self.sins
        axle = sd.C @ self._axis_b
        down = sd.C @ np.array([0.0, 0.0, 1.0])
        alpha = math.atan2(float(np.cross(axle, down)[2]), float(down[2]))
        sd.C = Rotation.from_rotvec(axle * alpha).as_matrix() @ sd.C
        if self.filter is not None:
            self.filter.P[ATT, ATT] += np.outer(axle, axle) * self.settings.reacquired_angle**2
            self.filter.pin()

    def add_fix(self, fix: PositionFix) -> bool:
        """A GNSS position, used at the end of the increment that holds its time; False when
        it falls after the GNSS window (and is dropped)."""
        return self.gnss.add(fix)

    def _update(self, residual: NDArray, H: NDArray, R: NDArray) -> None:
        """Queue a measurement; :meth:`_flush` makes the increment's updates in one (they are linear)."""
        self._queued.append((residual, H, R))

    def _flush(self) -> None:
        if not self._queued:
            return
        assert self.filter is not None
        r = np.concatenate([q[0] for q in self._queued])
        H = np.concatenate([q[1] for q in self._queued])
        R = np.zeros((len(r), len(r)))  # block-diagonal: the updates' noises are independent
        k = 0
        for q in self._queued:
            m = len(q[0])
            R[k:k + m, k:k + m] = q[2]
            k += m
        self._queued.clear()
        self._apply(self.filter.update(r, H, R))

    def _aid(self, inc: Increment, bias_h: NDArray, still_residual: NDArray, v0: NDArray,
             vehicle_xy: NDArray) -> None:
        """The updates the policy allows at the end of ``inc``."""
        s, sd, pol = self.settings, self.sins, self.policy
        if pol.zero_velocity(inc):
            self._update(*aiding.zupt(sd.v, s))
            self._update(*aiding.zaru(still_residual, bias_h, inc.duration, s,
                                              axle=not pol.index_sensor))
        elif pol.constrained(inc):
            self._vehicle = aiding.vehicle_velocity(sd.C, sd.v, self._axle_b)  # odometry's too
            self._update(*aiding.nhc(sd.C, sd.v, s, self._axle_b, self._vehicle))
        if pol.rolled(inc):
            self._odometry(inc, v0)
        self._vehicle = None
        sums = inc.sum_dtheta_s[:2]
        if not inc.stopped and inc.merged == 1 and not inc.saturated and math.isfinite(sums[0]) \
                and math.isfinite(sums[1]):
            self._update(*aiding.sensor_sums(sums, vehicle_xy, self.gyro_bias[:2], self.spin_tilt,
                                                     bias_h[:2, :2], inc.duration, inc.turn, s))
        if "gnss" in pol.updates and self.gnss.fixes:
            for update in self.gnss.updates(sd, self.filter.P):
                self._update(*update)
        self._flush()

    def _odometry(self, inc: Increment, v0: NDArray) -> None:
        """Odometry over the chain of increments from one index pulse to the next.

        A pulse-to-pulse turn is exact, whatever the module's angle estimates between
        pulses (at pulling away it holds the angle while the wheel creeps, and the next
        pulse gives all of it back at once): so the distance rolled is compared over the
        chain, as the mean speed against the navigation's mean forward speed. A chain
        with a stop in it, or longer than :data:`ODOMETRY_CHAIN_S`, is not used: its
        velocity error is not the present one. A chain through lost increments (a merged
        one) is used up to :data:`MERGED_CHAIN_S`: its mean speed against the present one,
        with what the speed may have changed by across it (:data:`MERGED_ACCEL`) as noise.
        """
        ch, s = self.odometry, self.settings
        forward = float(aiding.vehicle_forward(self.sins.C, self._axle_b) @ (v0 + self.sins.v)) * 0.5
        ch.add(inc.turn, inc.duration, forward, inc.stopped, inc.merged > 1)
        if not inc.end_pulse:
            return
        if ch.usable(s.merged_chain if ch.merged else s.odometry_chain):
            speed = self.rolling_sign * ch.turn * self.wheel_radius / ch.time
            sd = self.sins
            # the chain's mean forward speed against its mean rolled speed (the present speed
            # differs by a T / 2 accelerating at a); across lost increments only the present one
            r, H, R = aiding.odometry(sd.C, sd.v, speed, self.radius_scale, s, self._axle_b,
                                      None if self.policy.index_sensor else self.axis_scale, self._vehicle,
                                      None if ch.merged else ch.nav / ch.time)
            if ch.merged:
                # across lost increments only the mean speed is known: the present one may differ
                # by what the vehicle can accelerate in half the span
                R = R + (s.merged_accel * 0.5 * ch.time) ** 2
            self._update(r, H, R)
        ch.restart()

    def _apply(self, dx: NDArray) -> None:
        """Take an error estimate off the solution and the sensor-error estimates (closed loop)."""
        self.sins.correct(dx[POS], dx[VEL], dx[ATT])
        self.gyro_bias -= dx[BG]
        self.accel_bias -= dx[BA]
        self.axis_scale -= dx[SCALE]
        self.radius_scale -= dx[RADIUS]
        self.spin_tilt -= dx[SPIN]

    def _closure_replaces_axle_bias(self) -> None:
        """Closure's axle-gyro bias replaces the filter's: its axle bias state is what closure
        leaves, and starts again from its prior (``axis_gyro_bias``), uncorrelated.

        Instead of the retro-correction on a wheel with the filter: at the stops its
        zero-velocity and zero-rate updates have already taken back the tilt that the axle
        gyro's bias built before closure knew it (they see it in gravity), so a retro-correction
        would take it back twice (``tests/test_field_test.py``,
        ``test_an_axle_gyro_bias_is_taken_back_once``).
        """
        assert self.filter is not None
        self.gyro_bias[2] = 0.0
        self.filter.reset([BG.start + 2], [self.settings.axis_gyro_bias])

def navigate(state: NavState, inc: Increments, c_bm: Rotation, policy: MountPolicy,
             vertical: str = "free") -> NavTrack:
    """Run :class:`RevolutionNavigator` over a record; the track has one row per cut."""
    nav = RevolutionNavigator(state, c_bm, policy, vertical)
    return NavTrack.from_states([nav.sins.state] + [nav.feed(x) for x in inc])


class LevelledNavigator:
    """Levelling at rest, then :class:`RevolutionNavigator`, as a stream of increments.

    Levels on the increments of the first ``cfg.align_s`` seconds (the vehicle at
    rest), heading given, then navigates every increment from the first one on, those it
    levelled on as at rest (a vertical axis's closure calibrates on them). The
    host and the evaluation protocols both use it, so they level alike. ``add``
    returns the navigation states it produced: none while aligning.
    """

    def __init__(self, cfg: NavConfig) -> None:
        self.cfg = cfg
        self.c_bm = cfg.c_bm
        self.buffer: list[Increment] = []
        self.nav: RevolutionNavigator | None = None
        self.settings = filter_settings(cfg)
        self._fixes: list[PositionFix] = []

    def add_fix(self, fix: PositionFix) -> bool:
        """A GNSS position (module time), held until the navigation starts; False when it falls
        after the GNSS window."""
        if self.nav is not None:
            return self.nav.add_fix(fix)
        if not self.cfg.in_gnss_window(fix.t):
            return False
        self._fixes.append(fix)
        return True

    def _levelling_count(self) -> int:
        """How many of the buffered increments to level on: ``align_s`` of them (the one reaching
        it included), on a wheel up to a merged one in which it turned by ``NavConfig.levelling_turn``;
        at least the first. A merged increment across lost frames may run on into the drive, and
        levelling on the pulling away would tilt the solution by degrees."""
        wheel = Mount(kind=self.cfg.mount).is_wheel
        total, n = 0.0, 0
        for inc in self.buffer:
            if n and wheel and inc.merged > 1 and abs(inc.turn) > self.cfg.levelling_turn:
                break
            n += 1
            total += inc.duration
            if total >= self.cfg.align_s - 1e-6:
                break
        return n

    def _begin(self) -> list[NavState]:
        cfg = self.cfg
        n = self._levelling_count()
        th = np.array([s.dtheta_m - np.array([0.0, 0.0, s.turn]) for s in self.buffer[:n]])
        levelled = self.buffer[:n]
        # where the filter corrects each velocity change for the gyros' biases (a motor-turned platform's)
        # it is levelled on so; elsewhere the levelling's tilt takes up what they make of it at rest
        corrected = cfg.policy.filtering and cfg.policy.platform
        dv = levelling_increments(levelled) if corrected else np.array([s.dv_m for s in levelled])
        c_nb = align(self.c_bm.apply(th), self.c_bm.apply(dv), cfg.heading)
        st = NavState(self.buffer[0].t0, cfg.lat, cfg.lon, cfg.alt, np.zeros(3), c_nb)
        self.nav = RevolutionNavigator(st, self.c_bm, cfg.policy, cfg.vertical, cfg=cfg,
                                       settings=self.settings)
        for fix in self._fixes:
            self.nav.add_fix(fix)
        self._fixes.clear()
        out = []
        for i, s in enumerate(self.buffer):
            st = self.nav.feed(s, at_rest=i < n)  # levelled on: the vehicle stood still
            out += [*self.nav.sector_states, st]
        self.buffer.clear()
        return out

    def sector_state(self, piece: Increment) -> NavState | None:
        """A sector of the increment under way as it ended: its state (None while levelling)."""
        return None if self.nav is None else self.nav.sector_state(piece)

    def add(self, inc: Increment) -> list[NavState]:
        """Take one increment; returns the states it produced (several when levelling ends, or
        when it has sectors: the states at their ends, flagged ``within``, before its own)."""
        if self.nav is not None:
            st = self.nav.feed(inc)
            return [*self.nav.sector_states, st] if self.nav.sector_states else [st]
        self.buffer.append(inc)
        if sum(b.duration for b in self.buffer) < self.cfg.align_s - 1e-6:
            return []
        return self._begin()

    def finish(self) -> list[NavState]:
        """Start on what there is if the record ended while aligning."""
        return self._begin() if self.nav is None and self.buffer else []
