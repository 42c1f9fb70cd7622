"""The pulse-to-pulse chains: when odometry and closure may use them, and closure's retro-correction
against its closed form."""

import numpy as np
from scipy.spatial.transform import Rotation

from rotmod.nav.chains import ClosureChain, OdometryChain


def test_an_odometry_chain_is_used_whole_started_at_a_pulse_and_short_enough():
    ch = OdometryChain()
    ch.add(2 * np.pi, 0.5, 3.0, stopped=False, merged=False)
    assert not ch.usable(2.0)  # the record opened between pulses
    ch.restart()
    ch.add(np.pi, 0.4, 3.0, False, False)
    ch.add(np.pi, 0.4, 5.0, False, False)
    assert ch.usable(2.0) and np.isclose(ch.nav, 3.2) and np.isclose(ch.turn, 2 * np.pi)
    assert not ch.usable(0.5)  # longer than the limit: its error is not the present one
    ch.add(0.0, 0.2, 0.0, stopped=True, merged=False)
    assert not ch.usable(2.0)  # a stop in it
    ch.restart()
    ch.add(np.pi, 0.4, 3.0, False, merged=True)
    assert ch.merged and ch.usable(2.0)


def test_a_closure_chain_measures_only_a_whole_turning_chain():
    ch = ClosureChain(slots=4)
    ch.add(2 * np.pi, 2 * np.pi, 0.25, 0.0, True)
    assert not ch.measures()  # opened between pulses
    ch.restart()
    ch.add(np.pi, np.pi, 0.1, 0.0, True)
    ch.add(-np.pi, -np.pi, 0.1, 0.0, True)
    assert not ch.measures()  # a reversal through the mark: no net turn
    ch.restart()
    ch.add(2 * np.pi, 2 * np.pi, 0.25, 0.0, True)
    assert ch.measures()
    ch.add(0.1, 0.1, 0.01, 0.0, False)  # a saturated increment, say
    assert not ch.measures()
    ch.break_off()
    assert ch.time == 0.0 and not ch.measures() and ch.started


def test_the_retro_correction_takes_back_what_the_scale_estimate_says_was_integrated_too_much():
    """The axis along down, a raw rotation ``R`` integrated uncorrected, then closure finds the
    scale ``s``: the ideal total is ``R / (1 + s)``, so the attitude turns back about down by
    ``R s / (1 + s)``; the bias term ``b T`` likewise; a second call with the same estimate
    takes nothing more back."""
    ch = ClosureChain(slots=1)
    down = np.array([0.0, 0.0, 1.0])
    raw, duration, s, b = 20 * np.pi, 2.5, 1e-3, 2e-4
    ch.add_sums(0, down, raw, duration, raw)
    c = ch.retro_correction(np.array([s, b]))
    want = raw - (raw - b * duration) / (1 + s)
    assert np.allclose(Rotation.from_matrix(c).as_rotvec(), -want * down, atol=1e-12)
    assert np.allclose(ch.retro_correction(np.array([s, b])), np.eye(3), atol=1e-12)
