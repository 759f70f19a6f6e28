"""Terminal tables for the evaluation commands (the ``--json`` output is the dict itself)."""

from __future__ import annotations

import math

from rich import box
from rich.table import Table


def _f(v, digits: int = 3, suffix: str = "") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v:.{digits}f}{suffix}"


def trajectory_tables(res: dict) -> list[Table]:
    """Detection/localization, prediction and tracking tables of one evaluation."""
    fr = res["frames"]
    main = Table(
        title=f"{res['tracks']} ({fr['gt_rows']} GT rows of {fr['gt_people']} people, "
        f"{res['matched_rows']} matched at IoU ≥ {res['match_iou']}; BEV frame: "
        f"{res['bev_frame']})",
        title_justify="left",
        box=box.SIMPLE,
    )
    main.add_column("measure")
    main.add_column("value", justify="right")
    main.add_row("recall of GT people", _f(res["recall"]))
    main.add_row("precision of the tool's rows", _f(res["precision"]))
    b = res["bev_error_m"]
    main.add_row(
        "BEV error median / mean / p90 (m)", f"{_f(b['median'])} / {_f(b['mean'])} / {_f(b['p90'])}"
    )
    ax = res.get("bev_error_optical_axis_m")
    if ax is not None:
        main.add_row(
            "  with Y along the true optical axis instead",
            f"{_f(ax['median'])} / {_f(ax['mean'])} / {_f(ax['p90'])}",
        )
    d = res["distance_error"]
    if d is None:
        main.add_row("camera → person distance error", "– (no camera: pass --camera-truth)")
    else:
        main.add_row(
            "camera → person distance error, median |Δ| (m) / rel.",
            f"{_f(d['median_abs_m'])} / {_f(d['median_rel_pct'], 1, ' %')}",
        )
        main.add_row("  median signed Δ (m; + = too far)", _f(d["median_signed_m"]))
    c = res["coverage"]
    main.add_row("coverage: BEV error ≤ ln2·loc_sigma_m (0.5 = honest)", _f(c["bev"]))
    main.add_row("coverage: |Δ distance| ≤ ln2·loc_sigma_m", _f(c["distance"]))
    main.add_row(
        "median BEV error / loc_sigma_m (ln2 = 0.693 = honest)", _f(c["median_error_over_b"])
    )
    p = res["prediction"]
    pred = Table(
        title=f"prediction over 3 s against the true future ({p['rows']} rows, the same for all)",
        title_justify="left",
        box=box.SIMPLE,
    )
    for col in ("predictor", "ADE (m)", "FDE (m)"):
        pred.add_column(col, justify="right" if col != "predictor" else "left")
    for name, label in (
        ("tool", "the tool's (CSV)"),
        ("cv", "constant velocity"),
        ("kalman", "Kalman"),
    ):
        pred.add_row(label, _f(p[name]["ade_m"]), _f(p[name]["fde_m"]))
    tables = [main, pred]
    t = res.get("tracking")
    if t is not None:
        trk = Table(title="tracking (TrackEval)", title_justify="left", box=box.SIMPLE)
        for name in ("HOTA", "IDF1", "MOTA", "IDSW", "DetA", "AssA"):
            trk.add_column(name, justify="right")
        trk.add_row(
            *(
                str(t[k]) if k == "IDSW" else _f(t[k], 2)
                for k in ("HOTA", "IDF1", "MOTA", "IDSW", "DetA", "AssA")
            )
        )
        tables.append(trk)
    return tables


def predictor_table(res: dict, title: str) -> Table:
    table = Table(title=title, title_justify="left", box=box.SIMPLE)
    for col in ("predictor", "ADE (m)", "FDE (m)", "windows"):
        table.add_column(col, justify="left" if col == "predictor" else "right")
    for name, v in res["predictors"].items():
        table.add_row(name, _f(v["ade_m"]), _f(v["fde_m"]), str(v["windows"]))
    return table
