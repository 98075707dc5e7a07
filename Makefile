# hfd_control — set-up, main job and tests. Everything installs into .venv/.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup run test bench clean

setup: $(STAMP)

$(STAMP): requirements.txt setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps -e .
	touch $(STAMP)

# main job: Table 3.2 through the ROS 2 node graph (lock-step), one MCAP bag per row in bags/
run: setup
	$(PY) -m hfd_sim.run --backend ros --record bags/run_$$(date +%Y%m%d_%H%M%S)

test: setup
	$(PY) -m pytest -q test

# SOAK_S: wall time of the CiA 402 soak [s] (make bench SOAK_S=60 for a short one)
SOAK_S ?= 600
bench: setup
	$(PY) test/bench/bench_offline.py
	$(PY) test/bench/bench_causal_limit.py
	$(PY) test/bench/bench_optimal.py
	$(PY) test/bench/bench_ros_rtf.py
	$(PY) test/bench/bench_platform_floor.py
	$(PY) test/bench/bench_soak_cia402.py --duration $(SOAK_S) --allocator optimal --record /tmp/hfd_soak_bag_$$(date +%s)
	$(PY) test/bench/bench_soak_cia402.py --duration $(SOAK_S) --allocator pb
	$(PY) test/bench/bench_soak_cia402.py --drill
	$(PY) test/bench/bench_auth.py

clean:
	rm -rf $(VENV) build install log
