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

# The main job on the shipped default worlds: rebuild them from their sources (the same
# bytes as data/worlds), list them, write previews, run the paper's frontier protocol,
# draw its Fig. 7 and report, and draw a camera-frontier episode.
run: $(STAMP)
	mkdir -p $(OUT) $(OUT)/report
	$(BIN)/autosearch default-worlds --out $(OUT)/worlds --preview $(OUT)/previews --force
	cmp $(OUT)/worlds/subt.h5 data/worlds/subt.h5 && cmp $(OUT)/worlds/procedural.h5 data/worlds/procedural.h5
	$(BIN)/autosearch worlds data/worlds/subt.h5
	$(BIN)/autosearch worlds data/worlds/procedural.h5
	$(BIN)/autosearch eval --config data/configs/paper.yaml --method camera-frontier --out $(OUT)/paper_cfe --force
	$(BIN)/autosearch eval --config data/configs/paper.yaml --method map-frontier --out $(OUT)/paper_mfe --force
	$(BIN)/autosearch plot fig7 $(OUT)/paper_cfe $(OUT)/paper_mfe --out $(OUT)/fig7.png --force
	$(BIN)/autosearch report $(OUT)/paper_cfe $(OUT)/paper_mfe --out $(OUT)/report/REPORT.md --force
	$(BIN)/autosearch view data/worlds/subt.h5 --world urban_circuit_practice_03 --policy camera-frontier --every 5 --out $(OUT)/urban_circuit_practice_03.gif --force

test: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q
	OMP_NUM_THREADS=1 NUMBA_DISABLE_JIT=1 $(BIN)/python -m pytest -q -m 'not slow and not jit_only'

# Rewrite the shipped banks (after a deliberate change to an importer or generator).
data: $(STAMP)
	$(BIN)/autosearch default-worlds --out data/worlds --force

clean:
	rm -rf $(VENV) $(OUT)
