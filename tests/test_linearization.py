"""The linearised robot: against the constrained eigenproblem of dynamics.linearized_modes, and against
the nonlinear model's response to a small torque step."""

import json

import control
import numpy as np
import pytest

from flexrobot.cli import main
from flexrobot.config import default_config
from flexrobot.dynamics import PrescribedDriveRun, RobotPlant, RunOptions, linearized_modes
from flexrobot.errors import WorkspaceError
from flexrobot.linearization import linearize
from flexrobot.trajectories import HoldTrajectory

CFG = default_config()
POINT = (0.1, 0.0, -0.7)


@pytest.fixture(scope="module")
def lin():
    return linearize(CFG, POINT)


@pytest.mark.parametrize("load", [0.0, 5.0])
def test_locked_drive_frequencies_equal_the_constrained_eigenproblem(load):
    lin = linearize(CFG, POINT, load=load)
    run = PrescribedDriveRun(CFG.with_load(load), HoldTrajectory(point_m=POINT), 0.01)
    s = run.initial_state()
    ref = linearized_modes(run.system, s.q, s.lam)
    assert len(lin.locked_drive_modes_hz) == len(ref) == 72
    np.testing.assert_allclose(lin.locked_drive_modes_hz, ref, rtol=1e-6)
    np.testing.assert_allclose(lin.q0, s.q, atol=1e-12)


def test_names_sizes_and_statespace(lin):
    ss = lin.statespace
    assert isinstance(ss, control.StateSpace)
    assert (ss.nstates, ss.ninputs, ss.noutputs) == (150, 3, 15)
    assert ss.input_labels == ["tau1_Nm", "tau2_Nm", "tau3_Nm"]
    assert ss.output_labels[3:6] == ["px_m", "py_m", "pz_m"]
    assert lin.state_names[0] == "theta1_1_rad" and lin.state_names[75] == "d_theta1_1_rad"
    np.testing.assert_allclose(lin.y0[3:6], lin.q0[72 + 9:72 + 12])


def test_step_response_matches_the_nonlinear_model(lin):
    """A 0.05 N m step on drive 1 for 0.15 s: platform centre and tip deflections of RobotPlant against the
    linear model (deviations from the equilibrium). The nonlinear integrator's error is first order in its
    step (numerical dissipation of the elastic modes), so it halves from 1 ms to 0.5 ms, and the Richardson
    extrapolation of the two platform responses to step 0 agrees with the linear model ten times closer."""
    dtau = np.array([0.05, 0.0, 0.0])
    times = np.arange(151) * 1e-3
    ref = np.asarray(control.forced_response(lin.statespace, T=times, U=np.tile(dtau[:, None], (1, len(times)))).outputs)[3:]

    def nonlinear(step_s):
        plant = RobotPlant(CFG, POINT, options=RunOptions(step_s=step_s))
        out = []
        for t in times:
            plant.advance(t, plant.holding_torques + dtau)
            out.append(np.concatenate((plant.measure().platform_m, plant.model.tip_deflection(plant.state.q).ravel())))
        return np.array(out).T - lin.y0[3:, None]

    def error(y, rows):
        return np.abs(y[rows] - ref[rows]).max() / np.abs(ref[rows]).max()

    coarse, fine = nonlinear(1e-3), nonlinear(5e-4)
    extrapolated = 2.0 * fine - coarse
    platform, tips = slice(0, 3), slice(3, 12)
    assert np.abs(ref[platform]).max() > 1e-4  # the platform moves by 0.2 mm
    assert error(coarse, platform) < 0.01
    assert error(fine, platform) < 0.6 * error(coarse, platform)
    assert error(extrapolated, platform) < 0.1 * error(coarse, platform)
    assert error(fine, tips) < 0.6 * error(coarse, tips)
    assert error(fine, tips) < 0.15


def test_free_drive_poles_slow_motions_and_rayleigh_damped_elastic_modes(lin):
    """Drives free under constant torque: the mechanism's slow motions (< 1 Hz; one real pole unstable: held by
    a constant torque the robot falls away from its equilibrium), and elastic modes damped as stiffness-
    proportional Rayleigh damping predicts, zeta = beta omega / 2 = pi beta f (the default robot has
    alpha = 0 and no joint friction)."""
    freq, zeta = lin.poles()
    assert freq[0] < 1.0 and zeta.min() == -1.0
    assert np.sum(freq < 1.0) == 4
    beta = CFG.damping.rayleigh_beta_s
    elastic = (freq > 5.0) & (freq < 1000.0)
    assert elastic.sum() >= 20
    np.testing.assert_allclose(zeta[elastic], np.pi * beta * freq[elastic], rtol=2e-3)


@pytest.mark.slow
def test_cli_linearize_json_and_files(tmp_path, capsys):
    assert main(["linearize", "0.1", "0", "-0.7", "--json", "--out", str(tmp_path)]) == 0
    data = json.loads(capsys.readouterr().out)
    locked = data["locked_drive_modes_hz"]
    assert locked == sorted(locked) and locked[0] == pytest.approx(42.78, rel=1e-3)
    assert {"hz", "damping"} <= set(data["free_drive_poles"][0])
    for name in ("linearization.json", "statespace.npz", "bode.png"):
        assert (tmp_path / name).is_file()
    assert main(["linearize", "0.9", "0", "-0.7"]) == 2
    assert "cannot reach" in capsys.readouterr().err


def test_unreachable_point_is_refused():
    with pytest.raises(WorkspaceError):
        linearize(CFG, (0.9, 0.0, -0.7))


def test_frequency_response_is_the_transfer_function(lin):
    """The modal evaluation against C (jw I - A)^-1 B solved directly (at f = 0: the static gain)."""
    for f in (0.0, 60.0):
        direct = lin.C @ np.linalg.solve(2j * np.pi * f * np.eye(lin.A.shape[0]) - lin.A, lin.B)
        np.testing.assert_allclose(lin.frequency_response([f])[0], direct, rtol=1e-6, atol=1e-9 * np.abs(direct).max())
