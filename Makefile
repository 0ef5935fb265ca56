# One entry point for this machine: `make setup`, `make test` (the CI command), later `make demo`.
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.requirements.stamp
PACKAGES := group_gp2_interfaces group_gp2 sim_drake fleet
BASE_PATHS := $(wildcard $(PACKAGES))

.PHONY: setup build lint test clean

setup: build

# The venv is rebuilt only when the lock file or the wheel fix changes.
$(STAMP): requirements.txt scripts/fix_ros_wheels.py
	test -x $(PY) || python3 -m venv $(VENV)
	$(VENV)/bin/pip install --disable-pip-version-check -q -r requirements.txt
	$(PY) scripts/fix_ros_wheels.py $(VENV)
	touch $@

build: $(STAMP)
	GP2_ENV_NO_OVERLAY=1 source scripts/env.sh && \
	  colcon --log-base log build --symlink-install --base-paths $(BASE_PATHS) \
	    --event-handlers console_cohesion- summary+ \
	    --cmake-args -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF

lint: $(STAMP)
	$(VENV)/bin/ruff check .

test: setup lint
	source scripts/env.sh && pytest

clean:
	rm -rf build install log
