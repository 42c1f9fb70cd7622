"""A WID trial's GNSS-RTK as the host's reference: alignment, start, GNSS window, scoring.

Holds :class:`WidReference`: from the trial's ``GNSS.csv`` and the wheel's rolled
distance on its own clock, the clock offset (the fixes over the start of motion fitted
to the rolled distance, :func:`rotmod.motion.fitted_time_offset`, from both records' first
0.3 m of motion, :func:`rotmod.motion.time_offset`), the start position (the mean at rest), the heading
(the GNSS track's first metres of motion), the GNSS window (up to one second after the
car first exceeds 2 m/s: the initialisation a wheel-odometry-plus-chassis-gyro dead
reckoning gets on the same data), the navigation configuration and the error figures;
the reference the figures are taken against is the fixes with their outliers taken off
(:func:`clean_track`: the receiver's solution jumps by metres at times, trial06's
throughout), its distance counted in steps of :data:`PATH_STEP_M` (:func:`path_length`:
summed fix to fix, a jittering track's path is longer than the road, trial06's by a quarter),
its own sigma measured against the wheel's rolled distance (:func:`track_sigma`);
and which wheels steer: :func:`steering_departure` of a wheel's navigated heading from
the chassis IMU's yaw (:func:`chassis_yaw`), :func:`rear_pair` the wheels that do not.
Nothing in it is tuned per trial.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import median_filter, uniform_filter1d
from scipy.spatial.transform import Rotation

from evaluation.scoring import Reference, horizontal_figures, track_arrays
from evaluation.wid.reader import WID_ROW_S, read_wid_gnss
from host_stack.navigate import NavRecord
from host_stack.outputs import plot_track
from host_stack.track import Track
from module_fw.recording import Recording
from rotmod import earth
from rotmod.motion import first_distance_time, fitted_time_offset, time_offset
from rotmod.nav.alignment import heading_from_track
from rotmod.nav.config import MEASURED_RADIUS_SIGMA, NavConfig
from rotmod.nav.policy import AIDING_MODES
from rotmod.types import PositionFix

HEADING_DISTANCE_M = 5.0  #: the heading comes from the GNSS track's first metres of motion
#: its uncertainty, rad: the first metres at walking pace fix the heading to a few degrees at best
#: (a car pulling out of a parking place turns in them); the GNSS window then refines it
HEADING_SIGMA = np.deg2rad(15.0)
#: s: the GNSS file's fixes appear on its 10 ms rows at an irregular ~5 Hz, their time tags uncertain
#: by tens of milliseconds (0.2 m at 4 m/s): the fixes' sigma grows with the speed
GNSS_TIME_SIGMA = 0.05
#: the nominal radius's uncertainty: the car's rolling radius, measured, moves by about 1 % with
#: pressure, load and wear (a GNSS window of a few seconds, metres of jittering fixes, cannot
#: learn it to better than a few per cent)
RADIUS_SIGMA = MEASURED_RADIUS_SIGMA
#: m: the antenna's lever arm to the wheel hub is not in the dataset; a roof antenna amid a car
#: of this size (wheelbase 2.6 m, track 1.45 m: the Roomster's) is about 1.5 m from every hub
LEVER_SIGMA = 1.5
CLOCK_ALIGNMENTS = ("fit", "threshold")  #: how :meth:`WidReference.load` may align the clocks
GNSS_UNTIL_SPEED = 2.0  #: m/s: GNSS is used until :data:`GNSS_UNTIL_AFTER_S` after the car first exceeds this
GNSS_UNTIL_AFTER_S = 1.0  #: s
SPEED_WINDOW = 50  #: GNSS rows (0.5 s) the speed is smoothed over
CLEAN_FIXES = 5  #: fixes (about 1 s) the reference's running median is taken over
PATH_STEP_M = 10.0  #: m: the reference distance counts a step once the track has moved this far
SIGMA_STEP_S = 1.0  #: s: the reference's own sigma is measured over steps of this long ...
SIGMA_MIN_STEP_M = 0.3  #: ... in which the wheel rolled at least this far (m)


def clean_track(north: NDArray, east: NDArray) -> tuple[NDArray, NDArray]:
    """The fixes' positions (any linear coordinates) with a running median over :data:`CLEAN_FIXES`
    fixes: a jump of a fix or two (an RTK solution losing its fix) goes, the track along a road
    stays (shifted by up to a fix spacing where two jumps come together)."""
    return (median_filter(north, CLEAN_FIXES, mode="nearest"),
            median_filter(east, CLEAN_FIXES, mode="nearest"))


def path_length(north: NDArray, east: NDArray, step: float = PATH_STEP_M) -> NDArray:
    """Distance along a track (m, cumulative per point), counted in steps of ``step`` m.

    A step is counted once the track has moved ``step`` from the last counted point (and
    the remainder at the end): a receiver's jitter, at rest or on the move, adds to a path
    summed point to point (trial06's by a quarter), hardly to this: what is left grows as
    ``sigma^2 / step`` a step (0.2 m on trial06 with 10 m steps, 1.5 m with 5 m ones), while a
    step's chord on a turn of radius ``R`` is ``(step / R)^2 / 24`` short of its arc (0.7 % on
    a 25 m radius, the sharpest turn of these drives, 0.2 m on trial10). Points between
    counted ones carry the last count.
    """
    out = np.zeros(len(north))
    n0, e0, total = float(north[0]), float(east[0]), 0.0
    for i in range(1, len(north)):
        d = float(np.hypot(north[i] - n0, east[i] - e0))
        if d >= step or i == len(north) - 1:
            total += d
            n0, e0 = float(north[i]), float(east[i])
        out[i] = total
    return out


def track_sigma(t: NDArray, north: NDArray, east: NDArray, imu_t: NDArray, rolled: NDArray,
                step: float = SIGMA_STEP_S, min_m: float = SIGMA_MIN_STEP_M) -> float | None:
    """The sigma (m, north and east each) of a track's points (``t`` s, ``north``/``east`` m), from
    how far it moves over ``step`` seconds against how far the wheel rolled meanwhile (``rolled`` m at
    ``imu_t`` s, one clock): over a second the wheel's distance is good to a few centimetres (its
    radius's per cent), so what the two disagree by is the track's error along its way, the
    difference of two points' (``sqrt 2`` sigma). The steps in which the wheel rolled ``min_m`` or
    more are used (at rest a receiver's noise does not show in the distance); None when none."""
    later = np.searchsorted(t, t + step)
    ok = later < len(t)
    i, j = np.nonzero(ok)[0], later[ok]
    moved = np.interp(t[j], imu_t, rolled) - np.interp(t[i], imu_t, rolled)
    use = moved >= min_m
    if not use.any():
        return None
    along = np.hypot(north[j] - north[i], east[j] - east[i])[use] - moved[use]
    return float(np.sqrt(np.mean(along**2) / 2.0))


def fit_clock_offset(fixes: list[PositionFix], t_rows: NDArray, distance_rows: NDArray, imu_t: NDArray,
                     imu_distance: NDArray, **fit: float) -> float:
    """The IMU-to-GNSS clock offset (s) of :func:`fitted_time_offset` for a trial's GNSS as
    :func:`read_wid_gnss` reads it (fixes, rows and their distance, on the file's clock), from
    the threshold crossing (:func:`time_offset`); ``fit`` its ``span`` or ``loss_scale``."""
    lat, lon = np.array([f.lat for f in fixes]), np.array([f.lon for f in fixes])
    first = earth.lla_difference_ned(lat, lon, 0.0, lat[0], lon[0], 0.0)
    return fitted_time_offset(imu_t, imu_distance, np.array([f.t for f in fixes]), first[:, 0], first[:, 1],
                              time_offset(imu_t, imu_distance, t_rows, distance_rows), **fit)


@dataclass
class WidReference:
    """The GNSS-RTK of a trial on the wheel IMU's (module's) clock."""

    fixes: list[PositionFix]
    track: Reference  #: the fixes as a track, outliers off (:func:`clean_track`), for scoring
    path_m: NDArray  #: horizontal distance along :attr:`track` from the first point (:func:`path_length`), m
    offset_s: float  #: add to the IMU clock to read the GNSS clock
    motion_s: float  #: module time of the first 0.3 m of motion
    gnss_until_s: float
    #: m, north and east each: :attr:`track`'s own error, as :func:`track_sigma` measures it against
    #: the wheel (trial06's receiver is far from the RTK's centimetres), the fixes' stated sigma at least
    sigma_m: float
    lat: float  #: start, rad
    lon: float
    alt: float
    heading: float  #: rad

    @classmethod
    def load(cls, gnss_csv: str | Path, imu_t: NDArray, imu_distance: NDArray, sigma_h: float,
             clock_align: str = "fit", offset: float | None = None) -> WidReference:
        """Align ``gnss_csv`` with a wheel whose rolled distance is ``imu_distance`` (m) at ``imu_t`` (s).

        ``clock_align``: ``fit`` (the fixes over the start of motion, :func:`fitted_time_offset`)
        or ``threshold`` (the two records' first 0.3 m alone, :func:`time_offset`, for comparison);
        ``offset`` (s, added to the IMU clock to read the GNSS clock) when it is known instead."""
        if clock_align not in CLOCK_ALIGNMENTS:
            raise ValueError(f"clock alignment {clock_align!r}: expected {' or '.join(CLOCK_ALIGNMENTS)}")
        fixes, tg, dg = read_wid_gnss(gnss_csv, sigma_h)
        if offset is None and clock_align == "threshold":
            offset = time_offset(imu_t, imu_distance, tg, dg)
        elif offset is None:
            offset = fit_clock_offset(fixes, tg, dg, imu_t, imu_distance)
        fixes = [dataclasses.replace(f, t=f.t - offset) for f in fixes]  # onto the module's clock
        t_move = first_distance_time(imu_t, imu_distance)  # the wheel's: on the module's clock already
        rest = [f for f in fixes if f.t < t_move - 1.0] or fixes[:1]
        lat0, lon0 = float(np.mean([f.lat for f in rest])), float(np.mean([f.lon for f in rest]))
        alt0 = float(np.mean([f.alt for f in rest]))
        moving = [f for f in fixes if f.t >= t_move - 0.5]
        heading = heading_from_track([lat0] + [f.lat for f in moving], [lon0] + [f.lon for f in moving],
                                     HEADING_DISTANCE_M)
        t = np.array([f.t for f in fixes])
        # the median of latitude (longitude) is that of north (east): locally linear in it
        lat, lon = clean_track(np.array([f.lat for f in fixes]), np.array([f.lon for f in fixes]))
        track = Reference(t, lat, lon, np.array([f.alt for f in fixes]))
        ned = earth.lla_difference_ned(lat, lon, 0.0, lat0, lon0, 0.0)
        north, east = ned[:, 0], ned[:, 1]
        path = path_length(north, east)
        sigma = max(sigma_h, track_sigma(t, north, east, imu_t, imu_distance) or 0.0)
        grid = np.arange(t[0], t[-1], WID_ROW_S)
        fix_to_fix = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(north), np.diff(east)))])
        along = np.interp(grid, t, fix_to_fix)
        speed = uniform_filter1d(np.gradient(along, grid), SPEED_WINDOW)  # along the path, not displacement
        fast = np.nonzero(speed > GNSS_UNTIL_SPEED)[0]
        t_fast = float(grid[fast[0]]) if len(fast) else float(t[-1])
        return cls(fixes, track, path, offset, t_move, t_fast + GNSS_UNTIL_AFTER_S, sigma, lat0, lon0, alt0,
                   heading)

    def nav_config(self, recorded: NavConfig, aiding: str, sigma_h: float) -> NavConfig:
        """The host's configuration: the recorded drive's (``recorded``: the encoder-less wheel,
        levelled on the rest before the drive), started where the GNSS says, with its window."""
        return dataclasses.replace(recorded, lat=self.lat, lon=self.lon, alt=self.alt, heading=self.heading,
                                   heading_sigma=HEADING_SIGMA, updates=AIDING_MODES[aiding],
                                   gnss_until=self.gnss_until_s, wheel_radius_sigma=RADIUS_SIGMA,
                                   gnss_sigma_h=sigma_h, gnss_time_sigma=GNSS_TIME_SIGMA,
                                   gnss_lever_sigma=LEVER_SIGMA)

    def score(self, records: list[NavRecord] | Track) -> tuple[dict, NDArray]:
        """The scorer's figures against the GNSS track (interpolated at the records' times), the
        distance the fixes' path after the start of motion, and the error (m)."""
        t, hz = self.track.horizontal_error(records)
        moving = self.track.t > self.motion_s  # the path of the fixes after the start of motion
        distance = float(self.path_m[-1] - self.path_m[np.argmax(moving) - 1]) if moving.any() else 0.0
        return {**horizontal_figures(t, hz, distance),
                "imu_to_gnss_offset_s": self.offset_s, "motion_start_s": self.motion_s,
                "gnss_until_s": self.gnss_until_s, "heading_deg": float(np.rad2deg(self.heading)),
                "reference_sigma_m": self.sigma_m}, hz

    def write_map(self, path: Path, records: list[NavRecord] | Track, error: NDArray) -> None:
        """The navigated track over the GNSS track, and the error growth, as a plot."""
        t, nlat, nlon, _ = track_arrays(records)
        rlat, rlon, _ = self.track.at(t)
        ref = earth.lla_difference_ned(rlat, rlon, 0.0, self.lat, self.lon, 0.0)
        nav = earth.lla_difference_ned(nlat, nlon, 0.0, self.lat, self.lon, 0.0)
        plot_track(path, nav, ref, error, t)


STEERING_TREND = 1  #: polynomial degree taken off a departure (the two gyros' bias difference)


def chassis_yaw(t: NDArray, gyro: NDArray, accel: NDArray, corrupt: NDArray, rest_s: float = 1.0
                ) -> NDArray:
    """The chassis IMU's yaw (rad, integrated from 0) about the down direction it sees at rest:
    clockwise from above positive, as a heading.

    ``t`` (s), ``gyro`` (rad/s) and ``accel`` (m/s^2, specific force) as recorded, ``corrupt``
    the rows kept out; ``rest_s`` the opening seconds at rest that give the down direction.
    """
    rest = (t - t[0] < rest_s) & ~corrupt
    down = -np.mean(accel[rest], axis=0)  # specific force at rest points up
    rate = np.where(corrupt, 0.0, gyro @ (down / np.linalg.norm(down)))
    return np.concatenate([[0.0], np.cumsum(rate[:-1] * np.diff(t))])


def axle_heading(records: list[NavRecord] | Track) -> NDArray:
    """The heading (rad, unwrapped) of the forward direction across the axle, per record.

    The wheel's body y axis is its axle; forward is the axle crossed with down (the
    vehicle frame of :func:`rotmod.nav.aiding.vehicle_velocity`), whatever the body's
    turn about the axle.
    """
    if isinstance(records, Track):
        rot = records.c_nb
    else:
        rot = Rotation.concatenate([r.state.c_nb for r in records])
    c = rot.as_matrix()
    forward = np.cross(c[:, :, 1], [0.0, 0.0, 1.0])
    return np.unwrap(np.arctan2(forward[:, 1], forward[:, 0]))


def steering_departure(records: list[NavRecord] | Track, t_chassis: NDArray, yaw_chassis: NDArray,
                       start_s: float) -> float:
    """RMS (rad) of a wheel's navigated heading (:func:`axle_heading`) less the chassis yaw after
    ``start_s``, a linear trend off.

    A rear (non-steering) wheel turns with the chassis; a steered one departs from it by
    the steering angle. The trend takes the two gyros' bias difference off. Start after
    the GNSS window: the filter's heading corrections there are no steering. Both on one
    clock (the WID DOTs record on a common one).
    """
    t = track_arrays(records)[0]
    m = t > start_s
    if m.sum() < 3:
        return float("nan")
    d = axle_heading(records)[m] - np.interp(t[m], t_chassis, yaw_chassis)
    fit = np.polyval(np.polyfit(t[m], d, STEERING_TREND), t[m])
    return float(np.sqrt(np.mean((d - fit) ** 2)))


WHEEL_CLOCK_SPAN_S = 2.0  #: s: how far apart two wheels' clocks are searched
WHEEL_CLOCK_GRID_S = 0.001  #: s: the grid the wheels' spin rates are compared on


def wheel_clock_offset(a: Recording, b: Recording, span: float = WHEEL_CLOCK_SPAN_S) -> float:
    """s to add to wheel ``a``'s clock to read wheel ``b``'s: where their spin rates (the axle gyros'
    magnitude, the same but for turns and slip on one axle) agree best, by least squares over
    ``span`` either way, to a fraction of the grid (a parabola through the best three)."""
    grid = np.arange(max(a.t[0], b.t[0]) + span, min(a.t[-1], b.t[-1]) - span, WHEEL_CLOCK_GRID_S)

    def rate(r: Recording, t: NDArray) -> NDArray:
        ok = ~r.saturated
        return np.interp(t, r.t[ok], np.abs(r.gyro[ok, 2]))

    rb = rate(b, grid)
    shifts = np.arange(-span, span + WHEEL_CLOCK_GRID_S / 2, WHEEL_CLOCK_GRID_S)
    cost = np.array([np.mean((rate(a, grid - s) - rb) ** 2) for s in shifts])
    k = int(np.clip(np.argmin(cost), 1, len(cost) - 2))
    c0, c1, c2 = cost[k - 1:k + 2]
    vertex = 0.5 * (c0 - c2) / (c0 - 2 * c1 + c2) if c0 - 2 * c1 + c2 > 0 else 0.0
    return float(shifts[k] + vertex * WHEEL_CLOCK_GRID_S)


def rear_pair(departure: dict[str, float], side: dict[str, str]) -> list[str]:
    """The rear wheels: on each side of the car the wheel departing least from the chassis yaw."""
    rear = []
    for s in sorted(set(side.values())):
        wheels = [w for w in departure if side[w] == s and np.isfinite(departure[w])]
        if len(wheels) >= 2:
            rear.append(min(wheels, key=lambda w: departure[w]))
    return sorted(rear)
