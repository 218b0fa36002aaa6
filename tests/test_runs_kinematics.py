"""The configuration enters once: one closed-loop run builds the rigid mechanism's Kinematics once and passes it
down to the reference, the nominal model and the plant (issue 7). A plant or a nominal model built alone still
builds its own."""

from __future__ import annotations

import numpy as np
import pytest

from flexrobot import kinematics
from flexrobot.config import default_config
from flexrobot.dynamics import RobotPlant
from flexrobot.inverse_dynamics import RigidModel
from flexrobot.runs import Run, RunSpec

P0 = np.array([0.1, 0.0, -0.7])


@pytest.fixture
def built(monkeypatch):
    """The Kinematics objects built while the test runs."""
    made = []
    original = kinematics.Kinematics.__init__

    def counting(self, config):
        made.append(self)
        original(self, config)

    monkeypatch.setattr(kinematics.Kinematics, "__init__", counting)
    return made


@pytest.mark.parametrize("engine", ["flexrobot", "flexrobot-rigid", "exudyn"])
@pytest.mark.parametrize("controller", ["pid-ff", "ctc", "smc"])
def test_one_run_builds_the_kinematics_once(built, controller, engine):
    if engine == "exudyn":
        pytest.importorskip("exudyn")
    run = Run(RunSpec(controller=controller, engine=engine, t_end_s=0.002))
    assert len(built) == 1  # was 3: the Run, the nominal RigidModel and the plant each built one
    kin = built[0]
    assert run.kinematics is kin and run.reference.kinematics is kin and run.nominal.kin is kin
    assert run.plant.kinematics is kin if engine == "exudyn" else run.plant.kin is kin
    run.run()  # the closed loop (and the plant's reset) builds none either
    assert len(built) == 1


def test_a_plant_or_nominal_model_built_alone_builds_its_own(built):
    plant = RobotPlant(default_config(), P0)
    model = RigidModel(default_config())
    assert len(built) == 2 and plant.kin is built[0] and model.kin is built[1]
    # and one passed in is used, not rebuilt
    shared = built[0]
    assert RigidModel(default_config(), shared).kin is shared and len(built) == 2


def test_the_shared_kinematics_changes_no_number():
    """The run's plant and nominal model, on the shared Kinematics, equal ones built alone from their configs."""
    spec = RunSpec(controller="ctc", t_end_s=0.01)
    run = Run(spec)
    p0 = run.trajectory.position(0.0)
    alone = RobotPlant(spec.plant_scenario().plant_config(run.config), p0)
    np.testing.assert_array_equal(run.plant.state.q, alone.state.q)
    nominal = RigidModel(spec.nominal_config())
    theta, theta_dot, theta_ddot = (x[:, 0] for x in run.kinematics.joint_trajectory(*run.trajectory.state(0.3)))
    np.testing.assert_array_equal(run.nominal.torques(theta, theta_dot, theta_ddot),
                                  nominal.torques(theta, theta_dot, theta_ddot))


def test_the_payload_identification_shares_the_run_s_kinematics(built):
    """smc-id's payload regressor (two rigid models, loaded and not) uses the run's Kinematics."""
    run = Run(RunSpec(controller="smc-id", t_end_s=0.002))
    assert len(built) == 1 and run.kinematics is built[0]
