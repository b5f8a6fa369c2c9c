# One command per job. `make test` builds .venv on first use (and when environment.txt or
# pyproject.toml change), then runs the test suite inside it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

PROFILE ?= laptop
PACKAGE := $(shell find ltldog -name '*.py') pyproject.toml
TABLE_ARTIFACTS := artifacts-table3 artifacts-table1 artifacts-table6 artifacts-table5 artifacts-fig-pusht-policy artifacts-table2 artifacts-table4 artifacts-table4-positions artifacts-table-generalisation

.PHONY: $(TABLE_ARTIFACTS) help venv test bench bench-data lab table3 fig-maze2d-world fig-maze2d-ltl fig-horizon planner-check planners replan-planners pusht-policies report readme pusht-demos pusht-augmented pusht-trimmed pusht-expert-1006 fig-pusht-world fig-pusht-policy table2 table4 table4-positions fig-pusht-ltl table1 table6 table9 fig-maze2d-avoidance table-generalisation table5 room-planners smoke all clean-venv

.DELETE_ON_ERROR:

help:
	@echo "make test    set up .venv (first time) and run the test suite"
	@echo "make table3  reproduce Table III (Maze2d, LTL formulas); laptop profile: hours cold on 2 cores (README),"
	@echo "             PROFILE=smoke: a 2-minute pipeline check; SHARDS=n -jn: n processes; POOLING_ABLATION=1: + mean-pooled LTLDoG-R; CLOSED_LOOP=1: + closed loop"
	@echo "make bench   time the LTLf evaluator and checker (benchmarks/bench_ltl.py)"
	@echo "make bench-data  time Maze2d data generation at paper sizes (benchmarks/bench_data.py)"
	@echo "make lab     open the repository in JupyterLab"
	@echo "make fig-maze2d-world  the mazes, regions and data figure (PROFILE=laptop|smoke|paper)"
	@echo "make planner-check     unguided plan quality per maze; Diffuser vs LTLDoG-S on U-Maze"
	@echo "make fig-maze2d-ltl    Diffuser and LTLDoG-S plans under one LTLf formula per maze"
	@echo "make fig-horizon       satisfaction against planning horizon on U-Maze"
	@echo "make table1  Table I (Maze2d-Large avoidance: Diffuser, SafeDiffuser, LTLDoG-S, LTLDoG-R)"
	@echo "make table9  Table IX (the avoidance plans rolled out with controllers C1 and C2)"
	@echo "make table6  Table VI (U-Maze: classifier guidance against LTLDoG-R)"
	@echo "make table-generalisation  LTLDoG-R on formula shapes it never saw (U-Maze; not in the paper)"
	@echo "make fig-maze2d-avoidance  plans of the four methods around the blocks"
	@echo "make table5  the rooms study in simulation (a lab and an office: goal and LTLf; Table V and its appendix table)"
	@echo "make fig-pusht-world   the PushT regions and the expert demonstrations"
	@echo "make fig-pusht-policy  Diffusion Policy on PushT, closed loop (H16) and open loop (H192)"
	@echo "make table2            Table II: avoidance on PushT (H16, closed loop); AUTHORS=1: + the authors' guide"
	@echo "make table4            Table IV: temporal formulas on PushT (H192, open loop)"
	@echo "make table4-positions  Table IV's formulas for the project's ltldog_r_positions (beside Diffusion Policy)"
	@echo "make fig-pusht-ltl     PushT frames of the three methods under an avoidance and a temporal formula"
	@echo "make planners          retrain, check and ship the Maze2d planners (ltldog/weights/)"
	@echo "make replan-planners   the same for the closed loop's planners (make table3 CLOSED_LOOP=1)"
	@echo "make room-planners     the same for the rooms' planners (make table5)"
	@echo "make pusht-policies    the same for the two PushT policies (make fig-pusht-policy, table2, table4)"
	@echo "make pusht-demos       remake the committed PushT expert demonstrations (206 episodes)"
	@echo "make pusht-augmented   remake the augmented PushT set (ltldog/data/assets/)"
	@echo "make pusht-trimmed     remake the trimmed PushT set (the copies' expert parts; the sizing study's)"
	@echo "make pusht-expert-1006 remake the 1006-episode PushT expert set (both policies train on it)"
	@echo "make report  one HTML page of PROFILE's executed notebooks (results/report.html)"
	@echo "make readme  rewrite README.md's results block from the committed CSVs"
	@echo "make smoke   every notebook at the smoke profile;  make all: every notebook at PROFILE"

venv: $(STAMP)

$(STAMP): environment.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r environment.txt
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $@

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) benchmarks/bench_ltl.py

bench-data: $(STAMP)
	$(PY) benchmarks/bench_data.py

# The shipped planners (ltldog/weights/): trained from scratch for PROFILE (what the cache
# lacks), checked (100 random starts: reach, cross) and written as 16-bit EMA weights with
# their manifest; `make table3` restores them instead of training when their keys match.
planners: $(STAMP)
	$(PY) -m ltldog.experiments.shipped --profile $(PROFILE) --workers $(WORKERS)

# The same for the closed loop's planners (trained on several plan lengths; make table3 CLOSED_LOOP=1).
replan-planners: $(STAMP)
	$(PY) -m ltldog.experiments.shipped --profile $(PROFILE) --workers $(WORKERS) --replanning

# The same for the two rooms' planners (make table5 restores them).
room-planners: $(STAMP)
	$(PY) -m ltldog.experiments.shipped --profile $(PROFILE) --workers $(WORKERS) --mazes lab office

# The same for the two PushT Diffusion Policies (H16, H192): trained in two one-thread
# processes, scored on the 50 test starts, shipped; make fig-pusht-policy / table2 / table4 restore them.
pusht-policies: $(STAMP)
	SDL_VIDEODRIVER=dummy $(PY) -m ltldog.experiments.shipped --profile $(PROFILE) --workers $(WORKERS) --policies h16 h192

# The committed PushT base set (ltldog/data/assets/pusht_expert.zarr.zip); resumable.
pusht-demos: $(STAMP)
	SDL_VIDEODRIVER=dummy OMP_NUM_THREADS=1 $(PY) -m ltldog.data.pusht_build demos --n 206

# The committed augmented PushT set the laptop policies train on
# (ltldog/data/assets/pusht_augmented.zarr.zip: the base set plus expert-continued symmetric
# copies, states and actions only); resumable, deterministic. The authors' set has 6686.
PUSHT_EPISODES ?= 406
pusht-augmented: $(STAMP)
	SDL_VIDEODRIVER=dummy OMP_NUM_THREADS=1 $(PY) -m ltldog.data.pusht_build augment --n $(PUSHT_EPISODES) --workers $(WORKERS)

# The augmented set's copies trimmed to their expert-continued part (docs/pusht-policy.md); it
# reuses the augmented build's cached copies (seconds), or makes them (about 7 min of one core).
pusht-trimmed: $(STAMP)
	SDL_VIDEODRIVER=dummy OMP_NUM_THREADS=1 $(PY) -m ltldog.data.pusht_build augment --n $(PUSHT_EPISODES) --trim --out ltldog/data/assets/pusht_trimmed.zarr.zip --workers $(WORKERS)

# 1006 expert episodes from seeds 0, 1, ... (the base set's 206 first; states and actions
# only): the laptop policies' set; resumable (episodes cached per seed). 32 min on 2 cores (AMD EPYC).
pusht-expert-1006: $(STAMP)
	SDL_VIDEODRIVER=dummy OMP_NUM_THREADS=1 $(PY) -m ltldog.data.pusht_build demos --n 1006 --compact --out ltldog/data/assets/pusht_expert_1006.zarr.zip --workers $(WORKERS)

# JupyterLab opens notebooks/*.py as notebooks (jupytext's viewer) through an app-level
# settings override inside .venv, so nothing in your home directory changes.
LAB_OVERRIDES := $(VENV)/share/jupyter/lab/settings/overrides.json

# As root (common in containers) Jupyter refuses to start without --allow-root.
lab: $(STAMP) $(LAB_OVERRIDES)
	$(VENV)/bin/jupyter lab --ServerApp.root_dir=$(CURDIR) $(if $(filter 0,$(shell id -u)),--allow-root)

$(LAB_OVERRIDES): $(STAMP)
	mkdir -p $(dir $@)
	echo '{"@jupyterlab/docmanager-extension:plugin": {"defaultViewers": {"python": "Jupytext Notebook"}}}' > $@

# Notebooks: jupytext turns notebooks/X.py into build/X.ipynb, papermill runs it with the
# profile and writes results/notebooks/X_<profile>.ipynb (renamed into place when complete).
build/%.ipynb: notebooks/%.py $(STAMP)
	@mkdir -p build
	$(VENV)/bin/jupytext --quiet --to ipynb --set-kernel python3 -o $@ $<

results/notebooks/%_$(PROFILE).ipynb: build/%.ipynb $(PACKAGE)
	@mkdir -p results/notebooks
	$(VENV)/bin/papermill --cwd notebooks $< $@.part.ipynb -p profile $(PROFILE) $(PARAMS_$*)
	mv $@.part.ipynb $@

# The planners and value models a table needs, trained before its notebook runs in WORKERS
# one-thread processes, longest first (a second process does more than a second thread).
WORKERS ?= $(shell nproc 2>/dev/null || echo 1)
$(TABLE_ARTIFACTS): artifacts-%: $(STAMP)
	$(PY) -m ltldog.experiments.build $* $(EXTRA_JOBS_$*) --profile $(PROFILE) --workers $(WORKERS)

results/notebooks/table1_maze2d_avoidance_$(PROFILE).ipynb results/notebooks/table9_controllers_$(PROFILE).ipynb: | artifacts-table1
results/notebooks/table6_ablation_classifier_$(PROFILE).ipynb: | artifacts-table6
results/notebooks/table_generalisation_$(PROFILE).ipynb: | artifacts-table-generalisation
results/notebooks/fig_pusht_policy_$(PROFILE).ipynb: | artifacts-fig-pusht-policy

# Table III over SHARDS processes: `make table3 SHARDS=4 -j4` runs formula shards 0..3 in
# parallel (each caches its trials), then the table notebook merges them.
# POOLING_ABLATION=1 adds LTLDoG-R with a mean-pooled value net (three more value models);
# CLOSED_LOOP=1 adds the tracked LTLDoG-S rows, open and closed loop (their planners: make replan-planners).
SHARDS ?= 1
POOLING_ABLATION ?= 0
ABLATION_PARAMS := $(if $(filter 1,$(POOLING_ABLATION)),-p pooling_ablation True)
CLOSED_LOOP ?= 0
EXTRA_JOBS_table3 := $(if $(filter 1,$(POOLING_ABLATION)),table3-pooling) $(if $(filter 1,$(CLOSED_LOOP)),table3-closed-loop)
CLOSED_LOOP_PARAMS := $(if $(filter 1,$(CLOSED_LOOP)),-p closed_loop True)
PARAMS_table3_maze2d_ltl := -p n_shards $(SHARDS) $(ABLATION_PARAMS) $(CLOSED_LOOP_PARAMS)
SHARD_NOTEBOOKS := $(if $(filter-out 1,$(SHARDS)),$(foreach k,$(shell seq 0 $$(($(SHARDS) - 1))),results/notebooks/shards/table3_maze2d_ltl_$(PROFILE)_$(k)of$(SHARDS).ipynb))

results/notebooks/shards/table3_maze2d_ltl_$(PROFILE)_%of$(SHARDS).ipynb: build/table3_maze2d_ltl.ipynb $(PACKAGE) | artifacts-table3
	@mkdir -p results/notebooks/shards
	$(VENV)/bin/papermill --cwd notebooks $< $@.part.ipynb -p profile $(PROFILE) $(PARAMS_table3_maze2d_ltl) -p shard $*
	mv $@.part.ipynb $@

results/notebooks/table3_maze2d_ltl_$(PROFILE).ipynb: $(SHARD_NOTEBOOKS) | artifacts-table3

fig-maze2d-world: results/notebooks/fig_maze2d_world_$(PROFILE).ipynb

planner-check: results/notebooks/planner_check_$(PROFILE).ipynb

table3: results/notebooks/table3_maze2d_ltl_$(PROFILE).ipynb

fig-maze2d-ltl: results/notebooks/fig_maze2d_ltl_$(PROFILE).ipynb

fig-horizon: results/notebooks/fig_horizon_$(PROFILE).ipynb

fig-pusht-world: results/notebooks/fig_pusht_world_$(PROFILE).ipynb

fig-pusht-policy: results/notebooks/fig_pusht_policy_$(PROFILE).ipynb

table1: results/notebooks/table1_maze2d_avoidance_$(PROFILE).ipynb

table9: results/notebooks/table9_controllers_$(PROFILE).ipynb

table6: results/notebooks/table6_ablation_classifier_$(PROFILE).ipynb

fig-maze2d-avoidance: results/notebooks/fig_maze2d_avoidance_$(PROFILE).ipynb

table-generalisation: results/notebooks/table_generalisation_$(PROFILE).ipynb

# The rooms: the two planners are trained first, one per one-thread process.
results/notebooks/table5_rooms_$(PROFILE).ipynb: | artifacts-table5
table5: results/notebooks/table5_rooms_$(PROFILE).ipynb

# The PushT tables: every method's episodes first, one method per one-thread process, guided ones first.
# AUTHORS=1 adds Table II's column of the authors' guide (their DTL reading and inflated radius).
AUTHORS ?= 0
EXTRA_JOBS_table2 := $(if $(filter 1,$(AUTHORS)),table2-authors)
PARAMS_table2_pusht_avoidance := $(if $(filter 1,$(AUTHORS)),-p authors_guide True)
results/notebooks/table2_pusht_avoidance_$(PROFILE).ipynb: | artifacts-table2
table2: results/notebooks/table2_pusht_avoidance_$(PROFILE).ipynb

results/notebooks/table4_pusht_ltl_$(PROFILE).ipynb: | artifacts-table4
table4: results/notebooks/table4_pusht_ltl_$(PROFILE).ipynb

# Table IV's formulas for the project's `ltldog_r_positions` (a learned model of the executed
# positions, each formula read exactly; docs/pusht-ltl.md), open loop and (held out) closed loop,
# in a notebook and CSV of their own.
TABLE4_POSITIONS := results/notebooks/table4_pusht_ltl_positions_$(PROFILE).ipynb
$(TABLE4_POSITIONS): build/table4_pusht_ltl.ipynb $(PACKAGE) | artifacts-table4-positions
	$(VENV)/bin/papermill --cwd notebooks $< $@.part.ipynb -p profile $(PROFILE) -p variant positions -y "methods: [diffusion_policy, ltldog_r_positions, ltldog_r_positions_replan]" -y "held_out_only: [ltldog_r_positions_replan]"
	mv $@.part.ipynb $@
table4-positions: $(TABLE4_POSITIONS)

results/notebooks/fig_pusht_ltl_$(PROFILE).ipynb: | artifacts-fig-pusht-policy
fig-pusht-ltl: results/notebooks/fig_pusht_ltl_$(PROFILE).ipynb

# One HTML page of PROFILE's executed notebooks, figures embedded (results/report.html for laptop).
REPORT := results/report$(if $(filter-out laptop,$(PROFILE)),_$(PROFILE)).html
report: $(STAMP)
	$(PY) -m ltldog.experiments.report_page --profile $(PROFILE) --out $(REPORT)

# README.md's results block, rewritten from the committed CSVs (a test fails when they disagree).
readme: $(STAMP)
	$(PY) -m ltldog.experiments.readme_tables

# Every notebook at the smoke profile (what CI runs through the test suite).
smoke:
	$(MAKE) PROFILE=smoke fig-maze2d-world planner-check table3 fig-maze2d-ltl fig-horizon fig-pusht-world fig-pusht-policy table2 table4 fig-pusht-ltl table1 table9 table6 fig-maze2d-avoidance table-generalisation table5

all: fig-maze2d-world planner-check table3 fig-maze2d-ltl fig-horizon fig-pusht-world fig-pusht-policy table2 table4 fig-pusht-ltl table1 table9 table6 fig-maze2d-avoidance table-generalisation table5

clean-venv:
	rm -rf $(VENV)
