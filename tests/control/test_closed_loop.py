"""Every controller closes the loop on the stand-in plant (nominal model with a mismatch and a disturbance)."""

import numpy as np
import pytest

from flexrobot.control import CONTROLLER_NAMES, make_controller
from flexrobot.control.registry import CONTROLLERS

T_END_S = 0.5


@pytest.fixture()
def mismatched_plant(standin):
    """30 % more inertia, more gravity and friction than the nominal model, and a sinusoidal disturbance."""
    true = standin.Model(inertia_kg_m2=1.3 * standin.BASE_INERTIA_KG_M2, gravity_Nm=(-14.0, -12.0, -15.0),
                         viscous_Nm_s_rad=0.8)
    return standin.Plant(true, disturbance=lambda t, th, thd: 0.5 * np.sin(7.0 * t) * np.ones(3))


def controller_kwargs(name, reference, nominal):
    from flexrobot.control.pid import PIDTuning, pid_gains_from_bandwidth

    gains = pid_gains_from_bandwidth(np.diag(nominal.mass_matrix(np.zeros(3))), 6.0)
    tuning = PIDTuning(gains["kp_Nm_rad"], gains["ki_Nm_rad_s"], gains["kd_Nm_s_rad"], 6.0, None, True, "rule")
    return {"reference": reference, "model": nominal, "weights": np.zeros((5, 3)), "tuning": tuning}


def tracking_error(out, reference):
    return out["theta"] - np.array([reference.joint(t)[0] for t in out["t_s"]])


# the vibration blocks need the robot itself (tests/control/test_asmnn_plus.py)
FEEDBACK = [n for n in CONTROLLER_NAMES if n not in ("feedforward", "pid")
            and not {"payload", "deflection", "damping"} & set(CONTROLLERS[n].needs)]


# observed on the mismatched plant over 0.5 s (rad): max |e|, max |e| over the last 0.1 s; the bounds are twice
# these (the feedforward alone drifts by 0.45 rad on this plant)
OBSERVED_RAD = {"pid-ff": (0.0136, 0.0136), "pid-tuned": (1.06e-3, 2.0e-4), "ctc": (3.3e-4, 2.7e-4),
                "smc": (3.2e-4, 2.3e-4), "smc-bl": (3.5e-4, 3.0e-4), "asmnn": (2.8e-4, 9.9e-5),
                "asmnn-no-network": (3.5e-4, 3.0e-4), "asmnn-no-pretrain": (2.8e-4, 9.9e-5),
                "asmnn-no-sliding": (4.4e-4, 9.1e-5), "asmnn-pure": (2.1e-4, 1.7e-5)}


@pytest.mark.parametrize("name", FEEDBACK)
def test_feedback_controllers_track_a_mismatched_plant(name, reference, nominal, standin, mismatched_plant):
    controller = make_controller(name, **controller_kwargs(name, reference, nominal))
    assert controller.name == name
    out = standin.run(controller, mismatched_plant, T_END_S, reference.joint(0.0)[0])
    e = tracking_error(out, reference)
    assert np.all(np.isfinite(out["tau"]))
    peak, late = OBSERVED_RAD[name]
    assert np.abs(e).max() < 2.0 * peak
    assert np.abs(e[-100:]).max() < 2.0 * late
    assert np.abs(out["tau"]).max() < 30.0  # N m; observed 14.4-14.7


def test_paper_pid_without_feedforward_sags_under_gravity(reference, standin, mismatched_plant):
    """Read in N m/rad, the paper's K_P = 100 leaves a gravity offset of about 12 N m / 100 N m/rad."""
    out = standin.run(make_controller("pid", reference=reference), mismatched_plant, T_END_S,
                          reference.joint(0.0)[0])
    e = tracking_error(out, reference)
    assert np.abs(e).max() < 0.17  # observed 0.087 rad
    assert 0.05 < np.abs(e[-1]).max()


def test_feedforward_tracks_the_nominal_plant(reference, nominal, standin):
    out = standin.run(make_controller("feedforward", reference=reference, model=nominal),
                      standin.Plant(nominal), T_END_S, reference.joint(0.0)[0])
    assert np.abs(tracking_error(out, reference)).max() < 2e-4  # only the zero-order hold


# observed |e(0.5 s)| / |e(0)| (the bound is twice it): the exact-model laws remove the offset at their poles,
# the network's adaptation slows the sliding variable's decay
@pytest.mark.parametrize("name,observed", [("ctc", 9.1e-7), ("smc-bl", 3.4e-7), ("asmnn-no-pretrain", 5.0e-3)])
def test_error_decays_from_an_initial_offset(name, observed, reference, nominal, standin):
    controller = make_controller(name, reference=reference, model=nominal)
    theta0 = reference.joint(0.0)[0] + np.array([0.02, -0.015, 0.01])
    e = tracking_error(standin.run(controller, standin.Plant(nominal), T_END_S, theta0), reference)
    assert np.abs(e[-1]).max() < 2.0 * observed * np.abs(e[0]).max()


@pytest.mark.parametrize("name,observed_rad", [("smc-bl", 3.5e-4), ("asmnn-no-pretrain", 2.8e-4)])
def test_platform_measurement_closes_the_loop(name, observed_rad, reference, nominal, kinematics, standin,
                                              mismatched_plant):
    controller = make_controller(name, reference=reference, model=nominal, measurement="platform")
    assert controller.measurement == "platform"
    out = standin.run(controller, mismatched_plant, 0.3, reference.joint(0.0)[0], kinematics=kinematics)
    e = tracking_error(out, reference)
    assert np.abs(e).max() < 2.0 * observed_rad  # the same as with the encoders
