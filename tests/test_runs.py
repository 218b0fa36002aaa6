"""RunSpec's feedforward and pretraining-load options: the flexible tau_0 of Eq. 12, one network for every load."""

from __future__ import annotations

import json

import numpy as np
import pytest

from flexrobot.cli import main
from flexrobot.errors import FlexrobotError
from flexrobot.runs import Run, RunSpec, simulate
from flexrobot.sweep import _training_jobs

T_END_S = 0.05


def _tau0(table, t_s):
    return np.array([table(t) for t in t_s])


def test_flexible_tau0_is_the_torque_of_flexrobot_dynamics_on_the_true_robot(tmp_path, capsys):
    """Nominal masses = true ones, no payload: the flexible tau_0 is the prescribed-drive run's torque (CLI)."""
    out = tmp_path / "dyn"
    assert main(["dynamics", "--trajectory", "paper-circle", "--t-end", str(T_END_S), "--quiet", "--out", str(out)]) == 0
    data = np.genfromtxt(out / "timeseries.csv", delimiter=",", names=True)
    expected = np.column_stack([data[f"tau{i}_Nm"] for i in (1, 2, 3)])
    spec = RunSpec(controller="pid-ff", feedforward="flexible", mass_error=0.0, load=0.0, t_end_s=T_END_S)
    table = Run(spec).controller.tau0
    assert table.source == "flexible"
    got = _tau0(table, data["t_s"])
    # the CSV keeps 10 significant digits; the solver's Newton tolerance is 1e-10
    assert np.max(np.abs(got - expected)) <= 1e-8 * np.max(np.abs(expected))
    # the rigid tau_0 differs (no K0: the links' elastic sag and vibration are missing), but not grossly
    rigid = _tau0(Run(RunSpec(controller="pid-ff", mass_error=0.0, load=0.0, t_end_s=T_END_S)).controller.tau0,
                  data["t_s"])
    diff = np.max(np.abs(rigid - expected))
    assert 0.015 * np.max(np.abs(expected)) < diff < 0.062 * np.max(np.abs(expected))  # observed 3.1 %


def test_the_flexible_tau0_follows_the_nominal_masses():
    """With a mass error the flexible tau_0 is that of the perturbed nominal robot, not of the true one."""
    t = np.arange(0, T_END_S, 1e-3)
    true = _tau0(Run(RunSpec(controller="smc-bl", feedforward="flexible", mass_error=0.0, t_end_s=T_END_S))
                 .controller.tau0, t)
    off = _tau0(Run(RunSpec(controller="smc-bl", feedforward="flexible", mass_error=0.2, t_end_s=T_END_S))
                .controller.tau0, t)
    change = np.max(np.abs(off - true)) / np.max(np.abs(true))
    assert 0.09 < change < 0.36  # observed 17.8 % for the 20 % mass error


def test_summary_says_which_feedforward_and_pretraining_load(tmp_path):
    out = tmp_path / "sim"
    assert main(["simulate", "--controller", "pid-ff", "--feedforward", "flexible", "--t-end", "0.02", "--quiet",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["feedforward"] == "flexible" and summary["pretraining_load"] == 0.0
    with pytest.raises(FlexrobotError, match="feedforward 'soft'"):
        RunSpec(controller="pid-ff", feedforward="soft")
    with pytest.raises(FlexrobotError, match="pretraining_load"):
        RunSpec(controller="asmnn", pretraining_load=-1.0)


def test_one_network_for_every_load():
    """Train once (default): every load's case shares the unloaded robot's recording; per load: one each."""
    once = [RunSpec(controller="asmnn", load=k) for k in (0.0, 3.0, 5.0)]
    assert {s.pretraining_spec().key() for s in once} == {RunSpec(controller="asmnn", load=0.0).pretraining_spec().key()}
    assert all(s.pretraining_spec().robot().payload.load_factor == 0.0 for s in once)
    per_load = [RunSpec(controller="asmnn", load=k, pretraining_load=None) for k in (0.0, 3.0, 5.0)]
    assert [s.pretraining_spec().robot().payload.load_factor for s in per_load] == [0.0, 3.0, 5.0]
    jobs = [k for k in _training_jobs(once + per_load) if k[0] == "pretraining"]
    assert len(jobs) == 3  # load 0 is shared by both experiments
    # the test case still runs on its own load
    assert once[2].robot().payload.load_factor == 5.0


def test_a_train_once_case_runs_with_the_unloaded_recording(monkeypatch):
    """The loaded case's network is fitted on the recording of the unloaded robot (load 0 reaches the recorder)."""
    import flexrobot.runs as runs

    seen = []

    def fake_recording(spec, measurement):
        seen.append(spec.robot().payload.load_factor)
        n = 50
        rng = np.random.default_rng(1)
        return {"x": rng.normal(size=(n, 3, 5)), "targets": rng.normal(size=(n, 3)), "t_s": np.arange(n) * 1e-3}

    monkeypatch.setattr(runs, "record_training_run", fake_recording)
    res = simulate(RunSpec(controller="asmnn", load=3.0, t_end_s=0.01))
    assert seen == [0.0] and res.info["load_factor"] == 3.0 and res.info["pretraining_load"] == 0.0
    simulate(RunSpec(controller="asmnn", load=3.0, t_end_s=0.01, pretraining_load=None))
    assert seen == [0.0, 3.0]
