"""Scenarios: one simulated run, everything the module and the navigation need to know.

Holds :class:`Scenario` (trajectory, mount, rotation profile, measured samples,
index pulses, the module's settings and the navigation's start), :func:`build` (the
``static`` turntable and ``field`` drive scenarios every caller uses: the command
line, the field protocol, the tests and benchmarks), :func:`truth` (the axis point's
truth), and the file format of a reference track: :func:`write_track_csv` (truth or
GNSS, ``t_s,lat_deg,lon_deg,h_m`` first) and :func:`read_track_csv`.

Field mounts: the IMU on the chassis (no rotation), a 4 Hz platform with a vertical
or a longitudinal axis, the longitudinal platform with the two-position mechanism
(``reoriented``: the main IMU turned 90 deg every 20 s, an LSM9DS1 standing in over the
turns, :mod:`rotmod.reorientation`), the rear right wheel with an index sensor (``wheel``) and
without one (``wheel-encoderless``: the module indexes on its own integrated axis gyro,
so its angle drifts with the gyro's bias and scale factor). Static mounts: ``none`` (no rotation),
``vertical`` and ``horizontal`` (a longitudinal axis) turning at 0.5 Hz on a
laboratory turntable. The car (or turntable) stands still for the first 10 s; the
navigation levels on the first ``ALIGN_S`` of them with the heading given. A wheel's
angle at rest comes from gravity, as the module finds it at power-up. At 50 km/h a
0.3 m wheel turns at 2650 deg/s, beyond the MTi-1's +-2000 deg/s: the wheel mount
gets a +-4000 deg/s gyro with otherwise the same figures.

Units: SI, rad; the CSV files in degrees.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rotmod import earth
from rotmod.frames import euler_from_attitude
from rotmod.mount import Mount, fixed_mount, platform_mount, wheel_mount
from rotmod.nav.config import MEASURED_RADIUS_SIGMA, NavConfig, config_from_json, config_to_json
from rotmod.reorientation import Reorientation
from rotmod.revolution.demodulation import start_angle_from_gravity
from rotmod.revolution.encoderless_index import encoderless_pulses
from rotmod.sim.imu_errors import ImuErrorState, ImuSpec, corrupt, preset
from rotmod.sim.imu_sim import PointTruth, axis_point_truth, sample_times, simulate_imu
from rotmod.sim.road import (
    ROADS,
    Road,
    RoadTrajectory,
    RollingWheel,
    environment_errors,
    hub_motion,
    road_named,
)
from rotmod.sim.rotation import (
    FixedProfile,
    RotationProfile,
    WheelProfile,
    captured,
    constant_rate,
    index_pulses,
)
from rotmod.sim.servo import Servo
from rotmod.sim.trajectory import ROUTES, GroundTrajectory, simulate_gnss, static
from rotmod.types import ImuSamples, IndexPulses, PositionFix
from rotmod.vocabulary import FIELD_MOUNTS, MAX_SECTORS, MOUNTS, UsageError
from rotmod.vocabulary import STATIC_MOUNTS as STATIC_MOUNT_NAMES

#: the reoriented platform: the longitudinal one with the two-position mechanism and the auxiliary IMU
REORIENTED = Reorientation(dwell_s=20.0, turn_s=0.5, sequence="four", startup_s=2.0)
AUX_PRESET = "lsm9ds1-2000dps"  #: the auxiliary IMU of a reoriented module
SERVO_SEED, AUX_SEED = 3000, 4000  #: a run's servo timing and auxiliary IMU errors: its seed plus these
#: field mounts without an index sensor: the module indexes on its own integrated axis gyro
ENCODERLESS = ("wheel-encoderless",)
GNSS_SIGMA_H, GNSS_SIGMA_V = 0.5, 1.0  #: simulated GNSS noise, m (1 sigma)
STATIC_MOUNTS = {name: MOUNTS[name].kind for name in STATIC_MOUNT_NAMES}  #: static mount: its geometry
WHEEL_GYRO_RANGE = np.deg2rad(4000.0)  #: rad/s; 50 km/h on a 0.3 m wheel is 2650 deg/s
WHEEL_RADIUS = 0.3  #: nominal radius, m: what the host is told
WHEEL_RADIUS_TRUE = 1.01 * WHEEL_RADIUS  #: the effective rolling radius, 1 % off: the filter must learn it
#: the rear axle's left wheel (``build_axle``): its own rolling radius, and its IMU's errors drawn
#: from the run's seed plus :data:`LEFT_SEED`
LEFT_RADIUS_TRUE = 1.004 * WHEEL_RADIUS
LEFT_SEED = 5000
AXLE_MOUNT = "rear-axle"  #: both rear wheels, one module each (:class:`AxleScenario`)
AXLE_NODES = (34, 33)  #: the rear axle's modules' node-ids, left and right (the right one the usual 33)
TRACK_M = 1.5  #: m, the simulated car's rear track (:func:`rotmod.mount.wheel_mount`'s default)
PLATFORM_HZ = 4.0  #: rev/s, as the paper's powered platform
#: the mounts a motor turns, by scenario kind (``rotation_hz`` sets their rate)
MOTOR_MOUNTS = {"static": ("vertical", "horizontal"),
                "field": ("vertical", "longitudinal", "reoriented")}
STATIC_HZ = 0.5  #: rev/s, the paper's turntable
ALIGN_S = 9.0  #: levelling period within the initial 10 s stop, s
#: what the filter is told of the simulated wheel on the ideal road (:data:`rotmod.sim.road.ROADS`),
#: where it rolls without slip and does not vibrate: an odometry speed noise of 0.01 m/s (m/s) and an
#: attitude noise density of the gyro's own angle random walk times this (``NavConfig.gyro_noise``; 0.0105
#: deg/sqrt(s) for the MTi-1), at least the floor (rad/sqrt(s)): error-free sensors too leave the
#: simulation's own errors (the increments' discretisation of uneven turns)
SIM_ODOMETRY_SIGMA = 0.01
SIM_WHEEL_GYRO_NOISE_FACTOR = 1.5
SIM_WHEEL_GYRO_NOISE_FLOOR = np.deg2rad(0.01)
STALL_S = 0.5  #: stall timeout of a rotating module, s (at least; see :func:`stall_timeout`)
STALL_REVOLUTIONS = 1.5  #: a platform's stall timeout is at least this many revolutions of its motor
FIXED_STEP_S = 0.1  #: increment period of a fixed IMU, s
MAX_DURATION_S = 24 * 3600.0  #: longest scenario simulated in one piece


@dataclass
class Scenario:
    """One simulated run and what the module and the navigation are told about it."""

    name: str
    traj: GroundTrajectory
    mount: Mount
    profile: RotationProfile
    samples: ImuSamples  #: measured (with the IMU's errors)
    pulses: IndexPulses | None  #: index-sensor events, None for a fixed IMU
    seed: int
    sample_rate_hz: float
    stall_timeout: float  #: s
    start_angle: float | None  #: the module's angle at the first sample (a wheel: from gravity)
    nav: NavConfig  #: the navigation's start and settings
    spec: ImuSpec  #: the IMU model the samples were corrupted with
    rotation_hz: float | None  #: a platform's rate setpoint, rev/s (None: wheel or fixed)
    #: a reoriented module: the two-position mechanism's schedule, and the auxiliary IMU's samples
    #: (rotating frame, the main IMU's instants); ``samples`` are then the main IMU's as it turns
    reorientation: Reorientation | None = None
    aux_samples: ImuSamples | None = None
    sectors: int = 1  #: sectors per revolution the module cuts (:mod:`rotmod.revolution.sectors`)
    road: Road = ROADS["ideal"]  #: the road it was driven on (:mod:`rotmod.sim.road`)

    @property
    def stationary(self) -> bool:
        return self.nav.stationary


def turntable(mount: str, duration: float, seed: int, rotation_hz: float = STATIC_HZ,
              ripple: float = 1e-4, jitter: float = 1e-4) -> tuple[Mount, RotationProfile]:
    """The laboratory turntable of the static test: mount ``none|vertical|horizontal`` and motor.

    A laboratory turntable: 0.01 % once-per-revolution rate ripple and 0.01 % rate
    jitter by default.
    """
    if mount not in STATIC_MOUNTS:
        raise UsageError(f"static mounts: {sorted(STATIC_MOUNTS)}, not {mount!r}")
    if mount == "none":
        return fixed_mount(), FixedProfile()
    return platform_mount(STATIC_MOUNTS[mount]), constant_rate(
        rotation_hz, duration, ripple=ripple, jitter=jitter, seed=seed + 1000)


def run_servo(schedule: Reorientation, seed: int) -> Servo:
    """The servo of the run seeded ``seed`` (its own timing errors, drawn apart from the IMU's)."""
    return Servo(schedule, seed + SERVO_SEED)


def _sim_wheel_gyro_noise(spec: ImuSpec) -> float:
    """The attitude noise density (rad/sqrt(s)) the simulated wheel's filter is told."""
    return max(SIM_WHEEL_GYRO_NOISE_FACTOR * spec.gyro.noise_density, SIM_WHEEL_GYRO_NOISE_FLOOR)


#: the rolling radius's relative uncertainty the filter is told off the ideal road: a radius measured
#: for the car, as the WID trials'
ROAD_RADIUS_SIGMA = MEASURED_RADIUS_SIGMA


def real_road_nav(imu: str | None) -> dict:
    """What the navigation is told off the ideal road (:class:`NavConfig` fields): the real wheel's,
    its IMU's filter preset (``imu``, a :data:`~rotmod.vocabulary.IMU_PRESETS` name; None: the
    defaults) and the radius to :data:`ROAD_RADIUS_SIGMA`, with none of the ideal road's settings."""
    return {"imu": imu, "wheel_radius_sigma": ROAD_RADIUS_SIGMA}


def aux_imu_errors(spec: ImuSpec, seed: int) -> ImuErrorState:
    """The auxiliary IMU's errors in the run seeded ``seed``."""
    return ImuErrorState.draw(spec, seed + AUX_SEED)


def _mount_and_profile(kind: str, mount: str, traj: GroundTrajectory, seed: int, duration: float,
                       rotation_hz: float) -> tuple[Mount, RotationProfile]:
    if kind == "static":
        return turntable(mount, duration, seed, rotation_hz)
    if mount == "chassis":
        return Mount(kind="chassis"), FixedProfile()
    if mount in ("wheel", "wheel-left", *ENCODERLESS):
        m = wheel_mount("left" if mount == "wheel-left" else "right")
        radius = LEFT_RADIUS_TRUE if mount == "wheel-left" else WHEEL_RADIUS_TRUE
        if isinstance(traj, RoadTrajectory) and not traj.road.rolls_as_ideal:
            return m, RollingWheel(traj, m, radius)
        return m, WheelProfile(traj, m, radius)
    if mount == "reoriented":
        mount = "longitudinal"
    return platform_mount(mount), constant_rate(rotation_hz, duration, ripple=1e-3, jitter=1e-3, seed=seed)


def build(kind: str, mount: str, seed: int = 0, preset_name: str = "mti1", laps: int = 1,
          duration: float = 300.0, closure: bool = True, wheel_range: bool = True,
          updates: tuple[str, ...] = (), gnss_until: float = float("inf"), aux_preset: str = AUX_PRESET,
          reorientation: Reorientation = REORIENTED, spec: ImuSpec | None = None,
          aux_spec: ImuSpec | None = None, drive_s: float | None = None, route: str = "field",
          rotation_hz: float | None = None, sectors: int = 1, road: str | Road = "ideal") -> Scenario:
    """The ``static`` (``none|vertical|horizontal``) or ``field`` (``chassis|vertical|
    longitudinal|wheel``) scenario, seeded; ``duration`` (s) is the static record's length;
    ``wheel_range=False`` keeps the preset's own gyro range on the wheel; ``updates`` and
    ``gnss_until`` configure the navigation's aiding filter (:class:`NavConfig`); ``aux_preset``
    is the auxiliary IMU of the ``reoriented`` mount and ``reorientation`` its schedule; ``spec``
    an IMU model in place of the preset's (an error budget's one source alone), ``aux_spec`` in place
    of the auxiliary one's; ``drive_s`` (s) where a field drive is cut (None: at its end); ``route``
    the field drive's (:data:`~rotmod.sim.trajectory.ROUTES`); ``rotation_hz`` (rev/s) a motor-turned
    platform's rate (None: the turntable's :data:`STATIC_HZ`, a field platform's :data:`PLATFORM_HZ`);
    ``sectors`` per revolution the module cuts (1 to :data:`~rotmod.vocabulary.MAX_SECTORS`);
    ``road`` a field drive's (:data:`rotmod.sim.road.ROADS` by name, or a :class:`~rotmod.sim.road.Road`).

    Raises :class:`~rotmod.vocabulary.UsageError` (a ``ValueError``) for an unknown kind, mount or
    preset, or a length out of range.
    """
    if spec is None:
        try:
            spec = preset(preset_name)
        except KeyError as e:
            raise UsageError(e.args[0]) from None
    if route not in ROUTES or (route != "field" and kind != "field"):
        raise UsageError(f"routes: {', '.join(ROUTES)} (a field scenario's), not {route!r}")
    rd = road_named(road)
    if not rd.ideal and kind != "field":
        raise UsageError(f"--road is a field drive's (the turntable stands on the laboratory floor), "
                         f"not {rd.name!r} for a {kind} scenario")
    if kind == "static":
        mount = "horizontal" if mount == "longitudinal" else mount  # the turntable's name for it
        if not 20.0 <= duration <= MAX_DURATION_S:
            raise UsageError(f"--duration must be 20 to {MAX_DURATION_S:.0f} s, not {duration:g}")
        traj = static(duration + 12.0)
        t = sample_times(duration + 10.0, spec.rate_hz)
    elif kind == "field":
        if mount not in (*FIELD_MOUNTS, "wheel-left"):
            raise UsageError(f"field mounts: {list(FIELD_MOUNTS)}, not {mount!r}")
        if not 1 <= laps <= 50:
            raise UsageError(f"--laps must be 1 to 50, not {laps}")
        try:
            traj = ROUTES[route](laps)
        except ValueError as e:  # the route's own limits (the WID-like drive is one lap)
            raise UsageError(str(e)) from None
        if not rd.ideal:
            traj = RoadTrajectory(traj, rd)
        if mount in ("wheel", "wheel-left", *ENCODERLESS) and wheel_range:
            spec = dataclasses.replace(spec, gyro=dataclasses.replace(spec.gyro, range=WHEEL_GYRO_RANGE))
        t = sample_times(traj.duration - 0.5 if drive_s is None else min(traj.duration - 0.5, drive_s),
                         spec.rate_hz)
    else:
        raise UsageError(f"scenario must be 'static' or 'field', not {kind!r}")
    motor = STATIC_HZ if kind == "static" else PLATFORM_HZ
    if rotation_hz is not None:
        if mount not in MOTOR_MOUNTS[kind]:
            raise UsageError(f"--rotation-hz is a motor-turned platform's rate ({kind}: "
                             f"{', '.join(MOTOR_MOUNTS[kind])}), not the {mount} mount's")
        motor = rotation_hz
    m, prof = _mount_and_profile(kind, mount, traj, seed, traj.duration, motor)
    if not 1 <= sectors <= MAX_SECTORS or (sectors > 1 and not m.rotating):
        raise UsageError(f"--sectors must be 1 to {MAX_SECTORS}, and 1 for a mount that does not rotate "
                         f"({mount}), not {sectors}")
    errors_seed = seed + LEFT_SEED if mount == "wheel-left" else seed  # the axle's two modules differ
    exact = simulate_imu(traj, m, prof, t, hub=hub_motion(rd, traj, prof, m, errors_seed))
    schedule, aux = (reorientation, exact) if mount == "reoriented" else (None, None)
    if schedule is not None:  # the main IMU turned by the servo; the auxiliary one reads the rotating frame
        exact = simulate_imu(traj, m, prof, t, run_servo(schedule, seed).sensor_turn)
        a = corrupt(aux_imu_errors(aux_spec or preset(aux_preset), seed), aux.dt, aux.dtheta, aux.dv)
        aux = ImuSamples(t, *a)
    exact = environment_errors(rd, spec, errors_seed, exact)
    dth, dv, sat = corrupt(ImuErrorState.draw(spec, errors_seed), exact.dt, exact.dtheta, exact.dv)
    samples = ImuSamples(t, dth, dv, sat)
    g = float(earth.gravity(traj.lat0, traj.alt0))
    start_angle = start_angle_from_gravity(samples, m.c_bm, g, ALIGN_S) if m.is_wheel else None
    index_sensor = mount not in ENCODERLESS
    if not index_sensor:
        pulses = encoderless_pulses(samples, start_angle or 0.0, m.index_angle, STALL_S)
    else:
        pulses = index_pulses(prof, t[-1]) if m.rotating else None
        if pulses is not None:  # the module's timer captures them (the wire carries microseconds)
            pulses = captured(pulses)
    first = t[0] if (start_angle is not None or not m.rotating) else float(pulses.t[pulses.t > t[0]][0])
    truth0 = axis_point_truth(traj, m, [first])
    heading = float(euler_from_attitude(truth0.c_nb[0])[2])
    nav = NavConfig(mount=m.kind, lat=float(truth0.lat[0]), lon=float(truth0.lon[0]),
                    alt=float(truth0.alt[0]), heading=heading, align_s=ALIGN_S,
                    closure=closure and index_sensor, index_sensor=index_sensor,
                    stationary=kind == "static", updates=updates, wheel_radius=WHEEL_RADIUS,
                    gnss_until=gnss_until, gnss_lever_b=tuple(-np.asarray(m.axis_position_b)),
                    odometry_sigma=SIM_ODOMETRY_SIGMA if m.is_wheel and rd.ideal else None,
                    gyro_noise=_sim_wheel_gyro_noise(spec) if m.is_wheel and rd.ideal else None,
                    **({} if rd.ideal else real_road_nav(preset_name if spec.name == preset_name else None)))
    rate = None if not m.rotating or m.is_wheel else motor
    name = f"{kind}-{mount}" if route == "field" else f"{kind}-{route}-{mount}"
    name += "" if rd.ideal else f"-{rd.name}"
    return Scenario(name, traj, m, prof, samples, pulses, seed, spec.rate_hz,
                    stall_timeout(rate) if m.rotating else FIXED_STEP_S, start_angle, nav, spec, rate,
                    schedule, aux, sectors, rd)


def build_axle(seed: int = 0, preset_name: str = "mti1", laps: int = 1, updates: tuple[str, ...] = (),
               gnss_until: float = float("inf"), drive_s: float | None = None, road: str | Road = "ideal",
               route: str = "field") -> tuple[Scenario, Scenario]:
    """Both rear wheels of one car on ``route`` and ``road``: ``(left, right)``, the ``wheel-left``
    and ``wheel`` scenarios of ``seed``, each module with its own IMU errors (the left's drawn with
    ``seed + LEFT_SEED``, as its road profile) and rolling radius."""
    return tuple(build("field", mount, seed, preset_name, laps, updates=updates, gnss_until=gnss_until,
                       drive_s=drive_s, road=road, route=route)
                 for mount in ("wheel-left", "wheel"))  # type: ignore[return-value]


@dataclass(frozen=True)
class AxleScenario:
    """Both rear wheels of one car (:func:`build_axle`), one module each: ``nodes`` their node-ids
    on the bus (left, right), ``track`` the hubs apart (m)."""

    left: Scenario
    right: Scenario
    nodes: tuple[int, int] = AXLE_NODES
    track: float = TRACK_M

    @property
    def centre(self) -> Scenario:
        """The right wheel's scenario with the axle's centre (the vehicle's reference point) as the
        point its truth is of."""
        return dataclasses.replace(self.right, name="field-rear-axle", mount=fixed_mount())


def build_named(kind: str, mount: str, seed: int = 0, preset_name: str = "mti1", laps: int = 1,
                duration: float | None = None, route: str = "field", rotation_hz: float | None = None,
                sectors: int = 1, road: str | Road = "ideal") -> Scenario | AxleScenario:
    """:func:`build`, or for the ``rear-axle`` mount both wheels (:func:`build_axle`); ``duration``
    (s) the static record's (300 s when None), or where the field drive is cut (None: its end);
    ``route``, ``rotation_hz``, ``sectors`` and ``road`` as :func:`build` takes them."""
    if mount == AXLE_MOUNT:
        if kind != "field" or rotation_hz is not None or sectors != 1:
            raise UsageError("the rear-axle mount is a field scenario, its wheels turned by the car, one "
                             "increment a revolution")
        return AxleScenario(*build_axle(seed, preset_name, laps, drive_s=duration, road=road, route=route))
    if kind == "field":
        return build(kind, mount, seed, preset_name, laps, drive_s=duration, route=route,
                     rotation_hz=rotation_hz, sectors=sectors, road=road)
    return build(kind, mount, seed, preset_name, laps, 300.0 if duration is None else duration,
                 route=route, rotation_hz=rotation_hz, sectors=sectors, road=road)


def stall_timeout(rev_s: float | None) -> float:
    """The stall timeout (s) of a rotating module turned at ``rev_s`` by its motor (None: a wheel,
    turned by the car): at least :data:`STALL_REVOLUTIONS` revolutions, so that a normal
    revolution is never taken for a stall."""
    return STALL_S if rev_s is None else max(STALL_S, STALL_REVOLUTIONS / rev_s)


def truth(sc: Scenario, rate_hz: float = 10.0) -> PointTruth:
    """The axis point's truth over the scenario at ``rate_hz``."""
    t = np.arange(sc.samples.t[0], sc.samples.t[-1], 1.0 / rate_hz)
    return axis_point_truth(sc.traj, sc.mount, t)


def gnss(sc: Scenario, rate_hz: float = 5.0) -> dict[str, NDArray]:
    """Simulated GNSS fixes of the vehicle's reference point (0.5 m horizontal noise), seeded like it."""
    return simulate_gnss(sc.traj, rate_hz, seed=sc.seed)


def gnss_fixes(sc: Scenario, rate_hz: float = 5.0) -> list[PositionFix]:
    """:func:`gnss` as position fixes, with their noise as the fixes' uncertainty."""
    g = gnss(sc, rate_hz)
    return [PositionFix(float(t), float(a), float(o), float(h), GNSS_SIGMA_H, GNSS_SIGMA_V)
            for t, a, o, h in zip(g["t"], g["lat"], g["lon"], g["alt"])]


TRACK_COLUMNS = ("t_s", "lat_deg", "lon_deg", "h_m")


def write_track_csv(path: str | Path, t: NDArray, lat: NDArray, lon: NDArray, alt: NDArray,
                    velocity_n: NDArray | None = None, euler: NDArray | None = None) -> Path:
    """A track as CSV: ``t_s,lat_deg,lon_deg,h_m`` (then NED velocity and roll/pitch/yaw in deg)."""
    path = Path(path)
    cols = list(TRACK_COLUMNS)
    if velocity_n is not None:
        cols += ["vn_mps", "ve_mps", "vd_mps"]
    if euler is not None:
        cols += ["roll_deg", "pitch_deg", "yaw_deg"]
    with open(path, "w") as f:
        f.write(",".join(cols) + "\n")
        for i in range(len(t)):
            row = [f"{t[i]:.3f}", f"{np.rad2deg(lat[i]):.9f}", f"{np.rad2deg(lon[i]):.9f}", f"{alt[i]:.3f}"]
            if velocity_n is not None:
                row += [f"{x:.4f}" for x in velocity_n[i]]
            if euler is not None:
                row += [f"{x:.4f}" for x in np.rad2deg(euler[i])]
            f.write(",".join(row) + "\n")
    return path


def read_track_csv(path: str | Path) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """``(t, lat, lon, alt)`` (s, rad, rad, m) from a track CSV; ``ValueError`` names file and line."""
    path = Path(path)
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            missing = [c for c in TRACK_COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise ValueError(f"{path}:1: missing column(s) {', '.join(missing)} (a track CSV has "
                                 f"{','.join(TRACK_COLUMNS)})")
            rows = []
            for lineno, r in enumerate(reader, start=2):
                try:
                    rows.append([float(r[c]) for c in TRACK_COLUMNS])
                except (TypeError, ValueError):
                    raise ValueError(f"{path}:{lineno}: unreadable row") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text file (a track CSV has {','.join(TRACK_COLUMNS)})") from None
    if not rows:
        raise ValueError(f"{path}: no rows")
    a = np.array(rows)
    return a[:, 0], np.deg2rad(a[:, 1]), np.deg2rad(a[:, 2]), a[:, 3]


def write_reference_files(sc: Scenario, out_dir: str | Path) -> dict[str, Path]:
    """``truth.csv`` (the axis point at 10 Hz) and ``gnss.csv`` (5 Hz) of the scenario."""
    out = Path(out_dir)
    tr = truth(sc)
    g = gnss(sc)
    return {"truth": write_track_csv(out / "truth.csv", tr.t, tr.lat, tr.lon, tr.alt, tr.velocity_n,
                                     euler_from_attitude(tr.c_nb)),
            "gnss": write_track_csv(out / "gnss.csv", g["t"], g["lat"], g["lon"], g["alt"])}


#: a scenario.json's keys (``recording``: a recorded drive's defects, :mod:`module_fw.recorded_drive`)
SCENARIO_KEYS = ("name", "seed", "frames", "host", "truth", "recording", "axle")


def write_scenario_file(sc: Scenario | AxleScenario, path: str | Path, frames: int,
                        truth_file: str = "truth.csv") -> Path:
    """``scenario.json``: what the host must know (``host``: the :class:`NavConfig`), and the truth
    file; of an axle, ``host`` is the right wheel's and ``axle`` holds ``track_m`` and each side's
    ``node`` and ``host``."""
    path = Path(path)
    one = sc.centre if isinstance(sc, AxleScenario) else sc
    meta = {"name": one.name, "seed": one.seed, "frames": frames, "host": config_to_json(one.nav),
            "truth": truth_file}
    if isinstance(sc, AxleScenario):
        meta["axle"] = axle_to_json(dict(zip(("left", "right"), sc.nodes, strict=True)),
                                    {"left": sc.left.nav, "right": sc.right.nav}, sc.track)
    path.write_text(json.dumps(meta, indent=1, allow_nan=False))
    return path


def read_nav_config(path: str | Path) -> tuple[NavConfig, Path | None]:
    """The :class:`NavConfig` in a ``scenario.json`` and its truth file (None when absent).

    ``ValueError`` names the file and what is wrong with it.
    """
    path = Path(path)
    try:
        meta = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot read ({getattr(e, 'strerror', None) or e})") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}:{e.lineno}: not JSON ({e.msg})") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("host"), dict):
        raise ValueError(f"{path}: no 'host' object (the navigation's configuration)")
    unknown = sorted(set(meta) - set(SCENARIO_KEYS))
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {', '.join(unknown)}")
    try:
        cfg = config_from_json(meta["host"])
    except (TypeError, ValueError) as e:
        raise ValueError(f"{path}: bad 'host' ({e})") from None
    truth_file = path.parent / str(meta.get("truth", "truth.csv"))
    return cfg, truth_file if truth_file.exists() else None


def axle_to_json(nodes: dict[str, int], cfgs: dict[str, NavConfig], track: float) -> dict:
    """A ``scenario.json``'s ``axle``: ``track_m``, and by side its module's ``node`` and ``host``
    configuration (what :func:`read_axle` reads)."""
    sides = {s: {"node": nodes[s], "host": config_to_json(cfgs[s])} for s in ("left", "right")}
    return {"track_m": track, **sides}


def read_axle(path: str | Path) -> tuple[dict[str, int], dict[str, NavConfig], float] | None:
    """A ``scenario.json``'s axle (:func:`write_scenario_file`): node-ids and configurations by side,
    and the track (m); None when it holds one module. ``ValueError`` names the file and the fault."""
    path = Path(path)
    read_nav_config(path)  # the file's own faults first
    axle = json.loads(path.read_text()).get("axle")
    if axle is None:
        return None
    try:
        nodes = {side: int(axle[side]["node"]) for side in ("left", "right")}
        cfgs = {side: config_from_json(axle[side]["host"]) for side in ("left", "right")}
        return nodes, cfgs, float(axle["track_m"])
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{path}: bad 'axle' ({e!r})") from None
