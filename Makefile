# Two entry points: `make run` (set up + main job) and `make test` (set up + tests).
PY ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= outputs

.PHONY: run test setup data clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# torch first, pinned, so nothing else can pull a CUDA build.
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

# The main job on the shipped default worlds: the whole study at the smoke budget
# (worlds rebuilt from their sources, Fig. 7 runs, frontier rollouts, BC warm start and
# PPO, held-out evaluations of every method, figures, REPORT.md) in $(OUT)/smoke; a
# rerun continues it. Then the rebuilt banks are checked against data/worlds and one
# camera-frontier episode is drawn.
run: $(STAMP)
	mkdir -p $(OUT)
	$(BIN)/autosearch reproduce --budget smoke --out $(OUT)/smoke
	cmp $(OUT)/smoke/worlds/subt.h5 data/worlds/subt.h5 && cmp $(OUT)/smoke/worlds/procedural.h5 data/worlds/procedural.h5
	$(BIN)/autosearch worlds data/worlds/subt.h5
	$(BIN)/autosearch view data/worlds/subt.h5 --world urban_circuit_practice_03 --policy camera-frontier --every 5 --out $(OUT)/urban_circuit_practice_03.gif --force

test: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q
	OMP_NUM_THREADS=1 NUMBA_DISABLE_JIT=1 $(BIN)/python -m pytest -q -m 'not slow and not jit_only'

# Rewrite the shipped banks (after a deliberate change to an importer or generator).
data: $(STAMP)
	$(BIN)/autosearch default-worlds --out data/worlds --force

clean:
	rm -rf $(VENV) $(OUT)
