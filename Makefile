# Quick start: `make demo` and `make test` do all set-up (venv, ROS 2 wheels, interfaces).
SHELL := /bin/bash
PY_SYS ?= python3
VENV := $(CURDIR)/.venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.stamps
export AMENT_PREFIX_PATH := $(VENV)$(if $(AMENT_PREFIX_PATH),:$(AMENT_PREFIX_PATH),)
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export PYTHONDONTWRITEBYTECODE := 1
MSG_SRC := $(wildcard msg_defs/msg/*.msg msg_defs/srv/*.srv msg_defs/action/*.action) msg_defs/CMakeLists.txt msg_defs/package.xml

.PHONY: all setup demo test test-fast lint soak bench clean distclean
all: setup

$(STAMP)/venv:
	$(PY_SYS) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	@mkdir -p $(STAMP) && touch $@

$(STAMP)/deps: $(STAMP)/venv requirements.txt requirements-ros.txt requirements-nastran.txt
	$(VENV)/bin/pip install -q -r requirements.txt -r requirements-ros.txt
	$(VENV)/bin/pip install -q --no-deps -r requirements-nastran.txt
	@touch $@

# The interface package, compiled into the venv with plain CMake (no colcon), per the recipe.
$(STAMP)/msgs: $(STAMP)/deps $(MSG_SRC)
	@mkdir -p build
	cmake -S msg_defs -B build/coach_rig_msgs -DCMAKE_PREFIX_PATH=$(VENV) \
	  -DCMAKE_INSTALL_PREFIX=$(VENV) -DPython3_EXECUTABLE=$(PY) -DBUILD_TESTING=OFF > build/msgs.log 2>&1 \
	  || (cat build/msgs.log; exit 1)
	cmake --build build/coach_rig_msgs -j2 >> build/msgs.log 2>&1 || (tail -50 build/msgs.log; exit 1)
	cmake --install build/coach_rig_msgs >> build/msgs.log 2>&1 || (tail -50 build/msgs.log; exit 1)
	@touch $@

# The project itself, with the ros2-run layout (ament index, lib/coach_rig_ros/<node>). A regular
# (non-editable) install, because editable installs skip data_files; re-run when sources change.
PROJECT_SRC := $(shell find coach_rig_ros config -name '*.py' -o -name '*.yaml' -o -name '*.json') setup.py package.xml
$(STAMP)/project: $(STAMP)/msgs $(PROJECT_SRC)
	set -o pipefail; $(VENV)/bin/pip install -q --no-deps --no-build-isolation --force-reinstall . 2>&1 \
	  | { grep -v '^WARNING: Location' || true; }
	@test -x $(VENV)/bin/coach-rig && test -x $(VENV)/lib/coach_rig_ros/replay \
	  || { echo "install of coach_rig_ros incomplete (no .venv/bin/coach-rig or lib/coach_rig_ros)"; exit 1; }
	@touch $@
	@touch $@

setup: $(STAMP)/project

demo: setup
	$(VENV)/bin/coach-rig demo --out out/demo

test: setup
	$(PY) -m pytest -q -p no:cacheprovider

# The quick subset: no slow tests and nothing that needs ROS processes / DDS.
test-fast: setup
	$(PY) -m pytest -q -p no:cacheprovider -m "not slow and not ros"

lint: setup
	$(VENV)/bin/ruff check coach_rig_ros tests benchmarks
	$(VENV)/bin/mypy

soak: setup
	$(PY) -m pytest -q -s -p no:cacheprovider -m soak tests/soak

bench: setup
	for b in benchmarks/*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf build out

distclean: clean
	rm -rf $(VENV)
