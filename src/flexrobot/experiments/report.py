"""``flexrobot paper``: run the paper's experiments and write ``results/paper/report.md``."""

from __future__ import annotations

import platform
import time
from datetime import datetime, timezone
from pathlib import Path

from functools import partial

from .. import __version__
from ..output import atomic_write
from . import compare, control, model, vibration, vibration_control
from .control_runs import FAST, FULL, ControlRuns
from .parallel import BackgroundCalls


#: The title of the cross-check's section (its runs may start before the other sections: :func:`write_report`).
CROSS_CHECK = "cross-check: Exudyn"


def cross_check_sizes(settings) -> dict:
    """The cross-check's arguments (:func:`~flexrobot.experiments.compare.compare_experiment`) in ``settings``.

    Parameters
    ----------
    settings : Settings
        The report's configuration (:data:`~flexrobot.experiments.control_runs.FULL` or ``FAST``).

    Examples
    --------
    >>> cross_check_sizes(FULL)["loads"]
    (0, 3, 5)
    """
    return dict(t_end_s=settings.t_model_s, loads=settings.cross_check_loads, meshes=settings.cross_check_meshes,
                sag_meshes=settings.sag_meshes)


def sections(out, progress: bool = True, fast: bool = False, workers: int | None = None, pending=None):
    """(title, function(out) -> markdown) of every experiment, in report order; the control sections share one
    :class:`ControlRuns` (their cases, computed as sweeps into ``out/sweeps``).

    Parameters
    ----------
    out : Path
        The report's directory.
    progress : bool
        Progress bars over the sweeps' cases.
    fast : bool
        The fast configuration (:data:`~flexrobot.experiments.control_runs.FAST`: short runs, one load, a few
        controllers, a coarse mesh): every section and code path, numbers that mean nothing.
    workers : int, optional
        Worker processes of the sweeps and of the cross-check's prescribed-drive runs (default: the
        machine's cores).
    pending : BackgroundCalls, optional
        The cross-check's runs, started already (:func:`write_report`).

    Examples
    --------
    >>> import tempfile
    >>> titles = [title for title, _ in sections(Path(tempfile.mkdtemp()), progress=False)]
    >>> titles[0], titles[-1]
    ('model: drive torques', 'cross-check: Exudyn')
    """
    settings = FAST if fast else FULL
    runs = ControlRuns(out, progress=progress, settings=settings, workers=workers)
    t_model = settings.t_model_s
    return [
        ("model: drive torques", partial(model.torques_experiment, t_end_s=t_model)),
        ("model: elastic deviation", partial(model.deviation_experiment, t_end_s=t_model)),
        ("model: natural frequencies", model.modes_experiment),
        ("model: geometric stiffening", partial(model.stiffening_experiment, spinup_t_end_s=settings.t_spinup_s)),
        *[(title, partial(func, runs=runs)) for title, func in control.SECTIONS],
        *[(title, partial(func, runs=runs)) for title, func in vibration.SECTIONS],
        *[(title, partial(func, runs=runs)) for title, func in vibration_control.SECTIONS],
        ("claims: the paper's claims beside our measured answers", partial(control.claims_section, runs=runs)),
        (CROSS_CHECK, partial(compare.compare_experiment, **cross_check_sizes(settings), workers=workers,
                              pending=pending)),
    ]


def write_report(out_dir, only=None, progress: bool = True, fast: bool = False, workers: int | None = None) -> Path:
    """Run the experiments (all, or those whose title contains ``only``) and write the report.

    Parameters
    ----------
    out_dir : str or Path
        The report's directory (``report.md``, ``figures/``, ``sweeps/``).
    only : str, optional
        Run only the sections whose title contains this text.
    progress : bool
        Print each section's progress and time.
    fast : bool
        The fast configuration (see :func:`sections`; ``flexrobot paper --fast``), said in the report's header.
    workers : int, optional
        Worker processes of the sweeps (default: the machine's cores). With more than one, the cross-check's
        runs start at once on a worker of their own and run while the other sections do (their wall times
        in its table are then those of a shared machine); with one, every section runs in turn.

    Examples
    --------
    The whole report takes many minutes (``make paper``), the fast one about a minute; a title that matches no
    section writes the report's header only:

    >>> import tempfile
    >>> report = write_report(tempfile.mkdtemp(), only="no such section", progress=False)
    >>> report.read_text().splitlines()[0]
    "# flexrobot: reproduction of the paper's experiments"
    """
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    parts = []
    wall0 = time.perf_counter()
    pending = None
    if workers != 1 and (only is None or only in CROSS_CHECK):
        pending = BackgroundCalls(compare.cross_check_calls(**cross_check_sizes(FAST if fast else FULL)))
    todo = [(t, f) for t, f in sections(out, progress, fast, workers, pending) if only is None or only in t]
    try:
        for i, (title, func) in enumerate(todo):
            if progress:
                print(f"[{i + 1}/{len(todo)}] {title} ...", flush=True)
            t0 = time.perf_counter()
            parts.append(func(out))
            if progress:
                print(f"      done in {time.perf_counter() - t0:.1f} s", flush=True)
    finally:
        if pending is not None:
            pending.close()
    header = [
        "# flexrobot: reproduction of the paper's experiments",
        "",
        "\"Adaptive Sliding Mode Neural Network Control and Flexible Vibration Suppression of a Flexible Spatial "
        "Parallel Robot\", reproduced on the robot that `shared/SPEC.md` fixes (the paper gives no geometry). "
        "The paper's values are quoted beside ours where it has them; ours need not match them.",
        "",
        f"flexrobot {__version__}, Python {platform.python_version()}, {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC, "
        f"total wall time {time.perf_counter() - wall0:.0f} s. Reproduce with `make paper`.",
        "",
    ]
    if fast:
        header += ["**Fast configuration** (`flexrobot paper --fast`): runs of milliseconds, one load, a few "
                   "controllers, a coarse mesh. It exercises every section; its numbers and verdicts mean nothing.",
                   ""]
    report = out / "report.md"
    atomic_write(report, "\n".join(header) + "\n" + "\n".join(parts))
    return report
