# The two commands a new user needs: `make demo` (main job) and `make test`.
# Both install everything on first use (see scripts/setup.sh).
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: demo test setup clean-cache

$(VENV)/.installed: pyproject.toml scripts/setup.sh scripts/setup_vulkan.sh
	bash scripts/setup.sh

setup: $(VENV)/.installed

demo: $(VENV)/.installed
	$(VENV)/bin/biadapt demo

test: $(VENV)/.installed
	$(PY) -m pytest -q tests

clean-cache:
	rm -rf cache
