import numpy as np

from rotmod import earth
from rotmod.mount import Mount, fixed_mount, platform_mount, wheel_mount
from rotmod.sim import imu_sim, rotation, trajectory


def test_static_imu_reads_earth_rate_and_gravity():
    traj = trajectory.static(5.0)
    s = imu_sim.simulate_imu(traj, fixed_mount(), rotation.FixedProfile(),
                             imu_sim.sample_times(5.0, 100))
    assert np.allclose(s.dtheta / 0.01, earth.rate_n(traj.lat0), atol=1e-12)
    f = s.dv / 0.01
    assert np.allclose(f[:, 2], -earth.gravity(traj.lat0, traj.alt0), atol=1e-10)
    assert np.abs(f[:, :2]).max() < 1e-5  # only the Earth's turn within the interval


def test_turntable_axis_gyro_reads_the_rate_plus_earth():
    traj = trajectory.static(5.0)
    prof = rotation.constant_rate(2.0, 5.0)
    s = imu_sim.simulate_imu(traj, platform_mount("vertical"), prof,
                             imu_sim.sample_times(4.0, 100, 1.0))
    w_z = s.dtheta[:, 2] / 0.01
    assert np.allclose(w_z, 4 * np.pi + earth.rate_n(traj.lat0)[2], atol=1e-9)


def test_off_axis_imu_sees_centripetal_acceleration():
    traj = trajectory.static(5.0)
    r = 0.1
    prof = rotation.constant_rate(3.0, 5.0)
    mount = Mount(kind="vertical", lever_r=(r, 0.0, 0.0))
    s = imu_sim.simulate_imu(traj, mount, prof, imu_sim.sample_times(3.0, 1000, 1.5))
    f = s.dv / 0.001
    w = 6 * np.pi
    # centripetal, fixed in the sensor frame: -w^2 r along sensor x (towards the axis)
    assert np.allclose(f[:, 0], -(w**2) * r, rtol=1e-4)


def test_axis_point_truth_of_hub_in_a_curve(field_lap):
    mount = wheel_mount("right")
    t = np.array([50.0])  # in the first corner
    st = field_lap.state(t)
    tr = imu_sim.axis_point_truth(field_lap, mount, t)
    speed_hub = np.linalg.norm(tr.velocity_n[0])
    expected = abs(st.velocity_n[0, :2] @ [np.cos(st.heading[0]), np.sin(st.heading[0])]
                   - st.heading_rate[0] * 0.75)
    assert abs(speed_hub - expected) < 1e-6
