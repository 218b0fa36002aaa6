# Two commands do all the set-up: `make test` and `make paper`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
COMPILED := $(VENV)/.compiled

.PHONY: test coverage paper bench mutation clean clean-cache

# Python's bytecode caches are written into the tree's __pycache__ (beside numba's) even where the environment
# sets PYTHONDONTWRITEBYTECODE: without them every test worker, spawned process and report worker compiles the
# package and the tests from source (2.4 s of each worker's collection; docs/testing.md).
unexport PYTHONDONTWRITEBYTECODE

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found (set PYTHON=...)"; exit 2; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# numba compiles each kernel into its on-disk cache (src/flexrobot/__pycache__) at its first call: about a
# minute of CPU, paid by the first run of every process pool. Done once here, after the install (like the
# build of a compiled extension), by the fast report, which calls every kernel the report uses, and
# tools/compile_kernels.py, which calls the package's other kernels (batch plants, task-space batch, ...).
# A changed source file is recompiled at its next call, but numba does not see a change in a kernel of another
# module that a cached kernel calls (the closed loop's kernel calls the laws' kernels): after editing one,
# `make clean-cache` (or the tests compare a stale loop).
$(COMPILED): $(STAMP)
	rm -rf $(VENV)/precompile
	$(BIN)/flexrobot paper --fast --workers 1 --quiet --out $(VENV)/precompile
	rm -rf $(VENV)/precompile
	$(BIN)/python tools/compile_kernels.py
	touch $@

test: $(COMPILED)
	$(BIN)/python -m pytest

# line coverage of the package (the whole suite, in parallel; >= 90 %), then the same without experiments/
coverage: $(STAMP)
	$(BIN)/python -m pytest -q --cov=flexrobot --cov-report=term --cov-fail-under=90
	$(BIN)/python -m coverage report --omit='*/experiments/*' --skip-covered

paper: $(COMPILED)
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

# numba's on-disk caches of the package (recompiled at the next run, or by the compile step)
clean-cache:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
	rm -f $(COMPILED)
