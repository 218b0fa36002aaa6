"""The drives' friction block (control/friction.py): identification and the feedforward's sign."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control import Reference
from flexrobot.control.friction import DriveFriction, identify_drive_friction
from flexrobot.errors import FlexrobotError
from flexrobot.kinematics import Kinematics
from flexrobot.trajectories import paper_circle


def test_identification_recovers_a_known_law_under_a_smooth_rest():
    t = np.linspace(0.0, 6.0, 6001)
    rate = np.column_stack([np.sin(2.0 * t), np.cos(1.3 * t), np.sin(0.7 * t + 1.0)])
    acc = np.gradient(rate, t, axis=0)
    true = DriveFriction((0.3, 0.2, 0.4), (0.5, 0.1, 0.0), 0.005)
    rest = 3.0 + 0.8 * acc  # a gravity offset and an inertia error: the regressors' constant and acceleration
    fit = identify_drive_friction(rate, acc, true.torque(rate) + rest)
    assert fit.smoothing_rad_s == 0.005
    assert np.allclose(fit.coulomb_Nm, true.coulomb_Nm, atol=1e-9)
    assert np.allclose(fit.viscous_Nm_s_rad, true.viscous_Nm_s_rad, atol=1e-9)


def test_feedforward_supplies_power_along_the_reference():
    """tau_fr theta_d_dot >= 0 at every instant (it replaces the power the friction dissipates)."""
    reference = Reference(Kinematics(default_config()), paper_circle())
    friction = DriveFriction((0.25, 0.27, 0.29), (0.57, 0.55, 0.51), 0.01)
    for t in np.linspace(0.0, 3.1, 200):
        rate = reference.joint(t)[1]
        assert np.all(friction.torque(rate) * rate >= 0.0)


def test_a_drive_that_never_reverses_gets_no_friction():
    """Its Coulomb term would be a constant of the fit (a short recording, e.g. the fast report's 50 ms)."""
    t = np.linspace(0.0, 6.0, 601)
    rate = np.column_stack([np.sin(2.0 * t), 1.0 + 0.5 * np.sin(t), np.cos(t)])
    acc = np.gradient(rate, t, axis=0)
    fit = identify_drive_friction(rate, acc, DriveFriction((0.3,) * 3, (0.5,) * 3, 0.01).torque(rate))
    assert fit.coulomb_Nm[1] == 0.0 and fit.viscous_Nm_s_rad[1] == 0.0
    assert abs(fit.coulomb_Nm[0] - 0.3) < 1e-9 and abs(fit.coulomb_Nm[2] - 0.3) < 1e-9


def test_a_rate_that_only_touches_zero_or_stays_negative_does_not_reverse():
    """A reversal is a change of sign: a rate that comes to rest without turning back (|sin|, its sign never negative or never positive), or one that is
    negative throughout, gets no friction; with no drive that reverses v_s is the grid's first."""
    t = np.linspace(0.0, 6.0, 601)
    rate = np.column_stack([np.abs(np.sin(2.0 * t)), -1.0 - 0.5 * np.sin(t), -np.abs(np.sin(1.5 * t))])
    acc = np.gradient(rate, t, axis=0)
    fit = identify_drive_friction(rate, acc, DriveFriction((0.3,) * 3, (0.5,) * 3, 0.01).torque(rate),
                                  smoothing_grid_rad_s=(0.002, 0.01, 0.05))
    assert fit.coulomb_Nm == (0.0, 0.0, 0.0) and fit.viscous_Nm_s_rad == (0.0, 0.0, 0.0)
    assert fit.smoothing_rad_s == 0.002


def test_bad_input_names_what():
    with pytest.raises(FlexrobotError, match="coulomb_Nm"):
        DriveFriction((0.3, -0.1, 0.3), (0.0, 0.0, 0.0), 0.01)
    with pytest.raises(FlexrobotError, match="viscous_Nm_s_rad"):
        DriveFriction((0.3, 0.3, 0.3), (0.5, 0.5), 0.01)
    with pytest.raises(FlexrobotError, match="smoothing_rad_s"):
        DriveFriction((0.3, 0.3, 0.3), (0.5, 0.5, 0.5), 0.0)
    rate = np.ones((10, 3))
    for args in ((rate, rate, rate[:, :2]), (rate, rate[:, :2], rate), (rate[:, :2], rate[:, :2], rate[:, :2]),
                 (rate[:, 0], rate[:, 0], rate[:, 0])):
        with pytest.raises(FlexrobotError, match=r"\(N, 3\)"):
            identify_drive_friction(*args)


def test_the_law_is_immutable():
    friction = DriveFriction((0.3, 0.3, 0.3), (0.5, 0.5, 0.5), 0.01)
    with pytest.raises(AttributeError):
        friction.smoothing_rad_s = 0.02


@pytest.mark.slow
def test_identified_on_a_recording_of_the_rigid_plant_with_friction():
    """The pretraining recording on the rigid plant (exact nominal masses, noiseless sensors; 1.5 s, one reversal
    per drive): the torque the nominal model misses is the drives' friction, and the fit finds the plant's
    0.3 N m, 0.5 N m s/rad and 0.01 rad/s (observed: 0.304-0.314 N m, 0.469-0.472 N m s/rad)."""
    from flexrobot.runs import RunSpec, Scenario, identified_friction
    from flexrobot.sensors import SensorModel

    quiet = SensorModel(encoder_noise_rad=0.0, platform_noise_m=0.0)
    spec = RunSpec(controller="asmnn", engine="flexrobot-rigid", t_record_s=1.5, mass_error=0.0,
                   scenario=Scenario(mass_error=0.0, sensors=quiet))
    fit = identified_friction(spec.pretraining_spec(), "encoders")
    assert np.allclose(fit.coulomb_Nm, 0.3, rtol=0.05), fit
    assert np.allclose(fit.viscous_Nm_s_rad, 0.5, rtol=0.1), fit
    assert fit.smoothing_rad_s == 0.01
