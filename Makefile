# The README's commands. `make demo` and `make test` set everything up first.
SHELL  := /bin/bash
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup demo test test-fast lint bench results static-test field-test resync-figures reorientation-sweep clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "Python 3.11 or newer is needed"'
	@$(PYTHON) -m venv $(VENV) 2>/dev/null || { \
	  echo "python venv missing: installing it with apt-get"; \
	  apt-get update -qq && apt-get install -y -qq python3-venv >/dev/null && $(PYTHON) -m venv $(VENV); }
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	@touch $(STAMP)

CAN ?= virtual  # make demo CAN=socketcan: the demo on vcan0 (in a QEMU guest where the kernel has no CAN)
WID ?= ../shared/data/wid

demo: setup
ifeq ($(strip $(CAN)),socketcan)
	$(BIN)/python vcan_tests/guest.py -- $(BIN)/rotmod demo --interface socketcan --channel vcan0 --out out/demo
else
	$(BIN)/rotmod demo --out out/demo
endif

# the SocketCAN suite (in its emulated guest, mostly waiting on emulation) beside the unit tests: the
# machine's two cores both busy, and the run ten minutes shorter than one after the other
test: setup lint
	@mkdir -p out
	@$(BIN)/python vcan_tests/guest.py -- $(BIN)/python -m pytest -q -p no:cacheprovider vcan_tests \
	  > out/vcan-tests.log 2>&1 & guest=$$!; \
	$(BIN)/python -m pytest -q; unit=$$?; \
	echo "waiting for the SocketCAN suite (vcan_tests/, its output in out/vcan-tests.log)"; \
	wait $$guest; vcan=$$?; cat out/vcan-tests.log; \
	echo "unit and evaluation tests: exit $$unit; SocketCAN suite: exit $$vcan"; \
	test $$unit -eq 0 && test $$vcan -eq 0

test-fast: setup lint
	$(BIN)/python -m pytest -q -m "not evaluation and not slow"

lint: setup
	$(BIN)/ruff check rotmod module_fw host_stack dbc evaluation rotmod_cli tests vcan_tests bench

resync-figures: setup
	$(BIN)/python bench/resync_figures.py

reorientation-sweep: setup
	$(BIN)/python bench/reorientation_sweep.py --seeds 10

bench: setup
	@mkdir -p out/bench
	set -o pipefail; { $(BIN)/python bench/bench_cli.py && $(BIN)/python bench/bench_core.py && \
	  $(BIN)/python bench/bench_can.py && $(BIN)/python bench/bench_memory.py && \
	  $(BIN)/python bench/bench_batch.py; } 2>&1 | tee out/bench/bench.txt

# every figure of docs/results.md (and the README's headline table), measured afresh
results: setup static-test field-test bench
	$(BIN)/python -m evaluation.axle_test out/axle 10
	$(BIN)/python -m evaluation.weave_test out/weave 10
	$(BIN)/rotmod field-test --seeds 10 --sectors 8 --quiet --out out/field-test-sectors
	$(BIN)/rotmod static-test --seeds 20 --sectors 8 --quiet --out out/static-test-sectors
	$(BIN)/rotmod field-test --seeds 10 --road rough --preset xsens-dot --budget 5 --quiet --out out/field-test-rough
	$(BIN)/rotmod field-test --seeds 10 --road rough --preset xsens-dot --budget 5 --route wid --quiet \
	  --out out/field-test-rough-wid
	$(BIN)/rotmod field-test --seeds 10 --preset xsens-dot --quiet --out out/field-test-dot
	for t in trial06 trial10; do $(BIN)/rotmod wid $(WID)/$$t --wheel rear-pair --out out/wid/$$t || exit 1; done
	for t in trial06 trial10; do \
	  $(BIN)/python -m evaluation.wid.damage $(WID)/$$t out/wid-damaged/input/$$t && \
	  $(BIN)/rotmod wid out/wid-damaged/input/$$t --wheel all --out out/wid-damaged/$$t && \
	  $(BIN)/python -m evaluation.wid.damage $(WID)/$$t out/wid-damaged/$$t --sweep || exit 1; done
	$(BIN)/python -m evaluation.results out docs/results.md

static-test: setup
	$(BIN)/rotmod static-test --seeds 20 --quiet --out out/static-test

field-test: setup
	$(BIN)/rotmod field-test --seeds 10 --budget 5 --quiet --out out/field-test

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache .hypothesis
