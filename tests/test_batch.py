"""Batch processing of folders: discovery, failure isolation, resumption after a killed worker, and
the Dask executor on a local cluster started by the test. Real clip, real pose weights, shipped
MonoTransmotion weights; short time windows keep it quick."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from mtvideo.batch import discover, run_batch
from mtvideo.cli import app
from mtvideo.pipeline import ProcessSettings
from mtvideo.pipeline.settings import PoseSettings

runner = CliRunner()
WINDOW = ["--end", "1.0", "--pose", "yolo"]


@pytest.fixture(scope="module")
def tree(tmp_path_factory, example_clip):
    root = tmp_path_factory.mktemp("tree") / "videos"
    (root / "sub folder").mkdir(parents=True)
    shutil.copy(example_clip, root / "a.mp4")
    shutil.copy(example_clip, root / "sub folder" / "b copy.mp4")
    shutil.copy(example_clip, root / "Überweg café.mp4")
    (root / "empty.mp4").write_bytes(b"")
    (root / "notes.mp4").write_text("just text\n")
    data = example_clip.read_bytes()
    (root / "sub folder" / "cut.mp4").write_bytes(data[: len(data) // 2])
    (root / "readme.txt").write_text("not a video, no video extension: ignored\n")
    return root


GOOD = ["a.mp4", "sub folder/b copy.mp4", "Überweg café.mp4"]
BAD = {"empty.mp4": "empty file", "notes.mp4": "not a readable video",
       "sub folder/cut.mp4": "truncated"}  # fmt: skip


def test_discovery_probes_containers(tmp_path, example_clip, tree):
    shutil.copy(example_clip, tmp_path / "no_extension")
    (tmp_path / "picture.png").write_bytes((Path(__file__).parent / "conftest.py").read_bytes())
    shutil.copy(example_clip, tmp_path / "x.annotated.mp4")  # our own output, never an input
    names = [j.name for j in discover([tmp_path])]
    assert names == ["no_extension"]
    found = [j.name for j in discover([tree])]
    assert found == sorted(GOOD + list(BAD))
    assert discover([tree]) == discover([tree])  # stable order


@pytest.fixture(scope="module")
def batch_run(tree, tmp_path_factory):
    out = tmp_path_factory.mktemp("batch_out")
    result = runner.invoke(app, ["process", str(tree), "--output", str(out), "--jobs", "2",
                                 *WINDOW], terminal_width=250)  # fmt: skip
    return out, result


def test_batch_isolates_failures(batch_run):
    out, result = batch_run
    assert result.exit_code == 1, result.output
    report = pd.read_csv(out / "batch_report.csv", keep_default_na=False)
    status = dict(zip(report["video"], report["status"], strict=True))
    assert {v: status[v] for v in GOOD} == dict.fromkeys(GOOD, "done")
    for name, reason in BAD.items():
        row = report[report["video"] == name].iloc[0]
        assert row["status"] == "failed" and reason in row["error"], row.to_dict()
    for name in GOOD:
        stem = out / Path(name).with_suffix("")
        for suffix in (".tracks.csv", ".tracks.parquet", ".annotated.mp4", ".bev.png",
                       ".summary.json", ".manifest.json"):  # fmt: skip
            assert Path(f"{stem}{suffix}").is_file(), f"{stem}{suffix}"
    combined = pd.read_parquet(out / "all_tracks.parquet")
    assert sorted(combined["video"].unique()) == sorted(GOOD)
    assert list(combined.columns[:3]) == ["video", "frame", "time_s"]
    assert len(pd.read_csv(out / "all_tracks.csv")) == len(combined)


def test_batch_outputs_equal_single_runs(batch_run, tree, tmp_path):
    out, _ = batch_run
    single = runner.invoke(app, ["process", str(tree / "sub folder" / "b copy.mp4"),
                                 "--output", str(tmp_path), *WINDOW])  # fmt: skip
    assert single.exit_code == 0, single.output
    a = pd.read_csv(tmp_path / "b copy.tracks.csv")
    b = pd.read_csv(out / "sub folder" / "b copy.tracks.csv")
    pd.testing.assert_frame_equal(a, b, check_exact=False, atol=2e-3)


def test_rerun_skips_complete_and_redoes_changed(batch_run, tree, tmp_path):
    out = tmp_path / "out"  # a copy: the module's batch output stays as the first run left it
    shutil.copytree(batch_run[0], out)
    before = (out / "a.tracks.csv").read_bytes()
    again = runner.invoke(app, ["process", str(tree), "--output", str(out), "--jobs", "2",
                                *WINDOW], terminal_width=250)  # fmt: skip
    report = pd.read_csv(out / "batch_report.csv", keep_default_na=False)
    assert again.exit_code == 1
    assert set(report.loc[report["video"].isin(GOOD), "status"]) == {"skipped"}
    assert (out / "a.tracks.csv").read_bytes() == before
    # other settings → the outputs no longer match and are redone
    changed = runner.invoke(app, ["process", str(tree / "a.mp4"), str(tree / "notes.mp4"),
                                  "--output", str(out), "--end", "0.5", "--pose", "yolo"],
                            terminal_width=250)  # fmt: skip
    report = pd.read_csv(out / "batch_report.csv", keep_default_na=False)
    assert changed.exit_code == 1
    assert report.set_index("video").loc["a.mp4", "status"] == "done"
    assert pd.read_csv(out / "a.tracks.csv")["frame"].max() == 3  # 0.5 s at 7 fps


def _children(pid: int) -> list:
    import psutil

    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _is_worker(proc) -> bool:
    try:
        cmd = " ".join(proc.cmdline())
    except Exception:
        return False
    return "spawn_main" in cmd and "resource_tracker" not in cmd


def test_killed_worker_then_resume(tree, tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "mtvideo", "process", str(tree), "--output", str(out),
           "--jobs", "2", "--end", "3", "--pose", "yolo", "--no-video"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    victims = []
    deadline = time.time() + 240
    while time.time() < deadline and not victims and proc.poll() is None:
        parts = list(out.rglob(".*.part*")) if out.exists() else []
        if parts:  # a video is being written: kill the workers (not the resource tracker)
            victims = [c for c in _children(proc.pid) if _is_worker(c)]
        time.sleep(0.2)
    assert victims, "no worker seen writing"
    for victim in victims:
        os.kill(victim.pid, signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 1, stdout + stderr
    report = pd.read_csv(out / "batch_report.csv", keep_default_na=False)
    died = report[report["error"].str.contains("worker died")]
    assert len(died) >= 1
    killed = set(died["video"])
    # nothing that looks complete is left for the killed video
    for name in killed:
        assert not (out / Path(name).with_suffix(".manifest.json")).exists()

    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert rerun.returncode == 1  # the bad files still fail
    report = pd.read_csv(out / "batch_report.csv", keep_default_na=False).set_index("video")
    for name in GOOD:
        expected = "done" if name in killed else "skipped"
        assert report.loc[name, "status"] == expected, report
        assert (out / Path(name).with_suffix(".manifest.json")).is_file()
    assert not list(out.rglob(".*.part*"))


def test_dask_executor_matches_local(tree, tmp_path, batch_run):
    distributed = pytest.importorskip("distributed")
    local_out, _ = batch_run
    settings = ProcessSettings(pose=PoseSettings(backend="yolo"), end_s=1.0)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:  # fmt: skip
        result = run_batch([tree], tmp_path, settings, executor="dask",
                           scheduler=cluster.scheduler_address)  # fmt: skip
    status = {r.video: r.status for r in result.results}
    assert {v: status[v] for v in GOOD} == dict.fromkeys(GOOD, "done")
    assert all(status[v] == "failed" for v in BAD)
    for name in GOOD:
        rel = Path(name).with_suffix(".tracks.csv")
        a = pd.read_csv(local_out / rel)
        b = pd.read_csv(tmp_path / rel)
        pd.testing.assert_frame_equal(a, b, check_exact=False, atol=2e-3)
