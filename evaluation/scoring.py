"""The one scorer: a navigated track's horizontal error against a reference, as figures.

Holds :class:`Reference` (a reference track: truth, GNSS; ``t_s,lat_deg,lon_deg,h_m`` CSV),
:func:`track_arrays` (a track's times and positions, whatever holds them) and
:func:`horizontal_figures`, the figures every protocol reports under the same keys: the
horizontal error at the end, its maximum and RMS (m), as shares of the distance travelled
(%), and the autonomy times to 10, 50 and 100 m (s from the track's start, ``None`` when
never reached; ``docs/design.md``, "Evaluation"). The field test, the WID dataset and the
host's ``--reference`` all score through it; each says only how it measures distance.

Units: s, rad, m.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from evaluation.metrics import autonomy_time, path_length
from rotmod import earth
from rotmod.sim.scenario import read_track_csv

#: what :func:`horizontal_figures` gives
FIGURE_KEYS = ("final_m", "max_m", "rms_m", "distance_m", "final_pct", "max_pct",
               "autonomy_10m_s", "autonomy_50m_s", "autonomy_100m_s")


def horizontal_figures(t: ArrayLike, horizontal_m: ArrayLike, distance_m: float) -> dict:
    """The figures of a horizontal error ``horizontal_m`` (m) at times ``t`` (s) over ``distance_m`` (m).

    The shares of distance are ``None`` when the vehicle travelled less than a metre."""
    t = np.asarray(t, dtype=float)
    hz = np.asarray(horizontal_m, dtype=float)
    moved = distance_m > 1.0
    auto = autonomy_time(t, hz)
    return {"final_m": float(hz[-1]), "max_m": float(hz.max()), "rms_m": float(np.sqrt(np.mean(hz**2))),
            "distance_m": float(distance_m),
            "final_pct": float(100 * hz[-1] / distance_m) if moved else None,
            "max_pct": float(100 * hz.max() / distance_m) if moved else None,
            **{f"autonomy_{int(k)}m_s": v for k, v in auto.items()}}


def track_arrays(track) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(t, lat, lon, alt)`` (s, rad, rad, m) of a :class:`host_stack.track.Track`, a
    :class:`rotmod.types.NavTrack` or a list of navigation records."""
    if hasattr(track, "arrays"):
        return track.arrays()
    if hasattr(track, "lat") and hasattr(track, "t"):
        return np.asarray(track.t), np.asarray(track.lat), np.asarray(track.lon), np.asarray(track.alt)
    t = np.array([r.t for r in track])
    return (t, np.array([r.state.lat for r in track]), np.array([r.state.lon for r in track]),
            np.array([r.state.alt for r in track]))


@dataclass
class Reference:
    """A reference track: module time (s), lat, lon (rad), alt (m); its distance is the path summed."""

    t: NDArray
    lat: NDArray
    lon: NDArray
    alt: NDArray

    @classmethod
    def from_csv(cls, path: str | Path) -> Reference:
        """Read a track CSV (:func:`rotmod.sim.scenario.read_track_csv`: ``t_s,lat_deg,lon_deg,h_m``)."""
        return cls(*read_track_csv(path))

    def at(self, t: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """The reference's position at times ``t`` (s), interpolated."""
        return (np.interp(t, self.t, self.lat), np.interp(t, self.t, self.lon),
                np.interp(t, self.t, self.alt))

    def horizontal_error(self, track) -> tuple[NDArray, NDArray]:
        """``(t, horizontal error)`` (s, m) of a track against this reference."""
        t, lat, lon, alt = track_arrays(track)
        d = earth.lla_difference_ned(lat, lon, alt, *self.at(t))
        return t, np.hypot(d[:, 0], d[:, 1])

    def score(self, track) -> dict:
        """:func:`horizontal_figures` of ``track``, the distance the reference's path over its times."""
        t, hz = self.horizontal_error(track)
        dist = path_length(*self.at(t))
        return horizontal_figures(t, hz, float(dist[-1]))
