"""``benchmarks/prediction_selfcal.py`` scores the predictors on walkers the shipped predictor
never trained on: every real track its crowds draw comes from biwi_eth or biwi_hotel."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from mtvideo.synth import crowd as synth_crowd
from mtvideo.synth.trajectories import DEFAULT_SPLITS, TrackPool

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
try:
    from prediction_selfcal import FPS, FRAMES, held_out_walkers
finally:
    sys.path.pop(0)


def _drawn_scenes(monkeypatch, eth_ucy: Path, held_out: bool) -> set[str]:
    """The ETH/UCY scenes of every real track one :func:`real_crowd` samples."""
    drawn: list[str] = []
    sample = TrackPool.sample

    def spy(self, rng, n, steps, dt):
        xy, k = sample(self, rng, n, steps, dt)
        drawn.extend(str(s) for s in self.scene[k])
        return xy, k

    monkeypatch.setattr(TrackPool, "sample", spy)
    cam = synth_crowd.CrowdCamera(8.0, 25.0, 0.0, 60.0, 0.0, 12)
    rng = np.random.default_rng(3)
    if held_out:
        with held_out_walkers():
            crowd = synth_crowd.real_crowd(rng, cam, str(eth_ucy), frames=FRAMES, fps=FPS)
    else:
        crowd = synth_crowd.real_crowd(rng, cam, str(eth_ucy), frames=FRAMES, fps=FPS)
    assert crowd is not None and len(crowd.frames) == FRAMES
    return {s for s in drawn if s != "crowd"}  # "crowd": the windows re-pooled for simulate


def test_benchmark_walkers_are_the_predictors_held_out_scenes(monkeypatch, shared_data):
    eth_ucy = shared_data / "eth_ucy"
    original = synth_crowd.track_pool
    scenes = _drawn_scenes(monkeypatch, eth_ucy, held_out=True)
    assert scenes and scenes <= set(DEFAULT_SPLITS["test"]), scenes
    # the crowd's own draw mixes in the training scenes, which the benchmark must not score
    assert _drawn_scenes(monkeypatch, eth_ucy, held_out=False) - set(DEFAULT_SPLITS["test"])
    assert synth_crowd.track_pool is original  # the block put the crowd's own pool back
