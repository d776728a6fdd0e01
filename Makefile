# Reproduction suite of Lengagne, Mathieu, Kheddar, Yoshida (RSJ 2010).
# `make help` lists the targets.  Every target bootstraps .venv on first use,
# so a fresh machine needs only Python >= 3.11 and make.
#
# Experiment targets are files (their run.json) whose prerequisites are the
# experiment script, the library code and the installed environment: a change
# in the package re-runs what depends on it, and a fresh .venv re-runs all.

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PEERS_STAMP := $(VENV)/.peers-installed
PKG := pyproject.toml $(shell find repro -name '*.py' -not -path '*/__pycache__/*')
RUN = MPLBACKEND=Agg $(PY)
# The lock file (`make lock`): pip-freeze pins of the whole environment that produced the
# committed results (Drake included).  When it exists, every install is constrained by it.
LOCK := requirements.lock
CONSTRAINTS = $(if $(wildcard $(LOCK)),-c $(LOCK))

.DEFAULT_GOAL := help
# (replay targets: see the end of the file)
.PHONY: help venv lock all test test-fast lint clean check check-reference report ablations ablations-hrp2 robustness paper \
        bspline-hull taylor-vs-grid bench-bounds models contact-forces bench-contact \
        bench-dynamics bench-motion 2d 2d-flexing 2d-sit-to-stand 2d-reach-wall motion-2d flexing flexing-full forces-2d other-robots \
        animations flexing-table

help: ## list every target with what it does
	@grep -E '^[a-zA-Z0-9_-]+:.*## ' $(MAKEFILE_LIST) | \
	  awk 'BEGIN {FS = ":.*## "}; {printf "  %-16s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml $(wildcard $(LOCK))
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "Python >= 3.11 is required")'
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q $(CONSTRAINTS) -e '.[dev]'
	touch $@

venv: $(STAMP) ## create .venv with the package and its dev tools (pinned by requirements.lock)

# Re-record the lock file from the current .venv (with the peers group, so Drake is pinned
# too).  Run after a deliberate upgrade, then regenerate the results (run.json records the
# lock file's hash and any installed version that differs from it).
lock: $(PEERS_STAMP) ## write requirements.lock: pip freeze of .venv (dev + peers groups)
	{ echo "# Lock file of the environment that produced the committed results (make lock)."; \
	  echo "# pip freeze of .venv with the dev and peers groups; Python $$($(PY) -c 'import platform; print(platform.python_version())'), $$(uname -sm)."; \
	  echo "# Used as constraints (pip install -c $(LOCK)) by make venv and make peers."; \
	  $(PY) -m pip freeze --exclude-editable | grep -v -E '^(-e |repro==)' | LC_ALL=C sort -f; } > $(LOCK).tmp
	if cmp -s $(LOCK).tmp $(LOCK); then rm $(LOCK).tmp; else mv $(LOCK).tmp $(LOCK); fi

# The main job: every figure and results table at default settings, then the
# generated report.  About 25 min on 2 cores (see README); ablations are in `make paper`.
EXPERIMENTS := bspline-hull taylor-vs-grid bench-bounds models contact-forces bench-contact \
               bench-dynamics 2d motion-2d flexing peer-drake replay-nominal animations
all: $(EXPERIMENTS) ## regenerate every figure and results table (default settings) and the report
	$(MAKE) report

# The suite runs on TEST_JOBS worker processes (pytest-xdist; default: every core, each
# worker single-threaded by repro.results.threads.pin_threads); TEST_JOBS=0 runs it in
# this process.  worksteal: the long quick-run tests do not queue behind one worker.
TEST_JOBS ?= $(shell nproc 2>/dev/null || echo 1)
test: $(STAMP) ## run the test suite (includes --quick runs of the experiments; TEST_JOBS=N)
	MPLBACKEND=Agg $(PY) -m pytest -q -n $(TEST_JOBS) --dist worksteal

test-fast: $(STAMP) ## the tests without the slow ones (NLP solves, quick experiment runs, > 3 s)
	MPLBACKEND=Agg $(PY) -m pytest -q -m "not slow"

# CI accuracy checks (repro/checks.py): quick runs of the experiments compared with the
# committed quick-run references paper_results/checks/reference.json (run by .ci/run).
check: $(STAMP) ## CI accuracy checks: quick runs vs committed references (fails on a drift)
	$(RUN) -m repro.app.cli check --jobs 2

check-reference: $(STAMP) ## re-record paper_results/checks/reference.json (after a deliberate change)
	$(RUN) -m repro.app.cli check --jobs 2 --write-reference

# Ablations (issue 10): resumable sweeps, one table paper_results/ablations/<name>.csv and one
# figure figures/ablations_<name>.png each (Taylor order x intervals x expansion; Taylor vs
# Chebyshev vs Taylor model; QP backend for the forces; mu and beta/alpha; 2D motion factors).
# JOBS=N worker processes; DASK=tcp://host:8786 runs the cases on a Dask cluster;
# cases already in a table are skipped: FRESH=1 recomputes.
JOBS ?= 2
ablations: $(STAMP) ## ablation sweeps (resumable; JOBS=N, DASK=ADDRESS, FRESH=1)
	$(RUN) experiments/ablations.py --jobs $(JOBS) $(if $(DASK),--dask $(DASK)) \
	  $(if $(FRESH),--fresh)

# The HRP-2 grids (issue 10 §2, in `make paper`): the 3D flexing motion with Taylor order
# 2-6 x 1-2 intervals per span, the derivative path, mu and beta of the hands; 14 solves of
# 2-6 min each, two at a time.  paper_results/ablations/flexing.csv, figures/ablations_flexing.png.
ablations-hrp2: $(STAMP) ## HRP-2 flexing ablation grids (3D solves; resumable; JOBS=N, DASK=ADDRESS, FRESH=1)
	$(RUN) experiments/ablations.py --only ablation-flexing --jobs $(JOBS) \
	  $(if $(DASK),--dask $(DASK)) $(if $(FRESH),--fresh)

# Robustness (issue 17): each 2D case under obstacle height/distance +-15 cm, duration
# x0.7-x1.5 and mu 0.2-0.8, solved with the paper's method and the recovery stages,
# verified, every failure diagnosed.  paper_results/robustness/robustness.csv,
# figures/robustness.png; resumable (FRESH=1 recomputes), JOBS=N workers.
robustness: $(STAMP) ## robustness study: perturbed 2D cases solved, verified, diagnosed (resumable; JOBS=N, FRESH=1)
	$(RUN) experiments/robustness.py --jobs $(JOBS) $(if $(FRESH),--fresh)

# Everything at full resolution: every experiment and benchmark at default settings, the
# ablations, then the report.
paper: ## everything at full resolution + ablations + report (long)
	$(MAKE) all
	$(MAKE) replay
	$(MAKE) flexing-full
	$(MAKE) bench-motion
	$(MAKE) forces-2d
	$(MAKE) ablations
	$(MAKE) ablations-hrp2
	$(MAKE) robustness
	$(MAKE) report

# paper_results/REPORT.md: every claim of the paper with its evidence, figure, numbers
# and verdict, generated from the committed results files (never edited by hand).
report: $(STAMP) ## generate paper_results/REPORT.md from the results files
	$(RUN) -m repro.app.report

lint: $(STAMP) ## ruff (incl. docstrings of the public API) on repro, tests, experiments; mypy on the bottom layers
	$(VENV)/bin/ruff check repro tests experiments
	$(VENV)/bin/mypy

clean: ## remove .venv, caches and quick-run outputs (committed results stay)
	rm -rf $(VENV) .pytest_cache .ruff_cache build *.egg-info
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
	rm -rf paper_results/*_quick figures/*_quick.png figures/*_quick.pdf

# Component 1 (paper §1, first paragraph): B-spline convex-hull limits versus
# sampled limits.  Figures figures/bspline_hull_*.png, table paper_results/bspline_hull/.
bspline-hull: paper_results/bspline_hull/run.json ## component 1: convex-hull vs sampled joint limits
paper_results/bspline_hull/run.json: experiments/bspline_hull.py $(PKG) $(STAMP)
	$(RUN) experiments/bspline_hull.py

# Component 2 (paper §1, Eqs. 2-5): Taylor-Bernstein bounds versus grid sampling
# (and Chebyshev, Taylor models).  Figures figures/taylor_vs_grid_*.png.
taylor-vs-grid: paper_results/taylor_vs_grid/run.json ## component 2: Taylor/Bernstein bounds vs grid sampling
paper_results/taylor_vs_grid/run.json: experiments/taylor_vs_grid.py $(PKG) $(STAMP)
	$(RUN) experiments/taylor_vs_grid.py

# Benchmark (issues 3-4): grid density matching the worst-case error of order-4
# Taylor/Chebyshev-Bernstein, cost ratios, Taylor-model certificate cost.
bench-bounds: paper_results/bench_bounds/run.json ## benchmark: matched-accuracy cost of grid vs Bernstein bounds, certificates
paper_results/bench_bounds/run.json: experiments/bench_bounds.py $(PKG) $(STAMP)
	$(RUN) experiments/bench_bounds.py

# Robot models (hrp2 reconstruction, hrp2_2d, talos) in their key postures,
# with their parameter tables and sources.  Figures figures/models_*.png.
models: paper_results/models/run.json ## robot models, key postures and parameter tables with sources
paper_results/models/run.json: experiments/models.py $(PKG) $(STAMP)
	$(RUN) experiments/models.py

# Component 3 (paper §2, Eqs. 8-15): closed-form contact forces versus QP/SOCP
# along a flexing-like motion.  Figures figures/contact_forces_*.png.
contact-forces: paper_results/contact_forces/run.json ## component 3: closed-form forces vs QP/SOCP figures
paper_results/contact_forces/run.json: experiments/contact_forces.py $(PKG) $(STAMP)
	$(RUN) experiments/contact_forces.py

# Benchmark (issue 7): contact test set, closed form vs QP backends vs SOCP;
# paper_results/bench_contact/REPORT.md.
bench-contact: paper_results/bench_contact/run.json ## benchmark: contact test set (closed form, QP backends, SOCP)
paper_results/bench_contact/run.json: experiments/bench_contact.py $(PKG) $(STAMP)
	$(RUN) experiments/bench_contact.py

# Benchmark (issue 6): generic/jet RNEA vs Pinocchio, derivative paths (time,
# build, memory).  Figure figures/bench_dynamics_times.png.
bench-dynamics: paper_results/bench_dynamics/run.json ## benchmark: generic/jet RNEA and derivative paths
paper_results/bench_dynamics/run.json: experiments/bench_dynamics.py $(PKG) $(STAMP)
	$(RUN) experiments/bench_dynamics.py

# Benchmark (issue 20): motion solves on the one core, per-iteration split, rows imposed,
# the verdict, and the ratio to the pre-core stacks (revision e8b79ab from git history,
# run in the same session).  In `make paper` (the HRP-2 rows at the scenario's resolution
# are minutes each).  Figure figures/bench_motion.png.
bench-motion: paper_results/bench_motion/run.json ## benchmark: motion solves (per-iteration split, rows, ratio to the pre-core code)
paper_results/bench_motion/run.json: experiments/bench_motion.py $(PKG) $(STAMP)
	$(RUN) experiments/bench_motion.py

# The 2D multi-contact case studies (issue 8; reconstructions of the companion
# Humanoids 2010 paper): scenario experiments/scenarios/<case>.toml -> NLP ->
# trajectory file -> verification.  Figures figures/2d_<case>_{snapshots,joints,
# torques,forces}.png, tables and trajectory files in paper_results/2d_<case>/.
SCENARIOS := $(wildcard experiments/scenarios/*.toml)
2d: 2d-flexing 2d-sit-to-stand 2d-reach-wall ## all three 2D case studies
2d-flexing: paper_results/2d_flexing/run.json ## 2D case: lean both hands on a table and come back
paper_results/2d_flexing/run.json: experiments/2d_flexing.py experiments/scenarios/2d-flexing.toml $(PKG) $(STAMP)
	$(RUN) experiments/2d_flexing.py
2d-sit-to-stand: paper_results/2d_sit_to_stand/run.json ## 2D case: sit to stand with hands on the armrests
paper_results/2d_sit_to_stand/run.json: experiments/2d_sit_to_stand.py experiments/scenarios/2d-sit-to-stand.toml $(PKG) $(STAMP)
	$(RUN) experiments/2d_sit_to_stand.py
2d-reach-wall: paper_results/2d_reach_wall/run.json ## 2D case: push on a wall with both hands and come back
paper_results/2d_reach_wall/run.json: experiments/2d_reach_wall.py experiments/scenarios/2d-reach-wall.toml $(PKG) $(STAMP)
	$(RUN) experiments/2d_reach_wall.py

# The comparison that reproduces the paper's claim on the 2D cases: taylor /
# grid / chebyshev / taylor_model, every solution verified.  paper_results/motion_2d/.
motion-2d: paper_results/motion_2d/run.json ## 2D cases x constraint methods, verified (the comparison table)
paper_results/motion_2d/run.json: experiments/motion_2d.py $(SCENARIOS) $(PKG) $(STAMP)
	$(RUN) experiments/motion_2d.py

# Closed-form forces (the paper, Eq. 9) vs forces as decision variables (qp_forces) on the
# 2D cases, both verified (issue 8).  paper_results/forces_2d/, figures/forces_2d_*.png.
# About 8.5 min: part of `make paper`.
forces-2d: paper_results/forces_2d/run.json ## 2D cases: closed-form forces vs forces as NLP variables
paper_results/forces_2d/run.json: experiments/forces_2d.py $(SCENARIOS) $(PKG) $(STAMP)
	$(RUN) experiments/forces_2d.py

# Beyond the paper (issue 18): flexing on g1 and icub, the go2 quadruped stepping on a
# step, coarse [quick] spline of each file, every solution verified.
# paper_results/other_robots/, figures/other_robots_joints.png.
other-robots: paper_results/other_robots/run.json ## beyond the paper: g1 / icub flexing, go2 step (3D, coarse spline), verified
paper_results/other_robots/run.json: experiments/other_robots.py experiments/scenarios/flexing-g1.toml experiments/scenarios/flexing-icub.toml experiments/scenarios/go2-step.toml $(PKG) $(STAMP)
	$(RUN) experiments/other_robots.py

# Fig. 1 / §3 (issue 9): HRP-2 (and Talos) lean both hands on a table and come back,
# 3D transcription (repro.motion.nlp3d) with taylor / chebyshev / grid / taylor_model,
# every solution verified.  paper_results/flexing/, figures/flexing_*.png.
flexing: paper_results/flexing/run.json ## Fig. 1: HRP-2/Talos flexing motion (3D, coarse spline), verified
paper_results/flexing/run.json: experiments/flexing.py experiments/scenarios/flexing-hrp2.toml experiments/scenarios/flexing-talos.toml $(PKG) $(STAMP)
	$(RUN) experiments/flexing.py

# Issue 18 item 3: the flexing motion with the table as an obstacle, with and without the
# robot-environment distance rows (two 3D solves; not in `make all`).
flexing-table: paper_results/flexing_table/run.json ## flexing with a table obstacle: distance rows vs none
paper_results/flexing_table/run.json: experiments/flexing_table.py experiments/scenarios/flexing-hrp2-table.toml $(PKG) $(STAMP)
	$(RUN) experiments/flexing_table.py

# The same with every method (hrp2) and on talos + the tractability table
# (part of `make paper`; long).
flexing-full: paper_results/flexing_full/run.json ## Fig. 1 with every method on hrp2, and talos (long)
paper_results/flexing_full/run.json: experiments/flexing_full.py experiments/scenarios/flexing-hrp2.toml experiments/scenarios/flexing-talos.toml $(PKG) $(STAMP)
	$(RUN) experiments/flexing_full.py

# Issue 11: Drake's KinematicTrajectoryOptimization (effort bounds at N sample
# times) versus repro's taylor / taylor_model torque rows on the same fixed-base
# problems, every solution verified by Pinocchio at 10 kHz and certified.
# Needs the optional group peers (drake).  Figures figures/peer_drake_*.png,
# tables paper_results/peer_drake/.
.PHONY: peer-drake peers
$(PEERS_STAMP): $(STAMP)
	$(PY) -m pip install -q $(CONSTRAINTS) -e '.[peers]'
	touch $@
peers: $(PEERS_STAMP) ## install the optional peers group (drake) into .venv

peer-drake: paper_results/peer_drake/run.json ## issue 11: Drake sampled effort bounds vs repro continuous bounds
paper_results/peer_drake/run.json: experiments/peer_drake.py $(PKG) $(PEERS_STAMP)
	$(RUN) experiments/peer_drake.py

# Issue 19: one self-contained HTML page (meshcat viewer, time slider) and one GIF per
# committed motion (every paper_results/**/trajectory.json) in figures/animations/, listed
# with their sizes in figures/animations/index.md.  Last in `make all` (it animates what
# the experiments before it wrote); JOBS worker processes.
TRAJECTORIES = $(shell find paper_results -name trajectory.json 2>/dev/null)
animations: figures/animations/index.md ## HTML page + GIF of every committed motion (figures/animations/)
figures/animations/index.md: experiments/animations.py $(TRAJECTORIES) $(PKG) $(STAMP)
	$(RUN) experiments/animations.py --jobs $(JOBS)

# Issue 19 items 3-4: the committed motions (flexing hrp2/talos, the 2D comparison) executed
# in MuJoCo by feed-forward, feed-forward + joint PD and a whole-body QP; slip, falls,
# forces against the plan; sweeps of mu, mass +-5 %, control delay.  Needs the optional
# group sim (mujoco, also in dev).  paper_results/replay/, figures/replay_*.
# replay-nominal (in make all): the same without the sweeps, paper_results/replay_nominal/.
.PHONY: replay replay-nominal sim
SIM_STAMP := $(VENV)/.sim-installed
$(SIM_STAMP): $(STAMP)
	$(PY) -m pip install -q -e '.[sim]'
	touch $@
sim: $(SIM_STAMP) ## install the optional sim group (mujoco) into .venv

replay: paper_results/replay/run.json ## issue 19: committed motions in MuJoCo, every executor + sweeps
paper_results/replay/run.json: experiments/replay.py $(PKG) $(SIM_STAMP)
	$(RUN) experiments/replay.py

replay-nominal: paper_results/replay_nominal/run.json ## issue 19 (reduced, in make all): MuJoCo replay, nominal physics
paper_results/replay_nominal/run.json: experiments/replay_nominal.py $(PKG) $(SIM_STAMP)
	$(RUN) experiments/replay_nominal.py
