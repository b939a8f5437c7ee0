# drake-place: `make demo` and `make test` are the only two set-up steps a user needs.
# Each creates .venv when missing, installs the system libraries it needs when missing
# (libusb-1.0-0 for open3d, libegl1 for headless VTK rendering), installs the package, then runs.

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.drake-place-installed
ARGS ?=
PYTEST_ARGS ?=

# apt-get needs root; use sudo where we are not root and it is there.
SUDO := $(shell if [ "$$(id -u)" != "0" ] && command -v sudo >/dev/null 2>&1; then echo sudo; fi)

.PHONY: demo test test-slow bench lint format setup system-deps clean experiments experiments-ci

demo: setup
	$(VENV)/bin/drake-place demo $(ARGS)

# The browser tests (real headless Chromium) are part of it: browser-deps installs Chromium.
test: setup browser-deps
	$(PY) -m pytest -m "not slow" $(PYTEST_ARGS)

test-slow: setup
	$(PY) -m pytest -m "slow" $(PYTEST_ARGS)

# The paper's robot experiments in full (hours on 2 cores; resumable, records in out/experiments).
experiments: setup
	$(VENV)/bin/drake-place experiment table3 --json out/experiments/table3.json \
	  --markdown out/experiments/table3.md
	$(VENV)/bin/drake-place experiment table7 --json out/experiments/table7.json \
	  --markdown out/experiments/table7.md
	$(VENV)/bin/drake-place experiment loading --json out/experiments/loading.json \
	  --markdown out/experiments/loading.md

# Their 1-trial CI version: 3 cells of Table III (NENO models trained on the small table3_ci
# spec), a Table VII scene and the 6 loading tasks on their first objects.
CI_OUT := out/ci
experiments-ci: setup
	$(VENV)/bin/drake-place experiment table3 --trials 1 --no-progress \
	  --cells plate@rack1,martini@stemware,bowl@flat --dataset table3_ci \
	  --records $(CI_OUT)/table3.jsonl --json $(CI_OUT)/table3.json --markdown $(CI_OUT)/table3.md
	$(VENV)/bin/drake-place experiment table7 --no-progress --scenes office_2 \
	  --max-objects 6 --records $(CI_OUT)/table7.jsonl --json $(CI_OUT)/table7.json \
	  --markdown $(CI_OUT)/table7.md
	$(VENV)/bin/drake-place experiment loading --no-progress --max-objects 3 \
	  --records $(CI_OUT)/loading.jsonl --json $(CI_OUT)/loading.json \
	  --markdown $(CI_OUT)/loading.md

bench: setup
	$(PY) -m benchmarks.run $(ARGS)

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: setup
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

setup: system-deps $(STAMP)

# Installs a Debian package only when the shared library it provides is missing.
system-deps:
	@missing=""; \
	ldconfig -p | grep -q 'libusb-1.0.so.0' || missing="$$missing libusb-1.0-0"; \
	ldconfig -p | grep -q 'libEGL.so.1' || missing="$$missing libegl1"; \
	if [ -n "$$missing" ]; then \
	  echo "Installing system packages:$$missing"; \
	  $(SUDO) apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq --no-install-recommends $$missing; \
	fi

# Debian's chromium for the browser tests (tests/test_browser.py), only when no Chromium is on
# PATH: about 120 MB to download, 400 MB installed. Playwright (a Python dependency) drives it;
# `playwright install` (a browser download of Playwright's own) is not needed.
.PHONY: browser-deps test-browser
browser-deps:
	@if ! command -v chromium >/dev/null 2>&1 && ! command -v chromium-browser >/dev/null 2>&1 \
	    && ! command -v google-chrome >/dev/null 2>&1; then \
	  echo "Installing system packages: chromium"; \
	  $(SUDO) apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq --no-install-recommends chromium; \
	fi

# Written Meshcat pages opened in headless Chromium (they also run in `make test` when Chromium
# is installed, and are skipped when it is not).
test-browser: setup browser-deps
	$(PY) -m pytest -m browser $(PYTEST_ARGS)

$(STAMP): pyproject.toml
	@[ -x $(PY) ] || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	$(PY) -m drake_place.features.stability_features
	@touch $(STAMP)

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache

# The shipped default placement model, drake_place/models/default_model.npz (see the README
# there), reproduced exactly: the shared-sparsity stability SVM on the single-object dataset
# (600 placements per pair) and the polynomial semantic SVM on the semantic dataset, also taught
# every pair as 3 views of a scene's Kinects see it (--semantic-perceived-views 3), both
# Platt-calibrated into log-probabilities. Builds both datasets into out/datasets/ first
# (resumable; about 20 min on 2 cores) and perceives the library's assets once (cached beside
# the semantic dataset), unless SINGLE_OBJECT and SEMANTIC name built dataset folders.
SINGLE_OBJECT ?= single_object
SEMANTIC ?= semantic
.PHONY: default-model
default-model: setup
	$(VENV)/bin/drake-place train $(SINGLE_OBJECT) --placements-per-pair 600 --workers 2 \
	  --semantic $(SEMANTIC) --model shared --kernel linear --C 1 --lambda-s 1 --lambda-b 10 \
	  --semantic-kernel poly --semantic-C 1 --seed 0 --calibrate --semantic-perceived-views 3 \
	  --out drake_place/models/default_model.npz --json out/default_model.json
