"""GNSS fixes as measurements: the window, the age limit, the innovation gate."""

import numpy as np
from scipy.spatial.transform import Rotation

from rotmod import earth
from rotmod.nav.config import NavConfig
from rotmod.nav.ekf import FilterSettings
from rotmod.nav.gnss_aiding import GnssAiding
from rotmod.nav.strapdown import Strapdown
from rotmod.types import NavState, PositionFix

LAT, LON = np.deg2rad(32.77), np.deg2rad(35.05)


def _at(north_m: float, t: float, sigma: float = 0.5) -> PositionFix:
    """A fix ``north_m`` north of the start at module time ``t``."""
    return PositionFix(t, LAT + north_m / earth.A, LON, 0.0, sigma, 2 * sigma)


def _setup(**cfg):
    sd = Strapdown(NavState(10.0, LAT, LON, 0.0, np.zeros(3), Rotation.identity()), "hold")
    return sd, GnssAiding(NavConfig(mount="chassis", **cfg), FilterSettings(), None)


def test_fixes_after_the_window_are_dropped_and_old_ones_counted_stale():
    sd, g = _setup(gnss_until=9.0)
    assert g.add(_at(0.0, 5.0)) and g.add(_at(0.0, 8.5)) and not g.add(_at(0.0, 9.5))
    P = np.eye(19)
    ups = list(g.updates(sd, P))  # the solution is at 10 s: the fix at 5 s is older than 2 s
    assert len(ups) == 1 and g.counts() == {"used": 1, "for_course": 0, "rejected": 0, "stale": 1}


def test_a_jump_is_kept_out_by_the_gate_and_a_fix_where_the_solution_is_passes():
    sd, g = _setup()
    P = np.diag(np.full(19, 1e-2))
    near = _at(0.3, 10.0)
    g.add(near)
    g.add(_at(100.0, 10.0))  # a receiver's jump: chi-square in the thousands
    ups = list(g.updates(sd, P))
    assert len(ups) == 1 and g.rejected == 1
    north = earth.lla_difference_ned(near.lat, near.lon, 0.0, LAT, LON, 0.0)[0]
    assert 0.29 < north < 0.31 and np.isclose(ups[0][0][0], -north, atol=1e-9)  # predicted minus fix
