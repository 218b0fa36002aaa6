"""The report: the fast configuration runs every section of ``make paper``; each distinct case is computed once."""

from dataclasses import replace

import pytest

from flexrobot.experiments.control_runs import FAST, TABLE5_CONTROLLERS, ControlRuns, canonical
from flexrobot.experiments import vibration_control
from flexrobot.experiments.report import sections, write_report
from flexrobot.runs import RunSpec


def test_specs_that_differ_only_in_what_does_not_matter_are_one_case():
    runs = ControlRuns("/nonexistent", settings=FAST)
    groups = runs.groups()
    keys = {name: {spec.key() for _, spec in grid} for name, grid in groups.items()}
    default_asmnn = canonical(replace(runs.base, controller="asmnn", load=0.0)).key()
    # the per-load pretraining at k = 0 is the unloaded pretraining; n = 5 is the default network; the
    # flexrobot plant of Figs. 11-13 is the default plant: all the controllers group's ASMNN at k = 0
    assert default_asmnn in keys["controllers"]
    assert default_asmnn in keys["per-load-pretraining"]
    assert default_asmnn in keys["hidden-units"]
    assert default_asmnn in keys["plants"]
    # but a field that matters keeps cases apart
    assert canonical(replace(runs.base, controller="asmnn", load=0.0, pretraining_load=3.0)).key() != default_asmnn
    assert canonical(RunSpec(controller="pid-ff", feedforward="flexible")) != RunSpec(controller="pid-ff")


def test_the_table2_robot_computes_only_table5s_controllers():
    printed = ControlRuns("/nonexistent", "table2-as-printed", settings=FAST, groups=("table5",))
    assert {c["controller"] for c, _ in printed.grid()} == set(TABLE5_CONTROLLERS)
    assert len(printed.grid()) == len(TABLE5_CONTROLLERS) * len(FAST.loads)


@pytest.mark.slow
@pytest.mark.timeout(1800)  # about a minute of CPU; many more on a saturated machine
def test_the_fast_report_runs_every_section(tmp_path):
    report = write_report(tmp_path, progress=False, fast=True, workers=1).read_text()
    assert "**Fast configuration**" in report
    # every section wrote its part: one second-level heading per section
    titles = [title for title, _ in sections(tmp_path, progress=False, fast=True)]
    headings = [line for line in report.splitlines() if line.startswith("## ")]
    assert len(headings) == len(titles)
    # every figure the report shows exists
    figures = [line.split("](")[1].rstrip(")") for line in report.splitlines() if line.startswith("![")]
    assert figures and all((tmp_path / f).is_file() for f in figures)
    # each distinct case computed once: the case directories are the distinct keys of the groups
    for variant, groups in (("paper-robot", None), ("table2-as-printed", ("table5",))):
        runs = ControlRuns(tmp_path, variant, settings=FAST, groups=groups)
        computed = {p.name for p in (runs.dir / "cases").iterdir()}
        expected = {spec.key() for _, spec in runs.grid()}
        if variant == "paper-robot":  # the vibration-control section's cases (FAST's groups hold few of them)
            expected |= {spec.key() for spec in vibration_control.specs(runs)}
        assert computed == expected
    assert "diverged" not in report and "failed" not in report
