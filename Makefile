# Python-only path: everything installs into .venv from pinned requirements.
# Users with a real ROS 2 install use colcon instead (see README).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.hppf-installed
MSGS_STAMP := $(VENV)/.hppf-msgs-built
MSGS_SRC   := $(wildcard msgs/build.py msgs/requirements.txt msgs/cmake/*.cmake \
                msgs/*/package.xml msgs/*/CMakeLists.txt msgs/*/msg/*.msg)

.PHONY: setup msgs test demo lint bench clean

# msgs after the venv, also under make -j; a separate make so that `make msgs` alone never
# reinstalls the pip packages of an existing venv.
setup: $(STAMP)
	@$(MAKE) -s --no-print-directory msgs

$(STAMP): requirements.txt msgs/requirements.txt constraints.txt setup.py setup.cfg package.xml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt -c constraints.txt
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e . 2>/dev/null
	@touch $(STAMP)

# tf2_msgs and hri_msgs (no wheels) built with colcon into $(VENV)/ros_msgs, only where the
# environment does not already provide them (msgs/build.py); the pip step only installs the
# toolchain where it is missing (nothing already installed is reinstalled).
msgs: $(MSGS_STAMP)

$(MSGS_STAMP): $(MSGS_SRC) constraints.txt
	@test -x $(PY) || { echo "make msgs: no $(PY): run make setup" >&2; exit 2; }
	$(PY) -m pip install -q --disable-pip-version-check -r msgs/requirements.txt -c constraints.txt
	$(PY) msgs/build.py
	@touch $(MSGS_STAMP)

test: setup
	$(VENV)/bin/ruff check hppf_ros test msgs
	$(PY) -m pytest -q -n 2 --dist loadfile --durations=15 test

# --force replaces only the report/ (and bench/) outputs an earlier run wrote (they carry
# hppf_ros's mark); anything else of that name is refused, never deleted.
demo: setup
	$(VENV)/bin/hppf demo --force

bench: setup
	@mkdir -p bench
	$(VENV)/bin/hppf bench speed --force --particles 100,200,500,1000 --cameras 4 --json bench/speed.json --markdown bench/speed.md
	$(VENV)/bin/hppf bench accuracy --force --quick --json bench/accuracy-quick.json --report bench/accuracy-quick
	$(VENV)/bin/hppf bench init --force --quick --json bench/init-quick.json --markdown bench/init-quick.md

lint: setup
	$(VENV)/bin/ruff check hppf_ros test msgs

clean:
	rm -rf $(VENV) build install log *.egg-info
