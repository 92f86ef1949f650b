# Two commands set everything up on a fresh machine:
#   make demo   - virtual environment, install, whole pipeline on the generated demo data
#   make test   - virtual environment, install, the test suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# torch is installed first and pinned: pip takes the CPU wheel on disk instead of a CUDA build.
TORCH ?= torch==2.13.0
# --no-compile: pip would byte-compile all ~15,000 modules of torch, ray and the rest (about 70 s
# on 2 cores); Python compiles the ~4,500 a run imports on first use instead (about 10-15 s,
# once: the .pyc files land in $(VENV), which must stay writable, or every start pays it again).
PIP_INSTALL := $(BIN)/pip install --quiet --no-compile

.PHONY: venv demo quick test bench lint clean

$(BIN)/approach-rl: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(PIP_INSTALL) "$(TORCH)"
	$(PIP_INSTALL) -e ".[dev]"
	touch $@

venv: $(BIN)/approach-rl

demo: venv
	$(BIN)/approach-rl run

quick: venv
	$(BIN)/approach-rl run --quick

# One BLAS/OpenMP thread per worker: two workers on 2 cores with two threads each spin against
# each other (measured on 2026-12-21: 143 s wall and 268 s CPU, against 159 s and 297 s).
test: venv
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q -n 2 --dist loadgroup

bench: venv
	for b in bench/bench_*.py; do $(BIN)/python $$b || exit 1; done

lint: venv
	$(BIN)/ruff check .

clean:
	rm -rf data/processed/* models/*.pt reports/* runs/
