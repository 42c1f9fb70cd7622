"""Rate samples to increments, with the coning and sculling terms.

Holds :func:`from_rates`: instantaneous gyro and accelerometer samples (as a
recording such as WID provides) to per-interval rotation vectors and velocity
increments in the sensor frame at each interval's start, the form
:mod:`rotmod.revolution` and :mod:`rotmod.strapdown` consume.

Over an interval ``h`` the rates are taken to vary linearly, ``w = a + b t`` and
``f = c + d t``. Then (Bortz; Savage, *Strapdown Analytics* §7, §8)

    rotation vector  phi = (a + b h/2) h + (h^2 / 12) w_k x w_k+1      (coning)
    velocity         dv  = integral of (f + alpha(t) x f) dt,  alpha = a t + b t^2/2
                         = (c + d h/2) h + a x c h^2/2 + (a x d / 3 + b x c / 6) h^3 + b x d h^4 / 8

both exact to second order in the rotation over the interval.
Units: rad/s, m/s^2 in; rad, m/s out.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def from_rates(t: ArrayLike, gyro: ArrayLike, accel: ArrayLike, coning: bool = True
               ) -> tuple[NDArray, NDArray]:
    """Increments ``(dtheta, dv)`` (n-1, 3) between samples at times ``t`` (n,).

    ``coning=False`` gives the plain trapezoidal integrals, for comparison.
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
    if coning:
        dtheta = dtheta + h**2 / 12.0 * np.cross(w[:-1], w[1:])
        dv = dv + (np.cross(a, c) * h**2 / 2 + (np.cross(a, d) / 3 + np.cross(b, c) / 6) * h**3
                   + np.cross(b, d) * h**4 / 8)
    return dtheta, dv
