"""The paper's static test over 20 seeds: the finding, the magnitudes and the modes."""

import json

import numpy as np
import pytest

from rotmod.protocols import static_test
from rotmod_cli.main import main


@pytest.fixture(scope="module")
def result():
    return static_test.run_static_test(20)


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
    for config in static_test.CONFIGS:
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


def test_cli_writes_json_table_and_plot(tmp_path, capsys):
    assert main(["static-test", "--seeds", "2", "--duration", "60", "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "paper" in out and "point-sample" in out
    data = json.loads((tmp_path / "static_test.json").read_text())
    for config in ("static", "vertical", "horizontal"):
        for axis in ("x", "y", "z"):
            assert set(data["figures"][config][axis]) == {"e_deg", "dV_mps", "dS_km"}
    assert (tmp_path / "static_test.png").stat().st_size > 10000
