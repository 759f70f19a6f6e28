"""Refit the self-calibration's interval widening from ``--sim`` rows (``--fit-intervals F``).

Each row of ``benchmarks/calibration.py --sim ... --jsonl F`` records, per quantity, the estimate,
the reported spread (``sd_*``, already widened by ``selfcal.INTERVAL_WIDENING``) and the truth.
The widening that makes the 68 % interval (estimate ± spread) hold the truth 68 % of the time on
those cameras is the current one times the 68th percentile of |error| / spread. Fit it on seeds
other than 0 and check it with ``--table`` on a seed-0 run.
"""

from __future__ import annotations

import math

import numpy as np

from mtvideo.calibration.selfcal import INTERVAL_WIDENING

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
    if not any(len(_ratios(rows, k)) for k in FITTED):
        print("no calibrated rows with spreads (rows from before est_*/sd_* were recorded?)")
    print(f"\n{sum(r['ok'] for r in rows)} of {len(rows)} cameras calibrated; "
          f"{math.fsum(not r.get('solver_converged', True) for r in rows if r['ok']):.0f} "
          "of them hit the solver's evaluation limit")  # fmt: skip
