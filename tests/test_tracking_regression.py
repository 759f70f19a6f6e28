"""Regression against the official OC-SORT numbers on real MOT data (see the data README), and
ablations showing that the gate is tight enough to notice ORU, OCM or OCR switched off."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mtvideo.tracking import TrackerConfig, track_detections
from mtvideo.tracking.boxes import xyxy_to_xywh
from mtvideo.tracking.metrics import evaluate
from mtvideo.tracking.mot_io import MotRows, read_mot

# official OC-SORT (det_thresh 0.6, max_age 30, min_hits 3, iou 0.3, delta_t 3, inertia 0.2),
# published to two decimals: ours must agree to the last digit, and on every ID switch
REFERENCE = {
    "TUD-Campus": {"HOTA": 49.89, "MOTA": 58.77, "IDF1": 69.24, "IDSW": 3},
    "TUD-Stadtmitte": {"HOTA": 51.60, "MOTA": 69.55, "IDF1": 73.89, "IDSW": 14},
}
TOLERANCE = 0.01
OC_SORT = TrackerConfig(det_thresh=0.6, appearance=False, cmc=False, adaptive_weighting=False)

#: each OC-SORT component switched off, and the sequences whose output it changes (measured:
#: TUD-Campus has no re-found track or crossing where ORU or OCM alters an association, so its
#: output is identical without them; TUD-Stadtmitte is what guards those two)
ABLATIONS = {
    "ORU off": (dataclasses.replace(OC_SORT, oru=False), {"TUD-Stadtmitte"}),
    "OCM off": (dataclasses.replace(OC_SORT, inertia=0.0), {"TUD-Stadtmitte"}),
    "OCR off": (dataclasses.replace(OC_SORT, ocr=False), {"TUD-Campus", "TUD-Stadtmitte"}),
}


@pytest.fixture(scope="module")
def run_tracker(shared_data):
    """(sequence, config) → (output rows as {(frame, id): box}, metrics); cached per module."""
    cache: dict = {}

    def run(sequence: str, config: TrackerConfig):
        if (sequence, config) not in cache:
            folder = shared_data / "mot" / sequence
            rows = track_detections(read_mot(folder / "det.txt"), config)
            tracks = MotRows(
                np.array([r.frame for r in rows]),
                np.array([r.track_id for r in rows]),
                xyxy_to_xywh(np.array([r.box for r in rows])),
                np.ones(len(rows)),
            )
            metrics = evaluate(read_mot(folder / "gt.txt", "ground-truth"), tracks).as_dict()
            boxes = {(r.frame, r.track_id): np.asarray(r.box) for r in rows}
            cache[sequence, config] = boxes, metrics
        return cache[sequence, config]

    return run


def gate_failures(got: dict, ref: dict) -> list[str]:
    """The metrics that miss the reference: HOTA/MOTA/IDF1 by more than 0.01, IDSW at all."""
    bad = [k for k in ("HOTA", "MOTA", "IDF1") if abs(got[k] - ref[k]) > TOLERANCE]
    return bad + (["IDSW"] if got["IDSW"] != ref["IDSW"] else [])


def same_output(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("sequence", sorted(REFERENCE))
def test_reproduces_official_oc_sort(run_tracker, sequence):
    _, got = run_tracker(sequence, OC_SORT)
    assert gate_failures(got, REFERENCE[sequence]) == [], (got, REFERENCE[sequence])


@pytest.mark.parametrize("name", sorted(ABLATIONS))
def test_gate_catches_each_component_switched_off(run_tracker, name):
    config, changes = ABLATIONS[name]
    for sequence in sorted(REFERENCE):
        full, _ = run_tracker(sequence, OC_SORT)
        ablated, metrics = run_tracker(sequence, config)
        changed = not same_output(full, ablated)
        assert changed == (sequence in changes), (name, sequence)
        if changed:
            # the tightened gate fails on it (the old ±0.5 / ±1 gate let ORU off through)
            assert gate_failures(metrics, REFERENCE[sequence]), (name, sequence, metrics)
