"""Clock alignment at the start of motion (rotmod.motion) against a drive with a known offset."""

import numpy as np

from rotmod.motion import fitted_time_offset, time_offset

OFFSET = 0.7  #: s, clock b (the position track) reads clock a (the wheel) plus this


def _drive(wander: float, seed: int = 0):
    """A car at rest until 10 s, then 0.8 m/s^2 up to 4 m/s, on a straight road heading 40 deg:
    the wheel's rolled distance at 120 Hz (clock a) and a receiver's 5 Hz fixes (clock b) with
    2 cm of noise, one 1.5 m jump, and ``wander`` m of drift at rest before the car moves."""
    rng = np.random.default_rng(seed)
    t_a = np.arange(0.0, 30.0, 1 / 120)
    v = np.clip(0.8 * (t_a - 10.0), 0.0, 4.0)
    d_a = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t_a))])
    t_b = np.arange(0.1, 30.0, 0.2) + OFFSET
    s = np.interp(t_b - OFFSET, t_a, d_a)
    psi = np.deg2rad(40.0)
    drift = wander * np.clip((t_b - OFFSET) / 10.0, 0.0, 1.0)  # the rest's wander, across the road
    north = 3.0 + np.cos(psi) * s - np.sin(psi) * drift + rng.normal(0.0, 0.02, len(t_b))
    east = -2.0 + np.sin(psi) * s + np.cos(psi) * drift + rng.normal(0.0, 0.02, len(t_b))
    north[60] += 1.5  # a jump while driving away (t_b = 12.8 s)
    d_b = np.hypot(north - north[0], east - east[0])
    return t_a, d_a, t_b, north, east, d_b


def test_fit_finds_the_offset_a_wandering_rest_hides_from_the_threshold():
    t_a, d_a, t_b, north, east, d_b = _drive(wander=0.2)
    guess = time_offset(t_a, d_a, t_b, d_b)
    # measured from its first fix, the wander crosses the 0.3 m threshold 0.1 m early
    assert guess < OFFSET - 0.1
    assert abs(fitted_time_offset(t_a, d_a, t_b, north, east, guess) - OFFSET) < 0.02


def test_fit_agrees_with_the_threshold_where_the_rest_is_still():
    t_a, d_a, t_b, north, east, d_b = _drive(wander=0.0, seed=1)
    guess = time_offset(t_a, d_a, t_b, d_b)
    fitted = fitted_time_offset(t_a, d_a, t_b, north, east, guess)
    assert abs(fitted - OFFSET) < 0.02
    assert abs(guess - OFFSET) < 0.1  # the threshold's own resolution: a 5 Hz fix at walking pace


def test_too_few_fixes_keep_the_guess():
    t_a, d_a, t_b, north, east, _ = _drive(wander=0.0)
    sparse = slice(0, None, 40)  # one fix every 8 s
    assert fitted_time_offset(t_a, d_a, t_b[sparse], north[sparse], east[sparse], 0.55) == 0.55
