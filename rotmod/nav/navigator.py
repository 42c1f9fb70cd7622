"""Streaming navigation on per-revolution increments: compensation and SINS in one loop.

Holds :class:`RevolutionNavigator`, which takes demodulated increments one at a time (as
the host receives them), removes the modulation turn, calibrates the axis gyro by
revolution closure with the vehicle's rotation about the axis predicted from its
own attitude, and steps the NED strapdown; :class:`LevelledNavigator`, levelling at
rest and then the navigator, the one entry the host and the evaluation protocols
share; and :func:`navigate`, which runs the navigator over a record. What may
calibrate and when the attitude is held is :class:`rotmod.nav.policy.MountPolicy`'s
to say.

Closure needs the vehicle's own rotation ``r`` about the axis during each
revolution (see :mod:`rotmod.modulation`). The rotation of the navigation frame
(Earth rate plus transport rate, ~6e-5 rad/s) is known from the attitude and is
always included: left out, it is learnt as a bias that changes with heading, and
on a wheel that is a pitch error of ~1e-5 rad/s. The vehicle's rotation relative to
the navigation frame about the axis is taken as zero: true on average for a wheel
axle (pitch) and a longitudinal axis (roll) on a road, and for any axis at rest;
not for a vertical axis while moving (see the policy).

Units: s, rad, m/s. Frames: m mount, b body FRD, n NED.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from rotmod.frames import cross3, rotvec_matrix
from rotmod.nav.alignment import align
from rotmod.nav.closure import ClosureCalibrator
from rotmod.nav.config import NavConfig
from rotmod.nav.policy import MountPolicy
from rotmod.nav.strapdown import Strapdown
from rotmod.types import Increment, Increments, NavState, NavTrack


class RevolutionNavigator:
    """Per-increment compensation, closure calibration and NED strapdown."""

    def __init__(self, state: NavState, c_bm: Rotation, policy: MountPolicy,
                 vertical: str = "free", closure: ClosureCalibrator | None = None) -> None:
        self.sins = Strapdown(state, vertical)
        self.c_bm = c_bm
        self._c_mb = c_bm.inv().as_matrix()
        self._c_bm = c_bm.as_matrix()
        self._axis_b = self._c_bm[:, 2].copy()
        self.policy = policy
        self.closure = (closure or ClosureCalibrator()) if policy.closure else None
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

    def feed(self, inc: Increment) -> NavState:
        """One increment (mount frame, axis component holding the turn); returns the new state.

        Every increment's axis component is corrected, ``(raw - b T) / (1 + s)``, before
        the turn comes off: a chain of partial increments between two pulses then sums
        to the corrected whole, whatever the module's intermediate angle estimates
        (they hide the gyro's bias in the angle; the pulse that ends the chain gives it
        back). A chain, or a single revolution, from pulse to pulse is one closure
        measurement; the policy says which increments may take part.
        """
        duration, turn = inc.duration, inc.turn
        dtheta = np.array(inc.dtheta_m, dtype=float)
        if self.closure is not None:
            raw = dtheta[2]
            dtheta[2] = self.closure.correct(raw, duration)
            axis_n = self.sins.C @ self._axis_b
            self._raw_sum += axis_n * raw
            self._time_sum += axis_n * duration
            self._applied_sum += axis_n * dtheta[2]
            self._chain += np.array([raw, turn, duration,
                                     self.expected_axis_rotation(duration, dtheta, turn)])
            self._chain_ok &= self.policy.may_calibrate(inc)
        dtheta[2] -= turn
        if self.policy.holds(inc):
            # the module reports the wheel stopped: a stopped wheel is a stopped car, so
            # the axes across the axle turn with the Earth only (a zero angular rate
            # update): their unmodulated biases would otherwise act at every stop. The
            # axle component is kept (closure-corrected): it carries any error in the
            # module's held angle, which the next index pulse takes back exactly.
            dtheta[:2] = self.frame_rotation_m()[:2] * duration
        self.sins.step(duration, self._c_bm @ dtheta, self._c_bm @ np.asarray(inc.dv_m, dtype=float))
        if self.closure is not None and inc.end_pulse:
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


def navigate(state: NavState, inc: Increments, c_bm: Rotation, policy: MountPolicy,
             vertical: str = "free") -> NavTrack:
    """Run :class:`RevolutionNavigator` over a record; the track has one row per cut."""
    nav = RevolutionNavigator(state, c_bm, policy, vertical)
    return NavTrack.from_states([nav.sins.state] + [nav.feed(x) for x in inc])


class LevelledNavigator:
    """Levelling at rest, then :class:`RevolutionNavigator`, as a stream of increments.

    Levels on the increments of the first ``cfg.align_s`` seconds (the vehicle at
    rest), heading given, then navigates every increment from the first one on. The
    host and the evaluation protocols both use it, so they level alike. ``add``
    returns the navigation states it produced: none while aligning.
    """

    def __init__(self, cfg: NavConfig) -> None:
        self.cfg = cfg
        self.c_bm = cfg.c_bm
        self.buffer: list[Increment] = []
        self.nav: RevolutionNavigator | None = None

    def _begin(self) -> list[NavState]:
        cfg = self.cfg
        n = next((i + 1 for i, s in enumerate(self.buffer)
                  if sum(b.duration for b in self.buffer[:i + 1]) >= cfg.align_s - 1e-6), len(self.buffer))
        th = np.array([s.dtheta_m - np.array([0.0, 0.0, s.turn]) for s in self.buffer[:n]])
        dv = np.array([s.dv_m for s in self.buffer[:n]])
        c_nb = align(self.c_bm.apply(th), self.c_bm.apply(dv), cfg.heading)
        st = NavState(self.buffer[0].t0, cfg.lat, cfg.lon, cfg.alt, np.zeros(3), c_nb)
        self.nav = RevolutionNavigator(st, self.c_bm, cfg.policy, cfg.vertical)
        out = [self.nav.feed(s) for s in self.buffer]
        self.buffer.clear()
        return out

    def add(self, inc: Increment) -> list[NavState]:
        """Take one increment; returns the states it produced (several when levelling ends)."""
        if self.nav is not None:
            return [self.nav.feed(inc)]
        self.buffer.append(inc)
        if sum(b.duration for b in self.buffer) < self.cfg.align_s - 1e-6:
            return []
        return self._begin()

    def finish(self) -> list[NavState]:
        """Start on what there is if the record ended while aligning."""
        return self._begin() if self.nav is None and self.buffer else []
