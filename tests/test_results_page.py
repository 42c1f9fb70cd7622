"""docs/results.md from the measurement outputs: a section whose inputs are missing keeps the
previous page's figures, marked, and says "Not measured" where there were none."""

import json

from evaluation import results

BENCH = "decode throughput: ratio columnar / baseline 8.0"


def _write_bench(out, text: str) -> None:
    (out / "bench").mkdir(parents=True, exist_ok=True)
    (out / "bench" / "bench.txt").write_text(text + "\n")


def test_a_section_without_its_inputs_keeps_the_previous_figures_marked(tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    _write_bench(first, BENCH)
    page = results.render(first)
    assert BENCH in page and results.KEPT not in page
    static = "## Static test (`make static-test`)"
    assert page.split(static)[1].split("## ")[0].strip().startswith(results.NOT_MEASURED)

    second.mkdir()
    again = results.render(second, page)
    bench = again.split("## Benchmarks")[1]
    assert BENCH in bench and results.KEPT in bench  # kept, and said so
    assert again.count(results.KEPT) == 1  # the sections never measured still say so, unmarked
    assert again.split(static)[1].split("## ")[0].strip().startswith(results.NOT_MEASURED)
    assert results.render(second, again) == again  # kept twice: marked once

    _write_bench(second, "decode throughput: ratio columnar / baseline 9.1")
    fresh = results.render(second, again)
    assert "9.1" in fresh and BENCH not in fresh and results.KEPT not in fresh


def test_the_readme_headline_is_kept_when_no_output_holds_it(tmp_path):
    readme = tmp_path / "README.md"
    block = "| simulated wheel, aided (10 seeds) | 0.04 | 0.10 |"
    readme.write_text(f"intro\n<!-- results:begin -->\n{block}\n<!-- results:end -->\nrest\n")
    results.update_readme(readme, tmp_path / "empty")
    assert block in readme.read_text()

    out = tmp_path / "out" / "field-test"
    out.mkdir(parents=True)
    wheel = {m: {"final_pct": 0.5, "max_pct": 0.7} for m in ("paper", "constrained", "aided")}
    res = {"seeds": 3, "gnss_s": 30.0, "medians": {"wheel": wheel}}
    out.joinpath("field_test.json").write_text(json.dumps(res))
    results.update_readme(readme, tmp_path / "out")
    text = readme.read_text()
    assert block not in text and "| simulated wheel, the paper's SINS (3 seeds) | 0.50 | 0.70 |" in text
    assert text.startswith("intro\n") and text.endswith("rest\n")


def test_the_road_section_sets_the_rough_road_beside_the_wid_rear_wheels(tmp_path):
    assert results.road_section(tmp_path)[2].startswith(results.NOT_MEASURED)
    fig = {"final_pct": 0.4, "max_pct": 0.75, "position_nees": 2.0}
    seeds = [{"rms_m": 3.0, "distance_m": 2000.0}]
    medians = {m: {"aided": fig, "constrained": fig} for m in results.ROAD_MOUNTS}
    rough = {"preset": "xsens-dot", "seeds": 1, "gnss_s": 14.4, "road": {"name": "rough"},
             "medians": medians, "per_seed": {m: {"aided": seeds, "constrained": seeds} for m in medians}}
    (tmp_path / "field-test-rough").mkdir()
    (tmp_path / "field-test-rough" / "field_test.json").write_text(json.dumps(rough))
    trial = tmp_path / "wid" / "trial01"
    for wheel, top in (("IMU2", 2.0), ("IMU4", 1.0)):
        (trial / wheel).mkdir(parents=True)
        (trial / wheel / "report.json").write_text(json.dumps(
            {"trial": "trial01", "wheel": wheel, "aiding": "aided", "distance_m": 150.0, "final_pct": 1.0,
             "max_pct": top, "rms_m": 1.0, "position_nees": 6.5}))
    (trial / "wheels.json").write_text(json.dumps({"rear": ["IMU2", "IMU4"]}))
    text = "\n".join(results.road_section(tmp_path))
    assert "| WID trial01 IMU2 | aided | 150 | 1.00 | 2.00 | 1.00 | 6.50 |" in text
    assert "| simulated wheel | aided | 2000 | 0.40 | 0.75 | 3.00 | 2.00 |" in text
    assert "median maximum is 1.50 %" in text and "0.75 % for the wheel (0.50 times the real)" in text
    assert "WID-like" not in text.split("| drive |")[1]  # no such run: no rows, no comparison

    short = {**rough, "medians": {m: {k: {**fig, "max_pct": 1.8} for k in fig_modes}
                                  for m, fig_modes in ((m, ("aided", "constrained")) for m in medians)},
             "per_seed": {m: {k: [{"rms_m": 1.5, "distance_m": 190.0}] for k in ("aided", "constrained")}
                          for m in medians}}
    (tmp_path / results.ROUGH_WID_ROUTE).mkdir()
    (tmp_path / results.ROUGH_WID_ROUTE / "field_test.json").write_text(json.dumps(short))
    text = "\n".join(results.road_section(tmp_path))
    assert "| simulated wheel, WID-like drive | aided | 190 | 0.40 | 1.80 | 1.50 | 2.00 |" in text
    assert "0.75 % for the wheel (0.50 times the real)" in text  # the loop's still beside it
    assert "like for like, 1.80 % for the wheel (1.20 times the real)" in text
    assert "spread as" not in text  # a run without the seeds' spread: nothing said of it
    spread = {"seeds": 10, "below": 2, "in_bounds": 7, "above": 1, "q25": 1.2, "median": 1.55, "q75": 2.45}
    short["nees_spread"] = {m: {"aided": spread} for m in medians}
    (tmp_path / results.ROUGH_WID_ROUTE / "field_test.json").write_text(json.dumps(short))
    text = "\n".join(results.road_section(tmp_path))
    assert "the wheel 2 of 10 below 0.5, 7 within, 1 above (quartiles 1.20, 1.55, 2.45)" in text
