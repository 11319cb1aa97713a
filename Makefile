# Two entry points: `make run` (set up + main job) and `make test` (set up + tests).
PY ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test test-nojit setup clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# torch first, pinned, so nothing else can pull a CUDA build.
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	$(BIN)/autosearch default-worlds --out data/worlds --preview outputs/previews

test: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q
	OMP_NUM_THREADS=1 NUMBA_DISABLE_JIT=1 $(BIN)/python -m pytest -q -m 'not slow and not jit_only' tests

clean:
	rm -rf $(VENV)
