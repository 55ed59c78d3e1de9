# Quick start: `make run` and `make test` each set up .venv (if missing or stale) and run.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: run test mutation bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# One stamp per set of extras: re-installs when pyproject.toml changes.
$(VENV)/.installed-run: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[plot,sumo]'
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[all,dev]'
	touch $@

$(VENV)/.installed-mutation: $(VENV)/.installed-test
	$(BIN)/python -m pip install --quiet -e '.[all,dev,mutation]'
	touch $@

# The model curves, then the default study: the five vehicle policies against assertive and Chicken
# pedestrians at three pedestrian demands, three seeds each (90 SUMO runs; see the README for its time).
run: $(VENV)/.installed-run
	$(BIN)/chicken-traffic curve --out results/curves
	$(BIN)/chicken-traffic compare scenarios/crosswalk.toml --pedestrians assertive chicken \
		--pedestrian-demand 50 200 800 --seeds 0 1 2 --out results/study

# The suite on two pytest-xdist workers (the machines here have 2 cores; PYTEST_WORKERS=0 runs it serially, as a
# plain `.venv/bin/python -m pytest` does). loadgroup: the tests sharing a module-scoped fixture (one SUMO run, one
# node process) stay on one worker, which runs it once (tests/conftest.py groups them); the rest go to whichever is free.
PYTEST_WORKERS ?= 2
test: $(VENV)/.installed-test
	$(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadgroup

# Mutation testing of the safety-critical modules ([tool.mutmut] in pyproject.toml; not in CI: 16 min on
# 2 cores), then the score per module; fails on a survivor not listed in tests/equivalent_mutants.toml.
mutation: $(VENV)/.installed-mutation
	$(BIN)/mutmut run --max-children 2
	$(BIN)/python tests/mutation_score.py

# Speed against in-run baselines, printed as ratios (the README's benchmark tables).
bench: $(VENV)/.installed-test
	for script in benchmarks/bench_*.py; do echo "== $$script"; $(BIN)/python $$script || exit 1; done

clean:
	rm -rf $(VENV) results mutants .pytest_cache .hypothesis
