#!/usr/bin/env bash
# Fig. 8 from short real training runs (data/configs/train_smoke.yaml, 300 PPO
# iterations): from scratch and warm-started by behaviour cloning on camera-frontier
# rollouts, with CFE and MFE evaluations of the same simulator on the 100 m train
# worlds as references. About 15 minutes on 2 shared cores; one job at a time; an
# existing output is kept.
#
#   tools/fig8_runs.sh [RUNS]          # default runs/ (ignored by git)
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
RUNS=${1:-runs}
P=data/configs/warm_start_smoke.yaml
mkdir -p "$RUNS/figures"
export OMP_NUM_THREADS=1
have() { [[ -f $1/manifest.json || -f $1/data/metadata.json ]] && echo "kept $1"; }

have "$RUNS/cfe_smoke_dataset" || $PY cli.py collect --config $P --method camera-frontier --episodes 192 \
    --threads 1 --out "$RUNS/cfe_smoke_dataset"
have "$RUNS/train_scratch" || $PY cli.py train --config data/configs/train_smoke.yaml --iterations 300 \
    --threads 1 --torch-threads 1 --out "$RUNS/train_scratch"
have "$RUNS/train_warm" || $PY cli.py train --config data/configs/train_smoke.yaml --iterations 300 \
    --warm-start "$RUNS/cfe_smoke_dataset" --threads 1 --torch-threads 1 --out "$RUNS/train_warm"
for m in camera-frontier map-frontier; do
    have "$RUNS/smoke_ref_$m" || $PY cli.py eval --config $P --method $m --threads 1 --out "$RUNS/smoke_ref_$m"
done
$PY cli.py plot fig8 "$RUNS/train_warm" "$RUNS/train_scratch" --window 200 \
    --reference "$RUNS/smoke_ref_camera-frontier" --reference "$RUNS/smoke_ref_map-frontier" \
    --out "$RUNS/figures/fig8.png" --force
