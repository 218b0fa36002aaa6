"""Mutation testing of the physics and control core with Cosmic Ray (``make mutation``; docs/testing.md).

For each module listed in ``tools/mutation.toml`` it plants one small bug at a time (a sign, an operator, a
comparison, a condition, a loop that runs zero times) into a scratch copy of the tree (``.mutation/tree``:
the working files are never touched), runs only the tests that check that module, and counts the mutants
the tests kill. Cosmic Ray rewrites the file on disk and runs a command, so numba-compiled kernels need no
special support; the runs set ``NUMBA_DISABLE_JIT=1`` because numba's cache does not notice a change in a
jitted function of another file (a mutated callee would run its stale compiled code and survive) and the
focused tests run faster interpreted than recompiled for every mutant.

Usage::

    python tools/mutation.py [MODULE ...] [--sample N] [--retest-survivors] [--fresh] [--report]

MODULE is a path below src/flexrobot as listed in tools/mutation.toml (default: all of them). Sessions are
kept in ``.mutation/`` and resumed; a module whose source changed starts again. ``--sample N`` runs a
random (seeded) sample of N mutants of each module, the same sample for the same source (a resumed session
keeps its N when none is given); ``--retest-survivors`` runs the survivors again (after new tests were
written); ``--report`` only prints the table of the sessions so far. The table (killed /
total per module) goes to stdout and ``.mutation/report.md``, the survivors' diffs to
``.mutation/survivors/<module>.txt``. Columns: mutants (of the kept operators, outside the decorators of
``skip_decorators``), run (of them, so far),
killed (a test failed or the run timed out), survived, incompetent (the mutant could not run), pending,
score = killed / (killed + survived).
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import os
import random
import re
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / ".mutation"
TREE = WORK / "tree"
CONFIG = ROOT / "tools" / "mutation.toml"


def _load_config() -> dict:
    with open(CONFIG, "rb") as f:
        return tomllib.load(f)


def _key(module: str) -> str:
    return module.removesuffix(".py").replace("/", ".")


def _decorator_lines(source: Path, names) -> set[int]:
    """The lines of the module's decorators called ``names`` (e.g. ``@njit(cache=True, fastmath=...)``)."""
    lines = set()
    for node in ast.walk(ast.parse(source.read_text())):
        for d in getattr(node, "decorator_list", ()):
            f = d.func if isinstance(d, ast.Call) else d
            if getattr(f, "id", getattr(f, "attr", None)) in names:
                lines.update(range(d.lineno, d.end_lineno + 1))
    return lines


def _kept_filter(settings: dict, source: Path):
    """The predicate of the mutants counted: every mutation of a kept operator and none in a decorator named
    in ``settings.skip_decorators`` (with NUMBA_DISABLE_JIT=1 the arguments of ``@njit`` do nothing:
    ``cache=True`` -> ``False`` and the like are equivalent by construction)."""
    keep = re.compile("|".join(f"(?:{op})" for op in settings["operators"]))
    skip = _decorator_lines(source, settings.get("skip_decorators", ()))
    return lambda w: all(keep.match(m.operator_name) and m.start_pos[0] not in skip for m in w.mutations)


def _copy_tree() -> None:
    """The scratch copy the mutants are written into (sources, tests, pytest configuration)."""
    TREE.mkdir(parents=True, exist_ok=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache")
    for name in ("src", "tests"):
        shutil.rmtree(TREE / name, ignore_errors=True)
        shutil.copytree(ROOT / name, TREE / name, ignore=ignore)
    shutil.copy2(ROOT / "pyproject.toml", TREE / "pyproject.toml")


def _environment() -> dict:
    env = dict(os.environ)
    path = [str(TREE / "src")] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    env.update(PYTHONPATH=os.pathsep.join(path), NUMBA_DISABLE_JIT="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    return env


def _test_command(tests: list[str]) -> str:
    return " ".join([sys.executable, "-m", "pytest", "-x", "-q", "--no-header", "-p", "no:xdist", "-p",
                     "no:cacheprovider", "-o", "addopts=--import-mode=importlib --doctest-modules", *tests])


def _cosmic_ray(*args, env=None) -> None:
    subprocess.run([sys.executable, "-m", "cosmic_ray.cli", *args], cwd=TREE, env=env, check=True)


def _session(module: str, tests: list[str], settings: dict, sample: int | None, fresh: bool, env: dict):
    """Create (or resume) the module's session; returns its database and configuration paths.

    The mutants of the kept operators are put in a seeded random order; ``sample`` N runs the first N of that
    order (the others are marked skipped until a larger N asks for them); None: the N of the session's last
    sample if it had one, else all of them (a new session has none). Results already obtained are kept.
    """
    from cosmic_ray.work_db import WorkDB, WorkResultStorage, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    key = _key(module)
    db_path, cfg_path, stamp = WORK / f"{key}.sqlite", WORK / f"{key}.toml", WORK / f"{key}.stamp"
    source = TREE / "src" / "flexrobot" / module
    # what the mutants' results depend on (skip_decorators only chooses which are counted: no new session)
    digest = hashlib.sha256(source.read_bytes() + repr({k: v for k, v in settings.items()
                                                        if k != "skip_decorators"}).encode()).hexdigest()
    t0 = time.perf_counter()
    baseline = subprocess.run(_test_command(tests).split(), cwd=TREE, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if baseline.returncode != 0:
        sys.exit(f"mutation: the tests of {module} fail without a mutant:\n{baseline.stdout[-2000:]}")
    timeout = max(settings["min_timeout_s"], settings["timeout_factor"] * wall)
    cfg_path.write_text(
        "[cosmic-ray]\n"
        f'module-path = "src/flexrobot/{module}"\n'
        f"timeout = {timeout:.1f}\n"
        "excluded-modules = []\n"
        f'test-command = "{_test_command(tests)}"\n'
        '[cosmic-ray.distributor]\nname = "local"\n')
    sample_path = WORK / f"{key}.sample"
    if fresh or not db_path.exists() or not stamp.exists() or stamp.read_text() != digest:
        db_path.unlink(missing_ok=True)
        sample_path.unlink(missing_ok=True)
        _cosmic_ray("init", str(cfg_path), str(db_path), env=env)
        stamp.write_text(digest)
    if sample is not None:
        sample_path.write_text(str(sample))
    elif sample_path.exists():  # a resumed session keeps its sample (e.g. --retest-survivors alone)
        sample = int(sample_path.read_text())
    keep = _kept_filter(settings, source)
    keep_operator = re.compile("|".join(f"(?:{op})" for op in settings["operators"]))
    skipped = WorkResult(worker_outcome=WorkerOutcome.SKIPPED, output="operator not kept or not in the sample")
    with use_db(str(db_path), WorkDB.Mode.open) as db:
        items = sorted(db.work_items, key=lambda w: w.job_id)
        # the seeded order of the kept operators' mutants, then the decorators' left out (the samples of the
        # sessions measured before skip_decorators keep their order)
        # in the mutants' own order (position, operator, occurrence), not Cosmic Ray's job ids (random per init),
        # so that a new session of the same source draws the same sample
        kept = sorted((w for w in items if all(keep_operator.match(m.operator_name) for m in w.mutations)),
                      key=lambda w: [(m.start_pos, m.operator_name, m.occurrence) for m in w.mutations])
        random.Random(settings["seed"]).shuffle(kept)
        kept = [w for w in kept if keep(w)]
        chosen = {w.job_id for w in (kept if sample is None else kept[:sample])}
        results = dict(db.results)
        with db._session_maker.begin() as session:  # un-skip the chosen ones, skip the others still pending
            for job_id in chosen:
                r = results.get(job_id)
                if r is not None and r.worker_outcome == WorkerOutcome.SKIPPED:
                    session.query(WorkResultStorage).filter(WorkResultStorage.job_id == job_id).delete()
        db.set_multiple_results([w.job_id for w in items if w.job_id not in chosen and w.job_id not in results],
                                skipped)
        pending = sum(1 for j in chosen if j not in results or results[j].worker_outcome == WorkerOutcome.SKIPPED)
    print(f"mutation: {module}: {len(chosen)} of {len(kept)} mutants chosen, {pending} to run, "
          f"{wall:.1f} s per test run, timeout {timeout:.0f} s", flush=True)
    return db_path, cfg_path


def _retest_survivors(db_path: Path) -> None:
    """Forget the survivors' results, so that the next exec runs them again."""
    import sqlalchemy
    from cosmic_ray.work_db import WorkDB, WorkResultStorage, use_db
    from cosmic_ray.work_item import TestOutcome

    with use_db(str(db_path), WorkDB.Mode.open) as db:
        with db._session_maker.begin() as session:
            session.execute(sqlalchemy.delete(WorkResultStorage)
                            .where(WorkResultStorage.test_outcome == TestOutcome.SURVIVED))


def _tally(db_path: Path, keep):
    """(killed, survived, incompetent, pending, mutants of the kept operators, survivors' diffs) of a session."""
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    killed, survived, incompetent, pending, diffs = 0, 0, 0, 0, []
    with use_db(str(db_path), WorkDB.Mode.open) as db:
        items = {w.job_id: w for w in db.work_items}
        kept = sum(1 for w in items.values() if keep(w))
        results = dict(db.results)
        for job_id, w in items.items():
            r = results.get(job_id)
            if not keep(w):
                continue
            if r is None:
                pending += 1
            elif r.worker_outcome == WorkerOutcome.SKIPPED:
                continue
            elif r.test_outcome == TestOutcome.SURVIVED:
                survived += 1
                m = w.mutations[0]
                diffs.append(f"# {m.operator_name} line {m.start_pos[0]}\n{r.diff}\n")
            elif r.test_outcome == TestOutcome.KILLED:
                killed += 1
            else:
                incompetent += 1
    return killed, survived, incompetent, pending, kept, diffs


def _report(modules: list[str], settings: dict) -> str:
    lines = ["| module | mutants | run | killed | survived | incompetent | pending | score |",
             "|---|---|---|---|---|---|---|---|"]
    (WORK / "survivors").mkdir(parents=True, exist_ok=True)
    for module in modules:
        db_path = WORK / f"{_key(module)}.sqlite"
        if not db_path.exists():
            continue
        source = (TREE if TREE.exists() else ROOT) / "src" / "flexrobot" / module
        k, s, inc, pend, kept, diffs = _tally(db_path, _kept_filter(settings, source))
        score = f"{100.0 * k / (k + s):.1f} %" if k + s else "-"
        lines.append(f"| {module} | {kept} | {k + s + inc} | {k} | {s} | {inc} | {pend} | {score} |")
        (WORK / "survivors" / f"{_key(module)}.txt").write_text("\n".join(diffs))
    text = "\n".join(lines) + "\n"
    (WORK / "report.md").write_text(text)
    return text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("modules", nargs="*", help="paths below src/flexrobot (default: every listed module)")
    parser.add_argument("--sample", type=int, default=None, help="run a seeded random sample of N mutants per module")
    parser.add_argument("--retest-survivors", action="store_true", help="run the survivors again (new tests)")
    parser.add_argument("--fresh", action="store_true", help="start the sessions again")
    parser.add_argument("--report", action="store_true", help="only print the table of the sessions so far")
    args = parser.parse_args(argv)
    config = _load_config()
    listed = config["modules"]
    modules = args.modules or list(listed)
    unknown = [m for m in modules if m not in listed]
    if unknown:
        sys.exit(f"mutation: not listed in {CONFIG.relative_to(ROOT)}: {', '.join(unknown)}")
    if not args.report:
        _copy_tree()
        env = _environment()
        for module in modules:
            db_path, cfg_path = _session(module, listed[module], config["settings"], args.sample, args.fresh, env)
            if args.retest_survivors:
                _retest_survivors(db_path)
            _cosmic_ray("exec", str(cfg_path), str(db_path), env=env)
            print(_report([module], config["settings"]).splitlines()[-1], flush=True)
    print(_report(list(listed), config["settings"]), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
