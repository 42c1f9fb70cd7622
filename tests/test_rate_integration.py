"""Coning and sculling against a motion with a closed form."""

import numpy as np
from scipy.spatial.transform import Rotation

from rotmod import rate_integration


def _coning(t, half_angle=0.1, freq=5.0):
    """Attitude of classic coning motion: C(t) = Rz(W t) Rx(a) Rz(-W t)."""
    w = 2 * np.pi * freq
    return (Rotation.from_rotvec(np.outer(w * t, [0, 0, 1])) * Rotation.from_rotvec([half_angle, 0, 0])
            * Rotation.from_rotvec(np.outer(-w * t, [0, 0, 1])))


def _body_rate(t, h=1e-6):
    """Body rate by a central difference of the exact attitude (second method)."""
    a, b = _coning(t - h), _coning(t + h)
    return (a.inv() * b).as_rotvec() / (2 * h)


def test_coning_term_removes_the_coning_drift():
    t = np.arange(0.0, 2.0, 0.01)  # 100 Hz, 5 Hz coning
    w = _body_rate(t)
    truth = _coning(t[:1]).inv() * _coning(t[-1:])

    def drift(coning: bool, end_correction: bool = True) -> float:
        dth, _ = rate_integration.from_rates(t, w, np.zeros_like(w), coning=coning,
                                       end_correction=end_correction)
        r = Rotation.identity()
        for d in dth:
            r = r * Rotation.from_rotvec(d)
        return float((r * truth.inv()).magnitude()[0])

    assert drift(True) < drift(False) / 20
    assert drift(True) < drift(False, False) / 20  # the plain trapezoid
    # the end correction is needed too: without it half the drift stays
    assert drift(True, False) > drift(False, False) / 3


def test_sculling_term_against_rotating_specific_force():
    # constant rate about z and a constant specific force along x in the start frame:
    # in the body the force rotates backwards; the increment in the start frame is f h
    w = 20.0
    t = np.arange(0.0, 0.2, 0.01)
    f_body = np.stack([np.cos(w * t), -np.sin(w * t), 0 * t], axis=-1)
    gyro = np.tile([0.0, 0.0, w], (len(t), 1))
    _, dv = rate_integration.from_rates(t, gyro, f_body)
    att = Rotation.from_rotvec(np.outer(w * t[:-1], [0, 0, 1]))
    dv_start = att.apply(dv)
    plain = att.apply(rate_integration.from_rates(t, gyro, f_body, coning=False, end_correction=False)[1])
    # 0.2 rad a step: what is left is the third-order term, (w h)^2 / 6 of the increment
    assert np.abs(dv_start - [0.01, 0, 0]).max() < np.abs(plain - [0.01, 0, 0]).max() / 10
