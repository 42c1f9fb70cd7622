import json

import numpy as np
import pytest

from evaluation import field_test
from rotmod.sim import imu_errors, scenario
from rotmod_cli.main import main

pytestmark = pytest.mark.evaluation  # multi-seed protocol regressions


@pytest.fixture(scope="module")
def perfect():
    return imu_errors.preset("mti1").perfect()


@pytest.mark.parametrize("mode", ["paper", "aided"])
def test_error_free_sensors_navigate_every_mount_to_centimetres(perfect, mode):
    """Zero-error sensors. Aided, the filter can only add what the 0.5 m GNSS noise and the wheel
    radius, 1 % off, teach it wrongly: half a percent of the distance at most."""
    for name in scenario.FIELD_MOUNTS:
        if name == "reoriented":
            continue
        r = field_test.run_mount(name, mode, spec=perfect, closure=False)
        if mode == "paper":
            assert r.figures["final_m"] < 0.5, name
        else:
            assert r.figures["max_pct"] < 0.5, name


def test_error_free_sensors_on_the_reoriented_platform(perfect):
    """Both IMUs error-free. What remains is the module's own estimate of the accelerometer along
    the axis, from 20 s stays of vehicle dynamics: a share of a percent of the distance, not
    centimetres."""
    r = field_test.run_mount("reoriented", "paper", spec=perfect, aux_spec=perfect)
    assert r.figures["final_pct"] < 0.7
    assert field_test.run_mount("reoriented", "aided", spec=perfect, aux_spec=perfect).figures[
        "max_pct"] < 0.5


def test_rotation_and_closure_beat_the_chassis_imu():
    chassis = field_test.run_mount("chassis").figures["final_m"]
    for name in ("vertical", "longitudinal", "wheel"):
        plain = field_test.run_mount(name, closure=False).figures["final_m"]
        closed = field_test.run_mount(name, closure=True).figures["final_m"]
        assert closed * 5 < chassis, name
        if name in ("longitudinal", "wheel"):  # the axis gyro's scale factor dominates without closure
            assert closed * 10 < plain, name
        else:  # a powered vertical platform never reports a stop: its closure learns at the start's rest
            assert closed * 1.5 < plain, name


def test_the_mti1_range_saturates_on_a_wheel_at_50_kmh():
    r = field_test.run_mount("wheel", wheel_range=False)
    assert r.figures["saturated_samples"] > 1000
    ok = field_test.run_mount("wheel")
    assert ok.figures["saturated_samples"] == 0


def test_the_wheel_aided_and_unaided_against_the_issue_targets():
    """Three seeds (the published figures are medians over ten): aided end under 0.5 %, maximum
    under 1 %; unaided (the module's own data: stops only) under 40 %, where the paper's SINS
    is over it."""
    rows = {m: [field_test.run_mount("wheel", m, seed=s).figures for s in range(3)]
            for m in ("paper", "unaided", "aided")}
    med = {m: {k: float(np.median([r[k] for r in v])) for k in ("final_pct", "max_pct")}
           for m, v in rows.items()}
    assert med["aided"]["final_pct"] < 0.5 and med["aided"]["max_pct"] < 1.0
    assert med["unaided"]["max_pct"] < 40.0 and med["unaided"]["final_pct"] < 10.0
    assert med["paper"]["final_pct"] > 10 * med["unaided"]["final_pct"]


def test_field_test_cli_outputs(tmp_path, capsys):
    assert main(["field-test", "--seeds", "1", "--out", str(tmp_path), "--quiet"]) == 0
    data = json.loads((tmp_path / "field_test.json").read_text())
    assert data["road"]["name"] == "ideal" and not any(v for k, v in data["road"].items() if k != "name")
    assert set(data["medians"]) == {"chassis", "vertical", "longitudinal", "wheel", "wheel-encoderless",
                                    "reoriented", "rear-axle"}
    for mount in data["medians"].values():
        assert set(mount) == {"paper", "unaided", "constrained", "aided"}
        for f in mount.values():
            assert set(f) == set(field_test.FIGURE_KEYS)
    chassis = data["medians"]["chassis"]["paper"]
    assert chassis["autonomy_10m_s"] is not None and chassis["autonomy_10m_s"] < chassis["autonomy_50m_s"]
    assert len(data["per_seed"]["wheel"]["aided"]) == 1
    # GNSS-denied, the wheel's own data (stops, NHC, odometry) hold it to a share of a percent
    constrained = data["medians"]["wheel"]["constrained"]
    assert constrained["max_pct"] < 2.0 < data["medians"]["wheel"]["paper"]["max_pct"]
    assert data["per_seed"]["rear-axle"]["constrained"][0]["axle_constraints"] > 2000  # both wheels fused
    spread = data["nees_spread"]
    assert "paper" not in spread["wheel"] and spread["wheel"]["aided"]["seeds"] == 1
    for name in ("field_map.png", "field_error.png", "field_nees.png"):
        assert (tmp_path / name).stat().st_size > 10000
    out = capsys.readouterr().out
    assert "in bounds" in out
    assert "wheel" in out and "aided" in out


def test_the_nees_spread_counts_each_seed_against_the_bounds():
    """Seeds below, within (the bounds themselves included) and above 0.5 to 4, the paper's SINS
    (no covariance, no NEES) left out, and the quartiles numpy's of the seeds that have one."""
    values = [0.1, 0.5, 2.0, 4.0, 7.0, None]
    per_seed = {"wheel": {"paper": [{"position_nees": None}] * 6,
                          "aided": [{"seed": i, "position_nees": v} for i, v in enumerate(values)]}}
    spread = field_test.nees_spread(per_seed)
    assert set(spread) == {"wheel"} and set(spread["wheel"]) == {"aided"}
    s = spread["wheel"]["aided"]
    assert (s["seeds"], s["below"], s["in_bounds"], s["above"]) == (5, 1, 3, 1)
    assert (s["q25"], s["median"], s["q75"]) == (0.5, 2.0, 4.0)
    table = field_test.format_table({"laps": 1, "route_length_m": 2000.0, "duration_s": 300.0, "preset": "x",
                                     "seeds": 6, "gnss_s": 14.0, "nees_spread": spread,
                                     "medians": {"wheel": {m: dict.fromkeys(field_test.FIGURE_KEYS, 1.0)
                                                           for m in ("paper", "aided")}}})
    aided = next(line for line in table.splitlines() if line.split()[:2] == ["wheel", "aided"])
    assert aided.split()[-2:] == ["2.00", "3/5"]
    paper = next(line for line in table.splitlines() if line.split()[:2] == ["wheel", "paper"])
    assert paper.split()[-2:] == ["-", "-"]


def test_the_filter_covariance_is_consistent_with_its_errors():
    """Position NEES (2 degrees of freedom) over two simulated aided drives, after the GNSS."""
    from rotmod import earth
    from rotmod.mount import wheel_mount
    from rotmod.sim.imu_sim import axis_point_truth

    nees = []
    for seed in (0, 1):
        r = field_test.run_mount("wheel", "aided", seed=seed)
        nav = r.nav
        tr = axis_point_truth(scenario.build("field", "wheel", seed).traj, wheel_mount("right"), nav.t)
        d = earth.lla_difference_ned(nav.lat, nav.lon, 0.0, tr.lat, tr.lon, 0.0)[:, :2]
        late = np.nonzero((nav.t > field_test.GNSS_S) & np.isfinite(nav.p_horizontal[:, 0, 0]))[0]
        nees += [d[i] @ np.linalg.solve(nav.p_horizontal[i], d[i]) for i in late]
    nees = np.array(nees)
    assert 0.2 < nees.mean() < 6.0  # 2 for a consistent filter; a factor three either way
    assert np.mean(nees > 9.21) < 0.15  # beyond the 99 % bound: 1 % expected, some correlated excess


def test_the_encoder_less_wheel_navigates_as_well_as_with_an_index_sensor():
    """No index sensor: the module's angle is its own integrated axis gyro, so the mount frame
    drifts about the axle by the gyro's bias and scale factor (tens of degrees over the drive);
    odometry and the non-holonomic constraint in a vehicle frame built from the axle and gravity
    keep the navigation to the aided wheel's targets."""
    rows = [field_test.run_mount("wheel-encoderless", "aided", seed=s).figures for s in range(3)]
    assert np.median([r["final_pct"] for r in rows]) < 0.5
    assert np.median([r["max_pct"] for r in rows]) < 1.0
    assert max(abs(r["final_attitude_deg"][1]) for r in rows) > 5.0  # the mount frame's drift about the axle


def test_the_heading_found_from_the_gnss_course():
    """A heading given 150 deg wrong: the filter alone cannot recover (tens of % of distance); found
    from the GNSS course after 5 m, the aided wheel keeps to its targets."""
    import dataclasses

    sc = scenario.build("field", "wheel", 0)
    rows = {}
    for found in (False, True):
        cfg = dataclasses.replace(sc.nav, updates=field_test.MODE_UPDATES["aided"],
                                  gnss_until=field_test.GNSS_S, heading=sc.nav.heading + np.deg2rad(150.0),
                                  heading_sigma=np.deg2rad(10.0), heading_from_gnss=found)
        run = dataclasses.replace(sc, nav=cfg)
        rows[found] = field_test.score(run, field_test.core_navigation(run))[0]
    assert rows[False]["max_pct"] > 10.0
    assert rows[True]["final_pct"] < 0.5 and rows[True]["max_pct"] < 1.0


def test_the_radius_scale_learnt_in_the_gnss_window_is_unbiased(perfect):
    """Error-free sensors, the wheel's radius 1 % off, GNSS for 30 s: at the window's end the radius
    scale lies within 2.5 sigma of the truth on every seed: the odometry compares mean speeds over
    the same chain (the present speed taken off as the last increment's mean would be ``a T / 2``
    off accelerating at ``a``, and the scale several sigma off)."""
    import dataclasses

    from rotmod.nav.ekf import RADIUS
    from rotmod.nav.navigator import LevelledNavigator
    from rotmod.revolution.cuts import make_cuts
    from rotmod.revolution.demodulation import revolution_increments
    from rotmod.revolution.reoriented import increment_flags

    truth = scenario.WHEEL_RADIUS_TRUE / scenario.WHEEL_RADIUS - 1.0
    off = []
    for seed in range(4):
        sc = scenario.build("field", "wheel", seed, closure=False, spec=perfect)
        cfg = dataclasses.replace(sc.nav, updates=field_test.MODE_UPDATES["aided"],
                                  gnss_until=field_test.GNSS_S)
        cuts = make_cuts(sc.samples, sc.pulses, sc.mount.index_angle, sc.stall_timeout,
                         start=(float(sc.samples.t[0]), sc.start_angle), rotating=True)
        inc = revolution_increments(sc.samples, cuts)
        inc.position, inc.reoriented, inc.aux = increment_flags(sc.samples.t, None, inc.t0, inc.t1)
        nav = LevelledNavigator(cfg)
        for fix in scenario.gnss_fixes(sc):
            nav.add_fix(fix)
        for x in inc:
            nav.add(x)
            if x.t1 >= field_test.GNSS_S:
                break
        off.append((nav.nav.radius_scale - truth) / np.sqrt(nav.nav.filter.P[RADIUS, RADIUS]))
    assert max(abs(x) for x in off) < 2.5, off


@pytest.mark.parametrize("mode", ["unaided", "aided"])
def test_an_axle_gyro_bias_is_taken_back_once(perfect, mode):
    """Error-free sensors but for a 0.3 deg/s axle-gyro bias through the initial 10 s stop: the
    filter levels at the stop (it sees the tilt in gravity) and closure, at the first pulse, then
    knows the bias; were closure's retro-correction to take the stop's tilt back as well, the
    attitude would be degrees off at the first pulse. Pulling away it stays within 1.5 deg."""
    import dataclasses

    from evaluation.metrics import navigation_errors
    from rotmod.sim.imu_sim import axis_point_truth
    from rotmod.types import ImuSamples

    sc = scenario.build("field", "wheel", 0, spec=perfect)
    s = sc.samples
    dtheta = s.dtheta.copy()
    dtheta[:, 2] += np.deg2rad(0.3) * s.dt  # the sensor's z is the axle
    sc = dataclasses.replace(sc, samples=ImuSamples(s.t, dtheta, s.dv, s.saturated))
    nav = field_test.run_mount("wheel", mode, seed=0, scenario=sc).nav
    truth = axis_point_truth(sc.traj, sc.mount, nav.t)
    pulling_away = (nav.t > 10.0) & (nav.t < 30.0)
    error = np.degrees(np.linalg.norm(navigation_errors(nav, truth)["attitude_rad"][pulling_away], axis=1))
    assert error.max() < 1.5, error.max()


def test_a_weave_faster_than_the_revolutions_is_aliased(perfect):
    """Error-free sensors on the weave (0.5 Hz, 0.5 g): at 4 rev/s a weave spans eight increments and
    the SINS follows it to the centimetre; at the paper's 0.5 rev/s it spans one, whose trapezoid
    sees the lateral velocity only at the revolution's ends, and the solution drifts off by metres
    a revolution: the limitation the source paper names (an output at the revolution rate)."""
    figures = {}
    for hz in (0.5, 1.0, 4.0):
        sc = scenario.build("field", "vertical", spec=perfect, closure=False, route="weave", rotation_hz=hz)
        assert sc.rotation_hz == hz and np.isclose(np.median(np.diff(sc.pulses.t)), 1.0 / hz, rtol=1e-2)
        figures[hz] = field_test.run_mount("vertical", "paper", scenario=sc).figures
    assert figures[4.0]["max_m"] < 0.1
    assert figures[1.0]["max_m"] > 10 * figures[4.0]["max_m"]
    assert figures[0.5]["max_m"] > 5 * figures[1.0]["max_m"] and figures[0.5]["max_pct"] > 3.0


def test_the_field_test_on_the_wid_like_route(tmp_path, capsys):
    """``--route wid``: every mount, the rear axle's two wheels too, drives the WID-like route (its
    190 m, not the loop's 2 km), and the outputs name it; it is one drive, so laps are refused."""
    assert main(["field-test", "--seeds", "1", "--route", "wid", "--road", "rough", "--preset", "xsens-dot",
                 "--out", str(tmp_path), "--quiet"]) == 0
    data = json.loads((tmp_path / "field_test.json").read_text())
    assert data["route"] == "wid" and 180.0 < data["route_length_m"] < 200.0
    for mount in ("wheel", "wheel-encoderless", "rear-axle", "chassis"):
        assert 170.0 < data["per_seed"][mount]["aided"][0]["distance_m"] < 200.0, mount
    assert "of the wid route" in capsys.readouterr().out
    assert main(["field-test", "--seeds", "1", "--route", "wid", "--laps", "2", "--out", str(tmp_path),
                 "--quiet"]) == 2
    assert "one drive" in capsys.readouterr().err
