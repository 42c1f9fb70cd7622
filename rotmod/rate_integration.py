"""Rate samples to increments, with the coning and sculling terms.

Holds :func:`from_rates`: instantaneous gyro and accelerometer samples (as a
recording such as WID provides) to per-interval rotation vectors and velocity
increments in the sensor frame at each interval's start, the form
:mod:`rotmod.revolution` and :mod:`rotmod.strapdown` consume.

The integrals of the rates are the trapezoid with the Euler-Maclaurin end
correction ``-h^2/12 (w'_k+1 - w'_k)`` (rate derivatives by central differences),
fourth order in ``h``. Over an interval the rates are otherwise taken to vary
linearly, ``w = a + b t`` and ``f = c + d t``, giving (Bortz; Savage, *Strapdown
Analytics* §7, §8)

    rotation vector  phi = integral of w + (h^2 / 12) w_k x w_k+1      (coning)
    velocity         dv  = integral of (f + alpha(t) x f) dt,  alpha = a t + b t^2/2
                         = integral of f + a x c h^2/2 + (a x d / 3 + b x c / 6) h^3 + b x d h^4 / 8

exact to second order in the rotation over the interval. Without the end
correction the trapezoid's error correlates from one interval to the next and
leaves half the coning drift in place (the tests show it).
Units: rad/s, m/s^2 in; rad, m/s out.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def from_rates(t: ArrayLike, gyro: ArrayLike, accel: ArrayLike, coning: bool = True,
               end_correction: bool = True) -> tuple[NDArray, NDArray]:
    """Increments ``(dtheta, dv)`` (n-1, 3) between samples at times ``t`` (n,).

    ``coning=False`` leaves out the coning and sculling terms, ``end_correction=False``
    the Euler-Maclaurin term: both off give the plain trapezoid, for comparison.
    """
    t = np.asarray(t, dtype=float)
    w = np.asarray(gyro, dtype=float)
    f = np.asarray(accel, dtype=float)
    h = np.diff(t)[:, None]
    a, c = w[:-1], f[:-1]
    b = (w[1:] - w[:-1]) / h
    d = (f[1:] - f[:-1]) / h
    dtheta = (a + 0.5 * b * h) * h
    dv = (c + 0.5 * d * h) * h
    if end_correction and len(t) > 2:
        wd = np.gradient(w, t, axis=0, edge_order=2)
        fd = np.gradient(f, t, axis=0, edge_order=2)
        dtheta = dtheta - h**2 / 12.0 * (wd[1:] - wd[:-1])
        dv = dv - h**2 / 12.0 * (fd[1:] - fd[:-1])
    if coning:
        dtheta = dtheta + h**2 / 12.0 * np.cross(w[:-1], w[1:])
        dv = dv + (np.cross(a, c) * h**2 / 2 + (np.cross(a, d) / 3 + np.cross(b, c) / 6) * h**3
                   + np.cross(b, d) * h**4 / 8)
    return dtheta, dv
