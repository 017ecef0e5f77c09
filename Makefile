# Two entry points for a fresh machine: `make demo` (set up, run the main job) and `make test`;
# `make test-fast` runs the tests that start no processes (under a minute).
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
export MUJOCO_GL ?= egl

$(BIN)/.installed: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[sim,test,bayes]'
	touch $@

.PHONY: setup system-packages browser-packages demo test test-fast lint compose-check
setup: system-packages browser-packages $(BIN)/.installed

# the Debian packages offscreen rendering needs, and Chromium and its driver for the dashboard's browser
# test (tests/test_dashboard_browser.py): installed if missing (as root; else it says what to run)
system-packages:
	sh deploy/system-packages.sh rendering

browser-packages:
	sh deploy/system-packages.sh browser

demo: setup
	$(BIN)/basestation evolve --agents 2 --generations 8

test: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/pytest -q --durations=15

test-fast: setup
	$(BIN)/pytest -q -m "not slow"

lint: setup
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

# The compose demo in real containers with podman (README, Docker compose demo): installs podman, runc and
# debootstrap (as root), podman-compose into .venv, builds the image on a Debian base made here, runs both
# compose files with three agents and checks their runs. Not in `make test`: minutes, and root.
compose-check: setup
	sh deploy/system-packages.sh containers
	$(BIN)/pip install --quiet 'podman-compose>=1.1'
	bash deploy/check_compose.sh
