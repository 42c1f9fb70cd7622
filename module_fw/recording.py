"""The module ECU on a recorded wheel IMU: the traffic a real drive would have put on CAN.

Holds :func:`wid_traffic`: a WID wheel recording (120 Hz Xsens DOT, no index sensor)
through the encoder-less module (index events from the integrated axle gyro, the
start angle from gravity over the rest before the drive, as the firmware finds it at
power-up), as frames stamped in module time, with the module's settings.
"""

from __future__ import annotations

from collections.abc import Iterator

import can
import numpy as np

from module_fw.ecu import EcuConfig, ModuleEcu
from module_fw.sources import WidRecord, rest_period, wid_recording
from rotmod import earth
from rotmod.mount import Mount
from rotmod.revolution.demodulation import start_angle_from_gravity
from rotmod.types import ImuSamples

WID_RATE_HZ = 120.0
LEVEL_MARGIN_S = 0.5  #: the levelling period ends this long before the first motion
STALL_S = 0.5  #: stall timeout, s


def wid_traffic(rec: WidRecord, mount: Mount, lat: float, alt: float
                ) -> tuple[Iterator[can.Message], EcuConfig]:
    """The module's frames for a WID wheel record and the ECU configuration used.

    ``lat`` (rad) and ``alt`` (m) give gravity for the start angle.
    """
    samples = list(wid_recording(rec))
    t = np.array([samples[0].t0] + [s.t1 for s in samples])
    rest = max(min(rest_period(rec) - LEVEL_MARGIN_S, 9.0), 0.5)
    n = max(int(np.searchsorted(t, t[0] + rest)), 2)
    head = ImuSamples(t[:n], np.array([s.dtheta for s in samples[:n - 1]]),
                      np.array([s.dv for s in samples[:n - 1]]), np.zeros(n - 1, dtype=bool))
    angle = start_angle_from_gravity(head, mount.c_bm, float(earth.gravity(lat, alt)), rest)
    cfg = EcuConfig(sample_rate_hz=WID_RATE_HZ, index="axis_gyro", stall_timeout=STALL_S, start_angle=angle)
    return ModuleEcu(cfg).run(iter(samples)), cfg
