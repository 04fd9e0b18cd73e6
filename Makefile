# pcan-service: two commands on a fresh machine.
#   make serve  - install the serving half into .venv and start the service on the demo model + maps
#   make test   - install everything (serving + training + dev tools) into .venv and run the tests
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
PYTEST_ARGS ?=
# Test processes (pytest-xdist, one test file per process at a time; 0 = in this process).
# 2 = CI's two cores: the suite took 25 min in one process on a 2-core Zen 3.
PYTEST_WORKERS ?= 2
SERVE_ARGS ?=
PIP_QUIET ?= -q

# Two installs share .venv, each with a stamp keyed on pyproject.toml:
#   STAMP          runtime + train + dev extras (make test, lint, bench, web, demo-model)
#   RUNTIME_STAMP  the runtime (serving) dependencies alone (make serve): no torch, no dev tools
# The full install is a superset, so it sets both stamps; `make serve` on a venv whose full install
# is current runs no pip at all, and a serving install only adds what pyproject.toml's base
# dependencies lack (pip's only-if-needed), so neither order removes what the other installed.
# Measured on fresh clones (AMD EPYC, 2 shared cores, wheels from the local index): the serving
# install 991 MB in 44-60 s, the full one 2.4 GB in 1 min 52 s (1 min 5 s to add the extras after).
STAMP := $(VENV)/.installed
RUNTIME_STAMP := $(VENV)/.installed-runtime
RUNTIME_SIZE := about 1.0 GB
FULL_SIZE := about 2.4 GB

RUNTIME_VENV := .venv-runtime

.PHONY: serve test lint format install install-serve install-runtime clean bench web demo-model

$(BIN)/python:
	@echo "creating $(VENV) ($(PY) -m venv): first start"
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip setuptools wheel

# Full install (runtime + training + dev tools). torch is pinned to the CPU build on disk.
$(STAMP): pyproject.toml | $(BIN)/python
	@if [ -e $@ ]; then why="pyproject.toml changed since the last install"; \
	elif [ -e $(RUNTIME_STAMP) ]; then why="the tests need the training and dev extras, which make serve leaves out"; \
	else why="first install"; fi; \
	echo "installing the runtime, training and dev dependencies into $(VENV): $$why, $(FULL_SIZE) with torch (CPU build)"
	@t0=$$(date +%s); $(BIN)/pip install $(PIP_QUIET) -e '.[train,dev]' \
	  && echo "installed in $$(( $$(date +%s) - t0 )) s"
	@touch $@ $(RUNTIME_STAMP)

# The serving half: the base dependencies of pyproject.toml, editable, no extras.
$(RUNTIME_STAMP): pyproject.toml | $(BIN)/python
	@if [ $(STAMP) -nt pyproject.toml ]; then exit 0; fi; \
	if [ -e $@ ] || [ -e $(STAMP) ]; then why="pyproject.toml changed since the last install"; \
	else why="first start"; fi; \
	echo "installing the runtime (serving) dependencies into $(VENV): $$why, $(RUNTIME_SIZE), no torch or dev tools (make test adds those)"; \
	t0=$$(date +%s); $(BIN)/pip install $(PIP_QUIET) -e . \
	  && echo "installed in $$(( $$(date +%s) - t0 )) s"
	@touch $@

install: $(STAMP)

install-serve: $(RUNTIME_STAMP)

# The serving half alone in its own venv (not editable), as the runtime Docker image has it.
install-runtime:
	$(PY) -m venv $(RUNTIME_VENV)
	$(RUNTIME_VENV)/bin/pip install -q --upgrade pip setuptools wheel
	$(RUNTIME_VENV)/bin/pip install -q .

# Per-stage latency on this machine (bench/stages.py); the other benchmarks: service/docs/figures.md.
bench: $(STAMP)
	$(BIN)/python -m bench.stages

test: $(STAMP)
	@# pytest exit code 5 = no tests collected: that is a failure here, not a pass.
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile $(PYTEST_ARGS); rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "ERROR: pytest collected no tests" >&2; exit 1; fi; exit $$rc

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

# The web page's bundle, committed: service/api/static/ui/app.js from web/src (npm: three.js,
# esbuild). Only needed after changing web/; the service itself never runs npm.
web: $(STAMP)
	cd web && npm ci --no-audit --no-fund && npm run build
	$(BIN)/python web/record_bundle.py

# Rebuild the shipped demo model from its committed recipe (CPU, one torch thread, ~2 h on 2
# cores): towns, PointNetVLAD pretrain, graft, attention head, export, then the check against
# service/model/demo/model.onnx (byte-identical, or descriptor cosine >= 0.9999). Resumable.
DEMO_WORK ?= runs/demo-model
demo-model: $(STAMP)
	$(BIN)/pcan train model_export/recipes/demo_model.json --work $(DEMO_WORK)

# SERVE_ARGS: more `pcan serve` options, e.g. make serve SERVE_ARGS='--port 8010'
serve: $(RUNTIME_STAMP)
	$(BIN)/pcan serve --demo $(SERVE_ARGS)

clean:
	rm -rf $(VENV) $(RUNTIME_VENV) .pytest_cache .ruff_cache
