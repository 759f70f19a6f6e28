"""Refit the self-calibration's interval widening from ``--sim`` rows (``--fit-intervals F``).

Each row of ``benchmarks/calibration.py --sim ... --jsonl F`` records, per quantity, the estimate,
the reported spread (``sd_*``, already widened by ``selfcal.INTERVAL_WIDENING``) and the truth.
The widening that makes the 68 % interval (estimate ± spread) hold the truth 68 % of the time on
those cameras is the current one times the 68th percentile of |error| / spread. Fit it on seeds
other than 0 and check it with ``--table`` on a seed-0 run.

Several files may be given (runs of different clip lengths, ``--frames F --fps R``): the short
tracks' term ``selfcal.SHORT_TRACK_S`` is refitted on all of them together, the one ``T0`` whose
widening ``sqrt(1 + (T0 / T)²)`` brings the coverage of every quantity nearest 68 % in every band
of the people's seen seconds ``T`` (rows' ``track_s``; least squares, each band weighed by its
cameras).
"""

from __future__ import annotations

import math

import numpy as np

from mtvideo.calibration.selfcal import INTERVAL_WIDENING, SHORT_TRACK_S

#: Bands of the seconds the people are seen (rows' ``track_s``) for the short tracks' refit.
TRACK_BANDS_S = ((0.0, 2.5), (2.5, 6.0), (6.0, math.inf))
#: The candidate ``T0`` (seconds) of that refit.
TRACK_GRID_S = np.round(np.arange(0.0, 2.01, 0.05), 2)

#: Quantities whose widening is refitted (the rows' ``SIM_QUANTITIES``).
FITTED = ("hfov_deg", "height_m", "pitch_deg")


def _ratios(rows: list[dict], key: str) -> np.ndarray:
    """|error| / reported spread of each calibrated camera that reports one."""
    out = []
    for r in rows:
        truth = (r.get("truth") or {}).get(key)
        est, sd = r.get(f"est_{key}"), r.get(f"sd_{key}")
        if r["ok"] and truth is not None and est is not None and sd:
            out.append(abs(est - truth) / sd)
    return np.asarray(out)


def _widening(t0: float, seconds: np.ndarray) -> np.ndarray:
    """``selfcal.short_track_widening`` for an array of seen seconds (NaN: nobody moves)."""
    return np.where(np.isfinite(seconds), np.sqrt(1.0 + (t0 / np.maximum(seconds, 1e-3)) ** 2), 1.0)


def fit_short_tracks(rows: list[dict]) -> None:
    """Print the coverage per band of seen seconds and quantity now, and the ``T0`` that brings
    them all nearest 68 % (least squares over bands, weighed by their cameras, and quantities),
    with its coverage."""
    ok = [r for r in rows if r["ok"] and r.get("truth")]
    seconds = np.array([math.nan if r.get("track_s") is None else r["track_s"] for r in ok])
    if not len(ok) or not np.isfinite(seconds).any():
        print("\nno rows with track_s: the short tracks' term is not refitted")
        return
    # |error| / spread without the short-track widening the rows were run with
    applied = np.array([r.get("track_widening") or 0.0 for r in ok])
    applied = np.where(applied > 0, applied, _widening(SHORT_TRACK_S, seconds))
    z = {k: np.array([abs(r[f"est_{k}"] - r["truth"][k]) / r[f"sd_{k}"] for r in ok]) * applied
         for k in FITTED}  # fmt: skip
    bands = [(lo, hi, (seconds >= lo) & (seconds < hi)) for lo, hi in TRACK_BANDS_S]
    bands = [b for b in bands if b[2].sum()]

    def coverage(t0: float) -> dict[tuple[str, int], float]:
        w = _widening(t0, seconds)
        return {(k, j): float(np.mean(z[k][sel] / w[sel] <= 1.0)) for k in FITTED
                for j, (_, _, sel) in enumerate(bands)}  # fmt: skip

    counts = [int(sel.sum()) for _, _, sel in bands]  # each band weighs by its cameras
    cost = [sum(counts[j] * (c - 0.68) ** 2 for (_, j), c in coverage(t).items())
            for t in TRACK_GRID_S]  # fmt: skip
    best = float(TRACK_GRID_S[int(np.argmin(cost))])
    if len(bands) > 1:  # the table's last row: all of them together (not fitted on)
        bands.append((0.0, math.inf, np.ones(len(ok), bool)))
    print(f"\nshort tracks: SHORT_TRACK_S now {SHORT_TRACK_S:g} s, refitted {best:g} s")
    print("| seen seconds | cameras | in 68 % without (FOV / height / pitch) | now | refitted |")
    print("|---|---|---|---|---|")
    runs = [coverage(0.0), coverage(SHORT_TRACK_S), coverage(best)]
    for j, (lo, hi, sel) in enumerate(bands):
        cells = [" / ".join(f"{100 * c[(k, j)]:.0f} %" for k in FITTED) for c in runs]
        label = "all" if lo == 0.0 and hi == math.inf else f"{lo:g}–{hi:g} s"
        print(f"| {label} | {int(sel.sum())} | {' | '.join(cells)} |")


def fit_intervals(rows: list[dict]) -> None:
    """Print, per quantity, the coverage of the rows' intervals and the widening that would
    make it 68 %, overall and by crowd size and pitch (to see whether one factor fits all)."""
    groups = [("all", rows)]
    groups += [(f"{a}-{b} people", [r for r in rows if a <= r["people"] <= b])
               for a, b in ((5, 10), (11, 20), (21, 40))]  # fmt: skip
    groups += [(f"pitch {a}-{b}", [r for r in rows if a <= r["pitch"] < b])
               for a, b in ((5, 10), (10, 20), (20, 45.1))]  # fmt: skip
    print("| quantity | rows | cameras | in 68 % now | widening now | widening for 68 % |")
    print("|---|---|---|---|---|---|")
    for key in FITTED:
        now = INTERVAL_WIDENING.get(key, 1.0)
        for label, sel in groups:
            z = _ratios(sel, key)
            if not len(z):
                continue
            new = now * float(np.percentile(z, 68))
            print(f"| {key} | {label} | {len(z)} | {100 * np.mean(z <= 1):.0f} % | {now:.3g} | "
                  f"{new:.3g} |")  # fmt: skip
    fit_short_tracks(rows)
    if not any(len(_ratios(rows, k)) for k in FITTED):
        print("no calibrated rows with spreads (rows from before est_*/sd_* were recorded?)")
    print(f"\n{sum(r['ok'] for r in rows)} of {len(rows)} cameras calibrated; "
          f"{math.fsum(not r.get('solver_converged', True) for r in rows if r['ok']):.0f} "
          "of them hit the solver's evaluation limit")  # fmt: skip
