"""The vibration-control sections: every case they read is one of the report's, the verdicts follow the figures,
and the figures are written (on synthetic runs: the sections' logic, not the physics)."""

import math
import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.experiments import vibration_control as vc
from flexrobot.experiments.control_runs import FULL, ControlRuns, canonical
from flexrobot.results import Results
from flexrobot.runs import RunSpec
from flexrobot.sweep import _case_dir

T = np.arange(1500) * 1e-3


def _run(error_mm, tip_um, payload_kg=None):
    """A run whose platform error (mm) and tip deflection (um) are 50 Hz sines of these amplitudes on every axis."""
    wave = np.sin(2 * np.pi * 50.0 * T)[:, None]
    p_d = np.zeros((len(T), 3))
    extra = {f"tip_deflection{i}_{a}_m": 1e-6 * tip_um * wave[:, 0] for i in (1, 2, 3) for a in "xyz"}
    extra.update({f"tip_deflection{i}_m": 1e-6 * tip_um * wave[:, 0] for i in (1, 2, 3)})
    if payload_kg is not None:
        extra["payload_estimate_kg"] = np.full(len(T), payload_kg)
    return Results(T, np.zeros((len(T), 3)), p_d + 1e-3 * error_mm * wave, p_d, info={"status": "ok"}, extra=extra)


class FakeRuns:
    """The ControlRuns interface the sections use, with fixed runs."""

    def __init__(self, tmp_path, plus_error_mm):
        self.base = RunSpec(controller="pid", trajectory="paper-circle", t_end_s=math.pi, mass_error=0.10,
                            config=default_config("paper-robot"))
        self.config = self.base.config
        self.settings = FULL
        self.dir = tmp_path / "sweeps"
        self.plus_error_mm = plus_error_mm
        self.asked = []

    def run(self, name, load, **fields):
        self.asked.append((name, float(load), tuple(sorted(fields.items()))))
        if name in vc.CANDIDATES:
            return _run(self.plus_error_mm, 1.0, payload_kg=float(load) * self.config.total_link_mass_kg)
        return _run(0.1, 10.0)

    def results(self, spec):
        return Results.load(_case_dir(self.dir, spec))


@pytest.fixture
def fake(tmp_path):
    def make(plus_error_mm):
        runs = FakeRuns(tmp_path, plus_error_mm)
        for name in vc.CANDIDATES:
            _run(0.01, 1.0, payload_kg=43.2).save(_case_dir(runs.dir, vc.pick_and_place_spec(runs, name)), plots=False)
        (tmp_path / "figures").mkdir(exist_ok=True)
        return runs
    return make


def test_the_sections_read_the_report_s_own_paper_circle_cases(tmp_path):
    runs = ControlRuns(tmp_path, progress=False)
    report_keys = {canonical(spec).key() for grid in runs.groups().values() for _, spec in grid}
    mine = [canonical(spec) for spec in vc.specs(runs)]
    n = len(vc.CANDIDATES)
    assert all(spec.key() in report_keys for spec in mine[:-n])  # nothing new but the pick-and-place cases
    assert all(spec.key() not in report_keys and spec.load == vc.PICK_LOAD for spec in mine[-n:])
    assert [spec.controller for spec in mine[-n:]] == list(vc.CANDIDATES)


@pytest.mark.slow
def test_targets_met_and_missed_follow_the_figures(fake, tmp_path):
    md = vc.targets_section(tmp_path, fake(0.01))  # 10 um error, 1 um tips: every target met
    assert "missed" not in md and md.count("**met**") == len(vc.CANDIDATES) * (3 * 4 + 1)
    assert (tmp_path / "figures" / "vibration_control_payload.png").is_file()
    md = vc.targets_section(tmp_path, fake(0.2))  # 0.2 mm error: RMS and max worse than the references
    assert md.count("RMS t ≥ 1 s") >= 3 and "**missed**" in md
    k3 = [line for line in md.splitlines() if line.startswith("  * k = 3")][0]
    assert k3.endswith("**missed**.")  # RMS 0.141 mm > 0.05 mm


@pytest.mark.slow
def test_tip_section_draws_the_with_and_without_figures(fake, tmp_path):
    runs = fake(0.01)
    md = vc.tip_section(tmp_path, runs)
    for k in (0, 3, 5):
        assert (tmp_path / "figures" / f"vibration_control_tip_xyz_k{k}.png").is_file()
    assert ("asmnn", 3.0, (("pretraining_load", None),)) in runs.asked
    # 1 um sine on every chain and axis: RMS 0.71 um per axis
    assert "| 3 | asmnn-plus | 0.71 / 0.71 / 0.71 |" in md
