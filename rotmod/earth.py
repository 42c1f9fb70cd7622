"""WGS-84 Earth model: ellipsoid, normal gravity, Earth rate, transport rate.

Holds the constants (named once: ``A``, ``E2``, ``RATE``, ``GM``), the radii of
curvature, Somigliana normal gravity with its height correction, the Earth and
transport rates in the NED navigation frame, and geodetic <-> ECEF conversions.

Units: radians, metres, seconds. ``lat``, ``lon`` geodetic, ``alt`` above the
ellipsoid. NED means north-east-down at the point.

References: NIMA TR8350.2 (WGS-84); P. D. Groves, *Principles of GNSS, Inertial
and Multisensor Integrated Navigation Systems*, 2nd ed., ch. 2 (eqs. 2.105-2.106,
2.134, 2.139-2.140).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

A = 6378137.0  #: semi-major axis, m
F = 1.0 / 298.257223563  #: flattening
E2 = F * (2.0 - F)  #: first eccentricity squared
B = A * (1.0 - F)  #: semi-minor axis, m
RATE = 7.292115e-5  #: Earth rotation rate, rad/s
GM = 3.986004418e14  #: gravitational constant times Earth mass, m^3/s^2
GE = 9.7803253359  #: normal gravity at the equator, m/s^2
K_SOMIGLIANA = 1.931852652458e-3  #: Somigliana constant (b g_p / (a g_e) - 1)
M_GRAVITY = RATE**2 * A**2 * B / GM  #: m of Groves eq. 2.140
G0 = 9.80665  #: standard gravity, m/s^2, for unit conversions only
R_MEAN = 6371000.0  #: mean Earth radius, m
SCHULER_RATE = np.sqrt(G0 / R_MEAN)  #: nominal Schuler angular frequency, rad/s (period 84.4 min)


def principal_radii(lat: ArrayLike, alt: ArrayLike = 0.0) -> tuple[NDArray, NDArray]:
    """Meridian and transverse radii of curvature plus height, ``(R_N + h, R_E + h)``, m."""
    lat = np.asarray(lat, dtype=float)
    alt = np.asarray(alt, dtype=float)
    s2 = np.sin(lat) ** 2
    den = 1.0 - E2 * s2
    rn = A * (1.0 - E2) / den**1.5
    re = A / np.sqrt(den)
    return rn + alt, re + alt


def radii_and_gravity_scalar(lat: float, alt: float) -> tuple[float, float, float]:
    """``(R_N + h, R_E + h, g)`` for one point with the math module (the SINS's hot loop).

    The same formulas as :func:`principal_radii` and :func:`gravity` (tests hold them
    equal); numpy's per-call cost on scalars is ~20x the arithmetic.
    """
    s2 = math.sin(lat) ** 2
    den = 1.0 - E2 * s2
    rn = A * (1.0 - E2) / den**1.5
    re = A / math.sqrt(den)
    g0 = GE * (1.0 + K_SOMIGLIANA * s2) / math.sqrt(den)
    g = g0 * (1.0 - 2.0 / A * (1.0 + F + M_GRAVITY - 2.0 * F * s2) * alt + 3.0 * alt**2 / A**2)
    return rn + alt, re + alt, g


def gravity(lat: ArrayLike, alt: ArrayLike = 0.0) -> NDArray:
    """Magnitude of normal gravity (gravitation plus centrifugal), m/s^2.

    Somigliana's formula on the ellipsoid with the second-order height correction
    of Groves eq. 2.140.
    """
    lat = np.asarray(lat, dtype=float)
    alt = np.asarray(alt, dtype=float)
    s2 = np.sin(lat) ** 2
    g0 = GE * (1.0 + K_SOMIGLIANA * s2) / np.sqrt(1.0 - E2 * s2)
    return g0 * (1.0 - 2.0 / A * (1.0 + F + M_GRAVITY - 2.0 * F * s2) * alt + 3.0 * alt**2 / A**2)


def schuler_rate(lat: ArrayLike, alt: ArrayLike = 0.0) -> NDArray:
    """Local Schuler angular frequency ``sqrt(g / sqrt(R_N R_E))``, rad/s."""
    rn, re = principal_radii(lat, alt)
    return np.sqrt(gravity(lat, alt) / np.sqrt(rn * re))


def rate_n(lat: ArrayLike) -> NDArray:
    """Earth rotation rate resolved in NED, rad/s, shape ``(..., 3)``."""
    lat = np.asarray(lat, dtype=float)
    out = np.zeros(lat.shape + (3,))
    out[..., 0] = RATE * np.cos(lat)
    out[..., 2] = -RATE * np.sin(lat)
    return out


def transport_rate_n(lat: ArrayLike, alt: ArrayLike, velocity_n: ArrayLike) -> NDArray:
    """Transport rate (rotation of NED relative to ECEF) in NED, rad/s, shape ``(..., 3)``."""
    lat = np.asarray(lat, dtype=float)
    v = np.asarray(velocity_n, dtype=float)
    rn, re = principal_radii(lat, alt)
    out = np.empty(np.broadcast_shapes(lat.shape, v.shape[:-1]) + (3,))
    out[..., 0] = v[..., 1] / re
    out[..., 1] = -v[..., 0] / rn
    out[..., 2] = -v[..., 1] * np.tan(lat) / re
    return out


def lla_to_ecef(lat: ArrayLike, lon: ArrayLike, alt: ArrayLike) -> NDArray:
    """Geodetic latitude, longitude (rad) and height (m) to ECEF position, m, ``(..., 3)``."""
    lat = np.asarray(lat, dtype=float)
    lon = np.asarray(lon, dtype=float)
    alt = np.asarray(alt, dtype=float)
    _, re = principal_radii(lat, 0.0)
    cl = np.cos(lat)
    out = np.empty(np.broadcast_shapes(lat.shape, lon.shape, alt.shape) + (3,))
    out[..., 0] = (re + alt) * cl * np.cos(lon)
    out[..., 1] = (re + alt) * cl * np.sin(lon)
    out[..., 2] = (re * (1.0 - E2) + alt) * np.sin(lat)
    return out


def ecef_to_lla(r_e: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """ECEF position (m) to geodetic ``(lat, lon, alt)`` in rad, rad, m.

    Fixed-point iteration on latitude; four passes converge to well below a
    micrometre anywhere near the Earth's surface.
    """
    r = np.asarray(r_e, dtype=float)
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    lon = np.arctan2(y, x)
    p = np.hypot(x, y)
    lat = np.arctan2(z, p * (1.0 - E2))
    for _ in range(5):
        _, re = principal_radii(lat, 0.0)
        alt = p / np.cos(lat) - re
        lat = np.arctan2(z, p * (1.0 - E2 * re / (re + alt)))
    _, re = principal_radii(lat, 0.0)
    alt = p / np.cos(lat) - re
    return lat, lon, alt


def ned_to_ecef_rotation(lat: ArrayLike, lon: ArrayLike) -> Rotation:
    """Rotation ``C_en`` taking NED coordinates at (lat, lon) to ECEF coordinates."""
    lat = np.asarray(lat, dtype=float)
    lon = np.asarray(lon, dtype=float)
    sl, cl = np.sin(lat), np.cos(lat)
    so, co = np.sin(lon), np.cos(lon)
    m = np.empty(np.broadcast_shapes(lat.shape, lon.shape) + (3, 3))
    m[..., :, 0] = np.stack([-sl * co, -sl * so, cl], axis=-1)
    m[..., :, 1] = np.stack([-so, co, np.zeros_like(so * cl)], axis=-1)
    m[..., :, 2] = np.stack([-cl * co, -cl * so, -sl], axis=-1)
    return Rotation.from_matrix(m)


def down_ecef(lat: ArrayLike, lon: ArrayLike) -> NDArray:
    """Unit vector along the ellipsoid normal, downwards, in ECEF, ``(..., 3)``."""
    lat = np.asarray(lat, dtype=float)
    lon = np.asarray(lon, dtype=float)
    cl = np.cos(lat)
    return -np.stack(np.broadcast_arrays(cl * np.cos(lon), cl * np.sin(lon), np.sin(lat)), axis=-1)


def gravitation_ecef(r_e: ArrayLike) -> NDArray:
    """Gravitational acceleration (gravity less centrifugal) in ECEF, m/s^2, ``(..., 3)``.

    Built from normal gravity (:func:`gravity`) so that a navigator using it in NED and
    one using gravitation in an inertial frame see the same field.
    """
    r = np.asarray(r_e, dtype=float)
    lat, lon, alt = ecef_to_lla(r)
    g_e = down_ecef(lat, lon) * gravity(lat, alt)[..., None]
    g_e[..., 0] -= RATE**2 * r[..., 0]
    g_e[..., 1] -= RATE**2 * r[..., 1]
    return g_e


def lla_difference_ned(lat: ArrayLike, lon: ArrayLike, alt: ArrayLike,
                       lat_ref: ArrayLike, lon_ref: ArrayLike, alt_ref: ArrayLike) -> NDArray:
    """Small position differences ``(lat, lon, alt) - ref`` as north, east, down metres."""
    rn, re = principal_radii(lat_ref, alt_ref)
    parts = np.broadcast_arrays((np.asarray(lat) - lat_ref) * rn,
                                (np.asarray(lon) - lon_ref) * re * np.cos(lat_ref),
                                -(np.asarray(alt) - alt_ref))
    return np.stack(parts, axis=-1)
