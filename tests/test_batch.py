"""``rotmod batch``: a corpus of logs on Dask, one task a log, one summary row a log."""

import csv
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from evaluation.batch import COLUMNS, ROW_FILE, find_logs, run_batch
from module_fw import simulation
from rotmod.sim import scenario
from rotmod_cli.main import main

SEEDS = range(6)
FIGURES = [c for c in COLUMNS if c != "elapsed_s"]  # what must not depend on where a log ran


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> Path:
    """Six simulated 40 s wheel drives (each with its scenario.json, truth.csv and gnss.csv), one
    of them as BLF, and a file of random bytes named like a candump log (a scenario beside it)."""
    root = tmp_path_factory.mktemp("corpus")
    for seed in SEEDS:
        sc = scenario.build_named("field", "wheel", seed=seed, duration=40.0)
        simulation.write(sc, root / "fleet" / f"drive{seed}", log_format="blf" if seed == 5 else "log")
    junk = root / "junk"
    junk.mkdir()
    for name in ("scenario.json", "truth.csv"):  # what it fails on is its content
        shutil.copy(root / "fleet" / "drive0" / name, junk / name)
    noise = np.random.default_rng(7).integers(0, 256, 20_000, dtype=np.uint8)
    (junk / "random.log").write_bytes(noise.tobytes())
    return root


def _rows(path: Path) -> list[dict]:
    with path.open() as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def local_batch(corpus, tmp_path_factory):
    out = tmp_path_factory.mktemp("batch")
    lines: list[str] = []
    rows = run_batch([corpus], out, workers=2, progress=lines.append)
    return out, rows, lines


@pytest.mark.slow
def test_a_corpus_on_a_local_cluster_is_a_row_a_log_and_the_random_file_fails_alone(corpus, local_batch):
    out, rows, lines = local_batch
    drives = [f"fleet/drive{s}/module.{'blf' if s == 5 else 'log'}" for s in SEEDS]
    assert [r["path"] for r in rows] == [*drives, "junk/random.log"]
    by = {r["path"]: r for r in rows}
    bad = by.pop("junk/random.log")
    assert bad["status"] == "failed" and "random.log" in bad["error"]
    assert "no usable increment" in bad["error"]
    for r in by.values():
        assert r["status"] == "ok" and not r["error"] and r["frames_rejected_total"] == 0
        assert r["increments"] > 50 and r["distance_m"] > 100 and 35 < r["module_time_s"] < 41
        assert 0 < r["final_share_pct"] < 5 and r["max_horizontal_m"] > 0  # scored on truth.csv
    written = _rows(out / "summary.csv")
    assert [r["path"] for r in written] == [r["path"] for r in rows] and list(written[0]) == list(COLUMNS)
    table = pd.read_parquet(out / "summary.parquet")
    assert list(table.columns) == list(COLUMNS) and len(table) == 7
    first = "fleet/drive0/module.log"
    assert table.set_index("path").loc[first, "increments"] == by[first]["increments"]
    assert lines[-1].startswith("[" + "#" * 30 + "] 7/7 logs, 1 failed")


@pytest.mark.slow
def test_each_log_writes_what_navigate_writes_for_it(corpus, local_batch, tmp_path):
    out = local_batch[0]
    for seed in SEEDS:
        name = f"fleet/drive{seed}/module.{'blf' if seed == 5 else 'log'}"
        assert main(["navigate", str(corpus / name), "--out", str(tmp_path / name)]) == 0
        for f in ("nav.csv", "track.gpx"):
            assert (out / name / f).read_bytes() == (tmp_path / name / f).read_bytes(), (name, f)
        ours, theirs = (json.loads((d / name / "report.json").read_text()) for d in (out, tmp_path))
        assert ours == theirs


@pytest.mark.slow
def test_a_second_run_skips_complete_logs_and_force_redoes_them(corpus, local_batch, tmp_path):
    out, rows, _lines = local_batch
    copy = tmp_path / "again"
    shutil.copytree(out, copy)
    stamps = {p: p.stat().st_mtime_ns for p in copy.rglob(ROW_FILE)}
    lines: list[str] = []
    again = run_batch([corpus], copy, workers=1, progress=lines.append)
    assert [r["path"] for r in again] == [r["path"] for r in rows]
    assert lines[0] == "batch: 7 logs, 6 complete from an earlier run"  # the failed one is tried again
    redone = {p for p, t in stamps.items() if p.stat().st_mtime_ns != t}
    assert redone == {copy / "junk" / "random.log" / ROW_FILE}
    kept = [r["elapsed_s"] for r in again if r["status"] == "ok"]
    assert kept == [r["elapsed_s"] for r in rows if r["status"] == "ok"]
    log = corpus / "fleet" / "drive1" / "module.log"  # a log changed since: run again
    time.sleep(0.01)
    log.touch()
    lines.clear()
    run_batch([corpus / "fleet"], copy / "fleet", workers=1, progress=lines.append)
    assert lines[0] == "batch: 6 logs, 5 complete from an earlier run"
    lines.clear()
    forced = run_batch([corpus / "fleet"], copy / "fleet", workers=1, force=True, progress=lines.append)
    assert lines[0] == "batch: 6 logs, 0 complete from an earlier run"
    assert [{k: r[k] for k in FIGURES} for r in forced] == [
        {k: r[k] for k in FIGURES if k != "path"} | {"path": r["path"].removeprefix("fleet/")}
        for r in rows if r["path"].startswith("fleet/")]


@pytest.mark.slow
def test_a_scheduler_and_workers_started_apart_give_the_same_summary(corpus, local_batch, tmp_path):
    """A real ``dask scheduler`` and two ``dask worker`` processes on the loopback, found through a
    scheduler file, as a cluster of other machines would be."""
    _out, rows, _lines = local_batch
    dask = str(Path(sys.executable).with_name("dask"))
    file = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(file)], **quiet)]
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs += [subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-dashboard",
                                    "--name", f"w{i}"], **quiet) for i in range(2)]
        from dask.distributed import Client

        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=60)
            seen = client.scheduler_info()["workers"]
        assert len(seen) == 2
        remote = run_batch([corpus], tmp_path / "remote", scheduler=address)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    assert [{k: r[k] for k in FIGURES} for r in remote] == [{k: r[k] for k in FIGURES} for r in rows]


def test_the_logs_of_a_folder_are_every_format_the_host_reads_and_nothing_else(tmp_path):
    (tmp_path / "a" / "b").mkdir(parents=True)
    for name in ("a/module.log", "a/b/module.asc", "a/b/x.blf", "a/b/y.mf4", "a/z.trc", "a/notes.txt"):
        (tmp_path / name).write_text("")
    (tmp_path / "a" / "truth.csv").write_text("t_s,lat_deg,lon_deg,h_m\n")  # a table beside a log
    (tmp_path / "a" / "frames.csv").write_text("timestamp,arbitration_id,extended,remote,error,dlc,data\n")
    (tmp_path / "a" / "out").mkdir()
    (tmp_path / "a" / "out" / "old.log").write_text("")  # the batch's own output folder: never searched
    tasks = find_logs([tmp_path / "a", tmp_path / "a" / "z.trc"], tmp_path / "a" / "out")
    names = ["b/module.asc", "b/x.blf", "b/y.mf4", "frames.csv", "module.log", "z.trc"]
    assert [t.name for t in tasks] == names
    assert all(t.out == (tmp_path / "a" / "out" / t.name).resolve() and t.log.is_absolute() for t in tasks)
    with pytest.raises(OSError, match="nope: no such file or folder"):
        find_logs([tmp_path / "nope"], tmp_path / "out")
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "module.log").write_text("")
    with pytest.raises(ValueError, match=r"share an output folder: module\.log"):
        find_logs([tmp_path / "a" / "module.log", tmp_path / "c" / "module.log"], tmp_path / "out")


@pytest.mark.slow
def test_the_command_names_its_counts_and_exits_by_the_one_rule(corpus, tmp_path, capsys):
    assert main(["batch", str(corpus / "junk"), "--out", str(tmp_path / "j"), "--workers", "1"]) == 1
    assert "0 ok, 0 damaged, 1 failed" in capsys.readouterr().out
    fleet = tmp_path / "fleet"
    shutil.copytree(corpus / "fleet" / "drive0", fleet / "drive0")
    shutil.copytree(corpus / "junk", fleet / "junk")
    assert main(["batch", str(fleet), "--out", str(tmp_path / "f"), "--workers", "1"]) == 0
    got = capsys.readouterr()
    assert "1 ok, 0 damaged, 1 failed" in got.out and "1 log(s) failed" in got.err
    assert main(["batch", str(fleet), "--out", str(tmp_path / "f"), "--workers", "1", "--strict"]) == 3
    assert main(["batch", str(tmp_path / "nothing"), "--out", str(tmp_path / "n")]) == 1
    assert "nothing: no such file or folder" in capsys.readouterr().err
