#!/usr/bin/env bash
# Train the shipped MonoTransmotion checkpoint and every model of the results table, from scratch,
# on this machine's CPU (about 2 hours on 2 cores), then store the weights and rebuild the table.
#
#   scripts/train_default.sh [RUNS_DIR]      # default: runs/train (git-ignored)
#
# Every step is deterministic for its seed. The two localizers of the L_dir ablation train side by
# side with one thread each and the same budget.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
runs=${1:-$root/runs/train}
data=$runs/synth
bin=${MTVIDEO_VENV:-$root/.venv}/bin
mkdir -p "$runs"

L_EPOCHS=${L_EPOCHS:-4}
T_EPOCHS=${T_EPOCHS:-3}
LT_EPOCHS=${LT_EPOCHS:-1}

[[ -f $data/meta.json ]] || "$bin/mtvideo" synth --out "$data" --n 50000 --seed 2026 --workers 2

common=(--data "$data" --seed 0 --overwrite)
# Stage L: MT with and without the directional loss, and the single-frame MonoLoco baseline.
"$bin/mtvideo" train localizer "${common[@]}" --out "$runs/L_dir.pt" --epochs "$L_EPOCHS" \
    --batch-size 128 --lr 1e-3 --lambda-dir 0.05 --threads 1 > "$runs/L_dir.log" 2>&1 &
"$bin/mtvideo" train localizer "${common[@]}" --out "$runs/L_nodir.pt" --epochs "$L_EPOCHS" \
    --batch-size 128 --lr 1e-3 --lambda-dir 0 --threads 1 > "$runs/L_nodir.log" 2>&1 &
wait
"$bin/mtvideo" train localizer "${common[@]}" --out "$runs/L_monoloco.pt" --localizer monoloco \
    --epochs "$L_EPOCHS" --batch-size 128 --lr 1e-3 --lambda-dir 0 > "$runs/L_monoloco.log" 2>&1
# Stage T on the frozen localizer, then LT (joint, end to end) from L→T and from L alone.
"$bin/mtvideo" train predictor "${common[@]}" --init "$runs/L_dir.pt" --out "$runs/T.pt" \
    --epochs "$T_EPOCHS" --batch-size 32 --lr 1e-4 > "$runs/T.log" 2>&1
"$bin/mtvideo" train joint "${common[@]}" --init "$runs/T.pt" --out "$runs/LT.pt" \
    --epochs "$LT_EPOCHS" --batch-size 32 --threads 1 > "$runs/LT.log" 2>&1 &
"$bin/mtvideo" train joint "${common[@]}" --init "$runs/L_dir.pt" --out "$runs/LT_from_L.pt" \
    --epochs "$LT_EPOCHS" --batch-size 32 --threads 1 > "$runs/LT_from_L.log" 2>&1 &
wait
"$bin/python" "$root/scripts/ship_model.py" "$runs/LT.pt"
"$bin/python" "$root/benchmarks/results.py" --data "$data" --runs "$runs"
