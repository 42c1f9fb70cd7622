"""The filter's settings for the IMUs the host knows (``--imu NAME``; ``docs/robustness.md``).

Holds :data:`HOST_PRESETS`: for each name of :data:`rotmod.vocabulary.IMU_PRESETS`, the
:class:`rotmod.nav.ekf.FilterSettings` fields that differ from the defaults (which are sized for
the MTi-1 and Xsens DOT class: turn-on gyro biases to a few deg/s), and :func:`preset_settings`.
The bias priors come from the parts' datasheets (the sources :data:`rotmod.sim.imu_errors.PRESETS`
names); the attitude noise density, which carries what the model leaves out (a real road, uneven
turns), from drives where it was measured.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from rotmod.nav.ekf import FilterSettings

DEG = np.pi / 180.0

HOST_PRESETS: dict[str, dict[str, float]] = {
    "mti1": {},  # the defaults
    # Xsens DOT: as the MTi-1 (the same sensor class), with the attitude noise half the default's,
    # chosen on the WID rear wheels (the only drives there are: its sensitivity in CHANGELOG.md, 0.1.0);
    # closure's prior on the axis gyro's scale 1 %: the DOTs' were measured 0.2 to 1.2 % off on WID
    "xsens-dot": {"gyro_noise": 0.1 * DEG, "closure_scale": 0.01},
    # ST LSM9DS1: turn-on bias repeatability 10 deg/s and 30 mg (datasheet, as the simulator's),
    # beyond the defaults' 2 deg/s and 0.1 m/s^2: the priors are set to hold them, and its scale
    # factor's 1 % (the simulator's) closure's prior
    "lsm9ds1": {"gyro_bias": 10.0 * DEG, "accel_bias": 0.3, "closure_scale": 0.01},
    "lsm9ds1-2000dps": {"gyro_bias": 10.0 * DEG, "accel_bias": 0.3, "closure_scale": 0.01},
    # tactical grade (HG1700 class): bias 1 deg/h and 1 mg; the priors a hundred times the spec's,
    # which the filter still resolves (a cross-axis gyro bias modulates away within a revolution)
    "tactical": {"gyro_bias": 0.03 * DEG, "accel_bias": 0.01},
}


def preset_settings(name: str | None, settings: FilterSettings) -> FilterSettings:
    """``settings`` with the preset ``name``'s fields (None: unchanged); ``ValueError`` names the choices."""
    if name is None:
        return settings
    if name not in HOST_PRESETS:
        raise ValueError(f"unknown IMU {name!r}; choose one of {', '.join(HOST_PRESETS)}")
    return dataclasses.replace(settings, **HOST_PRESETS[name])
