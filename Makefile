# The two commands of the README: `make demo` (the main job) and `make test`. Both set up .venv first.
VENV ?= .venv
export MUJOCO_GL ?= egl
export HF_HUB_OFFLINE ?= 1

.PHONY: setup demo test lint bench

setup:
	@scripts/bootstrap.sh

demo: setup
	$(VENV)/bin/rtot-experiment --config_path=configs/experiment/smoke.yaml

# both tiers (plain `pytest` runs only the fast one), on both cores: two workers of one torch thread each, a
# test file to a worker (its module fixtures built once)
test: setup
	$(VENV)/bin/ruff check src tests benchmarks examples
	OMP_NUM_THREADS=1 $(VENV)/bin/pytest -q -m "slow or not slow" -n 2 --dist loadfile

bench: setup
	$(VENV)/bin/python benchmarks/sim_speed.py
	$(VENV)/bin/python benchmarks/experts.py
