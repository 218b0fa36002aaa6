"""Collection rules of the whole suite (tests/ and the doctests of src/flexrobot), and its one BLAS thread."""

import importlib.util

import pytest
from threadpoolctl import threadpool_limits

# Exudyn is a pinned dependency, but the suite still runs without it: the tests that need it importorskip it,
# and the two modules whose doctests run it are not collected.
collect_ignore = [] if importlib.util.find_spec("exudyn") else [
    "src/flexrobot/engines/exudyn_engine.py", "src/flexrobot/experiments/compare.py"]


@pytest.fixture(autouse=True, scope="session")
def one_blas_thread():
    """One BLAS thread per test process, as the CLI runs (:func:`flexrobot.cli.main`): the model's matrices are
    small, and xdist's workers already share the cores."""
    with threadpool_limits(limits=1, user_api="blas"):
        yield
