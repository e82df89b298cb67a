# Droplet Rig: `make demo` runs the main job, `make test` the suite. Both set up what they need.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
RUN_STAMP  := $(VENV)/.installed-run
TEST_STAMP := $(VENV)/.installed-test

.PHONY: setup system venv venv-test firmware warm warm-run demo test check lint bench clean

setup: system venv-test firmware warm

system:
	@bash scripts/install-system-packages.sh

# `make demo` needs the package alone; `make test` adds the test tools and the benchmark peers,
# in one pip run with the package (a second run would build the editable wheel again: ~20 s).
define new_venv
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
endef

$(RUN_STAMP): pyproject.toml
	$(new_venv)
	$(BIN)/python -m pip install -q -e .
	@touch $@

$(TEST_STAMP): pyproject.toml
	$(new_venv)
	$(BIN)/python -m pip install -q -e '.[test,bench]'
	@touch $(RUN_STAMP) $@

venv: system $(RUN_STAMP)

venv-test: system $(TEST_STAMP)

firmware: system
	@if [ -f firmware/Makefile ]; then $(MAKE) --no-print-directory -C firmware all; fi

# Compile the numba kernels into their on-disk cache so a fresh process starts without compiling:
# what `droplet-rig run` uses (warm-run), or everything the tests use (warm).
warm-run: venv
	@$(BIN)/python -m rig.warm --for run

warm: venv-test
	@$(BIN)/python -m rig.warm --for all

demo: system venv firmware warm-run
	@mkdir -p out
	$(BIN)/droplet-rig run --report out/report.json

lint: venv-test
	$(BIN)/ruff check .

# worksteal: a worker that runs out of tests takes queued ones from the other (with the default
# split the invariants' every-frame runs were left to one worker at the end, the other idle)
test: setup lint
	$(BIN)/python -m pytest -n 2 --dist worksteal -q

# The quick subset (tests not marked slow: each under a second), for the desk: 1.5 min on 2 cores.
check: setup lint
	$(BIN)/python -m pytest -n 2 --dist worksteal -q -m "not slow"

bench: setup
	$(BIN)/droplet-rig bench all

clean:
	rm -rf $(VENV) .build firmware/build
