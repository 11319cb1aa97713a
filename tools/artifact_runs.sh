#!/usr/bin/env bash
# The runs behind docs/results' artifact entries: every frontier method, both oracles
# and random actions on three SubT courses (urban_circuit_practice_03, urban_circuit_01,
# tunnel_circuit_practice_01: 20 artifacts each), 16 episodes per world from random
# starts (the same starts for every method), alpha as the paper (CFE 0.25-0.75, MFE
# 0-1), 1000 steps (500 s); CFE and MFE for an hour, as a SubT run lasted; then the
# artifacts figures, the head to head and a report.
#
#   tools/artifact_runs.sh [RUNS]        # default runs/ (ignored by git)
#
# One eval at a time with one numba thread (the machine is shared); an existing run is
# kept, so an interrupted study resumes where it stopped. 470,000 env-steps: about 15
# minutes on 2 shared cores. PY=... picks the interpreter.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
RUNS=${1:-runs}
A=$RUNS/artifacts
mkdir -p "$A" "$RUNS/figures"
export OMP_NUM_THREADS=1

WORLDS=(--world urban_circuit_practice_03 --world urban_circuit_01 --world tunnel_circuit_practice_01)
for m in camera-frontier map-frontier oracle-camera-frontier oracle-map-frontier random; do
    if [[ -f $A/$m/manifest.json ]]; then echo "kept $A/$m"; continue; fi
    $PY cli.py eval --config data/configs/paper.yaml --method "$m" "${WORLDS[@]}" --episodes 16 --envs 16 \
        --random-start --threads 1 --out "$A/$m"
done

# A SubT Challenge run lasted an hour: CFE and MFE for 7200 steps (3600 s) on
# urban_circuit_practice_03, the same 16 random starts.
for m in camera-frontier map-frontier; do
    if [[ -f $A/hour_$m/manifest.json ]]; then echo "kept $A/hour_$m"; continue; fi
    $PY cli.py eval --config data/configs/paper.yaml --method "$m" --world urban_circuit_practice_03 --episodes 16 \
        --envs 16 --random-start --max-steps 7200 --threads 1 --out "$A/hour_$m"
done

if [[ ${RUNS_ONLY:-0} == 1 ]]; then exit 0; fi
$PY cli.py plot artifacts "$A"/camera-frontier "$A"/map-frontier "$A"/oracle-camera-frontier \
    "$A"/oracle-map-frontier "$A"/random --out "$RUNS/figures/artifacts.png" --force
$PY cli.py plot artifacts "$A"/hour_camera-frontier "$A"/hour_map-frontier --out "$RUNS/figures/artifacts_hour.png" \
    --force
$PY cli.py plot compare "$A"/camera-frontier "$A"/map-frontier "$A"/oracle-camera-frontier \
    "$A"/oracle-map-frontier "$A"/random --out "$RUNS/figures/artifacts_compare.png" --force
$PY cli.py report "$A"/camera-frontier "$A"/map-frontier "$A"/oracle-camera-frontier "$A"/oracle-map-frontier \
    "$A"/random --out "$RUNS/artifacts_report/REPORT.md" --force
