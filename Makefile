# Droplet Rig: `make demo` runs the main job, `make test` the suite. Both set up what they need.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
VENV_STAMP := $(VENV)/.installed

.PHONY: setup system venv firmware warm demo test bench clean

setup: system venv firmware warm

system:
	@bash scripts/install-system-packages.sh

$(VENV_STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test,bench]'
	@touch $@

venv: system $(VENV_STAMP)

firmware: system
	@if [ -f firmware/Makefile ]; then $(MAKE) --no-print-directory -C firmware all; fi

# Compile the numba kernels into their on-disk cache so a fresh process starts without compiling.
warm: venv
	@$(BIN)/python -m rig.warm

demo: setup
	$(BIN)/droplet-rig run

test: setup
	$(BIN)/python -m pytest -n 2 -q

bench: setup
	$(BIN)/droplet-rig bench all

clean:
	rm -rf $(VENV) .build firmware/build
