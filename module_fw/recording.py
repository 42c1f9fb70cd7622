"""The module ECU on a recorded wheel IMU: the traffic a real drive would have put on CAN.

Holds :class:`Recording` (a wheel IMU recorded as rates, whatever logger wrote it: the
dataset readers of :mod:`evaluation` fill it in), :func:`recorded_samples` (its samples as
the module's events: rates to increments, corrupt rows flagged and never passed on
silently), :func:`rest_period`, :func:`wheel_distance`, :func:`wheel_side`, and
:func:`recorded_traffic`: a recording (no index sensor) through the encoder-less module
(index events from the integrated axle gyro, the start angle from gravity over the rest
before the drive, as the firmware finds it at power-up), as frames stamped in module time,
with the module's settings.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import can
import numpy as np
from numpy.typing import NDArray

from module_fw.ecu import EcuConfig, ModuleEcu
from module_fw.sources import Sample
from rotmod import earth
from rotmod.mount import Mount
from rotmod.rate_integration import from_rates
from rotmod.revolution.demodulation import start_angle_from_gravity
from rotmod.types import ImuSamples

LEVEL_MARGIN_S = 0.5  #: the levelling period ends this long before the first motion
STALL_S = 0.5  #: stall timeout, s


@dataclass
class Recording:
    """A wheel IMU recorded as rates: times (s, the module's clock from 0), rates, flags."""

    path: Path
    t: NDArray
    gyro: NDArray  #: rad/s, (n, 3), sensor frame; z the spin axis
    accel: NDArray  #: m/s^2, (n, 3), specific force
    corrupt: NDArray  #: bool, (n,): rows that must never reach the navigation
    rate_hz: float  #: the logger's nominal sample rate


def recorded_samples(rec: Recording) -> Iterator[Sample]:
    """Sample events from a recording: rates to increments (coning and sculling terms).

    A corrupt row is replaced by its predecessor's values (the interval it spans is
    flagged ``corrupt``, so the revolution holding it is flagged saturated/invalid).
    """
    gyro = rec.gyro.copy()
    accel = rec.accel.copy()
    for i in np.nonzero(rec.corrupt)[0]:
        j = i - 1 if i > 0 else i + 1
        gyro[i], accel[i] = gyro[j], accel[j]
    dth, dv = from_rates(rec.t, gyro, accel)
    bad = rec.corrupt[:-1] | rec.corrupt[1:]
    for k in range(len(dth)):
        yield Sample(float(rec.t[k]), float(rec.t[k + 1]), dth[k], dv[k], bool(bad[k]), bool(bad[k]))



def wheel_distance(rec: Recording, radius: float) -> NDArray:
    """Distance rolled (m, cumulative) from the axle gyro of a wheel record at ``radius`` (m)."""
    dt = np.diff(rec.t, prepend=rec.t[0])
    w = np.where(rec.corrupt, 0.0, np.abs(rec.gyro[:, 2]))
    return np.cumsum(w * dt) * radius


def rest_period(rec: Recording, rate: float = np.deg2rad(20.0)) -> float:
    """Seconds from the record's start until the axle first turns faster than ``rate`` (rad/s)."""
    moving = np.nonzero((np.abs(rec.gyro[:, 2]) > rate) & ~rec.corrupt)[0]
    return float(rec.t[moving[0]] - rec.t[0]) if len(moving) else float(rec.t[-1] - rec.t[0])


def wheel_side(rec: Recording) -> str:
    """The mount kind of a wheel record, from the data: over a drive forward the right wheel
    turns negatively about its outward axle (sensor z), the left one positively."""
    turned = float(np.sum(np.where(rec.corrupt, 0.0, rec.gyro[:, 2]) * np.diff(rec.t, prepend=rec.t[0])))
    return "wheel-right" if turned < 0 else "wheel-left"


def recorded_traffic(rec: Recording, mount: Mount, lat: float, alt: float
                     ) -> tuple[Iterator[can.Message], EcuConfig]:
    """The module's frames for a wheel recording and the ECU configuration used.

    ``lat`` (rad) and ``alt`` (m) give gravity for the start angle.
    """
    samples = list(recorded_samples(rec))
    t = np.array([samples[0].t0] + [s.t1 for s in samples])
    rest = max(min(rest_period(rec) - LEVEL_MARGIN_S, 9.0), 0.5)
    n = max(int(np.searchsorted(t, t[0] + rest)), 2)
    head = ImuSamples(t[:n], np.array([s.dtheta for s in samples[:n - 1]]),
                      np.array([s.dv for s in samples[:n - 1]]), np.zeros(n - 1, dtype=bool))
    angle = start_angle_from_gravity(head, mount.c_bm, float(earth.gravity(lat, alt)), rest)
    cfg = EcuConfig(sample_rate_hz=rec.rate_hz, index="axis_gyro", stall_timeout=STALL_S, start_angle=angle)
    return ModuleEcu(cfg).run(iter(samples)), cfg
