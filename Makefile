# Two commands do all the set-up: `make test` and `make paper`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: test coverage paper bench mutation clean

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found (set PYTHON=...)"; exit 2; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest

# line coverage of the package (the whole suite, in parallel; >= 90 %), then the same without experiments/
coverage: $(STAMP)
	$(BIN)/python -m pytest -q --cov=flexrobot --cov-report=term --cov-fail-under=90
	$(BIN)/python -m coverage report --omit='*/experiments/*' --skip-covered

paper: $(STAMP)
	$(BIN)/flexrobot paper --out results/paper

# mutation testing of the physics and control core (slow, not in CI; docs/testing.md). Options:
# make mutation MODULES="control/ctc.py integrators.py" MUTATION_ARGS="--sample 100"
$(VENV)/.installed-mutation: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,mutation]'
	touch $@

mutation: $(VENV)/.installed-mutation
	$(BIN)/python tools/mutation.py $(MODULES) $(MUTATION_ARGS)

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_dynamics.py

clean:
	rm -rf $(VENV) results
