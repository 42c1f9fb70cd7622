"""Shared fixtures: simulated records reused by several test files (built once per session)."""

from __future__ import annotations

import numpy as np
import pytest

from rotmod import imu_sim, revolution, rotation, trajectory


@pytest.fixture(scope="session")
def field_lap() -> trajectory.GroundTrajectory:
    return trajectory.field_route(1)


@pytest.fixture(scope="session")
def wheel_record(field_lap):
    """Error-free right-wheel IMU over one lap of the field route at 100 Hz."""
    mount = rotation.wheel_mount("right")
    prof = rotation.WheelProfile(field_lap, mount, 0.3)
    t = imu_sim.sample_times(field_lap.duration - 0.5, 100.0)
    samples = imu_sim.simulate_imu(field_lap, mount, prof, t)
    pulses = rotation.index_pulses(prof, t[-1])
    cuts = revolution.make_cuts(samples, pulses, stall_timeout=0.5)
    return {"traj": field_lap, "mount": mount, "profile": prof, "samples": samples,
            "pulses": pulses, "cuts": cuts, "encoder": prof.angle(t)}


def body_increments(samples: imu_sim.ImuSamples, mount: rotation.Mount,
                    prof: rotation.RotationProfile) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample increments in the body frame using the exact modulation angle."""
    from scipy.spatial.transform import Rotation

    from rotmod.frames import rotation_z

    c_bs = mount.c_bm * rotation_z(prof.angle(samples.t)) * mount.c_rs
    rb = c_bs[:-1] * Rotation.from_rotvec(samples.dtheta) * c_bs[1:].inv()
    return rb.as_rotvec(), c_bs[:-1].apply(samples.dv)
