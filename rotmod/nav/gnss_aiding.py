"""GNSS position fixes as the aiding filter's measurements: the window, the gate, the course.

Holds :class:`GnssAiding`: the fixes not yet used (each is used at the end of the increment
that holds its time, taken back to it at the present velocity), the GNSS window
(``NavConfig.gnss_until``), the innovation gate (``FilterSettings.gate_chi2``: a receiver's
jump is kept out), the age limit (``FilterSettings.fix_max_age``), the heading found from the
GNSS course where none is given (``NavConfig.heading_from_gnss``), and the widening of the fixes
by an unknown antenna lever arm as the vehicle turns; with the counts the host reports.

Units: s, rad, m. Frames: n NED, b body FRD.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from rotmod import earth
from rotmod.frames import rotation_z
from rotmod.nav import aiding
from rotmod.nav.config import NavConfig
from rotmod.nav.ekf import ATT, FilterSettings
from rotmod.nav.strapdown import Strapdown
from rotmod.types import PositionFix

Update = tuple[NDArray, NDArray, NDArray]  #: a measurement: residual, H, R


def lever_chord(length: float, turn: float | NDArray) -> float | NDArray:
    """m: how far a lever arm ``length`` m long moves its far end as the vehicle turns by ``turn``
    (rad), ``2 l |sin(turn / 2)|``: an antenna's place against the navigated point."""
    return 2.0 * length * np.abs(np.sin(0.5 * np.asarray(turn)))


class GnssAiding:
    """The fixes of one run and what became of them."""

    def __init__(self, cfg: NavConfig, settings: FilterSettings, axle_b: NDArray | None) -> None:
        self.cfg, self.settings = cfg, settings
        self._axle_b = axle_b  #: the axle the vehicle frame is built from (None: the mount frame's)
        self.lever_b = np.asarray(cfg.gnss_lever_b, dtype=float)
        self.fixes: deque[PositionFix] = deque()  #: fixes not yet used
        #: the first fix and the solution there, while the heading waits for the GNSS course
        self._course_anchor: tuple[PositionFix, NDArray] | None = None
        self.heading_found = not cfg.heading_from_gnss  #: the heading is the GNSS course's
        self.used = 0  #: fixes the filter took
        self.for_course = 0  #: fixes that only found the heading
        self.rejected = 0  #: fixes the innovation gate kept out
        self.stale = 0  #: fixes older than ``fix_max_age`` when their increment ended
        self._fix_heading: float | None = None  #: rad, the vehicle's heading at the first fix taken

    def add(self, fix: PositionFix) -> bool:
        """Queue a fix (module time); False when it falls after the GNSS window (and is dropped)."""
        if not self.cfg.in_gnss_window(fix.t):
            return False
        self.fixes.append(fix)
        return True

    def expected(self, t: float) -> bool:
        """True when fixes are coming at module time ``t`` (s): GNSS used, fixes seen, the window open."""
        return "gnss" in self.cfg.updates and bool(self.used or self.fixes) and self.cfg.in_gnss_window(t)

    def updates(self, sd: Strapdown, P: NDArray) -> Iterator[Update]:
        """The measurements of the fixes due by the solution's time ``sd.t``, against the prior
        covariance ``P`` (the gate's); the course, once found, turns the solution and ``P``."""
        s = self.settings
        while self.fixes and self.fixes[0].t <= sd.t + 1e-9:
            fix = self.fixes.popleft()
            if sd.t - fix.t > s.fix_max_age:
                self.stale += 1
                continue
            predicted_minus_fix = self._predicted_minus_fix(sd, fix)
            if not self.heading_found:
                predicted_minus_fix = self._course(sd, P, fix, predicted_minus_fix)
                if not self.heading_found:  # a fix against a heading not yet known teaches the filter wrong
                    self.for_course += 1
                    continue
            sigma_h = float(np.hypot(np.hypot(self.cfg.gnss_sigma_h or fix.sigma_h,
                                              np.hypot(sd.v[0], sd.v[1]) * self.cfg.gnss_time_sigma),
                                     self.lever_uncertainty(sd.C)))
            r, H, R = aiding.position_fix(predicted_minus_fix, sd.C, self.lever_b, sigma_h,
                                          max(fix.sigma_v, sigma_h))
            if self._outlier(P, r[:2], H[:2], R[:2, :2]):
                self.rejected += 1
                continue
            self.used += 1
            yield r, H, R

    def _course(self, sd: Strapdown, P: NDArray, fix: PositionFix, predicted_minus_fix: NDArray) -> NDArray:
        """The heading from the GNSS course: once a fix lies ``course_distance`` from the first, the
        solution is turned about down (attitude, velocity, and position about where it was at the
        first fix) so that its displacement between the two fixes' times points the way theirs
        does. Returns the fix's residual after the turn."""
        if self._course_anchor is None:
            self._course_anchor = (fix, predicted_minus_fix.copy())
            return predicted_minus_fix
        first, a1 = self._course_anchor  # a1: the solution at the first fix's time, from that fix
        g = earth.lla_difference_ned(fix.lat, fix.lon, 0.0, first.lat, first.lon, 0.0)
        n = g + predicted_minus_fix - a1  # the solution's displacement between the two fix times
        distance = self.settings.course_distance
        if np.hypot(g[0], g[1]) < distance or np.hypot(n[0], n[1]) < 0.5 * distance:
            return predicted_minus_fix
        turn = np.arctan2(g[1], g[0]) - np.arctan2(n[1], n[0])
        rz = rotation_z(turn).as_matrix()
        rel = earth.lla_difference_ned(sd.lat, sd.lon, 0.0, first.lat, first.lon, 0.0) - a1
        rel[2] = 0.0
        sd.correct(rel - rz @ rel, sd.v - rz @ sd.v, np.zeros(3))
        sd.C = rz @ sd.C
        self.heading_found = True
        if P is not None:
            heading = ATT.start + 2
            P[heading, heading] = max(P[heading, heading], self.settings.course_sigma**2)
        return self._predicted_minus_fix(sd, fix)

    def lever_uncertainty(self, c_nb: NDArray) -> float:
        """m: how far an unknown antenna lever arm (``gnss_lever_sigma`` long, horizontal) has moved
        the fixes against the navigated point since the first fix, ``2 l sin(dpsi / 2)`` with
        ``dpsi`` the vehicle's turn since then (attitude ``c_nb``). The start position came from
        the antenna, so the lever arm is in it; what the fixes then say of the heading is wrong by
        as much as the lever arm turned with the vehicle (0 where it is known)."""
        lever = self.cfg.gnss_lever_sigma
        if lever <= 0.0:
            return 0.0
        heading = aiding.vehicle_heading(c_nb, self._axle_b)
        if self._fix_heading is None:
            self._fix_heading = heading
        dpsi = (heading - self._fix_heading + math.pi) % (2.0 * math.pi) - math.pi
        return float(lever_chord(lever, dpsi))

    def _predicted_minus_fix(self, sd: Strapdown, fix: PositionFix) -> NDArray:
        """The antenna's predicted position (navigated point plus the lever arm, taken back to
        the fix's time at the present velocity) less the fix, NED, m."""
        at_fix = earth.lla_difference_ned(sd.lat, sd.lon, sd.alt, fix.lat, fix.lon, fix.alt)
        return at_fix + sd.C @ self.lever_b - sd.v * (sd.t - fix.t)

    def _outlier(self, P: NDArray, residual: NDArray, H: NDArray, R: NDArray) -> bool:
        """True when a measurement's innovation is beyond ``gate_chi2`` (a GNSS jump)."""
        S = H @ P @ H.T + R
        return float(residual @ np.linalg.solve(S, residual)) > self.settings.gate_chi2

    def counts(self) -> dict[str, int]:
        """What became of the fixes given: used, for the course, rejected by the gate, stale."""
        return {"used": self.used, "for_course": self.for_course, "rejected": self.rejected,
                "stale": self.stale}
