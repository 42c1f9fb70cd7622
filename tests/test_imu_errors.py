import dataclasses

import numpy as np
import pytest

from rotmod.sim import imu_errors as ie


def _run(spec, n=20000, dt=0.01, seed=0, rate=None):
    state = ie.ImuErrorState.draw(spec, seed)
    w = np.zeros((n, 3)) if rate is None else np.tile(rate, (n, 1))
    dts = np.full(n, dt)
    return state, *ie.corrupt(state, dts, w * dt, np.zeros((n, 3)))


def test_perfect_sensor_is_exact():
    spec = ie.preset("mti1").perfect()
    _, dth, dv, sat = _run(spec, rate=[0.1, -0.2, 3.0])
    assert np.allclose(dth / 0.01, [0.1, -0.2, 3.0], atol=1e-15) and not sat.any() and not dv.any()


def test_white_noise_density():
    spec = ie.preset("mti1").white_noise_only()
    _, dth, _, _ = _run(spec)
    # mean-rate std over dt is N / sqrt(dt)
    expected = spec.gyro.noise_density / np.sqrt(0.01)
    assert np.allclose(np.std(dth / 0.01, axis=0), expected, rtol=0.03)


def test_turn_on_bias_repeatability_over_seeds():
    spec = ie.preset("mti1")
    b = np.array([ie.ImuErrorState.draw(spec, s).gyro.bias for s in range(400)])
    assert abs(np.std(b) / spec.gyro.bias_repeatability - 1.0) < 0.08


def test_gauss_markov_stationary_std_and_correlation():
    g = ie.SensorSpec(bias_instability=1e-3, bias_correlation_time=1.0)
    spec = dataclasses.replace(ie.preset("mti1").perfect(), gyro=g)
    _, dth, _, _ = _run(spec, n=200000)
    b = dth[:, 0] / 0.01
    assert abs(np.std(b) / 1e-3 - 1) < 0.1
    lag = 100  # one correlation time
    rho = np.corrcoef(b[:-lag], b[lag:])[0, 1]
    assert abs(rho - np.exp(-1.0)) < 0.08


def test_saturation_is_flagged_and_clipped():
    spec = ie.preset("lsm9ds1").perfect()
    spec = dataclasses.replace(spec, gyro=ie.SensorSpec(range=np.deg2rad(500)))
    _, dth, _, sat = _run(spec, n=10, rate=[0.0, 0.0, np.deg2rad(600)])
    assert sat.all() and np.allclose(dth[:, 2] / 0.01, np.deg2rad(500))


def test_quantisation_step():
    spec = dataclasses.replace(ie.preset("mti1").perfect(), gyro=ie.SensorSpec(resolution=0.01))
    _, dth, _, _ = _run(spec, n=5, rate=[0.123, 0.0, 0.0])
    assert np.allclose(dth[:, 0] / 0.01, 0.12)


def test_seeded_and_reproducible():
    spec = ie.preset("mti1")
    _, a, _, _ = _run(spec, n=100, seed=7)
    _, b, _, _ = _run(spec, n=100, seed=7)
    _, c, _, _ = _run(spec, n=100, seed=8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_presets_have_sources_and_unknown_name_is_named():
    for name in ("mti1", "lsm9ds1", "xsens-dot", "tactical"):
        assert ie.preset(name).source
    with pytest.raises(KeyError, match="unknown IMU preset 'nope'"):
        ie.preset("nope")
