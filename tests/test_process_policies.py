"""Policies of ``mtvideo process`` that depend on where the poses come from and on the camera: the
keypoint threshold per pose backend (from a poses file's metadata sidecar, and without one), and
``--no-ground-fusion``.

The poses are made here, without a network: the real people of the example clip (its ground-truth
boxes) with a standing COCO skeleton drawn into each box. The lower body (knees and ankles) gets
confidence 0.35, between OpenPifpaf's model threshold (0.15) and YOLO's (0.5), so which threshold
applies shows in the model's output.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from mtvideo.cli import app
from mtvideo.outputs.schema import KEYPOINT_COLUMNS

runner = CliRunner()
END_S = 6.0  # frames 0-41 (the end is excluded) are enough and keep each run to seconds
FPS = 7.0
FRAMES = round(END_S * FPS)

# (x, y) as fractions of the box, a person facing the camera (its left on the image's right)
SKELETON = np.array([
    [0.50, 0.08], [0.55, 0.06], [0.45, 0.06], [0.60, 0.07], [0.40, 0.07],  # nose, eyes, ears
    [0.72, 0.20], [0.28, 0.20], [0.80, 0.36], [0.20, 0.36], [0.82, 0.50], [0.18, 0.50],  # arms
    [0.62, 0.52], [0.38, 0.52], [0.60, 0.73], [0.40, 0.73], [0.58, 0.96], [0.42, 0.96],  # legs
])  # fmt: skip
LOWER_BODY = [13, 14, 15, 16]
LOWER_CONF, UPPER_CONF = 0.35, 0.9

#: columns the keypoint threshold and ground fusion must leave alone: detection and tracking
UNTOUCHED = ["frame", "time_s", "track_id", "x1", "y1", "x2", "y2", "score", "n_obs", "predicted"]
#: columns ground fusion moves: the position and everything computed from it
FUSED = ["bev_x_m", "bev_y_m", "distance_m", "loc_sigma_m", "speed_mps", "heading_deg",
         "pred1_x_m", "pred6_y_m", "closest_pred_m"]  # fmt: skip


def write_poses(gt_file: Path, out: Path) -> Path:
    """A poses file (``mtvideo poses`` format) of the ground-truth people of the example clip."""
    gt = np.loadtxt(gt_file, delimiter=",")
    conf = np.full(17, UPPER_CONF)
    conf[LOWER_BODY] = LOWER_CONF
    with out.open("w", encoding="utf-8") as fh:
        for frame in range(FRAMES):
            people = []
            for left, top, w, h in gt[gt[:, 0] == frame + 1][:, 2:6]:  # GT frames count from 1
                xy = np.array([left, top]) + SKELETON * [w, h]
                kps = np.column_stack([xy, conf]).round(3).reshape(-1).tolist()
                people.append({"keypoints": kps, "bbox": [left, top, w, h], "score": 0.9,
                               "category_id": 1})  # fmt: skip
            line = {"frame": frame, "time_s": round(frame / FPS, 6), "predictions": people}
            fh.write(json.dumps(line) + "\n")
    return out


def write_sidecar(poses: Path, backend: str) -> None:
    """The metadata ``mtvideo poses`` writes beside its output (the fields ``process`` reads)."""
    meta = {"mtvideo": "0.1.0", "stage": "poses", "format": "openpifpaf-jsonl",
            "pose": {"backend": backend}}  # fmt: skip
    poses.with_name(poses.name + ".meta.json").write_text(json.dumps(meta), encoding="utf-8")


def process(video: Path, poses: Path, out: Path, *extra: str) -> tuple[pd.DataFrame, dict]:
    args = ["process", str(video), "--poses", str(poses), "-o", str(out), "--no-video",
            "--format", "csv", "--end", str(END_S), *extra]  # fmt: skip
    result = runner.invoke(app, args, terminal_width=200)
    assert result.exit_code == 0, result.output
    summary = json.loads((out / f"{video.stem}.summary.json").read_text(encoding="utf-8"))
    return pd.read_csv(out / f"{video.stem}.tracks.csv"), summary


@pytest.fixture(scope="module")
def gt_file(shared_data) -> Path:
    return shared_data / "clips" / "campus_walk.gt.txt"


@pytest.fixture(scope="module")
def by_backend(tmp_path_factory, example_clip, gt_file) -> dict[str, tuple[pd.DataFrame, dict]]:
    """The same poses processed as recorded by YOLO, by OpenPifpaf, and with no sidecar."""
    runs = {}
    for backend in ("yolo", "openpifpaf", None):
        folder = tmp_path_factory.mktemp(f"poses-{backend}")
        poses = write_poses(gt_file, folder / "campus_walk.poses.jsonl")
        if backend is not None:
            write_sidecar(poses, backend)
        runs[backend] = process(example_clip, poses, folder / "out")
    return runs


def test_the_generated_poses_are_tracked(by_backend):
    df, summary = by_backend["openpifpaf"]
    assert summary["counts"]["frames"] == FRAMES
    assert df["track_id"].nunique() >= 4  # the clip's people, followed
    assert df.groupby("frame").size().median() >= 4


@pytest.mark.parametrize(("backend", "threshold"), [("yolo", 0.5), ("openpifpaf", 0.15)])
def test_threshold_of_the_backend_in_the_sidecar(by_backend, backend, threshold):
    _, summary = by_backend[backend]
    assert summary["pose"]["source_backend"] == backend
    assert summary["pose"]["model_keypoint_threshold"] == threshold


def test_threshold_without_a_sidecar_is_openpifpafs(by_backend):
    """Without metadata the file is taken as OpenPifpaf's (its format): threshold 0.15."""
    df, summary = by_backend[None]
    assert "source_backend" not in summary["pose"]
    assert summary["pose"]["model_keypoint_threshold"] == 0.15
    pd.testing.assert_frame_equal(df, by_backend["openpifpaf"][0])


def test_the_threshold_reaches_the_model(by_backend):
    """YOLO's 0.5 drops the 0.35 knees and ankles before localization, OpenPifpaf's 0.15 keeps
    them: same tracks, other distances."""
    yolo, pifpaf = by_backend["yolo"][0], by_backend["openpifpaf"][0]
    pd.testing.assert_frame_equal(yolo[UNTOUCHED], pifpaf[UNTOUCHED])
    differs = ~np.isclose(yolo["distance_m"], pifpaf["distance_m"], rtol=1e-6, atol=0)
    print(f"distance differs on {differs.mean():.0%} of {len(yolo)} rows")
    assert differs.mean() > 0.9, differs.mean()


@pytest.fixture(scope="module")
def fusion_runs(tmp_path_factory, example_clip, example_camera, gt_file):
    folder = tmp_path_factory.mktemp("fusion")
    poses = write_poses(gt_file, folder / "campus_walk.poses.jsonl")
    write_sidecar(poses, "openpifpaf")  # ankles at 0.35 are kept and used (fusion needs ≥ 0.3)
    cam = ("--camera", str(example_camera))
    fused = process(example_clip, poses, folder / "fused", *cam, "--keypoints")
    plain = process(example_clip, poses, folder / "plain", *cam, "--keypoints",
                    "--no-ground-fusion")  # fmt: skip
    return fused, plain


def test_no_ground_fusion_changes_only_the_position_columns(fusion_runs):
    (fused, s_fused), (plain, s_plain) = fusion_runs
    assert s_fused["settings"]["model"]["ground_fusion"] is True
    assert s_plain["settings"]["model"]["ground_fusion"] is False
    assert list(fused.columns) == list(plain.columns)
    keypoints = [c for c, _ in KEYPOINT_COLUMNS]
    assert len(keypoints) == 51 and set(keypoints) <= set(fused.columns)
    position = set(FUSED) | {c for c in fused.columns if c.startswith("pred") and c.endswith("_m")}
    untouched = [c for c in fused.columns if c not in position and c != "closest_pred_s"]
    assert set(UNTOUCHED + keypoints) <= set(untouched)
    pd.testing.assert_frame_equal(fused[untouched], plain[untouched])
    for col in FUSED:
        both = fused[col].notna() & plain[col].notna()
        assert both.any(), col
        assert not np.allclose(fused.loc[both, col], plain.loc[both, col]), col


def test_dev_clip_snapshot_ground_fusion_brings_the_people_closer(fusion_runs, gt_file):
    """Regression snapshot on the development clip (the feet rule was compared on it): feet on
    the calibrated ground plane bring the fused positions nearer the true ones. The constants
    themselves were fitted on the simulator (docs/evaluation.md)."""
    (fused, _), (plain, _) = fusion_runs
    gt = pd.DataFrame(np.loadtxt(gt_file, delimiter=",")[:, [0, 2, 3, 4, 5, 7, 8]],
                      columns=["frame", "left", "top", "w", "h", "x", "y"])  # fmt: skip
    gt["frame"] -= 1
    errors = []
    for df in (fused, plain):
        err = []
        for row in df.itertuples():
            cands = gt[gt["frame"] == row.frame]
            # the ground-truth person whose box the track's box is (boxes come from those)
            centre = np.array([(row.x1 + row.x2) / 2, (row.y1 + row.y2) / 2])
            gt_c = np.column_stack([cands["left"] + cands["w"] / 2, cands["top"] + cands["h"] / 2])
            k = int(np.argmin(np.linalg.norm(gt_c - centre, axis=1)))
            err.append(np.hypot(row.bev_x_m - cands["x"].iloc[k], row.bev_y_m - cands["y"].iloc[k]))
        errors.append(float(np.median(err)))
    print(f"median BEV error: fused {errors[0]:.2f} m, without fusion {errors[1]:.2f} m")
    assert errors[0] < errors[1]
