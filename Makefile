# make demo        : install (pinned: requirements/runtime.txt), then run a local swarm with
#                    its live dashboard (router embedded)
# make test        : install with the test tools (pinned: requirements/test.txt), then run
#                    ruff, mypy (pure core), the docstrings' examples (doctest) and the suite
# make lock        : refresh both lock files to the newest versions within pyproject's ranges
# make test-latest : the same checks in a separate venv with the newest versions (no lock),
#                    so a refresh of the lock is a tested step (docs/DEVELOPMENT.md)
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
LATEST ?= .venv-latest
SCENARIO ?= paper_pool
# Every install is from a lock with hashes; the project itself is built with the locked
# setuptools (no build isolation, so nothing unpinned is downloaded for the build).
PIP_LOCKED = pip install --quiet --require-hashes --no-deps
PIP_SELF   = pip install --quiet --no-deps --no-build-isolation -e .
# uv resolves one lock for every supported Python at once (--universal: markers per
# version), which pip-tools cannot; its version is itself pinned in requirements/test.txt.
UV_COMPILE = $(BIN)/uv pip compile --quiet --universal --python-version 3.10 --generate-hashes \
             --custom-compile-command "make lock"

.PHONY: install install-test demo test test-latest lint lock bench bench-report clean mutate

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

install: $(BIN)/python
	$(BIN)/$(PIP_LOCKED) -r requirements/runtime.txt
	$(BIN)/$(PIP_SELF)

install-test: $(BIN)/python
	$(BIN)/$(PIP_LOCKED) -r requirements/test.txt
	$(BIN)/$(PIP_SELF)

demo: install
	$(BIN)/swarm launch $(SCENARIO) --dashboard

lint: install-test
	$(BIN)/ruff check .

# The suite runs on $(TEST_WORKERS) pytest-xdist workers (docs/DEVELOPMENT.md): the
# multi-process tests wait on real time far more than they compute. loadgroup hands out
# the tests one at a time, except that the tests of one xdist_group (a file whose module
# fixture is built once) go to one worker. The tests marked `serial` need the machine to
# themselves: they run afterwards, one at a time.
TEST_WORKERS ?= 2
PYTEST = -m pytest -q -p no:cacheprovider

# The checks of `make test`, with the tools of the venv given as $(1).
define CHECKS
	$(1)/ruff check .
	$(1)/mypy
	$(1)/python $(PYTEST) --doctest-modules swarm simulator agents dashboards
	$(1)/python $(PYTEST) -n $(TEST_WORKERS) --dist loadgroup -m "not serial" --durations=15
	$(1)/python $(PYTEST) -m serial --durations=5
endef

test: install-test
	$(BIN)/python scripts/lockcheck.py requirements/test.txt
	$(call CHECKS,$(BIN))

# requirements/test.txt first (runtime, test, lint, lock and build tools), then
# requirements/runtime.txt constrained by it, so `make demo` and `make test` agree.
lock: install-test
	$(UV_COMPILE) --upgrade --extra test --extra dev pyproject.toml requirements/build.in \
	    -o requirements/test.txt
	$(UV_COMPILE) --upgrade pyproject.toml requirements/build.in \
	    -c requirements/test.txt -o requirements/runtime.txt
	@echo "lock refreshed: run make test (and make test-latest) before committing it"

test-latest:
	rm -rf $(LATEST)
	$(PYTHON) -m venv $(LATEST)
	$(LATEST)/bin/pip install --quiet --upgrade pip 'setuptools>=68'
	$(LATEST)/bin/pip install --quiet --upgrade --upgrade-strategy eager -e '.[test]'
	$(LATEST)/bin/pip freeze --exclude-editable > $(LATEST)/freeze.txt
	@echo "newest versions within pyproject's ranges: $(LATEST)/freeze.txt"
	$(call CHECKS,$(LATEST)/bin)

# make bench        : every result the documents show, re-measured in turn (~75 min), then the report step
# make bench-report : BENCHMARKS.md and docs/MUTATION.md rendered again from their templates
#                     (bench/*.template.md) and bench/results/*.json; runs nothing
bench: install-test
	$(BIN)/python bench/run_all.py
	$(BIN)/python bench/report.py

bench-report:
	$(BIN)/python bench/report.py

# make mutate : mutation testing of the pure core (mutmut 3, [tool.mutmut] in pyproject.toml);
# slow (20–45 minutes on 2 cores), never part of `make test`. Report: docs/MUTATION.md.
mutate: install-test
	$(BIN)/pip install --quiet 'mutmut>=3.3,<4'
	$(BIN)/mutmut run --max-children 2
	$(BIN)/python bench/mutation_report.py
	$(BIN)/python bench/report.py

clean:
	rm -rf $(VENV) $(LATEST) *.egg-info .pytest_cache .ruff_cache mutants
