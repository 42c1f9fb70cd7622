import numpy as np
from scipy.spatial.transform import Rotation

from rotmod.types import INCREMENT_FIELDS, Increment, Increments, NavState, NavTrack


def _inc(j: int) -> Increment:
    return Increment(seq=j, t0=0.25 * j, t1=0.25 * (j + 1), turn=2 * np.pi, angle1=2 * np.pi * (j + 1),
                     dtheta_m=np.array([1e-3 * j, 0.0, 2 * np.pi]), dv_m=np.array([0.0, 0.1, -2.45]),
                     sum_dtheta_s=np.array([1e-4, 2e-4, np.nan]), n_samples=25, full=j % 2 == 0,
                     end_pulse=True, merged=1 + j % 3)


def test_array_form_and_rows_round_trip():
    rows = [_inc(j) for j in range(5)]
    arr = Increments.from_rows(rows)
    assert len(arr) == 5 and arr.dtheta_m.shape == (5, 3) and arr.full.dtype == bool
    assert np.allclose(arr.duration, 0.25)
    for a, b in zip(arr, rows):
        for name in INCREMENT_FIELDS:
            x, y = getattr(a, name), getattr(b, name)
            assert np.array_equal(x, y, equal_nan=True) if isinstance(y, np.ndarray) else x == y, name
    assert rows[1].turns == 0 and rows[2].turns == 1  # whole turns only for full revolutions


def test_track_from_states_keeps_every_field():
    states = [NavState(float(t), 0.5 + 1e-6 * t, 0.1, 10.0 * t, np.array([t, 0.0, 0.0]),
                       Rotation.from_euler("z", 0.1 * t)) for t in range(4)]
    tr = NavTrack.from_states(states)
    assert np.array_equal(tr.t, [0, 1, 2, 3]) and np.allclose(tr.alt, [0, 10, 20, 30])
    assert np.allclose(tr.c_nb[3].as_euler("zyx")[0], 0.3) and np.allclose(tr.velocity_n[2], [2, 0, 0])


def test_a_state_from_a_matrix_builds_its_rotation_only_when_asked_and_equal():
    """``NavState.from_matrix`` (the SINS's state at every step): the quaternion straight from the
    matrix equals scipy's; ``c_nb`` built on first use is the same rotation; replace and copy carry
    it; a new ``c_nb`` replaces the matrix's."""
    import dataclasses

    r = Rotation.from_euler("zyx", [2.9, -0.4, 0.7])
    s = NavState.from_matrix(1.0, 0.5, 0.6, 10.0, np.array([1.0, 2.0, 0.0]), r.as_matrix())
    assert "_c_nb" not in s.__dict__ or s.__dict__["_c_nb"] is None  # nothing built yet
    assert np.allclose(s.quat, r.as_quat(canonical=True), atol=1e-15)
    assert np.allclose(s.c_nb.as_matrix(), r.as_matrix(), atol=1e-15)
    t = dataclasses.replace(s, t=2.0)
    assert t.t == 2.0 and np.allclose(t.c_nb.as_matrix(), r.as_matrix(), atol=1e-15)
    assert np.allclose(s.copy().quat, s.quat)
    s.c_nb = Rotation.identity()
    assert np.allclose(s.quat, [0.0, 0.0, 0.0, 1.0])
    plain = NavState(0.0, 0.0, 0.0, 0.0, np.zeros(3), r)
    assert np.allclose(plain.quat, r.as_quat())
