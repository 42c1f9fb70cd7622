"""The field protocol (DESIGN §6): the ~2 km route with four mounts, SINS unaided.

Holds :func:`core_navigation` (a scenario through the module's algorithm and the
host's navigator, without CAN: the batch cut schedule and demodulation, then
:class:`rotmod.nav.navigator.LevelledNavigator`), :func:`run_mount` (one mount
simulated, navigated and scored), :func:`run_field_test`, :func:`format_table`
and :func:`write_outputs` (JSON, map and error-growth plots).

Each mount carries the same IMU realisation (seeded); the scenarios are those of
:func:`rotmod.sim.scenario.build`. The car stands for 10 s before it moves: the
navigation is levelled from that period with the heading given (a MEMS gyro cannot
find north), the velocity is zero; from then on the SINS runs unaided, as in the
paper. Closure and the standstill hold follow the mount's policy
(:class:`rotmod.nav.policy.MountPolicy`), exactly as in the host: on the vertical
platform closure learns only when the module reports the rotation stopped, which a
powered platform never does, so there it is in effect off.

Figures: the horizontal error at the end and its maximum, as a share of the
distance travelled, and the autonomy times to 10, 50 and 100 m.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rotmod import earth
from rotmod.nav.navigator import LevelledNavigator
from rotmod.protocols.metrics import autonomy_time, navigation_errors, path_length
from rotmod.revolution.cuts import make_cuts
from rotmod.revolution.demodulation import revolution_increments
from rotmod.sim.imu_sim import axis_point_truth
from rotmod.sim.scenario import FIELD_MOUNTS, Scenario, build
from rotmod.sim.trajectory import field_route
from rotmod.types import NavTrack


@dataclass
class MountResult:
    """Navigation of one mount against truth."""

    mount: str
    nav: NavTrack
    horizontal_m: NDArray
    figures: dict


def core_navigation(sc: Scenario, angle_quantum: float = 0.0) -> NavTrack:
    """The scenario through the module's algorithm and the host's navigator, without CAN.

    ``angle_quantum`` (rad) puts stall-cut angles on the grid the module reports them
    on (the CAN path does; see :class:`rotmod.revolution.cuts.CutSchedule`). Row 0 of
    the track stands for the start (the first increment's state repeated).
    """
    t0 = float(sc.samples.t[0])
    start = (t0, sc.start_angle) if sc.start_angle is not None else (None if sc.mount.rotating else (t0, 0.0))
    cuts = make_cuts(sc.samples, sc.pulses, sc.mount.index_angle, sc.stall_timeout, start=start,
                     angle_quantum=angle_quantum, rotating=sc.mount.rotating)
    inc = revolution_increments(sc.samples, cuts)
    nav = LevelledNavigator(sc.nav)
    states = [s for x in inc for s in nav.add(x)] + nav.finish()
    track = NavTrack.from_states([states[0], *states])
    track.t = np.concatenate([inc.t0[:1], inc.t1])
    return track


def run_mount(name: str, laps: int = 1, preset_name: str = "mti1", seed: int = 0, closure: bool = True,
              wheel_range: bool = True) -> MountResult:
    """Simulate, process and navigate one field mount; score it against truth."""
    sc = build("field", name, seed, preset_name, laps, closure=closure, wheel_range=wheel_range)
    nav = core_navigation(sc)
    truth = axis_point_truth(sc.traj, sc.mount, nav.t)
    err = navigation_errors(nav, truth)
    dist = path_length(truth.lat, truth.lon, truth.alt)
    hz = err["horizontal_m"]
    auto = autonomy_time(nav.t, hz)
    figures = {
        "final_horizontal_m": float(hz[-1]),
        "max_horizontal_m": float(hz.max()),
        "distance_m": float(dist[-1]),
        "final_share_pct": float(100 * hz[-1] / dist[-1]),
        "autonomy_s": {f"{int(k)}m": v for k, v in auto.items()},
        "final_attitude_deg": np.rad2deg(err["attitude_rad"][-1]).tolist(),
        "steps": len(nav.t) - 1,
        "saturated_samples": int(sc.samples.saturated.sum()),
    }
    return MountResult(name, nav, hz, figures)


def run_field_test(laps: int = 1, preset: str = "mti1", seed: int = 0,
                   progress: Callable[[str], None] | None = None) -> dict:
    """All mounts, with and without closure; returns a JSON-able dict and keeps the tracks."""
    results: dict[str, dict] = {}
    tracks: dict[str, MountResult] = {}
    for name in FIELD_MOUNTS:
        for cl in ((False,) if name == "chassis" else (False, True)):
            key = name + ("+closure" if cl else "")
            if progress:
                progress(f"field test: {key}")
            r = run_mount(name, laps, preset, seed, closure=cl)
            results[key] = r.figures
            tracks[key] = r
    traj = field_route(laps)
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
