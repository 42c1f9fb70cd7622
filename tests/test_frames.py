import numpy as np
from scipy.spatial.transform import Rotation

from rotmod import frames


def test_cumulative_product_equals_sequential_products():
    r = Rotation.random(257, random_state=3)
    c = frames.cumulative_product(r)
    ref = r[0]
    for i in range(1, 257):
        ref = ref * r[i]
        if i in (1, 100, 256):
            assert (c[i] * ref.inv()).magnitude() < 1e-13


def test_quat_multiply_matches_scipy():
    a, b = Rotation.random(50, random_state=1), Rotation.random(50, random_state=2)
    q = frames.quat_multiply(a.as_quat(), b.as_quat())
    assert np.all((Rotation.from_quat(q) * (a * b).inv()).magnitude() < 1e-14)


def test_euler_round_trip_and_convention():
    c = frames.attitude_from_euler(0.1, -0.2, 2.0)
    assert np.allclose(frames.euler_from_attitude(c), [0.1, -0.2, 2.0])
    # yaw 90 deg: body x (forward) points east
    assert np.allclose(frames.attitude_from_euler(0, 0, np.pi / 2).apply([1, 0, 0]), [0, 1, 0])
    # pitch up: body x gains an upward (negative down) component
    assert frames.attitude_from_euler(0, 0.1, 0).apply([1, 0, 0])[2] < 0


def test_mount_frame_axes():
    c = frames.mount_frame([0, 1, 0], [1, 0, 0]).as_matrix()
    assert np.allclose(c[:, 2], [0, 1, 0]) and np.allclose(c[:, 0], [1, 0, 0])
    assert np.allclose(c @ c.T, np.eye(3)) and np.isclose(np.linalg.det(c), 1.0)


def test_skew_is_cross_product():
    a, b = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.1, -4.0])
    assert np.allclose(frames.skew(a) @ b, np.cross(a, b))


def test_rotvec_matrix_equals_scipy():
    cases = (np.array([0.3, -1.2, 2.0]), np.array([1e-9, 2e-8, -3e-9]), np.zeros(3), np.array([0, 0, np.pi]))
    for v in cases:
        assert np.allclose(frames.rotvec_matrix(v), Rotation.from_rotvec(v).as_matrix(), atol=1e-15)


def test_cross3_equals_numpy():
    a, b = np.array([1.0, 2.0, -3.0]), np.array([0.5, -4.0, 2.5])
    assert np.allclose(frames.cross3(a, b), np.cross(a, b))


def test_matrix_quat_equals_scipy_every_pivot_and_half_turns():
    """Shepperd's method against scipy's ``from_matrix``: random rotations (all four pivots
    occur), half turns about each axis and a diagonal, the identity and a tiny rotation."""
    rots = Rotation.random(5000, random_state=2)
    special = Rotation.from_rotvec([[np.pi, 0, 0], [0, np.pi, 0], [0, 0, np.pi],
                                    [np.pi / np.sqrt(2), np.pi / np.sqrt(2), 0], [0, 0, 0], [1e-9, 0, 0]])
    for r in (rots, special):
        got = np.array([frames.matrix_quat(m) for m in r.as_matrix()])
        assert np.allclose(got, r.as_quat(canonical=True), atol=1e-14)
    pivots = {int(np.argmax([np.trace(m), m[0, 0], m[1, 1], m[2, 2]])) for m in rots.as_matrix()}
    assert pivots == {0, 1, 2, 3}
