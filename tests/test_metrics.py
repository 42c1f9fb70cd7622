import numpy as np

from evaluation import metrics


def test_asymptotic_estimates_match_the_papers_arithmetic():
    # the paper's unrotated X column: e = 16.35 deg, dV and dS dominated by dw g t^2/2, t^3/6
    dw = np.deg2rad(16.35 / 300.0)
    f = metrics.asymptotic(np.array([dw]), np.array([0.0]), 300.0)
    assert np.isclose(f["e_deg"][0], 16.35)
    assert np.isclose(f["dV_mps"][0], dw * 9.81 * 300**2 / 2)
    assert 40 < f["dS_km"][0] < 43  # the paper: 41.46 km


def test_asymptotic_accelerometer_terms_and_time_vector():
    f = metrics.asymptotic(np.zeros(3), np.array([0.01, 0.0, 0.0]), np.array([10.0, 100.0]))
    assert f["dV_mps"].shape == (2, 3)
    assert np.allclose(f["dV_mps"][:, 0], [0.1, 1.0]) and np.allclose(f["dS_km"][:, 0], [0.5e-3, 50e-3])


def test_autonomy_time():
    t = np.arange(0, 100.0, 1.0)
    e = t**2 / 10
    out = metrics.autonomy_time(t, e, (10.0, 50.0, 5000.0))
    assert out[10.0] == 11.0 and out[50.0] == 23.0 and out[5000.0] is None


def test_path_length_of_a_straight_track():
    from rotmod import earth

    rn, _ = earth.principal_radii(0.5)
    lat = 0.5 + np.linspace(0, 1000, 11) / rn
    d = metrics.path_length(lat, np.full(11, 0.1), np.zeros(11))
    assert np.isclose(d[-1], 1000.0, rtol=1e-6)
