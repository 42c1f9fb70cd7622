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
