"""The field protocol (DESIGN §6): the ~2 km route with four mounts, SINS unaided.

Holds :data:`MOUNTS` (the IMU on the chassis as the non-rotating reference, a
4 Hz platform with a vertical axis, one with a longitudinal axis, and the rear
right wheel), :func:`run_mount` (simulate, process, navigate and score one mount),
:func:`run_field_test`, :func:`format_table` and :func:`write_outputs` (JSON, map
and error-growth plots).

Each mount carries the same IMU realisation (seeded). The car stands for 10 s
before it moves: the navigation is levelled from that period (mount-frame
increments summed) with the heading given (a MEMS gyro cannot find north), the
velocity is zero; from then on the SINS runs unaided, as in the paper. Rotating
mounts are processed per revolution with stall cuts every 0.5 s; the chassis IMU at
100 Hz. Revolution closure calibrates the axis gyro: always on the wheel
(vehicle pitch about the axle averages out) and the longitudinal axis (roll), on
the vertical axis only while standing still (vehicle yaw is unknown when moving).
The wheel's angle at rest is taken from gravity
(:func:`rotmod.revolution.angle_from_gravity`), and while it stands still the
host holds the attitude across the axle (a zero angular rate update). At 50 km/h a
0.3 m wheel turns at 2650 deg/s, beyond the MTi-1's +-2000 deg/s: the wheel mount
gets a +-4000 deg/s gyro with otherwise the same figures (``wheel_range``).

Figures: the horizontal error at the end and its maximum, as a share of the
distance travelled, and the autonomy times to 10, 50 and 100 m.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rotmod import earth
from rotmod.alignment import align
from rotmod.evaluation import autonomy_time, navigation_errors, path_length
from rotmod.frames import euler_from_attitude
from rotmod.imu_errors import ImuErrorState, corrupt, preset
from rotmod.imu_sim import ImuSamples, axis_point_truth, sample_times, simulate_imu
from rotmod.modulation import ClosureCalibrator, compensate
from rotmod.navigator import navigate
from rotmod.revolution import angle_from_gravity, make_cuts, revolution_increments
from rotmod.rotation import (
    FixedProfile,
    Mount,
    RotationProfile,
    WheelProfile,
    constant_rate,
    fixed_mount,
    index_pulses,
    platform_mount,
    wheel_mount,
)
from rotmod.strapdown import NavState, NavTrack, integrate_batch
from rotmod.trajectory import GroundTrajectory, field_route

MOUNTS = ("chassis", "vertical", "longitudinal", "wheel")
WHEEL_GYRO_RANGE = np.deg2rad(4000.0)  #: rad/s; 50 km/h on a 0.3 m wheel is 2650 deg/s
WHEEL_RADIUS = 0.3  #: m
PLATFORM_HZ = 4.0  #: rev/s, as the paper's powered platform
ALIGN_S = 9.0  #: levelling period within the initial 10 s stop, s
STALL_S = 0.5  #: stall timeout, s


@dataclass
class MountResult:
    """Navigation of one mount against truth."""

    mount: str
    nav: NavTrack
    horizontal_m: NDArray
    distance_m: NDArray
    figures: dict


def wheel_start_angle(samples: ImuSamples, mount: Mount, traj: GroundTrajectory) -> float:
    """The wheel's modulation angle at rest, from gravity over the levelling period (rad)."""
    t = samples.t
    n0 = int(np.searchsorted(t, t[0] + ALIGN_S))
    f_s = samples.dv[:n0].sum(axis=0) / (t[n0] - t[0])
    f_m = mount.c_bm.inv().apply(np.array([0.0, 0.0, -earth.gravity(traj.lat0, traj.alt0)]))
    return angle_from_gravity(f_s, f_m)


def _mount_and_profile(name: str, traj: GroundTrajectory, seed: int) -> tuple[Mount, RotationProfile]:
    if name == "chassis":
        return fixed_mount(), FixedProfile()
    if name == "wheel":
        m = wheel_mount("right")
        return m, WheelProfile(traj, m, WHEEL_RADIUS)
    m = platform_mount(name)
    return m, constant_rate(PLATFORM_HZ, traj.duration + 1.0, ripple=1e-3, jitter=1e-3, seed=seed)


def run_mount(name: str, traj: GroundTrajectory, preset_name: str = "mti1", seed: int = 0,
              closure: bool = True, standstill_hold: bool = True, wheel_range: bool = True
              ) -> MountResult:
    """Simulate, process and navigate one mount on ``traj``; score it against truth."""
    spec = preset(preset_name)
    if name == "wheel" and wheel_range:
        # the MTi-1's +-2000 deg/s saturates above 38 km/h on a car wheel: the wheel
        # mount needs a +-4000 deg/s gyro (e.g. ST ISM330DHCX class), same other figures
        spec = dataclasses.replace(spec, gyro=dataclasses.replace(spec.gyro, range=WHEEL_GYRO_RANGE))
    mount, prof = _mount_and_profile(name, traj, seed)
    t = sample_times(traj.duration - 0.5, spec.rate_hz)
    exact = simulate_imu(traj, mount, prof, t)
    dth, dv, sat = corrupt(ImuErrorState.draw(spec, seed), exact.dt, exact.dtheta, exact.dv)
    meas = ImuSamples(t, dth, dv, sat)
    c_bm = mount.c_bm
    if name == "chassis":
        tb, dth_b, dv_b = t, c_bm.apply(meas.dtheta), c_bm.apply(meas.dv)
    else:
        pulses = index_pulses(prof, t[-1])
        start = None
        if name == "wheel":  # at rest the wheel's angle comes from gravity
            start = (t[0], wheel_start_angle(meas, mount, traj))
        cuts = make_cuts(meas, pulses, stall_timeout=STALL_S, start=start)
        inc = revolution_increments(meas, cuts)
        dth_b, dv_b = compensate(inc, c_bm)  # for levelling only
        tb = np.concatenate([inc.t0, inc.t1[-1:]])
    truth = axis_point_truth(traj, mount, tb)
    k_align = np.searchsorted(tb, tb[0] + ALIGN_S)
    heading = float(euler_from_attitude(truth.c_nb[0])[2])  # given, not estimated
    c_nb0 = align(dth_b[:k_align], dv_b[:k_align], heading)
    start_state = NavState(tb[0], truth.lat[0], truth.lon[0], truth.alt[0], np.zeros(3), c_nb0)
    if name == "chassis":
        nav = integrate_batch(start_state, tb, dth_b, dv_b, vertical="hold")
    else:
        # closure on a vertical axis only at rest (GNSS says so), where the yaw is known
        at_rest = np.abs(traj.motion(inc.t1)[1]) < 1e-3
        nav = navigate(start_state, inc, c_bm, ClosureCalibrator() if closure else None, "hold",
                       calibrate=at_rest if name == "vertical" else None,
                       standstill_hold=name == "wheel" and standstill_hold)
    err = navigation_errors(nav, truth)
    dist = path_length(truth.lat, truth.lon, truth.alt)
    hz = err["horizontal_m"]
    auto = autonomy_time(tb, hz)
    figures = {
        "final_horizontal_m": float(hz[-1]),
        "max_horizontal_m": float(hz.max()),
        "distance_m": float(dist[-1]),
        "final_share_pct": float(100 * hz[-1] / dist[-1]),
        "autonomy_s": {f"{int(k)}m": v for k, v in auto.items()},
        "final_attitude_deg": np.rad2deg(err["attitude_rad"][-1]).tolist(),
        "steps": len(tb) - 1,
        "saturated_samples": int(sat.sum()),
    }
    return MountResult(name, nav, hz, dist, figures)


def run_field_test(laps: int = 1, preset: str = "mti1", seed: int = 0,
                   progress: Callable[[str], None] | None = None) -> dict:
    """All mounts, with and without closure; returns a JSON-able dict and keeps the tracks."""
    traj = field_route(laps)
    results: dict[str, dict] = {}
    tracks: dict[str, MountResult] = {}
    for name in MOUNTS:
        for cl in ((False,) if name == "chassis" else (False, True)):
            key = name + ("+closure" if cl else "")
            if progress:
                progress(f"field test: {key}")
            r = run_mount(name, traj, preset, seed, closure=cl)
            results[key] = r.figures
            tracks[key] = r
    truth = traj.state(np.arange(0.0, traj.duration, 0.5))
    return {"laps": laps, "preset": preset, "seed": seed, "duration_s": traj.duration,
            "route_length_m": traj.path_length, "mounts": results,
            "_tracks": tracks, "_truth": truth}


def format_table(result: dict) -> str:
    """The field test's figures per mount, as text."""
    lines = [f"Field test: {result['laps']} lap(s) of the route, {result['route_length_m'] / 1000:.2f} km "
             f"per lap, {result['duration_s']:.0f} s, {result['preset']}, SINS unaided",
             "",
             f"{'mount':24s}{'final m':>10s}{'max m':>10s}{'% dist':>9s}"
             f"{'t>10m s':>10s}{'t>50m s':>10s}{'t>100m s':>10s}   final roll/pitch/yaw error, deg"]
    for key, f in result["mounts"].items():
        a = f["autonomy_s"]

        def fmt(v: float | None) -> str:
            return f"{v:10.1f}" if v is not None else f"{'never':>10s}"

        att = "/".join(f"{x:.2f}" for x in f["final_attitude_deg"])
        lines.append(f"{key:24s}{f['final_horizontal_m']:10.1f}{f['max_horizontal_m']:10.1f}"
                     f"{f['final_share_pct']:9.2f}{fmt(a['10m'])}{fmt(a['50m'])}{fmt(a['100m'])}   {att}")
    return "\n".join(lines)


def write_outputs(result: dict, out_dir: Path) -> list[Path]:
    """Write ``field_test.json``, ``field_map.png`` and ``field_error.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    js = out_dir / "field_test.json"
    tmp = js.with_suffix(".json.tmp")
    tmp.write_text(json.dumps({k: v for k, v in result.items() if not k.startswith("_")}, indent=1))
    tmp.replace(js)
    truth = result["_truth"]
    lat0, lon0 = truth.lat[0], truth.lon[0]

    def ne(lat: NDArray, lon: NDArray) -> NDArray:
        return earth.lla_difference_ned(lat, lon, 0.0, lat0, lon0, 0.0)

    fig, ax = plt.subplots(figsize=(9, 8))
    ref = ne(truth.lat, truth.lon)
    ax.plot(ref[:, 1], ref[:, 0], "k-", lw=2, label="reference (truth)")
    for key, r in result["_tracks"].items():
        p = ne(r.nav.lat, r.nav.lon)
        ax.plot(p[:, 1], p[:, 0], lw=1, label=key)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.set_title("Field test: unaided SINS tracks by mount")
    fig.tight_layout()
    m = out_dir / "field_map.png"
    fig.savefig(m, dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(10, 5))
    for key, r in result["_tracks"].items():
        ax.semilogy(r.nav.t, np.maximum(r.horizontal_m, 1e-3), lw=1, label=key)
    for thr in (10, 50, 100):
        ax.axhline(thr, color="grey", lw=0.5, ls="--")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("horizontal error (m)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Field test: horizontal error growth")
    fig.tight_layout()
    e = out_dir / "field_error.png"
    fig.savefig(e, dpi=100)
    plt.close(fig)
    return [js, m, e]
