# Two commands for a newcomer: `make run` (the study app) and `make test` (the suite).
# Both create the virtual environment and install everything on first use.

VENV    ?= .venv
PYTHON  ?= python3
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: run test lint bench install chromium clean

install: $(STAMP)

# torch first, pinned to the CPU build these machines carry; then the project and its test extra.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

chromium:
	@bash scripts/ensure-chromium.sh

run: $(STAMP)
	$(BIN)/legible serve

test: $(STAMP) chromium lint
	$(BIN)/python -m pytest -q

# ruff on the whole tree and mypy (both configured in pyproject.toml) on every package.
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy robot study planners app

bench: $(STAMP)
	for b in bench/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache
