"""The README is a newcomer's first ten minutes: short, its commands first, its example runs as
written; and nothing in the repository points outside it for the design."""

import json
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_the_readme_is_short_and_starts_with_the_two_commands():
    lines = README.splitlines()
    assert len(lines) <= 150
    assert "make demo" in "\n".join(lines[:4]) and "make test" in "\n".join(lines[:4])
    for link in re.findall(r"\]\(([^)#]+)\)", README):  # every link resolves
        assert (ROOT / link).exists(), link


def test_the_worked_example_runs_as_written():
    block = re.search(r"```sh\n(.*?)```", README, re.S).group(1)
    done = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", block], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "ROTMOD_ROT_X" in done.stdout  # cantools decoded the module's frames
    nav = ROOT / "out" / "example" / "nav"
    errors = json.loads((nav / "report.json").read_text())["errors"]
    assert errors["final_pct"] < 1.0 and errors["max_pct"] < 2.0  # no GNSS at all, the defaults
    assert (nav / "nav.png").stat().st_size > 10000


def test_nothing_points_outside_the_repository_for_the_design():
    dirs = ("rotmod", "module_fw", "host_stack", "dbc", "evaluation", "rotmod_cli", "tests", "bench",
            "vcan_tests", "docs")
    files = [p for d in dirs for p in (ROOT / d).rglob("*")
             if p.suffix in (".py", ".md") and p != Path(__file__)]
    files += [ROOT / "README.md", ROOT / "CHANGELOG.md"]
    bad = [p.relative_to(ROOT) for p in files if re.search(r"DESIGN(\.md)? ?§|shared/DESIGN", p.read_text())]
    assert not bad
