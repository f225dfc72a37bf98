# Two commands for a newcomer: `make run` (the study app) and `make test` (the suite).
# Both create the virtual environment and install everything on first use.

VENV    ?= .venv
PYTHON  ?= python3
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: run test bench install chromium clean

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

test: $(STAMP) chromium
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	for b in bench/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache
