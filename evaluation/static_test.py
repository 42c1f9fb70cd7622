"""The source paper's static turntable test, reproduced in simulation.

``docs/design.md``: "The source paper's system" and "Evaluation".

Holds the paper's table (:data:`PAPER`), the test's settings
(:class:`StaticTestSettings`), one simulated run (:func:`simulate_run`), the
residual sensor errors of a run under each processing mode
(:func:`run_residuals`), the whole experiment over many seeds
(:func:`run_static_test`) and its outputs (:func:`format_tables`,
:func:`write_outputs`).

Protocol: an IMU at rest for 300 s, not rotating, rotating at 0.5 Hz about a
vertical axis, or about a horizontal (longitudinal) axis, or ``reoriented``: about
the horizontal axis with the main IMU turned 90 deg every ``reorientation_s`` by the
two-position mechanism (:mod:`rotmod.reorientation`; the servo's timing errors
from :class:`rotmod.sim.servo.Servo`), the auxiliary IMU (LSM9DS1) standing in over
each turn and every sensor's bias estimated while it lies across the axis
(:mod:`rotmod.revolution.reoriented`). The paper has no such run. The rotation comes from
a laboratory turntable: 0.01 % once-per-revolution rate ripple and 0.01 % rate
jitter, the index pulse with 20 us timing jitter. The residual gyro and accelerometer errors in the
mount frame (z = rotation axis; for the unrotated IMU the sensor axes) are the
means over the record of measured minus true increments, the true ones processed
identically from error-free samples. The figures are the asymptotic estimates at
300 s (:func:`rotmod.evaluation.asymptotic`). Modes:

- ``integral``: exact composition over each revolution (this project's method);
- ``point``: the paper's point sample at the index instant, bias-corrected;
- ``closure``: ``integral`` with the axis gyro calibrated by revolution closure as
  the host's navigator does it (:class:`rotmod.nav.navigator.RevolutionNavigator`
  over the record, the turntable known to stand still; its retro-correction means
  the attitude it ends with is that of the final estimate applied throughout, so
  the residual is taken with that estimate);
- ``integral_white``, ``point_white``: the same with white noise as the only error
  (the physical floor of each mode).

Medians are over seeds of the magnitude of each signed figure (a median of signed
figures of zero-mean random biases would be near zero). The result's ``figures``
are those of the paper's own method (``point``), which reproduces its table: its
perpendicular figures sit at that method's white-noise floor, and ``integral``
brings them down to a floor about ten times lower.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from evaluation.metrics import asymptotic
from host_stack.outputs import write_json
from rotmod.mount import Mount
from rotmod.nav.ekf import sensor_to_mount
from rotmod.nav.navigator import RevolutionNavigator
from rotmod.nav.policy import MountPolicy
from rotmod.reorientation import Reorientation
from rotmod.revolution.comparison import point_sample_increments
from rotmod.revolution.cuts import Cuts, make_cuts
from rotmod.revolution.demodulation import revolution_increments
from rotmod.revolution.reoriented import SampleTags, increment_flags, rotor_samples
from rotmod.sim.imu_errors import ImuErrorState, ImuSpec, corrupt, preset
from rotmod.sim.imu_sim import sample_times, simulate_imu
from rotmod.sim.rotation import index_pulses
from rotmod.sim.scenario import aux_imu_errors, run_servo, turntable
from rotmod.sim.trajectory import static
from rotmod.types import TWO_PI, ImuSamples, Increments, NavState

CONFIGS = ("static", "vertical", "horizontal", "reoriented")
AXES = ("x", "y", "z")
FIGURES = ("e_deg", "dV_mps", "dS_km")
MODES = ("integral", "point", "closure", "integral_white", "point_white")
SECTOR_CONFIGS = ("vertical", "horizontal")  #: the turntable's runs that ``sectors`` applies to

# docs/design.md, The source paper's system: the paper's figures at 300 s, signed, per configuration and axis
PAPER: dict[str, dict[str, dict[str, float]]] = {
    "static": {"x": {"e_deg": 16.35, "dV_mps": 415.37, "dS_km": 41.46},
               "y": {"e_deg": -53.11, "dV_mps": -332.5, "dS_km": -33.29},
               "z": {"e_deg": 5.62, "dV_mps": 137.26, "dS_km": 6.67}},
    "vertical": {"x": {"e_deg": -0.95, "dV_mps": -33.66, "dS_km": -3.75},
                 "y": {"e_deg": 0.9, "dV_mps": 15.62, "dS_km": 4.2},
                 "z": {"e_deg": 14.07, "dV_mps": 95.76, "dS_km": 8.79}},
    "horizontal": {"x": {"e_deg": 1.08, "dV_mps": 30.83, "dS_km": 3.3},
                   "y": {"e_deg": 0.86, "dV_mps": 32.96, "dS_km": 6.08},
                   "z": {"e_deg": 9.2, "dV_mps": 117.3, "dS_km": 23.16}},
}


@dataclass(frozen=True)
class StaticTestSettings:
    """The static test's parameters (docs/design.md, The source paper's system)."""

    duration_s: float = 300.0
    rotation_hz: float = 0.5
    imu_rate_hz: float = 100.0
    preset: str = "mti1"
    ripple: float = 1e-4
    rate_jitter: float = 1e-4
    pulse_jitter_s: float = 20e-6
    heading_deg: float = 30.0
    reorientation_s: float = 20.0  #: ``reoriented``: dwell in each position, s
    startup_s: float = 6.0  #: ``reoriented``: dwell of the first pass (three revolutions at 0.5 Hz), s
    turn_s: float = 0.5  #: ``reoriented``: the servo's transit, s
    sequence: str = "four"  #: ``reoriented``: the position sequence (:data:`rotmod.reorientation.SEQUENCES`)
    aux_preset: str = "lsm9ds1-2000dps"  #: ``reoriented``: the auxiliary IMU standing in over the turns
    use_aux: bool = True  #: ``reoriented``: False maps the main IMU through the commanded servo angle
    sectors: int = 1  #: the figures at the worst sector end within the last revolution (1: at its end)

    @property
    def schedule(self) -> Reorientation:
        """The ``reoriented`` configuration's schedule."""
        return Reorientation(self.reorientation_s, self.turn_s, self.sequence, use_aux=self.use_aux,
                             startup_s=self.startup_s)


@dataclass
class Run:
    """One simulated run: exact samples, the cut schedule, the mount and the start state."""

    config: str
    seed: int
    exact: ImuSamples
    cuts: Cuts
    mount_kind: str
    c_bm: Rotation
    start: NavState  #: the true navigation state at the start
    truth: Increments  #: the exact samples through the same cuts
    #: ``reoriented``: the main IMU's exact samples as it is turned (``exact`` is then the rotating
    #: frame's, which the auxiliary IMU reads), its schedule and the index pulses
    main_exact: ImuSamples | None = None
    schedule: Reorientation | None = None
    pulse_t: NDArray | None = None


def simulate_run(config: str, seed: int, st: StaticTestSettings) -> Run:
    """Simulate the exact IMU samples and index pulses of one configuration and seed."""
    traj = static(st.duration_s + 1.0, heading=np.deg2rad(st.heading_deg))
    t = sample_times(st.duration_s, st.imu_rate_hz)
    rig = {"static": "none", "vertical": "vertical", "horizontal": "horizontal",
           "reoriented": "horizontal"}[config]
    mount, prof = turntable(rig, st.duration_s + 1.0, seed, st.rotation_hz, st.ripple, st.rate_jitter)
    exact = simulate_imu(traj, mount, prof, t)
    main_exact, schedule = None, None
    if config == "reoriented":
        schedule = st.schedule
        main_exact = simulate_imu(traj, mount, prof, t, run_servo(schedule, seed).sensor_turn)
    if mount.rotating:
        pulses = index_pulses(prof, st.duration_s, jitter_s=st.pulse_jitter_s, seed=seed + 2000)
        cuts = make_cuts(exact, pulses)
    else:
        ct = np.arange(0.0, st.duration_s + 1e-9, 1.0)
        cuts = Cuts(ct, np.zeros_like(ct), np.zeros(len(ct), dtype=bool), rotating=False)
    s0 = traj.state([0.0])
    start = NavState(0.0, float(s0.lat[0]), float(s0.lon[0]), float(s0.alt[0]), np.zeros(3), s0.c_nb[0])
    return Run(config, seed, exact, cuts, mount.kind, mount.c_bm, start, revolution_increments(exact, cuts),
               main_exact, schedule, pulses.t if mount.rotating else None)


def _closure_estimate(run: Run, inc: Increments) -> NDArray:
    """The host's closure estimates ``(scale, bias)`` at the end of the record, one row a position."""
    policy = MountPolicy.for_mount(Mount(kind=run.mount_kind), stationary=True)
    nav = RevolutionNavigator(run.start, run.c_bm, policy)
    for x in inc:
        nav.feed(x)
    return np.array(nav.closure_estimates())


def _closure_axis(run: Run, inc: Increments, est: NDArray) -> NDArray:
    """The axis components as the host's closure corrects them, with its final estimate ``est``."""
    scale, bias = est[inc.position, 0], est[inc.position, 1]
    return (inc.dtheta_m[:, 2] - bias * inc.duration) / (1.0 + scale)


def _within_last_revolution(run: Run, meas: ImuSamples, inc: Increments, dth_m: NDArray, sectors: int,
                            est: NDArray | None) -> tuple[NDArray, NDArray]:
    """The residual rates (rad/s, m/s^2; rows) at the end of each sector of the record's last
    revolution but its last, as the host navigating at the sector rate has them: the revolutions
    before it, then its sectors (boundaries from the motor's period, :mod:`rotmod.revolution.sectors`)
    with the sensor-frame biases across the axis that the earlier revolutions' sums show taken off
    each (:func:`rotmod.nav.ekf.sensor_to_mount`), and closure's estimate ``est`` on the axis."""
    truth = run.truth
    a, span_before = len(inc) - 1, float(inc.t0[-1] - inc.t0[0])
    err_th = (dth_m[:a] - truth.dtheta_m[:a]).sum(axis=0)
    err_dv = (inc.dv_m[:a] - truth.dv_m[:a]).sum(axis=0)
    period, t_a = float(inc.duration[-2]), float(inc.t0[-1])
    k = np.arange(sectors)
    t = t_a + k * period / sectors
    t = t[t < inc.t1[-1] - 2.0 * float(np.max(meas.dt))]
    angle = (inc.angle1[-1] - inc.turn[-1]) + np.sign(inc.turn[-1]) * k[:len(t)] * TWO_PI / sectors
    cuts = Cuts(t, angle, np.arange(len(t)) == 0)
    mine, true = revolution_increments(meas, cuts), revolution_increments(run.exact, cuts)
    full = slice(0, a)
    gyro_b = np.append(inc.sum_dtheta_s[full, :2].sum(axis=0) / inc.duration[full].sum(), 0.0)
    accel_b = np.append(inc.sum_dv_s[full, :2].sum(axis=0) / inc.duration[full].sum(), 0.0)
    maps = np.array([sensor_to_mount(a0, tau) for a0, tau in zip(mine.angle1 - mine.turn, mine.turn)])
    th = mine.dtheta_m - (maps @ gyro_b) * mine.duration[:, None]
    if est is not None:
        th[:, 2] = _closure_axis(run, mine, est)
    dv = mine.dv_m - (maps @ accel_b) * mine.duration[:, None]
    span = span_before + np.cumsum(mine.duration)
    dw = (err_th + np.cumsum(th - true.dtheta_m, axis=0)) / span[:, None]
    da = (err_dv + np.cumsum(dv - true.dv_m, axis=0)) / span[:, None]
    return dw, da


def measured(run: Run, spec: ImuSpec, aux_spec: ImuSpec | None = None
             ) -> tuple[ImuSamples, SampleTags | None]:
    """The run's samples as the IMU ``spec`` measures them; for ``reoriented`` the main IMU's
    (and the auxiliary's, ``aux_spec``) through :func:`rotor_samples` into the rotating frame,
    with their tags."""
    exact = run.exact if run.main_exact is None else run.main_exact
    dth, dv, sat = corrupt(ImuErrorState.draw(spec, run.seed), exact.dt, exact.dtheta, exact.dv)
    meas = ImuSamples(exact.t, dth, dv, sat)
    if run.schedule is None:
        return meas, None
    assert aux_spec is not None and run.pulse_t is not None
    a = corrupt(aux_imu_errors(aux_spec, run.seed), run.exact.dt, run.exact.dtheta, run.exact.dv)
    return rotor_samples(meas, ImuSamples(exact.t, *a), run.pulse_t, run.schedule)


def run_residuals(run: Run, spec: ImuSpec, mode: str, aux_spec: ImuSpec | None = None, sectors: int = 1
                  ) -> tuple[NDArray, NDArray]:
    """Residual gyro (rad/s) and accelerometer (m/s^2) errors, mount frame, of one mode; with
    ``sectors`` above 1 the revolution-integral modes' worst (per axis) over the ends of the last
    revolution's sectors and of the record (:func:`_within_last_revolution`)."""
    meas, tags = measured(run, spec, aux_spec)
    truth = run.truth
    if mode.startswith("point") and run.config != "static":
        inc = point_sample_increments(meas, run.cuts)
    else:
        inc = revolution_increments(meas, run.cuts)
    inc.position, inc.reoriented, inc.aux = increment_flags(meas.t, tags, inc.t0, inc.t1)
    dth_m = inc.dtheta_m.copy()
    est = None
    if mode == "closure" and run.config != "static":
        est = _closure_estimate(run, inc)
        dth_m[:, 2] = _closure_axis(run, inc, est)
    span = float(inc.t1[-1] - inc.t0[0])
    dw = (dth_m.sum(axis=0) - truth.dtheta_m.sum(axis=0)) / span
    da = (inc.dv_m.sum(axis=0) - truth.dv_m.sum(axis=0)) / span
    if sectors > 1 and run.config in SECTOR_CONFIGS and not mode.startswith("point"):
        w, a = _within_last_revolution(run, meas, inc, dth_m, sectors, est)
        w, a = np.vstack([w, dw]), np.vstack([a, da])
        cols = np.arange(3)
        dw, da = w[np.abs(w).argmax(axis=0), cols], a[np.abs(a).argmax(axis=0), cols]
    return dw, da


def run_static_test(seeds: int, st: StaticTestSettings = StaticTestSettings(),
                    progress: Callable[[str], None] | None = None) -> dict:
    """The whole experiment over ``seeds`` seeds; returns the result dictionary (JSON-able)."""
    spec, aux = preset(st.preset), preset(st.aux_preset)
    white, aux_white = spec.white_noise_only(), aux.white_noise_only()
    per_seed: dict[str, dict[str, list[dict]]] = {m: {c: [] for c in CONFIGS} for m in MODES}
    total = seeds * len(CONFIGS)
    done = 0
    for config in CONFIGS:
        for seed in range(seeds):
            run = simulate_run(config, seed, st)
            for mode in MODES:
                w = mode.endswith("white")
                dw, da = run_residuals(run, white if w else spec, mode, aux_white if w else aux, st.sectors)
                fig = asymptotic(dw, da, st.duration_s)
                per_seed[mode][config].append({
                    "seed": seed, "dw_dps": np.rad2deg(dw).tolist(), "da_mps2": da.tolist(),
                    **{k: v.tolist() for k, v in fig.items()}})
            done += 1
            if progress:
                progress(f"static test: {config:10s} seed {seed + 1}/{seeds}  ({done}/{total})")
    modes = {m: _medians(per_seed[m]) for m in MODES}
    return {"settings": asdict(st), "seeds": seeds, "paper": PAPER, "figures": modes["point"],
            "modes": modes, "per_seed": per_seed}


def _medians(runs: dict[str, list[dict]]) -> dict[str, dict[str, dict[str, float]]]:
    out: dict[str, dict[str, dict[str, float]]] = {}
    for config, rows in runs.items():
        out[config] = {}
        for i, axis in enumerate(AXES):
            out[config][axis] = {f: float(np.median([abs(r[f][i]) for r in rows])) for f in FIGURES}
    return out


def format_tables(result: dict) -> str:
    """The paper's table with ours beside it (paper's method and ours), then all modes, as text."""
    st = result["settings"]
    lines = [f"Static test, {st['preset']}, {st['duration_s']:.0f} s, rotation {st['rotation_hz']} Hz; "
             f"ours: median |figure| over {result['seeds']} seeds; paper: its single run",
             f"reoriented: the horizontal axis, the main IMU turned 90 deg every {st['reorientation_s']:g} s "
             f"({st['sequence']}-position sequence, {st['turn_s']:g} s turns, {st['aux_preset']} "
             "standing in); "
             "the paper has no such run"]
    units = {"e_deg": "attitude e, deg", "dV_mps": "velocity dV, m/s", "dS_km": "position dS, km"}
    for mode, title in (("point", "the paper's point-sample method"),
                        ("integral", "revolution integrals (exact composition)"),
                        ("closure", "revolution integrals, axis gyro calibrated by closure (the host's)")):
        lines += ["", f"-- {title} ({mode}) --",
                  f"{'figure at 300 s':18s}{'axis':>5s}" + "".join(f"{c:>22s}" for c in CONFIGS),
                  f"{'':18s}{'':>5s}" + "".join(f"{'paper':>11s}{'ours':>11s}" for _ in CONFIGS)]
        for f in FIGURES:
            for axis in AXES:
                row = f"{units[f] if axis == 'x' else '':18s}{axis.upper():>5s}"
                for c in CONFIGS:
                    paper = f"{PAPER[c][axis][f]:11.2f}" if c in PAPER else f"{'-':>11s}"
                    row += f"{paper}{result['modes'][mode][c][axis][f]:11.2f}"
                lines.append(row)
    lines += ["", "All modes, attitude figure e at 300 s (deg), median |e|:",
              f"{'config':12s}{'axis':>5s}" + "".join(f"{m:>16s}" for m in MODES)]
    for c in CONFIGS:
        for axis in AXES:
            lines.append(f"{c:12s}{axis.upper():>5s}"
                         + "".join(f"{result['modes'][m][c][axis]['e_deg']:16.3f}" for m in MODES))
    return "\n".join(lines)


def write_outputs(result: dict, out_dir: Path) -> list[Path]:
    """Write ``static_test.json`` and ``static_test.png`` (error growth) into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    js = out_dir / "static_test.json"
    write_json(js, result)  # atomic: a crash never leaves a half-written file
    png = out_dir / "static_test.png"
    plot_growth(result, png)
    return [js, png]


def plot_growth(result: dict, path: Path) -> None:
    """Error growth of the asymptotic estimates, median over seeds, with the paper's points.

    Top row: the paper's point-sample method; bottom row: revolution integrals.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    T = result["settings"]["duration_s"]
    t = np.linspace(1.0, T, 300)
    fig, axs = plt.subplots(2, 3, figsize=(16, 9), sharex=True)
    colours = {"static": "tab:red", "vertical": "tab:blue", "horizontal": "tab:green",
               "reoriented": "tab:purple"}
    styles = {"x": "-", "y": "--", "z": ":"}
    titles = {"e_deg": "attitude e (deg)", "dV_mps": "velocity dV (m/s)", "dS_km": "position dS (km)"}
    for row, mode in enumerate(("point", "integral")):
        for config in CONFIGS:
            rows = result["per_seed"][mode][config]
            dw = np.deg2rad(np.array([r["dw_dps"] for r in rows]))
            da = np.array([r["da_mps2"] for r in rows])
            for i, axis in enumerate(AXES):
                for ax, f in zip(axs[row], FIGURES):
                    curves = np.abs(np.stack([asymptotic(dw[k], da[k], t)[f][:, i]
                                              for k in range(len(rows))]))
                    ax.plot(t, np.median(curves, axis=0), styles[axis], color=colours[config],
                            label=f"{config} {axis.upper()}")
                    if config in PAPER:
                        ax.plot([T], [abs(PAPER[config][axis][f])], "o", color=colours[config], mfc="none")
        for ax, f in zip(axs[row], FIGURES):
            ax.set_yscale("log")
            ax.set_title(f"{titles[f]}, {mode} mode")
            ax.grid(True, which="both", alpha=0.3)
    for ax in axs[1]:
        ax.set_xlabel("time (s)")
    axs[0][0].legend(fontsize=7, ncol=3)
    fig.suptitle("Static test: median |asymptotic error| over seeds (lines); the paper at 300 s (circles)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run(seeds: int, st: StaticTestSettings, out_dir: Path, progress: Callable[[str], None] | None = None
        ) -> str:
    """The whole test: run it, write its outputs into ``out_dir``; returns the tables and what was written."""
    result = run_static_test(seeds, st, progress)
    return "\n".join([format_tables(result), *(f"wrote {p}" for p in write_outputs(result, out_dir))])
