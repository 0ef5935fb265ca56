# One entry point for this machine: `make setup`, `make test` (the CI command), later `make demo`.
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.requirements.stamp
PACKAGES := group_gp2_interfaces fleet_interfaces sim_drake_msgs group_gp2 sim_drake fleet devkit
BASE_PATHS := $(wildcard $(PACKAGES))
# tf2_msgs has no PyPI wheel: also build sim_drake's vendored TFMessage (sim_drake/vendor/README.md)
# unless a tf2_msgs from outside this repository is importable, e.g. from a ROS install.
TF2_MSGS_VENDOR = $(shell $(PY) -c "import os, tf2_msgs; raise SystemExit(os.path.realpath(tf2_msgs.__file__).startswith(os.path.realpath('.') + os.sep))" >/dev/null 2>&1 || echo sim_drake/vendor/tf2_msgs)

.PHONY: setup build bagcheck browser lint test clean

setup: build bagcheck browser

# The venv is rebuilt only when the lock file or the wheel fix changes. uv (pinned in the lock)
# installs the lock in about 10 s where pip took about 60 s; copies, not hard links into uv's
# cache, because fix_ros_wheels.py edits installed files; and compiled to bytecode at install as
# pip does: where PYTHONDONTWRITEBYTECODE is set (this machine) Python never writes a .pyc, and
# without them every process compiled what it imported again (measured: twice the suite's CPU).
$(STAMP): requirements.txt scripts/fix_ros_wheels.py
	test -x $(PY) || python3 -m venv $(VENV)
	$(VENV)/bin/pip install --disable-pip-version-check -q "$$(grep '^uv==' requirements.txt)"
	$(VENV)/bin/uv pip install -q --link-mode=copy --compile-bytecode --python $(PY) \
	  -r requirements.txt
	$(PY) scripts/fix_ros_wheels.py $(VENV)
	touch $@

build: $(STAMP)
	GP2_ENV_NO_OVERLAY=1 source scripts/env.sh && \
	  colcon --log-base log build --symlink-install --base-paths $(BASE_PATHS) $(TF2_MSGS_VENDOR) \
	    --event-handlers console_cohesion- summary+ \
	    --cmake-args -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF

# Foxglove's own MCAP/ROS 2 readers (npm), for tests/test_bag_foxglove.py; skipped without npm.
BAGCHECK := devkit/bagcheck
bagcheck:
	@if command -v npm >/dev/null 2>&1; then \
	  test $(BAGCHECK)/node_modules/.package-lock.json -nt $(BAGCHECK)/package-lock.json || \
	    npm ci --prefix $(BAGCHECK) --silent --no-audit --no-fund; \
	else echo "npm not found: tests/test_bag_foxglove.py (Foxglove reads the bags) will skip"; fi

# Debian's chromium and chromedriver, for tests/test_fleet_http_browser.py (the dashboard in a real
# browser, driven by selenium from requirements.txt); installed with apt where this is root or has
# password-less sudo, otherwise the test skips. Nothing is downloaded besides the apt packages.
browser:
	@if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then :; \
	elif command -v apt-get >/dev/null 2>&1 && { test "$$(id -u)" = 0 || sudo -n true 2>/dev/null; }; then \
	  sudo=$$(test "$$(id -u)" = 0 || echo "sudo -n"); \
	  echo "installing chromium and chromium-driver with apt (the browser test)"; \
	  $$sudo apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$sudo apt-get install -y -qq chromium chromium-driver >/dev/null; \
	else echo "chromium/chromedriver not found and apt as root not available:" \
	  "tests/test_fleet_http_browser.py will skip"; fi

lint: $(STAMP)
	$(VENV)/bin/ruff check .

# The suite in parallel (pytest-xdist): every test reserves its own ROS domain. It is CPU-bound
# on 2 cores with 3 workers already; a 4th only raised the load peaks (10-12) that starve the
# timing-sensitive tests.
# One test at a time per worker (--maxschedchunk 1; xdist would otherwise hand each worker a
# quarter of its share at once, all the slow tests to the first one) in conftest.py's order,
# slow modules first. The 25 slowest tests are printed every run.
PYTEST_WORKERS ?= 3
test: setup lint
	source scripts/env.sh && pytest -n $(PYTEST_WORKERS) --maxschedchunk 1 --durations=25

clean:
	rm -rf build install log

# --- GP2 (group_gp2): demo, cancel demo, team data, submission -----------------------------------
.PHONY: demo cancel-demo team submission
# `make demo REAL_TIME=1` runs the sim at real time; DEMO_ARGS passes more flags (see --help).
# The colcon build runs only when a package is not built yet (--symlink-install: edits need none).
# The scripts are thin entry points into devkit (devkit/devkit/), which needs the built workspace.
GP2_BUILT = test -d install/group_gp2 -a -d install/sim_drake -a -d install/group_gp2_interfaces \
  -a -d install/devkit
demo: $(STAMP)
	$(GP2_BUILT) || $(MAKE) build
	source scripts/env.sh && python scripts/gp2_demo.py $(if $(REAL_TIME),--real-time) $(DEMO_ARGS)

cancel-demo: $(STAMP)
	$(GP2_BUILT) || $(MAKE) build
	source scripts/env.sh && python scripts/gp2_cancel_demo.py

team: $(STAMP)
	$(GP2_BUILT) || $(MAKE) build
	source scripts/env.sh && python scripts/gp2_team.py

submission: $(STAMP)
	$(GP2_BUILT) || $(MAKE) build
	source scripts/env.sh && python scripts/gp2_submission.py
