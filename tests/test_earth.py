import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from rotmod import earth


def test_normal_gravity_at_equator_and_pole():
    # WGS-84 defining values: 9.7803253359 at the equator, 9.8321849378 at the poles
    assert abs(earth.gravity(0.0) - 9.7803253359) < 1e-9
    assert abs(earth.gravity(np.pi / 2) - 9.8321849378) < 1e-7


def test_gravity_decreases_with_height_at_free_air_rate():
    # free-air gradient about 3.086e-6 s^-2
    dg = (earth.gravity(0.7, 0.0) - earth.gravity(0.7, 1000.0)) / 1000.0
    assert 3.07e-6 < dg < 3.10e-6


def test_radii_of_curvature_at_equator():
    rn, re = earth.principal_radii(0.0)
    assert abs(re - earth.A) < 1e-6
    assert abs(rn - earth.A * (1 - earth.E2)) < 1e-6


@given(st.floats(-1.5, 1.5), st.floats(-3.1, 3.1), st.floats(-500, 9000))
def test_lla_ecef_round_trip(lat, lon, alt):
    r = earth.lla_to_ecef(lat, lon, alt)
    lat2, lon2, alt2 = earth.ecef_to_lla(r)
    assert abs(lat2 - lat) < 1e-11 and abs(lon2 - lon) < 1e-11 and abs(alt2 - alt) < 1e-5


def test_gravitation_plus_centrifugal_is_normal_gravity():
    lat, lon, alt = 0.57, 0.61, 120.0
    r = earth.lla_to_ecef(lat, lon, alt)
    g_e = earth.gravitation_ecef(r) + earth.RATE**2 * np.array([r[0], r[1], 0.0])
    g_n = earth.ned_to_ecef_rotation(lat, lon).inv().apply(g_e)
    assert np.allclose(g_n, [0.0, 0.0, earth.gravity(lat, alt)], atol=1e-12)


def test_ned_rotation_columns():
    c = earth.ned_to_ecef_rotation(0.0, 0.0).as_matrix()
    # at (0, 0): north = +z, east = +y, down = -x
    assert np.allclose(c[:, 0], [0, 0, 1]) and np.allclose(c[:, 1], [0, 1, 0])
    assert np.allclose(c[:, 2], [-1, 0, 0])


def test_schuler_period():
    assert abs(2 * np.pi / earth.SCHULER_RATE / 60.0 - 84.4) < 0.1


@given(st.floats(-1.5, 1.5), st.floats(-500, 9000))
def test_scalar_fast_path_equals_the_vector_functions(lat, alt):
    rn, re, g = earth.radii_and_gravity_scalar(lat, alt)
    vrn, vre = earth.principal_radii(lat, alt)
    assert np.isclose(rn, vrn, rtol=1e-15) and np.isclose(re, vre, rtol=1e-15)
    assert np.isclose(g, earth.gravity(lat, alt), rtol=1e-15)
