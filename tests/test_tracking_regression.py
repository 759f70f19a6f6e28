"""Regression against the official OC-SORT numbers on real MOT data (see the data README)."""

from __future__ import annotations

import numpy as np
import pytest

from mtvideo.tracking import TrackerConfig, track_detections
from mtvideo.tracking.boxes import xyxy_to_xywh
from mtvideo.tracking.metrics import evaluate
from mtvideo.tracking.mot_io import MotRows, read_mot

# official OC-SORT (det_thresh 0.6, max_age 30, min_hits 3, iou 0.3, delta_t 3, inertia 0.2)
REFERENCE = {
    "TUD-Campus": {"HOTA": 49.89, "MOTA": 58.77, "IDF1": 69.24, "IDSW": 3},
    "TUD-Stadtmitte": {"HOTA": 51.60, "MOTA": 69.55, "IDF1": 73.89, "IDSW": 14},
}
OC_SORT = TrackerConfig(det_thresh=0.6, appearance=False, cmc=False, adaptive_weighting=False)


@pytest.mark.parametrize("sequence", sorted(REFERENCE))
def test_reproduces_official_oc_sort(shared_data, sequence):
    folder = shared_data / "mot" / sequence
    dets = read_mot(folder / "det.txt")
    gt = read_mot(folder / "gt.txt", "ground-truth")
    rows = track_detections(dets, OC_SORT)
    tracks = MotRows(
        np.array([r.frame for r in rows]),
        np.array([r.track_id for r in rows]),
        xyxy_to_xywh(np.array([r.box for r in rows])),
        np.ones(len(rows)),
    )
    got = evaluate(gt, tracks).as_dict()
    ref = REFERENCE[sequence]
    for key in ("HOTA", "MOTA", "IDF1"):
        assert got[key] == pytest.approx(ref[key], abs=0.5), key
    assert abs(got["IDSW"] - ref["IDSW"]) <= 1
