# The two commands a new user needs: `make demo` (main job) and `make test`.
# Both install everything on first use (see scripts/setup.sh).
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: demo test test-fast lint mutation setup clean-cache wheelhouse docker-smoke

$(VENV)/.installed: pyproject.toml scripts/setup.sh scripts/setup_vulkan.sh
	bash scripts/setup.sh

setup: $(VENV)/.installed

# The small pipeline (collect, train, supporting set, adapt, evaluate: ~6 min on 2 cores),
# then the heuristic's table and pictures of both hands at their contact points.
demo: $(VENV)/.installed
	$(VENV)/bin/biadapt experiment --config configs/demo.json --run-dir runs/demo
	$(VENV)/bin/biadapt demo --out runs/demo/heuristic --episodes 10

test: $(VENV)/.installed
	$(PY) -m pytest -q tests

# The tests that build no SAPIEN scene and start no server or subprocess (docs/testing.md):
# under two minutes. `make test` (what CI runs) is the whole suite.
FAST := not scene and not server and not subprocess
test-fast: $(VENV)/.installed
	$(PY) -m pytest -q -m "$(FAST)" tests

# Mutation testing of the success criteria and the primitive with the fast tier's harness
# tests (docs/testing.md; tens of minutes on 2 cores, not part of `make test`).
mutation: $(VENV)/.installed
	PY=$(PY) bash scripts/mutation.sh

# Lint (ruff), formatting (ruff format, checked, not applied) and types (mypy); all configured
# in pyproject.toml.
lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

clean-cache:
	rm -rf cache

# Every wheel the Docker image installs, into wheels/, for an offline `docker build
# --build-arg WHEELHOUSE=wheels` (CPU torch 2.13.0 and the server extras).
wheelhouse:
	bash scripts/wheelhouse.sh wheels

# Build the image, run it with a token and a volume, exercise it through the client, stop it
# (minutes: not part of `make test`). Starts a private Docker engine when none answers.
docker-smoke: $(VENV)/.installed
	PYTHON=$(PY) bash scripts/docker_smoke.sh
