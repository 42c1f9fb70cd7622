"""The paper's static test over 10 seeds (the docs: 20): the finding, the magnitudes and the modes."""

import json

import numpy as np
import pytest

from evaluation import static_test
from rotmod_cli.main import main

pytestmark = pytest.mark.evaluation  # multi-seed protocol regressions


@pytest.fixture(scope="module")
def result():
    return static_test.run_static_test(10)


def _fig(result, mode, config, axis, f):
    return result["modes"][mode][config][axis][f]


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["point", "integral"])
def test_rotation_reduces_the_perpendicular_axes_tenfold(result, mode):
    for rotated in ("vertical", "horizontal"):
        for axis in ("x", "y"):
            for f in static_test.FIGURES:
                assert _fig(result, mode, rotated, axis, f) * 10 <= _fig(result, mode, "static", axis, f), \
                    (mode, rotated, axis, f)


@pytest.mark.slow
def test_rotation_axis_is_not_reduced(result):
    for rotated in ("vertical", "horizontal"):
        for f in static_test.FIGURES:
            static_z = _fig(result, "integral", "static", "z", f)
            assert _fig(result, "integral", rotated, "z", f) > 0.5 * static_z


@pytest.mark.slow
def test_magnitudes_are_the_papers(result):
    """Within a factor of four of the paper's single run, configuration by configuration."""
    for config in static_test.PAPER:
        for f in static_test.FIGURES:
            ours = np.mean([result["figures"][config][a][f] for a in ("x", "y")])
            paper = np.mean([abs(static_test.PAPER[config][a][f]) for a in ("x", "y")])
            assert paper / 4 < ours < paper * 4, (config, f, ours, paper)
        ours_z = result["figures"][config]["z"]["e_deg"]
        assert abs(static_test.PAPER[config]["z"]["e_deg"]) / 4 < ours_z < 4 * 53.0


@pytest.mark.slow
def test_integral_mode_beats_the_point_sample_mode_and_sits_at_its_floor(result):
    for rotated in ("vertical", "horizontal"):
        for axis in ("x", "y"):
            point = _fig(result, "point", rotated, axis, "e_deg")
            integral = _fig(result, "integral", rotated, axis, "e_deg")
            floor = _fig(result, "integral_white", rotated, axis, "e_deg")
            assert integral * 4 < point
            assert integral < 3 * floor  # within a few times the white-noise floor
            assert _fig(result, "point_white", rotated, axis, "e_deg") > 3 * floor


@pytest.mark.slow
def test_closure_removes_the_rotation_axis_error(result):
    for rotated in ("vertical", "horizontal"):
        plain = _fig(result, "integral", rotated, "z", "e_deg")
        assert _fig(result, "closure", rotated, "z", "e_deg") * 20 < plain


@pytest.mark.slow
def test_reorientation_reduces_every_axis_tenfold_the_rotation_axis_included(result):
    """The two-position mechanism with closure: all three axes, every figure, ten times
    below the unrotated IMU (the paper's Z figures are no better than unrotated)."""
    for axis in static_test.AXES:
        for f in static_test.FIGURES:
            ours = _fig(result, "closure", "reoriented", axis, f)
            assert ours * 10 <= _fig(result, "closure", "static", axis, f), (axis, f)


@pytest.mark.slow
def test_reorientation_removes_the_along_axis_accelerometer_bias(result):
    """What closure cannot reach: the accelerometer along the axis. Reoriented, its residual is
    a tenth of the single-axis horizontal turntable's (the bias estimated while it lay across)."""
    def da_z(config):
        return np.median([abs(r["da_mps2"][2]) for r in result["per_seed"]["integral"][config]])

    assert da_z("reoriented") * 10 < da_z("horizontal")


@pytest.mark.slow
def test_reorientation_keeps_the_scale_factor_times_the_modulation_rate_for_closure(result):
    """Without closure the axis gyro's scale-factor error times the modulation rate stays (no
    reorientation turns it: the rate is along the axis whichever sensor lies there)."""
    plain, closed = (_fig(result, m, "reoriented", "z", "e_deg") for m in ("integral", "closure"))
    assert plain > 20 * closed


def test_cli_writes_json_table_and_plot(tmp_path, capsys):
    assert main(["static-test", "--seeds", "2", "--duration", "60", "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "paper" in out and "point-sample" in out
    data = json.loads((tmp_path / "static_test.json").read_text())
    for config in ("static", "vertical", "horizontal", "reoriented"):
        for axis in ("x", "y", "z"):
            assert set(data["figures"][config][axis]) == {"e_deg", "dV_mps", "dS_km"}
    assert (tmp_path / "static_test.png").stat().st_size > 10000
