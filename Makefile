# pcan-service: two commands on a fresh machine.
#   make serve  - install into .venv and start the service on the demo model + demo map
#   make test   - install into .venv and run the test suite
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PYTEST_ARGS ?=

RUNTIME_VENV := .venv-runtime

.PHONY: serve test lint format install install-runtime clean bench web demo-model

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip setuptools wheel

# Full install (runtime + training + dev tools). torch is pinned to the CPU build on disk.
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e '.[train,dev]'
	touch $(STAMP)

install: $(STAMP)

# The serving half alone (no train extra, no dev tools), as the runtime Docker image has it.
install-runtime:
	$(PY) -m venv $(RUNTIME_VENV)
	$(RUNTIME_VENV)/bin/pip install -q --upgrade pip setuptools wheel
	$(RUNTIME_VENV)/bin/pip install -q .

# Per-stage latency on this machine (bench/stages.py); the other benchmarks: service/docs/figures.md.
bench: $(STAMP)
	$(BIN)/python -m bench.stages

test: $(STAMP)
	@# pytest exit code 5 = no tests collected: that is a failure here, not a pass.
	$(BIN)/python -m pytest $(PYTEST_ARGS); rc=$$?; \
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

serve: $(STAMP)
	$(BIN)/pcan serve --demo

clean:
	rm -rf $(VENV) $(RUNTIME_VENV) .pytest_cache .ruff_cache
