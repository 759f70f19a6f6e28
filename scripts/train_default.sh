#!/usr/bin/env bash
# Train the shipped MonoTransmotion checkpoint and every model of the results table, from scratch,
# on this machine's CPU (1 h 40 min on 2 cores here before stages LK and P, which add about
# 20 min), then store the weights and rebuild the table.
#
#   scripts/train_default.sh [RUNS_DIR]      # default: runs/train (git-ignored)
#
# Every step is deterministic for its seed. Jobs run two at a time with one torch thread each
# (on 2 cores that is faster than one job with two threads). The localizers of the L_dir ablation
# get the same budget: L_EPOCHS at LR, then L_EPOCHS more at LR/2 from the first stage's best.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
runs=${1:-$root/runs/train}
data=$runs/synth
bin=${MTVIDEO_VENV:-$root/.venv}/bin
mkdir -p "$runs"

N=${N:-50000}
L_EPOCHS=${L_EPOCHS:-4}
T_EPOCHS=${T_EPOCHS:-6}
LT_EPOCHS=${LT_EPOCHS:-2}
LAMBDA_DIR=${LAMBDA_DIR:-0.2}
CLEAN=${CLEAN:-0.5}  # share of each T / LT batch fed true tracks (the predictor must serve both)
SHARED=$root/../shared/data
ETH_UCY=${ETH_UCY:-$SHARED/eth_ucy}
# the shipped localizer saw KITTI (stage LK); KITTI= (empty) leaves it out
KITTI=${KITTI-$SHARED/kitti_pifpaf/train.json}
mt=("$bin/mtvideo" train)
common=(--data "$data" --seed 1 --overwrite --threads 1)

[[ -f $data/meta.json ]] || "$bin/mtvideo" synth --out "$data" --n "$N" --seed 2026 --workers 2

localizer() {  # name, extra options...
    local name=$1
    shift
    "${mt[@]}" localizer "${common[@]}" --out "$runs/$name.a.pt" --epochs "$L_EPOCHS" \
        --batch-size 128 --lr 1e-3 "$@" > "$runs/$name.log" 2>&1
    "${mt[@]}" localizer "${common[@]}" --init "$runs/$name.a.pt" --out "$runs/$name.pt" \
        --epochs "$L_EPOCHS" --batch-size 128 --lr 5e-4 "$@" >> "$runs/$name.log" 2>&1
}

# Stage L: MT with and without the directional loss.
localizer L_dir --lambda-dir "$LAMBDA_DIR" &
localizer L_nodir --lambda-dir 0 &
wait
# Stage T on the frozen MT localizer, beside the single-frame MonoLoco baseline.
"${mt[@]}" predictor "${common[@]}" --init "$runs/L_dir.pt" --out "$runs/T.pt" \
    --epochs "$T_EPOCHS" --batch-size 32 --lr 1e-4 --clean-fraction "$CLEAN" > "$runs/T.log" 2>&1 &
localizer L_monoloco --localizer monoloco --lambda-dir 0 &
wait
# Stage LT (joint, end to end): from L->T (the shipped model) and from L alone.
"${mt[@]}" joint "${common[@]}" --init "$runs/T.pt" --out "$runs/LT.pt" \
    --epochs "$LT_EPOCHS" --batch-size 32 --lambda-dir "$LAMBDA_DIR" --clean-fraction "$CLEAN" \
    > "$runs/LT.log" 2>&1 &
"${mt[@]}" joint "${common[@]}" --init "$runs/L_dir.pt" --out "$runs/LT_from_L.pt" \
    --epochs "$LT_EPOCHS" --batch-size 32 --lambda-dir "$LAMBDA_DIR" --clean-fraction "$CLEAN" \
    > "$runs/LT_from_L.log" 2>&1 &
wait
# Stage LK (with KITTI=path/to/train.json): the LT localizer fine-tuned on what the pipeline
# feeds it: OpenPifpaf's keypoint rule, lower bodies hidden in 15 % of the sequences, and KITTI's
# real frames (mirrored too) beside the first 6000 training sequences; one epoch. Five more runs
# leave one fold of KITTI's images out each, for the out-of-fold number
# (`mtvideo evaluate --data $KITTI --model $runs/LK.fI.pt --fold I/5`).
if [[ -n ${KITTI:-} ]]; then
    "$bin/python" - "$data" "$runs/synth6k" <<'PY'
import sys
import numpy as np
from mtvideo.model.data import read_dataset, read_meta, write_dataset
src, dst = sys.argv[1:]
train, val = read_dataset(src, "train"), read_dataset(src, "val")
meta = {"generator": f"first 6000 train / 500 val sequences of {src}", "source_meta": read_meta(src)}
write_dataset(dst, {"train": train[np.arange(6000)], "val": val[np.arange(500)]}, meta=meta)
PY
    lk=(--data "$runs/synth6k" --init "$runs/LT.pt" --epochs 1 --batch-size 128 --lr 2e-4
        --lambda-dir "$LAMBDA_DIR" --keypoint-rule openpifpaf --occlude-fraction 0.15
        --extra-data "$KITTI" --extra-repeat 10 --seed 1 --threads 1 --overwrite)
    "${mt[@]}" localizer "${lk[@]}" --out "$runs/LK.pt" > "$runs/LK.log" 2>&1 &
    for i in 1 2 3 4 5; do
        "${mt[@]}" localizer "${lk[@]}" --hold-out-fold "$i/5" --out "$runs/LK.f$i.pt" \
            > "$runs/LK.f$i.log" 2>&1 &
        (( i % 2 )) || wait
    done
    wait
    # Stage LK2: a second pass from LK (fold I from LK.fI) with KITTI weighted 4x (40 copies
    # beside the 6000 sequences: KITTI's people are a few percent smaller in metres than the
    # simulator's, which one light pass left as a +4 % distance bias) and a tenth of the
    # sequences cut to their 1-8 most confident keypoints (--sparse-fraction), under the
    # keypoint rule with its floor (mtvideo/pose/rule.py); one epoch. 25 copies kept more of the
    # simulator's far people but fitted KITTI less well out of fold (1.56 against 1.45 m).
    lk2=("${lk[@]}" --extra-repeat 40 --sparse-fraction 0.1)
    "${mt[@]}" localizer "${lk2[@]}" --init "$runs/LK.pt" --out "$runs/LK2.pt" \
        > "$runs/LK2.log" 2>&1 &
    for i in 1 2 3 4 5; do
        "${mt[@]}" localizer "${lk2[@]}" --init "$runs/LK.f$i.pt" --hold-out-fold "$i/5" \
            --out "$runs/LK2.f$i.pt" > "$runs/LK2.f$i.log" 2>&1 &
        (( i % 2 )) && wait
    done
    wait
fi
# Stage P: the shipped, noise-aware predictor, trained on real ETH/UCY motion with known noise,
# beside the localizer of LK2 (or of LT without KITTI). The shipped file is this one.
loc=$runs/LT.pt
[[ -n ${KITTI:-} ]] && loc=$runs/LK2.pt
"$bin/python" "$root/scripts/train_predictor.py" --localizer "$loc" --out "$runs/MT.pt" \
    --eth-ucy "$ETH_UCY" > "$runs/P.log" 2>&1
ship=("$runs/MT.pt")
# YOLO keypoints keep the localizer of LK: LK2 (tuned harder on real OpenPifpaf keypoints)
# places the example clip's YOLO people 7 % too far against LK's 6 % (docs/model.md)
[[ -n ${KITTI:-} ]] && ship+=(--backend-localizer "yolo=$runs/LK.pt")
"$bin/python" "$root/scripts/ship_model.py" "${ship[@]}"
"$bin/python" "$root/benchmarks/results.py" --data "$data" --runs "$runs"
