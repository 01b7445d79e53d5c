# greedy-perspectives: `make help` lists the targets.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.DEFAULT_GOAL := help
.PHONY: help install lint test bench demo reproduce readme wheel docker docker-context docker-smoke mutation

help: ## List the targets
	@awk 'BEGIN {FS = ":.*## "} /^[a-zA-Z_-]+:.*## / {printf "  make %-12s %s\n", $$1, $$2}' $(MAKEFILE_LIST)

install: $(STAMP) ## Create .venv and install the package with its test tools (pip install -e '.[dev]')

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e '.[dev]'
	touch $(STAMP)

lint: $(STAMP) ## ruff (style, imports, bugbear) and mypy (types), as configured in pyproject.toml
	$(BIN)/ruff check greedy_perspectives tests
	$(BIN)/mypy greedy_perspectives

test: $(STAMP) ## Run the test suite (real EGL rendering; about 15 minutes on 2 cores)
	$(BIN)/python -m pytest

MUTANTS ?= "greedy_perspectives.camera*" "greedy_perspectives.rewards*" "greedy_perspectives.mdp*" \
	"greedy_perspectives.metrics*" "greedy_perspectives.oracle.core*camera_key*" "greedy_perspectives.oracle.key*code_digest*"

mutation: $(STAMP) ## Mutation testing (mutmut, [tool.mutmut] in pyproject.toml): camera, mdp, metrics, rewards and the cache key with their fast tests (MUTANTS= narrows)
	$(BIN)/python -m pip install -q mutmut
	$(BIN)/mutmut run --max-children 2 $(MUTANTS); $(BIN)/mutmut results

bench: $(STAMP) ## Benchmarks as ratios measured in one run; writes bench.json
	$(BIN)/greedy-perspectives bench all -o bench.json

demo: $(STAMP) ## Split, start configuration 0: 12 runs (both modes, round robin, the authors'-code deviations), a mini report and figures (results/demo)
	$(BIN)/greedy-perspectives reproduce --only split --starts 0 --no-scaling --no-limits --no-exact --no-receding --out results/demo

reproduce: $(STAMP) ## The paper's experiments: results/REPORT.md, tables/, figures/ (resumable)
	$(BIN)/greedy-perspectives reproduce --out results

readme: $(STAMP) ## README.md's results block from results/ (after make reproduce; --check: see docs/cli.md)
	$(BIN)/greedy-perspectives report readme results --write README.md

IMAGE  ?= greedy-perspectives
EXTRAS ?= service

wheel: $(STAMP) ## Build the wheel and sdist into dist/ (python -m build; shaders and scenarios inside)
	rm -f dist/greedy_perspectives-*
	$(BIN)/python -m build --outdir dist .

docker-context: wheel
	rm -rf dist/docker && mkdir -p dist/docker
	cp docker/Dockerfile docker/install.sh dist/greedy_perspectives-*.whl dist/docker/

docker: docker-context ## Build the headless Docker image (needs a Docker engine; IMAGE=, EXTRAS=service,ray adds Ray; docs/docker.md)
	docker build -t $(IMAGE) --build-arg EXTRAS="$(EXTRAS)" dist/docker

docker-smoke: docker-context ## Build the image (podman/buildah or docker) and run doctor and the demo in it; results/docker-smoke (docs/docker.md)
	sh docker/smoke.sh dist/docker $(IMAGE) results/docker-smoke "$(EXTRAS)"
