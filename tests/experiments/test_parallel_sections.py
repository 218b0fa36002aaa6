"""The Exudyn cross-check section gives the same text on one worker and with its runs started earlier on a
worker of their own (as ``make paper`` runs it): its prescribed-drive runs are independent and each runs
single-threaded; a pool of workers keeps the calls' order."""

import pytest

from flexrobot.experiments import compare, parallel
from flexrobot.experiments.control_runs import FAST
from flexrobot.experiments.report import CROSS_CHECK, cross_check_sizes, write_report


def without_wall_times(markdown: str) -> str:
    """The section with the cells of every table column whose header names a wall time blanked (each run's
    own clock, the one thing that differs between two runs)."""
    lines, wall = [], set()
    for line in markdown.splitlines():
        cells = line.split("|")
        if not line.startswith("|"):
            wall = set()
        elif "wall" in line:
            wall = {i for i, cell in enumerate(cells) if "wall" in cell}
        lines.append("|".join("·" if i in wall else cell for i, cell in enumerate(cells)))
    return "\n".join(lines)


def test_the_wall_column_is_blanked_and_nothing_else():
    table = "| robot | wall (s) |\n|---|---|\n| paper | 1.5 |\n\n| a | b |\n| 1.5 | 2 |"
    assert without_wall_times(table) == "| robot |·|\n|---|·|\n| paper |·|\n\n| a | b |\n| 1.5 | 2 |"


@pytest.mark.slow  # a worker process starts and loads the kernels (about 6 s)
def test_the_exudyn_cross_check_is_the_same_on_one_worker_and_in_the_background(tmp_path):
    pytest.importorskip("exudyn")
    (tmp_path / "figures").mkdir()
    sizes = cross_check_sizes(FAST)
    serial = compare.compare_experiment(tmp_path, workers=1, **sizes)
    # as make paper runs it: the report starts the runs on a worker of their own before its sections
    report = write_report(tmp_path / "report", only=CROSS_CHECK, fast=True, workers=2, progress=False).read_text()
    background = report[report.index("## Cross-check"):]
    assert "| 3 | flexible | off |" in serial and "### Mesh convergence" in serial
    assert without_wall_times(background) == without_wall_times(serial)


def test_parallel_runs_on_two_workers_keep_the_order():
    calls = [(pow, (2, n)) for n in range(6)]
    assert parallel.parallel_runs(calls, workers=2) == parallel.parallel_runs(calls, workers=1) == [1, 2, 4, 8, 16, 32]


def test_background_calls_refuse_other_calls_and_raise_a_call_s_exception():
    pending = parallel.BackgroundCalls([(divmod, (7, 2))])
    with pytest.raises(ValueError, match="not the calls that were started"):
        pending.results([(divmod, (7, 3))])
    pending.close()  # again: nothing left to stop
    pending = parallel.BackgroundCalls([(divmod, (7, 2)), (divmod, (1, 0))])
    with pytest.raises(ZeroDivisionError):
        pending.results([(divmod, (7, 2)), (divmod, (1, 0))])
    assert not pending._process.is_alive()
