"""Streaming navigation on per-revolution increments: compensation and SINS in one loop.

Holds :class:`RevolutionNavigator`, which takes demodulated increments one at a
time (as the host receives them), removes the modulation turn, calibrates the axis
gyro by revolution closure with the vehicle's rotation about the axis predicted
from its own attitude, and steps the NED strapdown; and :func:`navigate`, which
runs it over a record.

Closure needs the vehicle's own rotation ``r`` about the axis during each
revolution (see :mod:`rotmod.modulation`). The rotation of the navigation frame
(Earth rate plus transport rate, ~6e-5 rad/s) is known from the attitude and is
always included: left out, it is learnt as a bias that changes with heading, and
on a wheel that is a pitch error of ~1e-5 rad/s. The vehicle's rotation relative to
the navigation frame about the axis is taken as zero: true on average for a wheel
axle (pitch) and a longitudinal axis (roll) on a road, and for any axis at rest;
not for a vertical axis while moving, which is why ``calibrate`` can restrict the
updates (for instance to standstill).

Units: s, rad, m/s. Frames: m mount, b body FRD, n NED.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from rotmod.frames import cross3, rotvec_matrix
from rotmod.modulation import ClosureCalibrator
from rotmod.revolution import RevolutionIncrements
from rotmod.strapdown import NavState, NavTrack, Strapdown


class RevolutionNavigator:
    """Per-increment compensation, closure calibration and NED strapdown."""

    def __init__(self, state: NavState, c_bm: Rotation, closure: ClosureCalibrator | None = None,
                 vertical: str = "free", standstill_hold: bool = False) -> None:
        self.sins = Strapdown(state, vertical)
        self.c_bm = c_bm
        self._c_mb = c_bm.inv().as_matrix()
        self._c_bm = c_bm.as_matrix()
        self._axis_b = self._c_bm[:, 2].copy()
        self.closure = closure
        self.standstill_hold = standstill_hold
        # closure bookkeeping, in the navigation frame: sums of the axis direction times
        # the measured axis component, the duration and the component as corrected
        self._raw_sum = np.zeros(3)
        self._time_sum = np.zeros(3)
        self._applied_sum = np.zeros(3)
        # the chain since the last index pulse: raw axis component, turn, duration, r
        self._chain = np.zeros(4)
        self._chain_ok = True
        self._chain_started = False  # the record may open between pulses

    def frame_rotation_m(self) -> NDArray:
        """Rotation rate of the navigation frame (Earth + transport) in the mount frame, rad/s."""
        sd = self.sins
        w_ie, w_en, _, _, _ = sd.earth_terms(sd.lat, sd.alt, sd.v)
        return self._c_mb @ (sd.C.T @ (w_ie + w_en))

    def expected_axis_rotation(self, duration: float, dtheta_m: NDArray, turn: float) -> float:
        """The vehicle's rotation about the axis over one revolution, rad.

        The mount turns with the navigation frame, ``a = w_in T``, and relative to it
        by ``c`` with no axis component (see the module docstring); composed,
        ``rotvec(exp(a) exp(c)) = a + c + (a x c) / 2 + ...``, whose axis component is
        ``a_z + (a x c)_z / 2`` with ``c`` taken from the measurement itself. The
        cross term is ~5e-7 rad a revolution in a corner: left out, it is learnt as a
        bias.
        """
        a = self.frame_rotation_m() * duration
        c = np.array(dtheta_m, dtype=float)
        c[2] -= turn
        c -= a
        return float(a[2] + 0.5 * cross3(a, c)[2])

    def feed(self, duration: float, dtheta_m: ArrayLike, dv_m: ArrayLike, turn: float,
             full: bool, calibrate: bool = True, end_pulse: bool | None = None) -> NavState:
        """One increment (mount frame, axis component holding ``turn``); returns the new state.

        ``full``: both ends are index pulses; ``end_pulse``: it ends at one (default:
        ``full``). ``calibrate=False`` keeps it out of the closure estimate (a
        saturated revolution, or a vertical axis on the move).

        Every increment's axis component is corrected, ``(raw - b T) / (1 + s)``, before
        the turn comes off: a chain of partial increments between two pulses then sums
        to the corrected whole, whatever the module's intermediate angle estimates
        (they hide the gyro's bias in the angle; the pulse that ends the chain gives it
        back). A chain, or a single revolution, from pulse to pulse is one closure
        measurement.
        """
        end_pulse = full if end_pulse is None else end_pulse
        dtheta = np.array(dtheta_m, dtype=float)
        stopped = not full and turn == 0.0
        if self.closure is not None:
            raw = dtheta[2]
            dtheta[2] = self.closure.correct(raw, duration)
            axis_n = self.sins.C @ self._axis_b
            self._raw_sum += axis_n * raw
            self._time_sum += axis_n * duration
            self._applied_sum += axis_n * dtheta[2]
            self._chain += np.array([raw, turn, duration,
                                     self.expected_axis_rotation(duration, dtheta, turn)])
            self._chain_ok &= calibrate
        dtheta[2] -= turn
        if self.standstill_hold and stopped:
            # the module reports the wheel stopped: a stopped wheel is a stopped car, so
            # the axes across the axle turn with the Earth only (a zero angular rate
            # update): their unmodulated biases would otherwise act at every stop. The
            # axle component is kept (closure-corrected): it carries any error in the
            # module's held angle, which the next index pulse takes back exactly.
            dtheta[:2] = self.frame_rotation_m()[:2] * duration
        self.sins.step(duration, self._c_bm @ dtheta, self._c_bm @ np.asarray(dv_m, dtype=float))
        if self.closure is not None and end_pulse:
            raw_c, turn_c, dur_c, r_c = self._chain
            # a chain that made no net turn (a reversal through the mark) measures nothing
            if self._chain_ok and self._chain_started and abs(turn_c) > np.pi:
                self.closure.update(raw_c, turn_c, dur_c, r_c)
                self._retro_correct()
            self._chain[:] = 0.0
            self._chain_ok = True
            self._chain_started = True
        return self.sins.state

    def _retro_correct(self) -> None:
        """Take back what the earlier revolutions were under- or over-corrected by.

        Closure is linear in the measurement, so the total axis rotation the SINS should
        have integrated so far is ``(sum raw - b sum T) / (1 + s)`` with today's
        estimate, each term along the axis as it pointed in the navigation frame then;
        the difference from what it did integrate is an attitude error in the
        navigation frame, removed here. The early revolutions and the initial
        standstill, before the estimate settles, would otherwise leave a permanent
        tilt (0.08 deg/s of axle-gyro bias over a 10 s stop is 0.8 deg).
        """
        ideal = (self._raw_sum - self.closure.bias * self._time_sum) / (1.0 + self.closure.scale)
        delta_n = self._applied_sum - ideal
        self.sins.C = rotvec_matrix(-delta_n) @ self.sins.C
        self._applied_sum = ideal


def navigate(state: NavState, inc: RevolutionIncrements, c_bm: Rotation,
             closure: ClosureCalibrator | None = None, vertical: str = "free",
             calibrate: ArrayLike | None = None, standstill_hold: bool = False) -> NavTrack:
    """Run :class:`RevolutionNavigator` over a record; the track has one row per cut."""
    nav = RevolutionNavigator(state, c_bm, closure, vertical, standstill_hold)
    n = len(inc)
    allow = np.ones(n, dtype=bool) if calibrate is None else np.asarray(calibrate, dtype=bool)
    lat, lon, alt = (np.empty(n + 1) for _ in range(3))
    vel = np.empty((n + 1, 3))
    quat = np.empty((n + 1, 4))

    def record(i: int, s: NavState) -> None:
        lat[i], lon[i], alt[i], vel[i], quat[i] = s.lat, s.lon, s.alt, s.velocity_n, s.c_nb.as_quat()

    record(0, nav.sins.state)
    dur = inc.duration
    for j in range(n):
        record(j + 1, nav.feed(dur[j], inc.dtheta_m[j], inc.dv_m[j], inc.turn[j], bool(inc.full[j]),
                               bool(allow[j] and not inc.saturated[j]), bool(inc.end_pulse[j])))
    t = np.concatenate([inc.t0[:1], inc.t1])
    return NavTrack(t, lat, lon, alt, vel, Rotation.from_quat(quat))




@dataclass
class Step:
    """One increment as :class:`LevelledNavigator` takes it (mount frame at its start)."""

    duration: float
    dtheta_m: NDArray  #: rad; z holds the turn
    dv_m: NDArray  #: m/s
    turn: float
    full: bool
    end_pulse: bool
    calibrate: bool  #: may update closure
    t0: float = 0.0


class LevelledNavigator:
    """Levelling at rest, then :class:`RevolutionNavigator`, as a stream of increments.

    Levels on the increments of the first ``align_s`` seconds (the vehicle at rest),
    heading given, then navigates every increment from the first one on. The host
    and the core pipeline both use it, so they level alike. ``add`` returns the
    navigation states it produced: none while aligning.
    """

    def __init__(self, lat: float, lon: float, alt: float, heading: float, c_bm: Rotation,
                 align_s: float = 9.0, closure: bool = True, vertical: str = "hold",
                 standstill_hold: bool = False) -> None:
        self.start = (lat, lon, alt, heading)
        self.c_bm = c_bm
        self.align_s = align_s
        self.closure = closure
        self.vertical = vertical
        self.standstill_hold = standstill_hold
        self.buffer: list[Step] = []
        self.nav: RevolutionNavigator | None = None

    def _begin(self) -> list[NavState]:
        from rotmod.alignment import align

        n = next((i + 1 for i, s in enumerate(self.buffer)
                  if sum(b.duration for b in self.buffer[:i + 1]) >= self.align_s - 1e-6), len(self.buffer))
        th = np.array([s.dtheta_m - np.array([0.0, 0.0, s.turn]) for s in self.buffer[:n]])
        dv = np.array([s.dv_m for s in self.buffer[:n]])
        c_nb = align(self.c_bm.apply(th), self.c_bm.apply(dv), self.start[3])
        lat, lon, alt, _ = self.start
        st = NavState(self.buffer[0].t0, lat, lon, alt, np.zeros(3), c_nb)
        self.nav = RevolutionNavigator(st, self.c_bm, ClosureCalibrator() if self.closure else None,
                                       self.vertical, self.standstill_hold)
        out = [self._step(s) for s in self.buffer]
        self.buffer.clear()
        return out

    def _step(self, s: Step) -> NavState:
        assert self.nav is not None
        return self.nav.feed(s.duration, s.dtheta_m, s.dv_m, s.turn, s.full, s.calibrate, s.end_pulse)

    def add(self, s: Step) -> list[NavState]:
        if self.nav is not None:
            return [self._step(s)]
        self.buffer.append(s)
        if sum(b.duration for b in self.buffer) < self.align_s - 1e-6:
            return []
        return self._begin()

    def finish(self) -> list[NavState]:
        """Start on what there is if the record ended while aligning."""
        return self._begin() if self.nav is None and self.buffer else []
