# linterp — common tasks. Run inside the virtual environment of the README
# (python -m venv .venv && . .venv/bin/activate && pip install -e '.[dev,all]').

PYTHON  ?= python
JOBS    ?= 2
N       ?= 1000
RESULTS ?= results
CONFIG  ?= configs/table1.toml
# src on the path too, so the targets also work from a checkout without installing
LINTERP  = PYTHONPATH=src $(PYTHON) -m linterp

.PHONY: install test table1 atrest bench bench-tuning lint format clean baselines \
	robust robust-tune robust-validate robust-offset robust-whole robust-experiments robust-summary

# pip builds the compiled closed loop (src/linterp/native/csrc) with CMake; after editing
# a .c or .h file, run `pip install --no-deps -e .` again (a few seconds)
install:
	$(PYTHON) -m pip install -e '.[dev,all]'

test:
	$(PYTHON) -m pytest -q

# Table 1 and Fig. 2: tune p = 0, 1, 2 with the stable V law and with the literal `paper`
# law (same seed, same roots), then the report (results/report/report.md + PNGs), which
# only reads them (--no-robust: not results/robust either, so a re-run on a clone
# leaves `git status` clean; the robust tables are `make robust`'s summary.md) and the
# committed results/evaluation tables (its margins and evaluation sections).
table1:
	$(LINTERP) tune --p all --n $(N) --jobs $(JOBS) --config $(CONFIG) --out $(RESULTS) --quiet --overwrite
	$(LINTERP) tune --p all --n $(N) --jobs $(JOBS) --config $(CONFIG) --out $(RESULTS) --v-law paper --quiet --overwrite
	$(LINTERP) report --results $(RESULTS) --out $(RESULTS)/report --no-robust

# The documented alternative start: robot at rest on the reference (docs/reproduction.md).
# Renamed, so its report and figure titles do not claim the robot starts moving.
ATREST_DESC = Sinusoid, Pioneer dynamic model (P3-DX laser set), robot on the reference at rest
atrest:
	$(LINTERP) tune --p all --n $(N) --jobs $(JOBS) --config $(CONFIG) --out $(RESULTS)/atrest --set 'initial.speeds=[0,0]' \
	  --set scenario.name=table1-atrest --set 'scenario.description=$(ATREST_DESC)' --quiet --overwrite
	$(LINTERP) report --results $(RESULTS)/atrest --out $(RESULTS)/atrest/report --no-paper-law

# Performance benchmark (docs/performance.md): the compiled closed loop against the scalar
# C program (benchmarks/table1_scalar.c, cc -O3) and the numpy path, medians of 5 with the
# load average at each measurement; prints the table, writes benchmarks/results/bench.json
# (machine-specific, beside the benchmarks) and the table in docs/performance.md. About
# 15 minutes on 2 cores; never part of `make test`.
BENCH_OUT ?= benchmarks/results
BENCH_DOC ?= docs/performance.md
bench:
	PYTHONPATH=src $(PYTHON) benchmarks/bench.py --runs 5 --out $(BENCH_OUT)/bench.json --doc $(BENCH_DOC)

# MuJoCo plant speed (docs/mujoco.md): the stepping loop against the batched rollout path
# and the fast model, sims/s of 60 s episodes on 2 cores, medians of 5 interleaved rounds
# with the load average of each; writes benchmarks/results/mujoco.json. About 5 minutes
# at the default size on 2 free cores; MUJOCO_BENCH_BATCH=16 for a larger batch.
MUJOCO_BENCH_BATCH ?= 8
.PHONY: bench-mujoco
bench-mujoco:
	PYTHONPATH=src $(PYTHON) benchmarks/bench_mujoco.py --batch $(MUJOCO_BENCH_BATCH) --runs 5 --cores $(JOBS) --out $(BENCH_OUT)/mujoco.json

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

# untracked build output only: results/ stays (its raw outputs are ignored, not removed)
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
experiments: baselines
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
	$(LINTERP) experiment circles --config configs/experiments_mujoco.toml --out $(MUJOCO_OUT)/experiments-friction0.6 --set plant.friction=0.6
	$(LINTERP) experiment all --config configs/experiments_mujoco.toml --out $(MUJOCO_OUT)/experiments-fast --set plant.timestep=0.005 --set plant.effective_track=0.7399 --set experiments.disturbance.runs=20
	PYTHONPATH=src $(PYTHON) scripts/mujoco_sec5_compare.py --reference $(MUJOCO_OUT)/experiments --fast $(MUJOCO_OUT)/experiments-fast --out $(MUJOCO_OUT)/sec5_fast_model.md
	PYTHONPATH=src $(PYTHON) scripts/mujoco_robustness.py

# The baselines C4 (VFO) and C5 (Kanayama) tuned on the Table 1 scenario:
# results/tune_vfo_p0.parquet and tune_kanayama_p0.parquet (make experiments and make
# robust read them).
baselines:
	$(LINTERP) tune --controller vfo --p 0 --n $(N) --jobs $(JOBS) --config $(CONFIG) --out $(RESULTS) --quiet --overwrite
	$(LINTERP) tune --controller kanayama --p 0 --n $(N) --jobs $(JOBS) --config $(CONFIG) --out $(RESULTS) --quiet --overwrite

# Robust tuning and held-out validation (docs/robust-tuning.md). Every row is chosen with
# --best (the table's own objective, or its cost for a Table 1 file), never by row
# number. `make robust` runs all of it, about 30 min on 2 free cores; its parts:
#   robust-tune         n = 1000 candidates x S = 32 scenarios of the $(ROBUST_SET) set per
#                       controller, cvar:0.9 (results/robust/tune_$(ROBUST_SET)_*_{candidates,matrix}.parquet)
#   robust-validate     Table 1 and robust gains on 1000 fresh $(ROBUST_SET) scenarios
#   robust-offset       the same on the 'offset' set (results/robust/offset), and the
#                       robust gains on 1000 fresh 'offset' scenarios (validate-offset)
#   robust-whole        tuned and validated under the whole-run cost (results/robust/whole,
#                       validate-whole)
#   robust-experiments  Sec. 5 with the robust gains, and each circle in its own run
#   robust-summary      results/robust/summary.md and robust_validation.png, from the files
# robust-validate and robust-experiments read the Table 1 files and `make baselines`'.
# ROBUST_SET is robust-v1, the set the committed results/robust files were made with (the
# packaged `robust` is now the question sets as declared families, docs/scenario-sets.md);
# ROBUST_SET=robust tunes and validates on that one instead.
ROBUST      = $(RESULTS)/robust
ROBUST_SET ?= robust-v1
ROBUST_TUNE = $(LINTERP) robust --n 1000 --n-scenarios 32 --objective cvar:0.9 --jobs $(JOBS) --quiet --overwrite
VALIDATE    = $(LINTERP) validate --n-scenarios 1000 --seed 0 --best
robust: robust-tune robust-validate robust-offset robust-whole robust-experiments robust-summary

robust-tune:
	$(ROBUST_TUNE) --scenario-set $(ROBUST_SET) --out $(ROBUST) --p 0,1,2
	$(ROBUST_TUNE) --scenario-set $(ROBUST_SET) --out $(ROBUST) --p 0 --controller vfo
	$(ROBUST_TUNE) --scenario-set $(ROBUST_SET) --out $(ROBUST) --p 0 --controller kanayama
	$(ROBUST_TUNE) --scenario-set $(ROBUST_SET) --out $(ROBUST) --p 1,2 --antiwindup conditional
	$(ROBUST_TUNE) --scenario-set $(ROBUST_SET) --out $(ROBUST) --p 1,2 --antiwindup backcalc:0.3

# labels table1_* (the Table 1 gains) and robust_* (the robust gains), as summary.md names them
robust-validate:
	for p in 0 1 2; do \
	  $(VALIDATE) --scenario-set $(ROBUST_SET) --out $(ROBUST) --gains $(RESULTS)/tune_li_lsq_p$$p.parquet --label table1_li_p$$p && \
	  $(VALIDATE) --scenario-set $(ROBUST_SET) --out $(ROBUST) --gains $(ROBUST)/tune_$(ROBUST_SET)_li_p$${p}_candidates.parquet --label robust_li_p$$p || exit 1; \
	done
	for c in vfo kanayama; do \
	  $(VALIDATE) --scenario-set $(ROBUST_SET) --out $(ROBUST) --gains $(RESULTS)/tune_$${c}_p0.parquet --label table1_$$c && \
	  $(VALIDATE) --scenario-set $(ROBUST_SET) --out $(ROBUST) --gains $(ROBUST)/tune_$(ROBUST_SET)_$${c}_p0_candidates.parquet --label robust_$$c || exit 1; \
	done
	for s in li_p1_conditional li_p2_conditional li_p1_backcalc03 li_p2_backcalc03; do \
	  $(VALIDATE) --scenario-set $(ROBUST_SET) --out $(ROBUST) --gains $(ROBUST)/tune_$(ROBUST_SET)_$${s}_candidates.parquet --label robust_$$s || exit 1; \
	done

robust-offset:
	$(ROBUST_TUNE) --scenario-set offset --out $(ROBUST)/offset --p 0,1,2
	$(ROBUST_TUNE) --scenario-set offset --out $(ROBUST)/offset --p 0 --controller vfo
	$(ROBUST_TUNE) --scenario-set offset --out $(ROBUST)/offset --p 0 --controller kanayama
	$(ROBUST_TUNE) --scenario-set offset --out $(ROBUST)/offset --p 1,2 --antiwindup conditional
	for s in li_p0 li_p1 li_p2 vfo_p0 kanayama_p0 li_p1_conditional li_p2_conditional; do \
	  $(VALIDATE) --scenario-set offset --out $(ROBUST)/offset --gains $(ROBUST)/offset/tune_offset_$${s}_candidates.parquet --label offset_$$s || exit 1; \
	done
	for p in 0 1 2; do \
	  $(VALIDATE) --scenario-set offset --out $(ROBUST)/validate-offset --gains $(RESULTS)/tune_li_lsq_p$$p.parquet --label table1_li_p$$p && \
	  $(VALIDATE) --scenario-set offset --out $(ROBUST)/validate-offset --gains $(ROBUST)/tune_$(ROBUST_SET)_li_p$${p}_candidates.parquet --label robust_li_p$$p || exit 1; \
	done
	for c in vfo kanayama; do \
	  $(VALIDATE) --scenario-set offset --out $(ROBUST)/validate-offset --gains $(RESULTS)/tune_$${c}_p0.parquet --label table1_$$c && \
	  $(VALIDATE) --scenario-set offset --out $(ROBUST)/validate-offset --gains $(ROBUST)/tune_$(ROBUST_SET)_$${c}_p0_candidates.parquet --label robust_$$c || exit 1; \
	done

# the best cvar:0.9 gains under the whole-run cost: tuned with --cost whole, so that
# --best is that row (scripts/robust_cost_choice.py recomputes it from robust-tune's matrices)
robust-whole:
	$(ROBUST_TUNE) --scenario-set $(ROBUST_SET) --cost whole --out $(ROBUST)/whole --p 0,1,2
	$(ROBUST_TUNE) --scenario-set $(ROBUST_SET) --cost whole --out $(ROBUST)/whole --p 1,2 --antiwindup conditional
	$(ROBUST_TUNE) --scenario-set $(ROBUST_SET) --cost whole --out $(ROBUST)/whole --p 0 --controller vfo
	$(ROBUST_TUNE) --scenario-set $(ROBUST_SET) --cost whole --out $(ROBUST)/whole --p 0 --controller kanayama
	for s in li_p0 li_p1 li_p2 li_p1_conditional li_p2_conditional vfo kanayama; do \
	  f=$$s; case $$s in vfo|kanayama) f=$${s}_p0;; esac; \
	  $(VALIDATE) --scenario-set $(ROBUST_SET) --cost whole --threshold 20 --out $(ROBUST)/validate-whole \
	    --gains $(ROBUST)/whole/tune_$(ROBUST_SET)_$${f}_candidates.parquet --label $$s || exit 1; \
	done

# --gains robust exports the best cvar:0.9 rows of robust-tune to results/robust/gains first
robust-experiments:
	$(LINTERP) experiment all --gains robust --out $(ROBUST)/experiments
	$(LINTERP) experiment circles --separate-circles --results $(RESULTS) --out $(ROBUST)/single-circles/table1
	$(LINTERP) experiment circles --separate-circles --gains robust --out $(ROBUST)/single-circles/robust

robust-summary:
	PYTHONPATH=src $(PYTHON) -c "from linterp.report.robust import write_summary; print('wrote', write_summary('$(ROBUST)'))"

# One run of the best p = 2 controller, the figure of docs/cli.md.
.PHONY: example-run optimum figures figures-list
example-run:
	$(LINTERP) simulate --p 2 --roots 0.880913,0.889472,0.883568 --plot $(RESULTS)/example_run_p2.png

# Where the optimum lies outside the paper's root box (docs/optimisers.md), about an hour.
optimum:
	PYTHONPATH=src $(PYTHON) benchmarks/true_optimum.py --out benchmarks/results/optimum

# Every committed figure, by the one target that regenerates it. `make figures` runs them
# all (hours: bench-tuning, optimum, robust and mujoco dominate); `make figures-list`
# prints the table, which tests/test_figures.py checks against the committed PNGs.
FIGURE_TARGETS          = table1 atrest example-run experiments robust mujoco bench-tuning optimum \
                          benchmark benchmark-all benchmark-reach
FIGURES_table1          = $(RESULTS)/report/*.png
FIGURES_atrest          = $(RESULTS)/atrest/report/*.png
FIGURES_example-run     = $(RESULTS)/example_run_p2.png
FIGURES_experiments     = $(RESULTS)/experiments/*.png $(RESULTS)/experiments/*/*.png
FIGURES_robust          = $(RESULTS)/robust/*.png $(RESULTS)/robust/experiments/*.png \
                          $(RESULTS)/robust/single-circles/*/*/*.png
FIGURES_mujoco          = $(RESULTS)/mujoco/*/*.png
FIGURES_bench-tuning    = benchmarks/results/tuning/*.png
FIGURES_optimum         = benchmarks/results/optimum/*.png
FIGURES_benchmark       = $(RESULTS)/benchmark/*.png
FIGURES_benchmark-all   = $(RESULTS)/benchmark/all-controllers/*.png
FIGURES_benchmark-reach = $(RESULTS)/benchmark/reach/*.png
figures: $(FIGURE_TARGETS)

figures-list:
	@$(foreach t,$(FIGURE_TARGETS),echo '$(t): $(FIGURES_$(t))';)

# The benchmark (docs/benchmark.md), each run in build/benchmark/..., resumable (run it
# again after a kill), its curated files (no steps/) copied to results/benchmark/...:
#   benchmark       the 12 controllers but LTV-MPC tuned on the robust set with CMA-ES
#                   (budget 400 on 32 scenarios, with margins), validated on 500 fresh
#                   scenarios of each question set, each on its own window (--cost
#                   window), tuning seeds 0, 1, 2 (~5 min each)
#   benchmark-all   all 13 controllers, LTV-MPC included, at the budget LTV-MPC affords
#                   (24 on 8 scenarios, 32 validation scenarios), seeds 0, 1, 2 (~5 min each)
BENCHMARK_OUT  ?= $(RESULTS)/benchmark
BENCHMARK_WORK ?= build/benchmark
BENCHMARK_SETS  = --train-set robust --test-set approach,mismatch,limits,noise-delay --method cmaes \
                  --cost window
BENCHMARK_FAST  = li-p0,li-p1,li-p2,li-p1-conditional,li-p2-conditional,vfo,kanayama,ramsete,ltvlqr,stanley,pursuit,rpp
BENCHMARK_BOARD = matrix.parquet tuning.parquet benchmark.json leaderboard.parquet pairwise.parquet \
                  leaderboard.md leaderboard.html ecdf.png failure.png pareto.png heatmap.png winloss.png
BENCHMARK_SEED  = tuning.parquet benchmark.json leaderboard.parquet leaderboard.md
.PHONY: benchmark benchmark-all benchmark-reach
benchmark:
	for s in 0 1 2; do $(LINTERP) benchmark $(BENCHMARK_SETS) --controllers $(BENCHMARK_FAST) \
	  --budget 400 --n-scenarios 32 --n-validation 500 --seed $$s --margin --jobs $(JOBS) \
	  --out $(BENCHMARK_WORK)/seed$$s --quiet || exit 1; done
	mkdir -p $(BENCHMARK_OUT)/seeds/seed1 $(BENCHMARK_OUT)/seeds/seed2
	for f in $(BENCHMARK_BOARD); do cp $(BENCHMARK_WORK)/seed0/$$f $(BENCHMARK_OUT)/$$f; done
	for s in 1 2; do for f in $(BENCHMARK_SEED); do \
	  cp $(BENCHMARK_WORK)/seed$$s/$$f $(BENCHMARK_OUT)/seeds/seed$$s/$$f; done; done
	$(PYTHON) scripts/benchmark_seeds.py --out $(BENCHMARK_OUT)/seeds/ranking.md \
	  $(BENCHMARK_WORK)/seed0 $(BENCHMARK_WORK)/seed1 $(BENCHMARK_WORK)/seed2
	$(PYTHON) scripts/benchmark_verdicts.py $(BENCHMARK_OUT) --out $(BENCHMARK_OUT)/verdicts.md
benchmark-all:
	for s in 0 1 2; do $(LINTERP) benchmark $(BENCHMARK_SETS) --budget 24 --n-scenarios 8 \
	  --n-validation 32 --seed $$s --jobs $(JOBS) --out $(BENCHMARK_WORK)/all-seed$$s --quiet \
	  || exit 1; done
	mkdir -p $(BENCHMARK_OUT)/all-controllers/seeds/seed1 $(BENCHMARK_OUT)/all-controllers/seeds/seed2
	for f in $(BENCHMARK_BOARD); do \
	  cp $(BENCHMARK_WORK)/all-seed0/$$f $(BENCHMARK_OUT)/all-controllers/$$f; done
	for s in 1 2; do for f in $(BENCHMARK_SEED); do \
	  cp $(BENCHMARK_WORK)/all-seed$$s/$$f $(BENCHMARK_OUT)/all-controllers/seeds/seed$$s/$$f; done; done
	$(PYTHON) scripts/benchmark_seeds.py --out $(BENCHMARK_OUT)/all-controllers/seeds/ranking.md \
	  $(BENCHMARK_WORK)/all-seed0 $(BENCHMARK_WORK)/all-seed1 $(BENCHMARK_WORK)/all-seed2
	$(PYTHON) scripts/benchmark_verdicts.py $(BENCHMARK_OUT)/all-controllers \
	  --out $(BENCHMARK_OUT)/all-controllers/verdicts.md
# benchmark-reach: make benchmark under the paper's reach cost everywhere (no matrix kept)
benchmark-reach:
	for s in 0 1 2; do $(LINTERP) benchmark $(subst --cost window,--cost reach,$(BENCHMARK_SETS)) \
	  --controllers $(BENCHMARK_FAST) --budget 400 --n-scenarios 32 --n-validation 500 --seed $$s \
	  --margin --jobs $(JOBS) --out $(BENCHMARK_WORK)/reach-seed$$s --quiet || exit 1; done
	mkdir -p $(BENCHMARK_OUT)/reach
	for f in $(filter-out matrix.parquet leaderboard.html,$(BENCHMARK_BOARD)); do \
	  cp $(BENCHMARK_WORK)/reach-seed0/$$f $(BENCHMARK_OUT)/reach/$$f; done
	$(PYTHON) scripts/benchmark_seeds.py --out $(BENCHMARK_OUT)/reach/ranking.md \
	  $(BENCHMARK_WORK)/reach-seed0 $(BENCHMARK_WORK)/reach-seed1 $(BENCHMARK_WORK)/reach-seed2
	$(PYTHON) scripts/benchmark_verdicts.py $(BENCHMARK_OUT)/reach --out $(BENCHMARK_OUT)/reach/verdicts.md
