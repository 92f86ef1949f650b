# Two commands set everything up on a fresh machine:
#   make demo   - virtual environment, install, whole pipeline on the generated demo data
#   make test   - virtual environment, install, the test suite
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# torch is installed first and pinned: pip takes the CPU wheel on disk instead of a CUDA build.
TORCH ?= torch==2.13.0

.PHONY: venv demo quick test bench lint clean

$(BIN)/approach-rl: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet "$(TORCH)"
	$(BIN)/pip install --quiet -e ".[dev]"
	touch $@

venv: $(BIN)/approach-rl

demo: venv
	$(BIN)/approach-rl run

quick: venv
	$(BIN)/approach-rl run --quick

test: venv
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup

bench: venv
	for b in bench/bench_*.py; do $(BIN)/python $$b || exit 1; done

lint: venv
	$(BIN)/ruff check .

clean:
	rm -rf data/processed/* models/*.pt reports/* runs/
