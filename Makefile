# gmam_planner: set-up on first use, then the job.  `make demo`, `make test`, `make test-fast`, `make lint`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.gmam-setup-done
DEMO_PARAMS ?= config/shelves.yaml

.PHONY: setup demo lint test test-fast bench clean distclean

setup: $(STAMP)

$(STAMP): requirements.txt requirements-build.txt requirements-dev.txt constraints.txt setup.py tools/build_interfaces.py $(wildcard gmam_msgs_py/gmam_msgs/msg/*.msg gmam_msgs_py/gmam_msgs/srv/*.srv gmam_msgs_py/gmam_msgs/action/*.action)
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade "pip==26.3"
	$(PY) -m pip install --quiet -r requirements.txt -r requirements-build.txt -r requirements-dev.txt -c constraints.txt
	$(PY) tools/build_interfaces.py
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	@touch $(STAMP)
	@echo "gmam_planner: environment ready in $(VENV)"

demo: $(STAMP)
	$(VENV)/bin/gmam demo --params $(DEMO_PARAMS)

bench: $(STAMP)
	$(VENV)/bin/gmam bench --params config/shelves.yaml --queries 100 --seed 0 --timeout 60 --out bench_out/shelves
	$(VENV)/bin/gmam bench --params config/table.yaml --queries 100 --seed 0 --timeout 60 --out bench_out/table

# ruff over the whole repository (ruff.toml); fails on any finding
lint: $(STAMP)
	$(VENV)/bin/ruff check .

# lint first, then every test (the ROS and slow ones included)
test: lint
	$(PY) -m pytest test -q

# the unit tests only: no DDS/ROS processes, nothing slow (markers in setup.cfg)
test-fast: $(STAMP)
	$(PY) -m pytest test -q -m "not ros and not slow"

clean:
	rm -rf build *.egg-info .pytest_cache .ruff_cache

distclean: clean
	rm -rf $(VENV)
