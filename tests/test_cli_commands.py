"""The CLI's run commands in process (``cli.main([...])``): what they compute is what the Python API computes,
what they write loads back, and their error exits are one line with the documented exit code."""

import json

import numpy as np
import pytest

from flexrobot.cli import main
from flexrobot.results import Results
from flexrobot.runs import RunSpec, simulate


def run(args, capsys):
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


# -- simulate ---------------------------------------------------------------------------------------------
def test_simulate_is_the_api_run_and_its_files_load_back(tmp_path, capsys):
    out = tmp_path / "run"
    code, stdout, err = run(["simulate", "--controller", "ctc", "--load", "3", "--t-end", "0.02", "--quiet",
                             "--out", str(out)], capsys)
    assert code == 0 and err == ""
    api = simulate(RunSpec(controller="ctc", load=3.0, t_end_s=0.02))
    saved = Results.load(out)
    np.testing.assert_allclose(saved.t_s, api.t_s, atol=1e-12)
    # the files keep 10 significant digits
    np.testing.assert_allclose(saved.tau_Nm, api.tau_Nm, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(saved.p_m, api.p_m, rtol=1e-9, atol=0)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] == "ctc" and summary["load_factor"] == 3.0 and summary["status"] == "ok"
    assert summary["samples"] == 20 and summary["t_planned_s"] == 0.02
    # what was written, then the summary's figures
    wrote, figures = stdout.splitlines()
    assert wrote.startswith(f"wrote {out}: summary.json, timeseries.csv")
    assert figures.startswith("ctc, load 3: max |p - p_d| (mm) ") and f"x {summary['max_dev_mm']['x']:.4f}" in figures


def test_simulate_a_run_out_of_its_envelope_keeps_its_results_and_exits_3(tmp_path, capsys):
    """An envelope of 1 N m: the controller's first torques (~12 N m hold the robot) stop the run."""
    from flexrobot.config import default_config

    path = tmp_path / "tight.toml"
    path.write_text(default_config().to_toml().replace("max_drive_torque_Nm = 2000.0", "max_drive_torque_Nm = 1.0"))
    out = tmp_path / "run"
    code, stdout, err = run(["simulate", "--controller", "pid-ff", "--t-end", "0.02", "--quiet", "--config",
                             str(path), "--out", str(out)], capsys)
    assert code == 3 and len(err.strip().splitlines()) == 1 and "drive torque" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "empty" and "outside the envelope" in summary["stopped"]
    assert summary["t_planned_s"] == 0.02 and stdout == ""


def test_a_simulation_error_without_results_is_one_line_exit_3(tmp_path, capsys, monkeypatch):
    """A run that stops before its first sample (no partial results) is reported, not a traceback."""
    import flexrobot.runs as runs
    from flexrobot.errors import SimulationError

    def fails(spec, progress=True):
        raise SimulationError("t = 0 s: Newton did not converge")

    monkeypatch.setattr(runs, "simulate", fails)
    code, _, err = run(["simulate", "--controller", "pid", "--t-end", "0.01", "--quiet", "--out",
                        str(tmp_path / "run")], capsys)
    assert code == 3 and err == "flexrobot: simulation stopped: t = 0 s: Newton did not converge\n"


@pytest.mark.parametrize("args, message", [
    (["simulate", "--controller", "lqr"], "invalid choice: 'lqr'"),
    (["simulate", "--controller", "pid", "--disturbance", "nan"], "--disturbance"),
    (["sweep", "--controller", "pid", "--gain", "kd_Nm_s_rad"], "expected NAME=V1"),
    (["simulate", "--controller", "smc", "--rate", "300"], "whole multiple"),
    (["sweep", "--controller", "pid", "--gain", "=3"], "expected NAME=V1"),
])
def test_simulate_and_sweep_input_mistakes_are_one_line_exit_2(args, message, tmp_path, capsys):
    code, _, err = run(args + ["--t-end", "0.01", "--quiet", "--out", str(tmp_path / "run")], capsys)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_a_sweep_with_one_value_per_axis_runs_the_controller_axis_and_keeps_the_seed(tmp_path, capsys):
    out = tmp_path / "sweep"
    code, _, err = run(["sweep", "--controller", "ctc", "--seed", "7", "--t-end", "0.01", "--workers", "1",
                        "--quiet", "--out", str(out)], capsys)
    assert code == 0, err
    import xarray as xr

    ds = xr.open_dataset(out / "sweep.nc", engine="h5netcdf")
    assert list(ds["controller"].values) == ["ctc"] and str(ds["status"].values[0]) == "ok"
    case = xr.open_dataset(out / "cases" / str(ds["case"].values[0]) / "results.nc", engine="h5netcdf")
    assert case.attrs["seed"] == 7


# -- dynamics on the other engine, modes and linearize as text ------------------------------------------------
def test_dynamics_on_exudyn_gives_our_rigid_torques(tmp_path, capsys):
    pytest.importorskip("exudyn")
    for engine in ("flexrobot", "exudyn"):
        code, _, err = run(["dynamics", "--engine", engine, "--rigid", "--t-end", "0.02", "--quiet", "--out",
                            str(tmp_path / engine)], capsys)
        assert code == 0, err
    ours, exu = Results.load(tmp_path / "flexrobot"), Results.load(tmp_path / "exudyn")
    assert exu.info["engine"] == "exudyn" and ours.info["engine"] == "flexrobot"
    # the rigid engines agree to ~4e-8 of the torque (tests/experiments/test_compare.py)
    np.testing.assert_allclose(exu.tau_Nm, ours.tau_Nm, rtol=1e-6)


def test_modes_as_text_lists_the_json_frequencies(capsys):
    code, text, _ = run(["modes", "--elements", "4"], capsys)
    assert code == 0
    code, js, _ = run(["modes", "--elements", "4", "--json"], capsys)
    freq = json.loads(js)["bending_out_of_plane_hz"]
    lines = text.splitlines()
    assert lines[0].startswith("driven link clamped at D, free at the tip (4 elements")
    row = next(line for line in lines if line.strip().startswith("bending out of plane"))
    assert row.rstrip().endswith("Hz") and f"{freq[0]:.2f}" in row


def test_linearize_as_text_prints_the_requested_poles(capsys):
    code, text, _ = run(["linearize", "0.1", "0", "-0.7", "--elements", "2", "--poles", "4"], capsys)
    assert code == 0
    lines = text.splitlines()
    assert lines[0].startswith("linearised at P = (0.1, 0, -0.7) m, load 0: ")
    head = lines.index(next(line for line in lines if line.startswith("free-drive poles (lowest 4 of")))
    assert all(line.strip().endswith(tuple("0123456789")) and " Hz   damping " in line
               for line in lines[head + 1:head + 5])
    locked = next(line for line in lines if line.startswith("locked-drive natural frequencies (Hz): "))
    assert len(locked.split(": ")[1].split(", ")) == 4


# -- compare and paper -------------------------------------------------------------------------------------
@pytest.mark.slow  # ~2.5 s: two rigid, two flexible, the mesh study's three and the paper circle's runs
def test_compare_writes_its_table_and_figures(tmp_path, capsys):
    pytest.importorskip("exudyn")
    out = tmp_path / "cmp"
    code, stdout, err = run(["compare", "--t-end", "0.01", "--loads", "0", "--workers", "1", "--out", str(out)],
                            capsys)
    assert code == 0, err
    text = (out / "compare.md").read_text()
    assert stdout.startswith(text) and f"wrote {out}/compare.md" in stdout
    rows = [line for line in text.splitlines() if line.startswith("| 0 |")]
    assert [r.split(" | ")[1] for r in rows] == ["rigid", "flexible"]
    assert all(r.rstrip().endswith("| yes |") for r in rows)  # within the tolerances
    assert (out / "figures" / "compare_rigid_k0.png").stat().st_size > 0
    assert (out / "figures" / "compare_flexible_k0.png").stat().st_size > 0


def test_paper_only_one_section_writes_it_and_nothing_else(tmp_path, capsys):
    out = tmp_path / "paper"
    code, stdout, err = run(["paper", "--only", "natural frequencies", "--quiet", "--out", str(out)], capsys)
    assert code == 0, err
    report = (out / "report.md").read_text()
    assert stdout.strip() == f"wrote {out / 'report.md'}"
    assert "## Natural frequencies" in report and "## Cross-check" not in report


def test_paper_only_matching_no_section_names_them(tmp_path, capsys):
    code, _, err = run(["paper", "--only", "no such section", "--out", str(tmp_path / "paper")], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "--only 'no such section' matches no section (sections: model: drive torques; " in err
    assert not (tmp_path / "paper").exists()  # refused before any work
