# greedy-perspectives: `make help` lists the targets.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.DEFAULT_GOAL := help
.PHONY: help install test bench

help: ## List the targets
	@awk 'BEGIN {FS = ":.*## "} /^[a-zA-Z_-]+:.*## / {printf "  make %-12s %s\n", $$1, $$2}' $(MAKEFILE_LIST)

install: $(STAMP) ## Create .venv and install the package with its test tools (pip install -e '.[dev]')

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e '.[dev]'
	touch $(STAMP)

test: $(STAMP) ## Run the test suite (real EGL rendering; a few minutes on 2 cores)
	$(BIN)/python -m pytest

bench: $(STAMP) ## Benchmarks as ratios measured in one run; writes bench.json
	$(BIN)/greedy-perspectives bench all -o bench.json
