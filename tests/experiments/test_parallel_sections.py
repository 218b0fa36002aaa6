"""The Exudyn cross-check section gives the same text on one worker and on two: its prescribed-drive runs are
independent and each runs single-threaded."""

import pytest

from flexrobot.experiments import compare
from flexrobot.experiments.control_runs import FAST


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


@pytest.mark.slow  # two worker processes start and load the kernels (about 7 s)
def test_the_exudyn_cross_check_is_the_same_on_one_and_two_workers(tmp_path):
    pytest.importorskip("exudyn")
    (tmp_path / "figures").mkdir()
    sizes = dict(t_end_s=FAST.t_model_s, loads=FAST.cross_check_loads, meshes=FAST.cross_check_meshes,
                 sag_meshes=FAST.sag_meshes)
    serial = compare.compare_experiment(tmp_path, workers=1, **sizes)
    parallel = compare.compare_experiment(tmp_path, workers=2, **sizes)
    assert "| 3 | flexible | off |" in serial and "### Mesh convergence" in serial
    assert without_wall_times(parallel) == without_wall_times(serial)
