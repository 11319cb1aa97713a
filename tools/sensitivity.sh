#!/usr/bin/env bash
# The runs behind docs/results' sensitivity entry and docs/figures/: the CFE/MFE study
# over LiDAR range (100, 30, 10, 5 m), beam count (36, 360) and world type, the paper's frontier protocol
# (Fig. 7), oracle and random baselines, then the figures and the report.
#
#   tools/sensitivity.sh [RUNS]        # default runs/ (ignored by git)
#
# One eval at a time with one numba thread (the machine is shared); an existing run
# is kept, so an interrupted study resumes where it stopped. About 2 million
# env-steps: about 30 minutes on 2 shared cores (the 360-beam runs are the slow
# ones). PY=... picks the interpreter.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
RUNS=${1:-runs}
S=$RUNS/sensitivity
mkdir -p "$S" "$RUNS/figures" "$RUNS/report"
export OMP_NUM_THREADS=1

SUBT=(--worlds data/worlds/subt.h5 --world urban_circuit_practice_03 --world urban_circuit_01
      --world urban_circuit_05 --world tunnel_circuit_practice_01 --world tunnel_circuit_practice_03)
PROC=(--worlds data/worlds/procedural.h5 --world urban200_test_001 --world urban300_test_001
      --world tunnel200_test_001 --world tunnel300_test_001)

ev() {  # ev OUT ARGS...: one evaluation unless its run folder is there
    local out=$1; shift
    if [[ -f $out/manifest.json ]]; then echo "kept $out"; return; fi
    $PY cli.py eval --threads 1 --out "$out" "$@"
}

for r in 100 30 10 5; do
    for m in camera-frontier map-frontier; do
        ev "$S/lidar${r}_${m}_subt" --config "data/configs/lidar_${r}m.yaml" --method "$m" "${SUBT[@]}"
        ev "$S/lidar${r}_${m}_proc" --config "data/configs/lidar_${r}m.yaml" --method "$m" "${PROC[@]}"
    done
done
# A dense scan (360 beams instead of 36): does a LiDAR that maps rooms from their door
# send the map frontier past them?
for r in 100 30; do
    for m in camera-frontier map-frontier; do
        ev "$S/lidar${r}b360_${m}_subt" --config "data/configs/lidar_${r}m_360beams.yaml" --method "$m" "${SUBT[@]}"
        ev "$S/lidar${r}b360_${m}_proc" --config "data/configs/lidar_${r}m_360beams.yaml" --method "$m" "${PROC[@]}"
    done
done
for m in oracle-camera-frontier random; do
    ev "$S/lidar100_${m}_subt" --config data/configs/lidar_100m.yaml --method "$m" "${SUBT[@]}"
    ev "$S/lidar100_${m}_proc" --config data/configs/lidar_100m.yaml --method "$m" "${PROC[@]}"
done
# The paper's protocol (urban_circuit_practice_03, the world's start, 64 episodes).
ev "$RUNS/paper_cfe" --config data/configs/paper.yaml --method camera-frontier
ev "$RUNS/paper_mfe" --config data/configs/paper.yaml --method map-frontier
ev "$RUNS/paper_oracle" --config data/configs/paper.yaml --method oracle-camera-frontier
ev "$RUNS/paper_random" --config data/configs/paper.yaml --method random

if [[ ${RUNS_ONLY:-0} == 1 ]]; then exit 0; fi
$PY cli.py plot fig7 "$RUNS/paper_cfe" "$RUNS/paper_mfe" --out "$RUNS/figures/fig7.png" --force
$PY cli.py plot sensitivity "$S"/lidar*_camera-frontier_* "$S"/lidar*_map-frontier_* \
    --out "$RUNS/figures/sensitivity.png" --force
$PY cli.py plot compare "$S"/lidar100_*_subt "$S"/lidar100_*_proc --out "$RUNS/figures/compare.png" --force
$PY cli.py report "$RUNS/paper_cfe" "$RUNS/paper_mfe" "$RUNS/paper_oracle" "$RUNS/paper_random" "$S"/lidar*_* \
    --out "$RUNS/report/REPORT.md" --force
