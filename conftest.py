"""Collection rules of the whole suite (tests/ and the doctests of src/flexrobot)."""

import importlib.util

# Exudyn is a pinned dependency, but the suite still runs without it: the tests that need it importorskip it,
# and the two modules whose doctests run it are not collected.
collect_ignore = [] if importlib.util.find_spec("exudyn") else [
    "src/flexrobot/engines/exudyn_engine.py", "src/flexrobot/experiments/compare.py"]
