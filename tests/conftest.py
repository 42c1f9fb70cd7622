"""Shared fixtures: simulated records reused by several test files (built once per session)."""

from __future__ import annotations

import numpy as np
import pytest

from rotmod.mount import Mount, wheel_mount
from rotmod.revolution.cuts import make_cuts
from rotmod.sim import imu_sim, rotation, trajectory
from rotmod.types import ImuSamples


@pytest.fixture(scope="session")
def field_lap() -> trajectory.GroundTrajectory:
    return trajectory.field_route(1)


@pytest.fixture(scope="session")
def wheel_record(field_lap):
    """Error-free right-wheel IMU over one lap of the field route at 100 Hz."""
    mount = wheel_mount("right")
    prof = rotation.WheelProfile(field_lap, mount, 0.3)
    t = imu_sim.sample_times(field_lap.duration - 0.5, 100.0)
    samples = imu_sim.simulate_imu(field_lap, mount, prof, t)
    pulses = rotation.index_pulses(prof, t[-1])
    cuts = make_cuts(samples, pulses, stall_timeout=0.5)
    return {"traj": field_lap, "mount": mount, "profile": prof, "samples": samples,
            "pulses": pulses, "cuts": cuts, "encoder": prof.angle(t)}


def body_increments(samples: ImuSamples, mount: Mount,
                    prof: rotation.RotationProfile) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample increments in the body frame using the exact modulation angle."""
    from scipy.spatial.transform import Rotation

    from rotmod.frames import rotation_z

    c_bs = mount.c_bm * rotation_z(prof.angle(samples.t)) * mount.c_rs
    rb = c_bs[:-1] * Rotation.from_rotvec(samples.dtheta) * c_bs[1:].inv()
    return rb.as_rotvec(), c_bs[:-1].apply(samples.dv)


def mount_to_body(inc, c_bm) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame increments from mount-frame ones, the modulation turn taken off.

    Written out here, apart from the navigator, so that tests can check it against a
    second method (a rotation vector maps like a vector under the constant ``C_bm``).
    """
    th = np.array(inc.dtheta_m, dtype=float)
    th[:, 2] -= inc.turn
    return c_bm.apply(th), c_bm.apply(inc.dv_m)


@pytest.fixture(scope="session")
def wheel():
    """The field drive with the IMU on the rear wheel (seed 0) and the module's frames of it."""
    from module_fw import simulation
    from rotmod.sim import scenario

    sc = scenario.build("field", "wheel", seed=0)
    return sc, list(simulation.ecu_frames(sc))
