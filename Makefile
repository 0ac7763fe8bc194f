# toas_planner: set-up, tests, demo and benchmarks from a fresh clone.
#
#   make demo    the whole ROS pipeline on the diamond path (sets itself up)
#   make test    every test (sets itself up)
#   make bench   the benchmark suite (never part of make test)
#   make setup   only the set-up: .venv, interfaces, package (idempotent)
#   make test-fast   the unit tests only (no processes, no DDS, no whole-path plans, no lint)
#   make test-stress  make test in two fresh clones at once, three rounds (not in make test)

SHELL := /bin/bash
ROOT := $(CURDIR)
VENV := $(ROOT)/.venv
PY := $(VENV)/bin/python
PYTHON ?= python3.11
PYTEST_ARGS ?=
# pytest-xdist workers of make test-fast (one per core of the 2-core machines here).
TEST_FAST_JOBS ?= 2
# Worker processes for the path-suite benchmark (independent plans side by side).
BENCH_JOBS ?= 2
PIP_VERSION := 26.3

# Every process that uses rclpy runs loopback-only (see config/fastdds_loopback.xml).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export FASTRTPS_DEFAULT_PROFILES_FILE := $(ROOT)/config/fastdds_loopback.xml
export RMW_IMPLEMENTATION := rmw_fastrtps_cpp
export AMENT_PREFIX_PATH := $(VENV)
export PYTHONDONTWRITEBYTECODE := 1

STAMP_REQ := $(VENV)/.stamp-requirements
STAMP_IFACE := $(VENV)/.stamp-interfaces
STAMP_PKG := $(VENV)/.stamp-package
STAMP_COMPILED := $(VENV)/.stamp-compiled
DATA_FILES := $(wildcard config/*.yaml config/*.xml config/paths/*.yaml urdf/*.urdf launch/*.py) \
	package.xml setup.py setup.cfg resource/toas_planner

.PHONY: setup test test-fast test-stress lint bench demo clean

setup: $(STAMP_COMPILED)

$(STAMP_REQ): requirements.txt
	@command -v $(PYTHON) >/dev/null || { echo "make: $(PYTHON) is required" >&2; exit 1; }
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@# A pinned pip: older ones install the editable package the legacy way,
	@# with setup.cfg's ROS script directory instead of .venv/bin.
	$(PY) -m pip install --quiet --disable-pip-version-check pip==$(PIP_VERSION)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps -r requirements.txt
	@tools/system_deps.sh
	@touch $@

$(STAMP_IFACE): $(STAMP_REQ) $(wildcard toas_planner_interfaces/*.txt toas_planner_interfaces/*.xml toas_planner_interfaces/srv/*.srv \
		toas_planner_interfaces/action/*.action) \
		$(wildcard tools/tf2_msgs/*.txt tools/tf2_msgs/*.xml tools/tf2_msgs/msg/*.msg) tools/build_interfaces.sh
	tools/build_interfaces.sh
	@touch $@

$(STAMP_PKG): $(STAMP_IFACE) $(DATA_FILES)
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(PY) setup.py --quiet install_data --install-dir $(VENV) 2>/dev/null
	@touch $@

# numba's on-disk cache of every compiled loop, filled once (a cold compile
# takes about 1.5 min here): a node started after make setup plans at once,
# instead of its first request waiting for the planning worker to compile.
# Refilled when a module changes (numba recompiles only what changed).
$(STAMP_COMPILED): $(STAMP_PKG) $(shell find toas_planner -name '*.py')
	$(PY) -c "from toas_planner.planner.joint_constraint import warm_up; warm_up()"
	@touch $@

test: setup
	$(PY) -m pytest $(PYTEST_ARGS); rc=$$?; \
	  if [ $$rc -eq 5 ]; then echo "make test: pytest collected no tests" >&2; fi; exit $$rc

# The unit tests in TEST_FAST_JOBS worker processes; --dist loadfile keeps a
# test module in one worker, so its module-scoped fixtures are built once.
test-fast: setup
	$(PY) -m pytest -m unit -q -n $(TEST_FAST_JOBS) --dist loadfile $(PYTEST_ARGS)

# Two fresh clones of HEAD, make test in both at once, three rounds in a row
# (STRESS_CLONES, STRESS_ROUNDS override); reports each failing test id.
test-stress:
	tools/test_stress.sh

lint: setup
	$(PY) -m pytest -q test/test_code_style.py

bench: setup
	$(VENV)/bin/toas bench --jobs $(BENCH_JOBS) --update-readme README.md

demo: setup
	$(VENV)/bin/toas demo --out $(ROOT)/demo_output

clean:
	rm -rf build install log .pytest_cache .hypothesis toas_planner.egg-info demo_output
