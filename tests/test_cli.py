"""The command line: outputs a user relies on, and one clear line (exit code 2) for every input mistake."""

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
import tomllib
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flexrobot.cli import build_parser, main
from flexrobot.config import _SECTION_TYPES, config_from_dict, default_config, load_config
from flexrobot.limits import Range


def run(args, capsys):
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_config_show_is_the_default_robot_and_loads_back(tmp_path, capsys):
    code, out, _ = run(["config", "--show"], capsys)
    assert code == 0 and "elastic_modulus_Pa = 70000000000.0" in out
    path = tmp_path / "robot.toml"
    path.write_text(out)
    assert run(["config", "--config", str(path)], capsys)[0] == 0


@pytest.mark.parametrize("edit,message", [
    (("mass_kg = 1.5", "mass_kg = -1.5"), "driven_link.mass_kg = -1.5: must be a finite number in [0.001, 1000] kg"),
    (("[payload]", "[payload]\ncolour = 1"), "unknown key payload.colour"),
    (("length_m = 0.8\n", ""), "missing key driven_link.length_m"),
    (("mass_kg = 1.8", 'mass_kg = "heavy"'), "driving_link.mass_kg = 'heavy': must be a finite number"),
])
@pytest.mark.slow
def test_bad_config_is_one_line_and_exit_code_2(tmp_path, capsys, edit, message):
    text = run(["config", "--show"], capsys)[1].replace(*edit)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, _, err = run(["ik", "0.1", "0", "-0.7", "--config", str(path)], capsys)
    assert code == 2
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_ik_json(capsys):
    code, out, _ = run(["ik", "0.1", "0", "-0.7", "--json"], capsys)
    theta = np.array(json.loads(out)["theta"])
    assert code == 0 and theta.shape == (3, 3)
    assert theta[0, 2] == pytest.approx(0.0, abs=1e-12)  # chain 1 at phi = 0 sees no tangential offset


def test_unreachable_point(capsys):
    code, _, err = run(["ik", "0.9", "0", "-0.1"], capsys)
    assert code == 2 and "cannot reach P=(0.9, 0, -0.1)" in err


def test_modes_json(capsys):
    code, out, _ = run(["modes", "--json", "--elements", "8"], capsys)
    modes = json.loads(out)
    assert code == 0 and len(modes["bending_hz"]) >= 4 and modes["axial_hz"] and modes["torsion_hz"]
    assert modes["bending_hz"][0] == pytest.approx(32.6, abs=0.1)


@pytest.mark.slow
def test_dynamics_writes_the_documented_files(tmp_path, capsys):
    out = tmp_path / "run"
    code, _, _ = run(["dynamics", "--t-end", "0.05", "--quiet", "--out", str(out)], capsys)
    assert code == 0
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:10] == ["t_s", "tau1_Nm", "tau2_Nm", "tau3_Nm", "px_m", "py_m", "pz_m", "pdx_m", "pdy_m", "pdz_m"]
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["max_dev_mm"]) == {"x", "y", "z"} and len(summary["rms_torque_Nm"]) == 3
    assert summary["steps"] == 50 and summary["wall_s"] > 0
    assert (out / "torques.png").stat().st_size > 0 and (out / "deviation.png").stat().st_size > 0


@pytest.mark.parametrize("args,message", [
    (["simulate", "--controller", "nope", "--out", "x"], "invalid choice"),
    (["simulate", "--controller", "pid", "--rate", "2000", "--out", "x"], "above the simulation rate"),
    (["dynamics", "--t-end", "-1", "--out", "x"], "argument --t-end: '-1': must be a finite number in (0, 3600] s"),
    (["dynamics", "--elements", "0", "--out", "x"], "argument --elements: '0': must be an integer in [1, 64]"),
])
def test_bad_arguments_exit_code_2(args, message, capsys):
    try:
        code = main(args)
    except SystemExit as exit_:  # argparse's own checks exit
        code = exit_.code
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err


# -- input checked at the edge: every bad number is one line naming the option, before anything is built ----
def _numeric_arguments():
    """(command, option or positional name, allowed Range) of every numeric argument of the parser."""
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    found = []
    for command, sub in commands.items():
        for action in sub._actions:
            allowed = getattr(action.type, "allowed", None)
            if allowed is not None:
                found.append((command, action.option_strings[0] if action.option_strings else action.dest, allowed))
            else:
                assert action.type not in (int, float), f"{command} {action.dest}: a number without a range"
    return found


NUMERIC_ARGUMENTS = _numeric_arguments()
REQUIRED = {"dynamics": ["--quiet"], "simulate": ["--controller", "pid", "--quiet"], "compare": [], "modes": [],
            "ik": [], "paper": ["--quiet"], "sweep": ["--controller", "pid", "--quiet"],
            "linearize": ["0.1", "0", "-0.7"], "animate": ["."], "spinup": []}


def _refused(text, allowed):
    try:
        value = int(text) if allowed.integer else float(text)
    except ValueError:
        return True
    return not allowed.accepts(value)


def _argv(command, name, text, out):
    if not name.startswith("-"):  # a positional of ik or linearize
        xyz = {"x": "0.1", "y": "0", "z": "-0.7", name: text}
        return [command, "--", xyz["x"], xyz["y"], xyz["z"]]
    return [command, *REQUIRED[command], f"{name}={text}"] + (["--out", out] if command in ("dynamics", "simulate",
                                                                                                "compare", "sweep", "spinup") else [])


SPECIAL = ["nan", "NaN", "inf", "-inf", "Infinity", "1e309", "-1e309", "0", "-0", "-1", "1e6", "1e300", "-1e300",
           "1e-300", "5e-324", "", " ", "abc", "1,5", "0x10", "1e3", "2.5", "1_000_000", "１", "None", "[1]"]


@st.composite
def bad_arguments(draw):
    command, name, allowed = draw(st.sampled_from(NUMERIC_ARGUMENTS))
    text = draw(st.one_of(st.sampled_from(SPECIAL), st.floats().map(repr), st.integers(-10**30, 10**30).map(str),
                          st.text(max_size=12)).filter(lambda t: _refused(t, allowed) and "\x00" not in t))
    return command, name, text


@pytest.mark.slow
@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=bad_arguments())
def test_fuzz_bad_numbers_are_one_line_naming_the_option(case, tmp_path, capsys):
    command, name, text = case
    out = tmp_path / "never"
    code = main(_argv(command, name, text, str(out)))
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert f"argument {name}" in lines[0] and "must be" in lines[0] and str(Range) not in lines[0], lines[0]
    assert captured.out == "" and not out.exists()


@pytest.mark.parametrize("args,message", [
    (["dynamics", "--t-end", "0.0004"], "--t-end 0.0004 s is shorter than one step (0.001 s)"),
    (["dynamics", "--t-end", "3600", "--step", "1e-6"], "3600000000 steps x 87 coordinates: about"),
    (["simulate", "--controller", "pid", "--rate", "10", "--t-end", "0.05"], "--t-end (control periods) 0.05 s is "
                                                                             "shorter than one step (0.1 s)"),
    (["compare", "--t-end", "1e-300"], "shorter than one step"),
    (["paper", "--only", "no such section"], "--only 'no such section' matches no section"),
])
def test_runs_without_a_step_or_beyond_the_machine_are_refused(args, message, tmp_path, capsys):
    out = tmp_path / "never"
    code, _, err = run(args + ["--out", str(out)], capsys)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1 and not out.exists()


@pytest.mark.parametrize("make,message", [
    (lambda d: d / "file", "output directory {} is a file"),
    (lambda d: d / "file" / "run", "cannot create the output directory {}: Not a directory"),
    (lambda d: d / ("x" * 300), "File name too long"),
    (lambda d: Path("/proc/flexrobot"), "cannot create the output directory /proc/flexrobot"),
    (lambda d: Path("/sys/flexrobot"), "cannot create the output directory /sys/flexrobot"),
])
def test_unusable_output_paths_are_one_line(make, message, tmp_path, capsys):
    (tmp_path / "file").write_text("not a directory")
    out = make(tmp_path)
    code, _, err = run(["dynamics", "--t-end", "0.01", "--quiet", "--out", str(out)], capsys)
    assert code == 2 and message.format(out) in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_stdout_on_a_full_disk_is_one_line():
    with open("/dev/full", "w") as full:
        proc = subprocess.run([sys.executable, "-m", "flexrobot.cli", "config", "--show"], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr == "flexrobot: error: cannot write the output: No space left on device\n"


def test_config_show_round_trips_an_awkward_name(tmp_path, capsys):
    path = tmp_path / "robot.toml"
    path.write_text(replace(default_config(), name='a "quoted"\nname with \\back\\slashes').to_toml())
    code, out, _ = run(["config", "--show", "--config", str(path)], capsys)
    again = tmp_path / "again.toml"
    again.write_text(out)
    assert code == 0 and load_config(again) == load_config(path)


def test_a_bad_config_file_through_the_cli(tmp_path, capsys):
    path = tmp_path / "robot.toml"
    path.write_bytes(default_config().to_toml().encode("utf-16"))
    code, _, err = run(["dynamics", "--config", str(path), "--out", str(tmp_path / "run")], capsys)
    assert code == 2 and err == f"flexrobot: error: {path}: the file is UTF-16; save it as UTF-8\n"


# -- results whole or marked ------------------------------------------------------------------------
@pytest.mark.slow
def test_a_diverged_run_replaces_the_earlier_run_and_is_marked(tmp_path, capsys):
    out = tmp_path / "run"
    assert run(["dynamics", "--t-end", "0.02", "--quiet", "--out", str(out)], capsys)[0] == 0
    assert (out / "torques.png").exists()
    text = default_config().to_toml().replace("max_drive_torque_Nm = 2000.0", "max_drive_torque_Nm = 1.0")
    (tmp_path / "tight.toml").write_text(text)
    code, _, err = run(["dynamics", "--t-end", "0.02", "--quiet", "--config", str(tmp_path / "tight.toml"),
                        "--out", str(out)], capsys)
    summary = json.loads((out / "summary.json").read_text())
    assert code == 3 and len(err.strip().splitlines()) == 1 and "envelope.max_drive_torque_Nm = 1 N m" in err
    assert summary["status"] == "empty" and "drive torque" in summary["stopped"] and summary["t_planned_s"] == 0.02
    assert not (out / "torques.png").exists() and not (out / "deviation.png").exists()  # the old run's plots are gone


def _signal_once_polling(signum):
    from flexrobot import interrupt

    def send():
        while interrupt._State.last_poll == 0.0:
            time.sleep(0.01)
        time.sleep(0.3)
        signal.raise_signal(signum)

    threading.Thread(target=send, daemon=True).start()


@pytest.mark.slow
def test_sigterm_stops_a_run_with_its_results_marked(tmp_path, capsys):
    out = tmp_path / "run"
    _signal_once_polling(signal.SIGTERM)
    code, _, err = run(["dynamics", "--t-end", "20", "--quiet", "--out", str(out)], capsys)
    summary = json.loads((out / "summary.json").read_text())
    assert code == 143 and len(err.strip().splitlines()) == 1 and "interrupted by SIGTERM" in err
    assert summary["status"] == "interrupted" and 0 < summary["t_reached_s"] < 20
    assert len((out / "timeseries.csv").read_text().splitlines()) == summary["samples"] + 1


@pytest.mark.slow
def test_sigint_on_a_real_run(tmp_path):
    """Ctrl-C on `flexrobot dynamics` in its own process: exit 130, one line, partial results marked."""
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "flexrobot.cli", "dynamics", "--t-end", "30", "--out", str(out)],
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE)
    seen, deadline = b"", time.monotonic() + 60
    os.set_blocking(proc.stderr.fileno(), False)
    # the progress bar has counted a step: running (a loaded machine may take seconds to get there)
    while not re.search(rb"\| *[1-9][0-9]*/", seen) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
        seen += proc.stderr.read() or b""
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=60)
    err = (seen + rest).decode()
    last = [line for line in err.replace("\r", "\n").splitlines() if line.strip()][-1]
    summary = json.loads((out / "summary.json").read_text())
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert last.startswith("flexrobot: simulation interrupted (interrupted by SIGINT); results up to t = ")
    assert summary["status"] == "interrupted" and 0 < summary["t_reached_s"] < 30


@pytest.mark.slow
def test_the_payload_of_a_config_file_reaches_simulate(tmp_path, capsys):
    path = tmp_path / "loaded.toml"
    path.write_text(default_config().with_load(3).to_toml())
    code, _, _ = run(["simulate", "--controller", "pid", "--t-end", "0.005", "--quiet", "--config", str(path),
                      "--out", str(tmp_path / "run")], capsys)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert code == 0 and summary["load_factor"] == 3
    # --load overrides the file
    code, _, _ = run(["simulate", "--controller", "pid", "--t-end", "0.005", "--quiet", "--config", str(path),
                      "--load", "1", "--out", str(tmp_path / "run1")], capsys)
    assert code == 0 and json.loads((tmp_path / "run1" / "summary.json").read_text())["load_factor"] == 1


def _ends(allowed):
    """The two ends of a range (just inside an open end)."""
    if allowed.integer:
        return int(allowed.low), int(allowed.high)
    low = allowed.low + (1e-9 * max(abs(allowed.low), 1.0) if allowed.low_open else 0.0)
    high = allowed.high - (1e-9 * max(abs(allowed.high), 1.0) if allowed.high_open else 0.0)
    return low, high


CONFIG_ENDS = [(section, f.name, v, f.metadata["length"]) for section, cls in _SECTION_TYPES.items()
               for f in fields(cls) if f.metadata["range"] is not None for v in _ends(f.metadata["range"])]


@pytest.mark.parametrize("section,key,value,length", CONFIG_ENDS)
def test_every_config_key_at_the_ends_of_its_range_builds_or_says_why(section, key, value, length):
    """Values inside the ranges build and run the robot (link modes, a few steps of dynamics) or stop with
    a FlexrobotError (one line in the CLI: exit 2 or 3), never another exception."""
    from flexrobot.dynamics import PrescribedDriveRun
    from flexrobot.errors import FlexrobotError
    from flexrobot.fem.modes import link_modes
    from flexrobot.trajectories import smooth_circle

    data = tomllib.loads(default_config().to_toml())
    data[section][key] = [value] * length if length else value
    try:
        cfg = config_from_dict(data)
        assert link_modes(cfg)["bending_hz"][0] > 0
        if section == "fem":  # the mesh's own cost (64 elements: seconds to build) is not an input problem
            return
        run = PrescribedDriveRun(cfg, smooth_circle(), t_end_s=0.003)
        if section in ("damping", "friction", "payload", "envelope"):  # what acts in the integration
            assert run.run().summary()["status"] == "ok"
        else:  # what acts in the model and its static equilibrium
            assert run.initial_state().q.shape == (run.model.n_coordinates,)
    except FlexrobotError as err:
        assert "\n" not in str(err)
