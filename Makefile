# One command per job. `make test` builds .venv on first use (and when environment.txt or
# pyproject.toml change), then runs the test suite inside it.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: help venv test bench lab table3 clean-venv

help:
	@echo "make test    set up .venv (first time) and run the test suite"
	@echo "make table3  reproduce Table III (Maze2d, LTL formulas)"
	@echo "make bench   time the LTLf evaluator and checker (benchmarks/bench_ltl.py)"
	@echo "make lab     open the repository in JupyterLab"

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

# JupyterLab opens notebooks/*.py as notebooks (jupytext's viewer) through an app-level
# settings override inside .venv, so nothing in your home directory changes.
LAB_OVERRIDES := $(VENV)/share/jupyter/lab/settings/overrides.json

lab: $(STAMP) $(LAB_OVERRIDES)
	$(VENV)/bin/jupyter lab --ServerApp.root_dir=$(CURDIR)

$(LAB_OVERRIDES): $(STAMP)
	mkdir -p $(dir $@)
	echo '{"@jupyterlab/docmanager-extension:plugin": {"defaultViewers": {"python": "Jupytext Notebook"}}}' > $@

table3:
	@echo "make table3: not yet available (the Table III notebook is tracked in issue 6)" >&2
	@exit 2

clean-venv:
	rm -rf $(VENV)
