# Two entry points for a fresh machine: `make demo` (set up, run the main job) and `make test`;
# `make test-fast` runs the tests that start no processes (under a minute).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
export MUJOCO_GL ?= egl

$(BIN)/.installed: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[sim,test]'
	touch $@

.PHONY: setup system-packages demo test test-fast lint
setup: system-packages $(BIN)/.installed

# the Debian packages offscreen rendering needs, installed if missing (as root; else it says what to run)
system-packages:
	sh deploy/system-packages.sh

demo: setup
	$(BIN)/basestation evolve --agents 2 --generations 8

test: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/pytest -q

test-fast: setup
	$(BIN)/pytest -q -m "not slow"

lint: setup
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .
