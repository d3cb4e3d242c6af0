# linterp — common tasks. Run inside the virtual environment of the README
# (python -m venv .venv && . .venv/bin/activate && pip install -e '.[dev,all]').

PYTHON  ?= python
JOBS    ?= 2
N       ?= 1000
RESULTS ?= results
CONFIG  ?= configs/table1.toml
# src on the path too, so the targets also work from a checkout without installing
LINTERP  = PYTHONPATH=src $(PYTHON) -m linterp

.PHONY: install test table1 atrest bench bench-tuning lint format clean

# pip builds the compiled closed loop (src/linterp/native/csrc) with CMake; after editing
# a .c or .h file, run `pip install --no-deps -e .` again (a few seconds)
install:
	$(PYTHON) -m pip install -e '.[dev,all]'

test:
	$(PYTHON) -m pytest -q

# Table 1 and Fig. 2: tune p = 0, 1, 2 with the stable V law and with the literal `paper`
# law (same seed, same roots), then the report (results/report/report.md + PNGs), which
# only reads them.
table1:
	$(LINTERP) tune --p all --n $(N) --jobs $(JOBS) --config $(CONFIG) --out $(RESULTS) --quiet --overwrite
	$(LINTERP) tune --p all --n $(N) --jobs $(JOBS) --config $(CONFIG) --out $(RESULTS) --v-law paper --quiet --overwrite
	$(LINTERP) report --results $(RESULTS) --out $(RESULTS)/report

# The documented alternative start: robot at rest on the reference (docs/reproduction.md).
# Renamed, so its report and figure titles do not claim the robot starts moving.
ATREST_DESC = Sinusoid, Pioneer dynamic model (P3-DX laser set), robot on the reference at rest
atrest:
	$(LINTERP) tune --p all --n $(N) --jobs $(JOBS) --config $(CONFIG) --out $(RESULTS)/atrest --set 'initial.speeds=[0,0]' \
	  --set scenario.name=table1-atrest --set 'scenario.description=$(ATREST_DESC)' --quiet --overwrite
	$(LINTERP) report --results $(RESULTS)/atrest --out $(RESULTS)/atrest/report --no-paper-law

# Performance benchmark of the Table 1 workload (docs/performance.md): prints a table and
# writes results/bench.json. Several minutes; never part of `make test`.
bench:
	PYTHONPATH=src $(PYTHON) benchmarks/bench_table1.py --out $(RESULTS)/bench.json
	PYTHONPATH=src $(PYTHON) benchmarks/bench_kernel.py --out $(RESULTS)/bench_kernel.json --doc docs/performance-kernel.md

# ruff (format and rules, complexity included) and the layer contracts of pyproject.toml
# Search methods against random search on budget, 20 seeds each (docs/optimisers.md);
# about an hour on 2 cores. Never part of `make test`.
bench-tuning:
	PYTHONPATH=src $(PYTHON) benchmarks/bench_tuning.py --out benchmarks/results/tuning --seeds 20

lint:
	$(PYTHON) -m ruff format --check src tests
	$(PYTHON) -m ruff check src tests
	PYTHONPATH=src $(PYTHON) -c "import sys; from importlinter.cli import lint_imports; sys.exit(lint_imports())"

format:
	$(PYTHON) -m ruff format src tests

# untracked build output only: the results are tracked and stay
clean:
	rm -rf build dist src/*.egg-info .pytest_cache .ruff_cache .hypothesis .benchmarks
	find . -name __pycache__ -type d -prune -not -path './.venv/*' -exec rm -rf {} +

# Sec. 5 experiments (docs/experiments.md). The LI gains (C1–C3) come from `make table1`'s
# tune_li_lsq_p*.parquet (absent: the fallback roots of configs/experiments.toml); the baselines
# (C4 VFO, C5 Kanayama) are tuned here on the same Table 1 scenario. Then the three
# experiments on the Pioneer model, and three supplements: the kinematic plant, the Pioneer
# model without its saturations, the baselines at the config's moderate gains, and the
# LI controller with our (not the paper's) anti-windup options.
EXPERIMENTS_OUT ?= $(RESULTS)/experiments
.PHONY: experiments
experiments:
	$(LINTERP) tune --controller vfo --p 0 --n $(N) --jobs $(JOBS) --config $(CONFIG) --out $(RESULTS) --quiet --overwrite
	$(LINTERP) tune --controller kanayama --p 0 --n $(N) --jobs $(JOBS) --config $(CONFIG) --out $(RESULTS) --quiet --overwrite
	$(LINTERP) experiment all --results $(RESULTS) --out $(EXPERIMENTS_OUT)
	$(LINTERP) experiment all --results $(RESULTS) --out $(EXPERIMENTS_OUT)/kinematic --plant kinematic
	$(LINTERP) experiment all --results $(RESULTS) --out $(EXPERIMENTS_OUT)/no-saturation --set plant.saturate=false --set plant.saturate_accel=false
	$(LINTERP) experiment all --results $(RESULTS) --out $(EXPERIMENTS_OUT)/moderate-gains --set experiments.use_tuning=false
	$(LINTERP) experiment all --results $(RESULTS) --out $(EXPERIMENTS_OUT)/antiwindup --set controller.antiwindup=conditional
	$(LINTERP) experiment all --results $(RESULTS) --out $(EXPERIMENTS_OUT)/antiwindup-gate --set controller.antiwindup=conditional --set controller.gate=0.02
	$(LINTERP) experiment all --results $(RESULTS) --out $(EXPERIMENTS_OUT)/antiwindup-clamp --set controller.antiwindup=clamp --set controller.clamp=0.01

# The skid-steer Pioneer 3-AT in MuJoCo (docs/mujoco.md; needs pip install '.[mujoco]').
# About 0.5–0.75 simulations/s per core: n = 200 per p by default.
MUJOCO_N   ?= 200
MUJOCO_OUT ?= $(RESULTS)/mujoco
.PHONY: mujoco
mujoco:
	$(LINTERP) calibrate --out $(MUJOCO_OUT)/calibration.json
	$(LINTERP) tune --p all --n $(MUJOCO_N) --jobs $(JOBS) --config configs/mujoco.toml --out $(MUJOCO_OUT) --quiet --overwrite
	$(LINTERP) tune --controller vfo --p 0 --n 50 --jobs $(JOBS) --config configs/mujoco.toml --out $(MUJOCO_OUT) --quiet --overwrite
	$(LINTERP) tune --controller kanayama --p 0 --n 50 --jobs $(JOBS) --config configs/mujoco.toml --out $(MUJOCO_OUT) --quiet --overwrite
	$(LINTERP) report --results $(MUJOCO_OUT) --out $(MUJOCO_OUT)/report --no-paper-law
	$(LINTERP) experiment all --config configs/experiments_mujoco.toml --out $(MUJOCO_OUT)/experiments
	PYTHONPATH=src $(PYTHON) scripts/mujoco_robustness.py
