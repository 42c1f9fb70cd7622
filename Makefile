# The README's commands. `make demo` and `make test` set everything up first.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup demo test lint bench static-test field-test resync-figures reorientation-sweep clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Python 3.11 or newer is needed"'
	@$(PYTHON) -m venv $(VENV) 2>/dev/null || { \
	  echo "python venv missing: installing it with apt-get"; \
	  apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null && $(PYTHON) -m venv $(VENV); }
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	@touch $(STAMP)

demo: setup
	$(BIN)/rotmod demo --out out/demo

test: setup lint
	$(BIN)/python -m pytest -q
	$(BIN)/python vcan_tests/guest.py -- $(BIN)/python -m pytest -q -p no:cacheprovider vcan_tests

lint: setup
	$(BIN)/ruff check rotmod module_fw host_stack dbc rotmod_cli tests vcan_tests bench

resync-figures: setup
	$(BIN)/python bench/resync_figures.py

reorientation-sweep: setup
	$(BIN)/python bench/reorientation_sweep.py --seeds 10

bench: setup
	$(BIN)/python bench/bench_core.py
	$(BIN)/python bench/bench_can.py
	$(BIN)/python bench/bench_memory.py

static-test: setup
	$(BIN)/rotmod static-test --seeds 20 --out out/static-test

field-test: setup
	$(BIN)/rotmod field-test --seeds 10 --budget 5 --out out/field-test

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache .hypothesis
