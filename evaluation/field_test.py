"""The field protocol (``docs/design.md``, "Evaluation"): the ~2 km route, every mount, every mode.

Holds :func:`core_navigation` (a scenario through the module's algorithm and the
host's navigator, without CAN: the batch cut schedule and demodulation, then
:class:`rotmod.nav.navigator.LevelledNavigator`), :func:`score`, :func:`run_mount`
(one mount in one mode, simulated, navigated and scored), :func:`axle_navigation` and
:func:`run_axle_mount` (the ``rear-axle``: both rear wheels, one module each, in one
:class:`rotmod.nav.axle.AxleNavigator`, scored at the axle's centre), :func:`run_field_test`
(every mount and mode over seeds, medians), :func:`nees_spread` (the seeds' position NEES
against the consistency bounds), :func:`error_budget` (the error by source),
:func:`format_table` and :func:`write_outputs` (JSON, map, error-growth and NEES plots).

Each mount carries the same IMU realisation (seeded); the scenarios are those of
:func:`rotmod.sim.scenario.build`. The car stands for 10 s before it moves: the
navigation is levelled from that period with the heading given (a MEMS gyro cannot
find north), the velocity is zero. Then, by mode (:data:`MODES`): the paper's
unaided SINS; ``unaided``, the module's own data only (the filter estimates the
biases where modulation does not cancel them, with zero-velocity and zero-rate
updates when a wheel stops); ``constrained``, every update the mount can take without
GNSS (NHC on any vehicle mount; odometry and stops on the wheel); ``aided``, those with
GNSS for the first 30 s.
Closure and the standstill hold follow the mount's policy
(:class:`rotmod.nav.policy.MountPolicy`), exactly as in the host: on the vertical
platform closure learns only when the module reports the rotation stopped, which a
powered platform never does, so there it is in effect off.

Figures: the horizontal error at the end and its maximum, as a share of the
distance travelled, and the autonomy times to 10, 50 and 100 m.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from evaluation.consistency import NEES_BOUNDS, NEES_FROM_S, mean_nees, position_nees
from evaluation.metrics import navigation_errors, path_length
from evaluation.scoring import horizontal_figures
from evaluation.wid.reference import GNSS_UNTIL_AFTER_S, GNSS_UNTIL_SPEED
from host_stack.outputs import write_json
from module_fw.sources import Pulse, simulated
from rotmod import earth
from rotmod.mount import fixed_mount
from rotmod.nav.axle import SIDES, AxleNavigator, AxleSettings
from rotmod.nav.navigator import LevelledNavigator
from rotmod.nav.policy import AIDING_MODES
from rotmod.revolution.cuts import make_cuts
from rotmod.revolution.demodulation import revolution_increments
from rotmod.revolution.reoriented import increment_flags, rotor_samples
from rotmod.revolution.sectors import mount_sector_angle
from rotmod.revolution.stream import RevolutionStream
from rotmod.sim.imu_errors import ImuSpec
from rotmod.sim.imu_errors import preset as imu_preset
from rotmod.sim.imu_sim import axis_point_truth
from rotmod.sim.road import Road, road_named
from rotmod.sim.scenario import AUX_PRESET, FIELD_MOUNTS, Scenario, build, build_axle, gnss_fixes
from rotmod.sim.trajectory import ROUTES, GroundTrajectory
from rotmod.types import ImuSamples, Increment, Increments, NavState, NavTrack, PositionFix

AXLE = "rear-axle"  #: the field test's row of both rear wheels fused
MOUNTS = (*FIELD_MOUNTS, AXLE)


@dataclass
class MountResult:
    """Navigation of one mount against truth."""

    mount: str
    nav: NavTrack
    horizontal_m: NDArray
    figures: dict


def scenario_increments(sc: Scenario, angle_quantum: float = 0.0) -> Increments:
    """The scenario's increments as the module's algorithm makes them (batch cuts, demodulation);
    ``angle_quantum`` as :func:`core_navigation` has it."""
    t0 = float(sc.samples.t[0])
    start = (t0, sc.start_angle) if sc.start_angle is not None else (None if sc.mount.rotating else (t0, 0.0))
    samples, tags = sc.samples, None
    if sc.reorientation is not None:
        samples, tags = rotor_samples(samples, sc.aux_samples, sc.pulses.t, sc.reorientation)
    if sc.sectors > 1:
        inc = streamed_increments(sc, samples, start, angle_quantum)
    else:
        cuts = make_cuts(samples, sc.pulses, sc.mount.index_angle, sc.stall_timeout, start=start,
                         angle_quantum=angle_quantum, rotating=sc.mount.rotating)
        inc = revolution_increments(samples, cuts)
    inc.position, inc.reoriented, inc.aux = increment_flags(samples.t, tags, inc.t0, inc.t1)
    return inc


def streamed_increments(sc: Scenario, samples: ImuSamples, start: tuple[float, float] | None,
                        angle_quantum: float) -> Increments:
    """The increments, with their sectors, as the module's stream makes them sample by sample
    (:class:`~rotmod.revolution.stream.RevolutionStream`: the same cuts as the batch schedule)."""
    stream = RevolutionStream(1.0 / sc.sample_rate_hz, sc.mount.index_angle, sc.stall_timeout, start=start,
                              angle_quantum=angle_quantum, rotating=sc.mount.rotating, sectors=sc.sectors,
                              sector_angle=mount_sector_angle(sc.mount))
    out: list[Increment] = []
    for ev in simulated(samples, sc.pulses):
        if isinstance(ev, Pulse):
            stream.add_pulse(ev.t, ev.direction)
        else:
            out += stream.add_sample(ev.t0, ev.t1, ev.dtheta, ev.dv, ev.saturated)
    return Increments.from_rows(out + stream.close())


def core_navigation(sc: Scenario, angle_quantum: float = 0.0) -> NavTrack:
    """The scenario through the module's algorithm and the host's navigator, without CAN.

    ``angle_quantum`` (rad) puts stall-cut angles on the grid the module reports them
    on (the CAN path does; see :class:`rotmod.revolution.cuts.CutSchedule`). Row 0 of
    the track stands for the start (the first increment's state repeated).
    """
    return navigate_increments(sc, scenario_increments(sc, angle_quantum))


def navigate_increments(sc: Scenario, inc: Increments) -> NavTrack:
    """:func:`core_navigation` of the increments ``inc`` (:func:`scenario_increments`'s)."""
    nav = LevelledNavigator(sc.nav)
    if "gnss" in sc.nav.updates:
        for fix in gnss_fixes(sc):
            nav.add_fix(fix)
    states = [s for x in inc for s in nav.add(x)] + nav.finish()
    track = NavTrack.from_states([states[0], *states])
    ends = np.array([s.t for s in states]) if sc.sectors > 1 else inc.t1  # sector ends: their own times
    track.t = np.concatenate([inc.t0[:1], ends])
    return track


MODES = ("paper", "unaided", "constrained", "aided")
#: the navigation of each mode: the paper's SINS (no filter); the module's own data (bias
#: estimation, zero-velocity and zero-rate updates at stops); ``constrained``, every update the
#: mount can take without GNSS (stops, NHC, odometry: the GNSS-denied figure, the start heading
#: given); and those with GNSS for the first :data:`GNSS_S` seconds
MODE_UPDATES = {"paper": AIDING_MODES["none"], "unaided": AIDING_MODES["unaided"],
                "constrained": AIDING_MODES["constrained"], "aided": AIDING_MODES["aided"]}
GNSS_S = 30.0  #: s of GNSS in the aided mode (10 s at rest, 20 s of driving)
DISTANCE_STEP_S = 0.05  #: s between the truth's points the distance travelled is measured on
FIGURE_KEYS = ("final_pct", "max_pct", "max_rev_pct", "autonomy_10m_s", "autonomy_50m_s", "autonomy_100m_s",
               "position_nees")


def gnss_window(traj: GroundTrajectory, wid_rule: bool) -> float:
    """Until when (s) the aided mode takes GNSS on ``traj``: :data:`GNSS_S`, or with ``wid_rule`` (a
    road that is not ideal) the WID trials' rule, :data:`~evaluation.wid.reference.GNSS_UNTIL_AFTER_S`
    after the car first exceeds :data:`~evaluation.wid.reference.GNSS_UNTIL_SPEED`, so that the two
    are judged alike."""
    if not wid_rule:
        return GNSS_S
    t = np.arange(0.0, traj.duration, 0.01)
    fast = np.nonzero(np.abs(traj.motion(t)[1]) > GNSS_UNTIL_SPEED)[0]
    return float(t[fast[0]]) + GNSS_UNTIL_AFTER_S if len(fast) else GNSS_S


def score(sc: Scenario, nav: NavTrack, revolution_ends: NDArray | None = None) -> tuple[dict, NDArray]:
    """Figures of one navigation against the scenario's truth, and the horizontal error (m).

    ``max_rev_pct``: the maximum at the ends of the increments ``revolution_ends`` (s) alone, where
    a navigation with sectors has more records between (every record: None given); the same
    instants for both, so a denser output is not judged on more samples of its error.
    ``position_nees``: the mean position NEES (:mod:`evaluation.consistency`) from the GNSS window's
    end (with GNSS) or the levelling's (without) on; None without a covariance (the paper's SINS)."""
    truth = axis_point_truth(sc.traj, sc.mount, nav.t)
    err = navigation_errors(nav, truth)
    # the distance on a grid of its own: the records' times would make it longer the denser they come
    grid = axis_point_truth(sc.traj, sc.mount, np.append(np.arange(nav.t[0], nav.t[-1], DISTANCE_STEP_S),
                                                           nav.t[-1]))
    dist = float(path_length(grid.lat, grid.lon, grid.alt)[-1])
    hz = err["horizontal_m"]
    figures = horizontal_figures(nav.t, hz, dist)
    at_ends = np.ones(len(hz), bool) if revolution_ends is None else np.isin(nav.t, revolution_ends)
    at_ends[0] = True  # the start
    moved = figures["max_pct"] is not None
    nees = position_nees(nav.lat, nav.lon, nav.p_horizontal, truth.lat, truth.lon)
    after = (sc.nav.gnss_until if "gnss" in sc.nav.updates else sc.nav.align_s) + NEES_FROM_S
    return {**figures, "max_rev_pct": float(100 * hz[at_ends].max() / dist) if moved else None,
            "position_nees": mean_nees(nav.t, nees, after),
            "final_attitude_deg": np.rad2deg(err["attitude_rad"][-1]).tolist(),
            "saturated_samples": int(sc.samples.saturated.sum())}, hz


def run_mount(name: str, mode: str = "paper", laps: int = 1, preset_name: str = "mti1", seed: int = 0,
              closure: bool = True, wheel_range: bool = True, scenario: Scenario | None = None,
              aux_preset: str = AUX_PRESET, spec: ImuSpec | None = None,
              aux_spec: ImuSpec | None = None, road: str | Road = "ideal", gnss_until: float | None = None,
              route: str = "field") -> MountResult:
    """One field mount in one mode: simulate (or take ``scenario``), navigate, score against truth;
    ``spec`` (``aux_spec``) an IMU model in place of the (auxiliary) preset's; ``road`` and ``route``
    the drive's; ``gnss_until`` (s) the aided mode's window (None: :func:`gnss_window`'s for its road)."""
    sc = scenario or build("field", name, seed, preset_name, laps, closure=closure, wheel_range=wheel_range,
                           aux_preset=aux_preset, spec=spec, aux_spec=aux_spec, road=road, route=route)
    window = gnss_window(sc.traj, not sc.road.ideal) if gnss_until is None else gnss_until
    nav_cfg = dataclasses.replace(sc.nav, updates=MODE_UPDATES[mode], gnss_until=window)
    sc = dataclasses.replace(sc, nav=nav_cfg)
    inc = scenario_increments(sc)
    nav = navigate_increments(sc, inc)
    figures, hz = score(sc, nav, inc.t1)
    return MountResult(name, nav, hz, figures)


def axle_navigation(left: Scenario, right: Scenario, fixes: Iterable[PositionFix] = (),
                    settings: AxleSettings | None = None, angle_quantum: float = 0.0
                    ) -> tuple[AxleNavigator, list[NavState]]:
    """Both wheels' increments in time order through one axle navigator; it, and the axle centre's
    states (:meth:`AxleNavigator.centre`, from either wheel's increments) in time order;
    ``angle_quantum`` as :func:`core_navigation` has it."""
    axle = AxleNavigator(left.nav, right.nav, settings or AxleSettings())
    for f in fixes:
        axle.add_fix(f)
    incs = {k: scenario_increments(sc, angle_quantum) for k, sc in zip(SIDES, (left, right), strict=True)}
    centre: list[NavState] = []
    for side, x in sorted(((k, x) for k in SIDES for x in incs[k]), key=lambda p: p[1].t1):
        centre += [axle.centre(side, st) for st in axle.add(side, x)]
    for k in SIDES:
        centre += [axle.centre(k, st) for st in axle.finish(k)]
    return axle, sorted(centre, key=lambda st: st.t)


def run_axle_mount(mode: str, seed: int = 0, preset_name: str = "mti1", laps: int = 1,
                   scenarios: tuple[Scenario, Scenario] | None = None,
                   settings: AxleSettings | None = None) -> MountResult:
    """The rear axle in one mode (``scenarios``: :func:`rotmod.sim.scenario.build_axle`'s, or built):
    both wheels fused, the axle centre scored against the vehicle's reference point (the centre)."""
    left, right = scenarios or build_axle(seed, preset_name, laps)
    window = gnss_window(right.traj, not right.road.ideal)
    cfg = {"updates": MODE_UPDATES[mode], "gnss_until": window}
    left, right = (dataclasses.replace(sc, nav=dataclasses.replace(sc.nav, **cfg)) for sc in (left, right))
    fixes = gnss_fixes(right) if "gnss" in MODE_UPDATES[mode] else []  # one receiver on the car
    axle, states = axle_navigation(left, right, fixes, settings)
    nav = NavTrack.from_states(states)
    figures, hz = score(dataclasses.replace(right, mount=fixed_mount()), nav)
    figures["saturated_samples"] += int(left.samples.saturated.sum())
    figures["axle_constraints"] = axle.constraints  #: rigid-axle updates made
    return MountResult(AXLE, nav, hz, figures)


def _median(values: list) -> float | None:
    """Median of figures, ``None`` (never reached) counting as beyond every number."""
    v = np.array([np.inf if x is None else x for x in values], dtype=float)
    m = float(np.median(v))
    return None if not np.isfinite(m) else m


def run_field_test(seeds: int = 1, laps: int = 1, preset: str = "mti1",
                   progress: Callable[[str], None] | None = None, sectors: int = 1,
                   road: str | Road = "ideal", route: str = "field") -> dict:
    """Every mount (and the rear axle) in every mode over ``seeds`` seeds; a JSON-able dict (tracks of
    seed 0 kept apart). ``sectors`` a revolution for the rotating mounts (the axle's two modules and
    the chassis IMU one increment a revolution or step); ``road`` the drive's (:mod:`rotmod.sim.road`);
    ``route`` a :data:`~rotmod.sim.trajectory.ROUTES` name (``wid``: a WID trial's length and shape)."""
    road = road_named(road)
    per_seed: dict[str, dict[str, list[dict]]] = {m: {k: [] for k in MODES} for m in MOUNTS}
    tracks: dict[str, MountResult] = {}
    errors: dict[str, list[NDArray]] = {}
    for seed in range(seeds):
        for name in MOUNTS:
            if progress:
                progress(f"field test: seed {seed + 1}/{seeds}, {name}")
            if name == AXLE:
                sc = build_axle(seed, preset, laps, road=road, route=route)
            else:
                sc = build("field", name, seed, preset, laps, sectors=1 if name == "chassis" else sectors,
                           road=road, route=route)
            for mode in MODES:
                r = run_mount(name, mode, scenario=sc) if name != AXLE else run_axle_mount(mode, scenarios=sc)
                per_seed[name][mode].append({"seed": seed, **r.figures})
                grid = np.arange(0.0, float(r.nav.t[-1]), ERROR_STEP_S)
                errors.setdefault(f"{name} {mode}", []).append(np.interp(grid, r.nav.t, r.horizontal_m))
                if seed == 0:
                    tracks[f"{name} {mode}"] = r
    medians = {m: {k: {f: _median([r[f] for r in per_seed[m][k]]) for f in FIGURE_KEYS} for k in MODES}
               for m in MOUNTS}
    traj = ROUTES[route](laps)
    truth = traj.state(np.arange(0.0, traj.duration, 0.5))
    return {"route": route, "laps": laps, "preset": preset, "seeds": seeds, "sectors": sectors,
            "gnss_s": gnss_window(traj, not road.ideal),
            "road": road.describe(),
            "duration_s": traj.duration,
            "route_length_m": traj.path_length, "medians": medians, "per_seed": per_seed,
            "nees_spread": nees_spread(per_seed), "_tracks": tracks, "_truth": truth,
            "_errors": {k: np.median([e[:min(map(len, v))] for e in v], axis=0) for k, v in errors.items()}}


def _seed_nees(rows: list[dict]) -> list[float]:
    """The seeds' position NEES where they have one."""
    return [r["position_nees"] for r in rows if r.get("position_nees") is not None]


def nees_spread(per_seed: dict[str, dict[str, list[dict]]]) -> dict[str, dict[str, dict]]:
    """Per mount and mode with a position NEES, how the seeds' NEES (2 dof) spread: ``seeds`` with
    one, ``in_bounds`` of them within :data:`NEES_BOUNDS`, ``below`` and ``above`` them, and the
    quartiles (``q25``, ``median``, ``q75``). One drive's mean NEES is a few independent draws of
    its constant errors (heading, radius), so a filter whose median is consistent has single drives
    far outside the bounds: the spread, not one drive, says whether it is."""
    lo, hi = NEES_BOUNDS
    out: dict[str, dict[str, dict]] = {}
    for mount, modes in per_seed.items():
        for mode, rows in modes.items():
            v = np.array(_seed_nees(rows), dtype=float)
            if not len(v):
                continue
            q25, q50, q75 = (float(q) for q in np.percentile(v, (25, 50, 75)))
            below, above = int(np.sum(v < lo)), int(np.sum(v > hi))
            out.setdefault(mount, {})[mode] = {"seeds": len(v), "in_bounds": len(v) - below - above,
                                               "below": below, "above": above,
                                               "q25": q25, "median": q50, "q75": q75}
    return out


ERROR_STEP_S = 0.5  #: s, the grid on which the median error growth is drawn
COLOURS = {"chassis": "tab:red", "vertical": "tab:blue", "longitudinal": "tab:green", "wheel": "tab:purple",
           "wheel-encoderless": "tab:orange", "reoriented": "tab:brown", AXLE: "tab:pink"}
STYLES = {"paper": ":", "unaided": "--", "constrained": "-.", "aided": "-"}


def error_budget(seeds: int = 5, mode: str = "unaided", mount: str = "wheel", preset: str = "mti1",
                 progress: Callable[[str], None] | None = None, route: str = "field"
                 ) -> dict[str, dict[str, float]]:
    """The remaining error broken down by source: each error source of the preset alone, on ``route``.

    Returns, per source (and ``all`` and ``none``), the median over seeds of the final
    and maximum horizontal error as % of distance.
    """
    base = imu_preset(preset)
    perfect = base.perfect()
    sources = {"all": base, "none": perfect}
    for triad in ("gyro", "accel"):
        for field in ("bias_repeatability", "bias_instability", "noise_density", "random_walk",
                      "scale_factor", "misalignment"):
            if getattr(getattr(base, triad), field) > 0.0:
                value = getattr(getattr(base, triad), field)
                one = dataclasses.replace(getattr(perfect, triad), **{field: value})
                sources[f"{triad} {field.replace('_', ' ')}"] = dataclasses.replace(perfect, **{triad: one})
    out: dict[str, dict[str, float]] = {}
    for key, spec in sources.items():
        rows = []
        for seed in range(seeds):
            if progress:
                progress(f"error budget: {key}, seed {seed + 1}/{seeds}")
            rows.append(run_mount(mount, mode, seed=seed, spec=spec, route=route).figures)
        out[key] = {f: _median([r[f] for r in rows]) for f in ("final_pct", "max_pct")}
    return out


def road_budget(road: Road, seeds: int = 5, mode: str = "aided", mount: str = "wheel", preset: str = "mti1",
                progress: Callable[[str], None] | None = None, route: str = "field"
                ) -> dict[str, dict[str, float]]:
    """The error on ``road`` (driven on ``route``) by its terms: each term alone on the ideal road
    (:meth:`Road.only`), and the road whole (``all``) and the ideal road (``none``), every one
    navigated as off the ideal road (:func:`rotmod.sim.scenario.real_road_nav`: the ideal road's own
    settings would make ``none`` a different filter); per source the medians over seeds of the final
    and maximum horizontal error (% of distance) and of the position NEES."""
    from rotmod.sim.scenario import real_road_nav
    from rotmod.vocabulary import ROAD_TERMS

    roads = {"all": road, "none": road_named("ideal"),
             **{t: road.only(t) for t in ROAD_TERMS if not road.only(t).ideal}}
    out: dict[str, dict[str, float]] = {}
    for key, rd in roads.items():
        rows = []
        for seed in range(seeds):
            if progress:
                progress(f"road budget: {key}, seed {seed + 1}/{seeds}")
            sc = build("field", mount, seed, preset, road=rd, route=route)
            if rd.ideal:
                real = dataclasses.replace(sc.nav, odometry_sigma=None, gyro_noise=None,
                                           **real_road_nav(preset))
                sc = dataclasses.replace(sc, nav=real)
            rows.append(run_mount(mount, mode, scenario=sc, gnss_until=gnss_window(sc.traj, True)).figures)
        out[key] = {f: _median([r[f] for r in rows]) for f in ("final_pct", "max_pct", "position_nees")}
    return out


MOUNT_WIDTH = max(len(m) for m in MOUNTS) + 2


def format_table(result: dict) -> str:
    """The paper's field table: every mount and mode, medians over seeds, as text."""
    lines = [f"Field test: {result['laps']} lap(s) of the {result.get('route', 'field')} route, "
             f"{result['route_length_m'] / 1000:.2f} km "
             f"per lap, {result['duration_s']:.0f} s, {result['preset']}; medians over {result['seeds']} "
             f"seed(s); {result.get('road', {}).get('name', 'ideal')} road; aided: GNSS for the first "
             f"{result['gnss_s']:.1f} s",
             "",
             f"{'mount':{MOUNT_WIDTH}s}{'mode':13s}{'final %':>9s}{'max %':>9s}{'t>10m s':>10s}"
             f"{'t>50m s':>10s}{'t>100m s':>10s}{'NEES':>9s}{'in bounds':>11s}"]
    spread = result.get("nees_spread", {})

    def fmt(v: float | None) -> str:
        return f"{v:10.1f}" if v is not None else f"{'never':>10s}"

    for mount, modes in result["medians"].items():
        for mode, f in modes.items():
            n = spread.get(mount, {}).get(mode)
            nees = (f"{n['median']:9.2f}{n['in_bounds']:>6d}/{n['seeds']:<4d}" if n
                    else f"{'-':>9s}{'-':>7s}")
            lines.append(f"{mount:{MOUNT_WIDTH}s}{mode:13s}{f['final_pct']:9.2f}{f['max_pct']:9.2f}"
                         f"{fmt(f['autonomy_10m_s'])}{fmt(f['autonomy_50m_s'])}{fmt(f['autonomy_100m_s'])}"
                         f"{nees}".rstrip())
    if spread:
        lines += ["", f"NEES: the seeds' median position NEES (2 dof); in bounds: the seeds within "
                      f"{NEES_BOUNDS[0]:g} to {NEES_BOUNDS[1]:g}"]
    if "error_budget" in result:
        lines += ["", "Error budget, wheel, unaided: each error source alone "
                      "(median % of distance, final / max)"]
        for key, f in result["error_budget"].items():
            lines.append(f"  {key:32s}{f['final_pct']:9.2f}{f['max_pct']:9.2f}")
    if "road_budget" in result:
        lines += ["", f"Road budget, wheel, aided: each term of the {result['road']['name']} road alone "
                      "(median % of distance, final / max; position NEES)"]
        for key, f in result["road_budget"].items():
            nees = f"{f['position_nees']:9.2f}" if f["position_nees"] is not None else f"{'-':>9s}"
            lines.append(f"  {key:32s}{f['final_pct']:9.2f}{f['max_pct']:9.2f}{nees}")
    return "\n".join(lines)


def write_outputs(result: dict, out_dir: Path) -> list[Path]:
    """Write ``field_test.json``, ``field_map.png``, ``field_error.png`` and, where any mode has a
    position NEES, ``field_nees.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    js = out_dir / "field_test.json"
    write_json(js, {k: v for k, v in result.items() if not k.startswith("_")})
    truth = result["_truth"]
    lat0, lon0 = truth.lat[0], truth.lon[0]

    def ne(lat: NDArray, lon: NDArray) -> NDArray:
        return earth.lla_difference_ned(lat, lon, 0.0, lat0, lon0, 0.0)

    fig, ax = plt.subplots(figsize=(9, 8))
    ref = ne(truth.lat, truth.lon)
    ax.plot(ref[:, 1], ref[:, 0], "k-", lw=2, label="reference (truth)")
    for key, r in result["_tracks"].items():
        p = ne(r.nav.lat, r.nav.lon)
        mount, mode = key.split()
        ax.plot(p[:, 1], p[:, 0], STYLES[mode], color=COLOURS[mount], lw=1, label=key)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    span = np.ptp(ref, axis=0).max()
    ax.set_xlim(ref[:, 1].min() - 0.3 * span, ref[:, 1].max() + 0.3 * span)  # the route, not the km drifts
    ax.set_ylim(ref[:, 0].min() - 0.3 * span, ref[:, 0].max() + 0.3 * span)
    ax.set_aspect("equal", adjustable="box")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("Field test: tracks by mount and mode (seed 0)")
    fig.tight_layout()
    m = out_dir / "field_map.png"
    fig.savefig(m, dpi=100)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(10, 5))
    for key, e in result["_errors"].items():
        mount, mode = key.split()
        ax.semilogy(np.arange(len(e)) * ERROR_STEP_S, np.maximum(e, 1e-3), STYLES[mode], color=COLOURS[mount],
                    lw=1, label=key)
    for thr in (10, 50, 100):
        ax.axhline(thr, color="grey", lw=0.5, ls="--")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("horizontal error (m)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Field test: horizontal error growth, median over {result['seeds']} seed(s)")
    fig.tight_layout()
    e = out_dir / "field_error.png"
    fig.savefig(e, dpi=100)
    plt.close(fig)
    written = [js, m, e]
    if result.get("nees_spread"):
        written.append(_plot_nees(plt, result, out_dir / "field_nees.png"))
    return written


def _plot_nees(plt, result: dict, path: Path) -> Path:
    """Each seed's position NEES per mount and mode with a NEES, over the consistency bounds."""
    keys = [(mount, mode) for mount, modes in result["nees_spread"].items() for mode in modes]
    fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(keys) + 2), 5))
    lo, hi = NEES_BOUNDS
    ax.axhspan(lo, hi, color="tab:green", alpha=0.15, label=f"bounds {lo:g} to {hi:g}")
    ax.axhline(2.0, color="tab:green", lw=0.8)
    for i, (mount, mode) in enumerate(keys):
        v = _seed_nees(result["per_seed"][mount][mode])
        ax.plot(np.full(len(v), i), np.maximum(v, 1e-3), "o", ms=4, alpha=0.6, color=COLOURS[mount])
        ax.plot(i, max(result["nees_spread"][mount][mode]["median"], 1e-3), "k_", ms=16, mew=2)
    ax.set_yscale("log")
    ax.set_xticks(range(len(keys)), [f"{a}\n{b}" for a, b in keys], fontsize=7, rotation=90)
    ax.set_ylabel("mean position NEES after the GNSS (2 dof)")
    ax.set_title(f"Field test: position NEES per seed (bar: median of {result['seeds']})")
    ax.grid(True, which="both", axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def run(seeds: int, laps: int, preset: str, budget: int, out_dir: Path,
        progress: Callable[[str], None] | None = None, sectors: int = 1, road: str | Road = "ideal",
        route: str = "field") -> str:
    """The whole protocol (and the error budget over ``budget`` seeds, when not 0: by IMU error source,
    and on a road that is not ideal by road term too): run it, write its outputs into ``out_dir``;
    returns the table and what was written."""
    road = road_named(road)
    result = run_field_test(seeds=seeds, laps=laps, preset=preset, progress=progress, sectors=sectors,
                            road=road, route=route)
    if budget:
        result["error_budget"] = error_budget(budget, preset=preset, progress=progress, route=route)
        if not road.ideal:
            result["road_budget"] = road_budget(road, budget, preset=preset, progress=progress, route=route)
    return "\n".join([format_table(result), *(f"wrote {p}" for p in write_outputs(result, out_dir))])
