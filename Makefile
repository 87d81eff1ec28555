# make demo : install, then run a local swarm with its live dashboard (router embedded)
# make test : install with test dependencies, then run ruff, mypy (pure core), the docstrings'
#             examples (doctest) and the whole test suite
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
SCENARIO ?= paper_pool

.PHONY: install install-test demo test lint bench clean mutate

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

install: $(BIN)/python
	$(BIN)/pip install --quiet -e .

install-test: $(BIN)/python
	$(BIN)/pip install --quiet -e '.[test]'

demo: install
	$(BIN)/swarm launch $(SCENARIO) --dashboard

lint: install-test
	$(BIN)/ruff check .

test: install-test
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/python -m pytest -q -p no:cacheprovider --doctest-modules swarm simulator agents dashboards
	$(BIN)/python -m pytest -q -p no:cacheprovider

bench: install-test
	$(BIN)/python bench/run_all.py

# make mutate : mutation testing of the pure core (mutmut 3, [tool.mutmut] in pyproject.toml);
# slow (about 20 minutes on 2 cores), never part of `make test`. Report: docs/MUTATION.md.
mutate: install-test
	$(BIN)/pip install --quiet -e '.[test,mutate]'
	$(BIN)/mutmut run --max-children 2
	$(BIN)/python bench/mutation_report.py

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache .ruff_cache mutants
