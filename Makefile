# Python-only path: everything installs into .venv from pinned requirements.
# Users with a real ROS 2 install use colcon instead (see README).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.hppf-installed

.PHONY: setup test demo lint bench clean

setup: $(STAMP)

$(STAMP): requirements.txt constraints.txt setup.py setup.cfg package.xml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements.txt -c constraints.txt
	$(PY) -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e . 2>/dev/null
	@touch $(STAMP)

test: setup
	$(VENV)/bin/ruff check hppf_ros test
	$(PY) -m pytest -q test

# --force replaces only the report/ (and bench/) outputs an earlier run wrote (they carry
# hppf_ros's mark); anything else of that name is refused, never deleted.
demo: setup
	$(VENV)/bin/hppf demo --force

bench: setup
	@mkdir -p bench
	$(VENV)/bin/hppf bench speed --force --particles 100,200,500,1000 --cameras 4 --json bench/speed.json --markdown bench/speed.md
	$(VENV)/bin/hppf bench accuracy --force --quick --json bench/accuracy-quick.json --report bench/accuracy-quick

lint: setup
	$(VENV)/bin/ruff check hppf_ros test

clean:
	rm -rf $(VENV) build install log *.egg-info
