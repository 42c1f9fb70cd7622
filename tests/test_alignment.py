import numpy as np
import pytest

from rotmod import earth
from rotmod.frames import attitude_from_euler, euler_from_attitude
from rotmod.nav import alignment


def test_levelling_recovers_roll_and_pitch():
    c = attitude_from_euler(0.05, -0.12, 1.0)
    f_b = c.inv().apply([0.0, 0.0, -9.8])
    roll, pitch = alignment.level(f_b)
    assert np.isclose(roll, 0.05) and np.isclose(pitch, -0.12)


def test_align_from_increments_with_heading():
    c = attitude_from_euler(0.02, 0.03, 0.0)
    dv = np.tile(c.inv().apply([0.0, 0.0, -9.8]) * 0.5, (20, 1))
    out = alignment.align(np.zeros((20, 3)), dv, heading=2.0)
    assert np.allclose(euler_from_attitude(out), [0.02, 0.03, 2.0])


def test_heading_from_track():
    lat0, lon0 = 0.5, 0.6
    rn, re = earth.principal_radii(lat0)
    d = np.linspace(0, 30, 31)
    lat = lat0 + d * np.cos(0.7) / rn
    lon = lon0 + d * np.sin(0.7) / (re * np.cos(lat0))
    assert np.isclose(alignment.heading_from_track(lat, lon), 0.7, atol=1e-6)
    with pytest.raises(ValueError, match="never moves"):
        alignment.heading_from_track(lat[:3], lon[:3], 100.0)
