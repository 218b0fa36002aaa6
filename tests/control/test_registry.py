"""The registry (control/registry.py): each row is the controller its summary says (its fixed parameters and what it
needs), and ``make_controller`` hands each built part to the controller that needs it, refusing a row whose need is
not supplied. Stand-in nominal model, no plant."""

import numpy as np
import pytest

from flexrobot.control.asmnn_plus import ASMNNPlus
from flexrobot.control.feedforward import Tau0Table
from flexrobot.control.registry import CONTROLLERS, make_controller
from flexrobot.errors import FlexrobotError

PLUS_BLOCKS = {"payload": "regressor", "deflection": "compensation", "damping": "damping_gain", "friction": "friction"}


def test_the_rows_fix_what_their_names_say():
    assert CONTROLLERS["pid"].fixed["feedforward"] is False and "tau0" not in CONTROLLERS["pid"].needs
    for name in ("pid-ff", "pid-tuned"):  # the paper's PID with tau_0, and with gains tuned
        assert CONTROLLERS[name].fixed["feedforward"] is True and "tau0" in CONTROLLERS[name].needs
    for name in ("asmnn-no-network", "asmnn-plus-no-network", "smc-id", "smc-deflection", "smc-damping"):
        assert CONTROLLERS[name].fixed["use_network"] is False, name
    assert "use_network" not in CONTROLLERS["asmnn"].fixed and "use_network" not in CONTROLLERS["asmnn-plus"].fixed


@pytest.mark.parametrize("name, extra", [("asmnn-plus-split", set()), ("asmnn-plus-soft", {"friction"})])
def test_the_split_rows_are_asmnn_plus_without_the_strain_rate_damping(name, extra):
    assert set(CONTROLLERS[name].needs) == set(CONTROLLERS["asmnn-plus"].needs) - {"damping"} | extra
    assert CONTROLLERS[name].cls is ASMNNPlus and CONTROLLERS[name].kind == "controller"


def test_tau0_goes_to_the_controllers_that_need_it(reference, nominal):
    table = Tau0Table(reference, nominal)
    assert make_controller("pid-ff", reference, nominal, tau0=table).tau0 is table
    assert make_controller("smc", reference, nominal, tau0=table).tau0 is table
    # the computed torque and the plain PID take no tau_0: a table given is not passed on
    make_controller("ctc", reference, nominal, tau0=table)
    make_controller("pid", reference, nominal, tau0=table)
    # without one, a controller that needs it builds its own from the model
    own = make_controller("pid-ff", reference, nominal).tau0
    assert isinstance(own, Tau0Table) and own is not table


@pytest.fixture(scope="module")
def blocks():
    """asmnn-plus's parts as a run builds them (the compensation on a one-element mesh: fast)."""
    from dataclasses import replace

    from flexrobot.config import default_config
    from flexrobot.control import Reference
    from flexrobot.control.deflection import DeflectionCompensation
    from flexrobot.control.friction import DriveFriction
    from flexrobot.control.payload_id import PayloadRegressor
    from flexrobot.inverse_dynamics import RigidModel
    from flexrobot.kinematics import Kinematics
    from flexrobot.trajectories import paper_circle

    cfg = default_config()
    reference = Reference(Kinematics(cfg), paper_circle())
    nominal = RigidModel(cfg)
    parts = {"regressor": Tau0Table(reference, PayloadRegressor(cfg)),
             "compensation": DeflectionCompensation(replace(cfg, fem=replace(cfg.fem, elements=1)), paper_circle(), 0.05),
             "damping_gain": np.arange(18.0).reshape(3, 6), "friction": DriveFriction((0.3,) * 3, (0.5,) * 3, 0.01)}
    return reference, nominal, parts


@pytest.mark.parametrize("name", ["asmnn-plus", "asmnn-plus-soft"])
def test_each_block_that_is_needed_must_be_given_and_reaches_the_controller(blocks, name):
    """Every block the row needs: missing, it is named; all given, each is the controller's."""
    reference, nominal, parts = blocks
    needed = {key: parts[key] for block, key in PLUS_BLOCKS.items() if block in CONTROLLERS[name].needs}
    assert set(needed) == ({"regressor", "compensation", "damping_gain"} if name == "asmnn-plus"
                           else {"regressor", "compensation", "friction"})
    for key in needed:
        with pytest.raises(FlexrobotError, match=f"needs {key}="):
            make_controller(name, reference, nominal, weights=np.zeros((5, 3)), **dict(needed, **{key: None}))
    ctrl = make_controller(name, reference, nominal, weights=np.zeros((5, 3)), **needed)
    assert ctrl.regressor is parts["regressor"] and ctrl.reference.compensation is parts["compensation"]
    if name == "asmnn-plus":
        np.testing.assert_array_equal(ctrl.damping.K, parts["damping_gain"])
    else:
        assert ctrl.friction is parts["friction"] and ctrl.damping is None


def test_a_row_cannot_be_changed():
    """The registry is the one list of names and what they mean: its rows and their fixed parameters are frozen."""
    import dataclasses

    row = CONTROLLERS["pid-ff"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        row.needs = ()
    with pytest.raises(TypeError):
        row.fixed["feedforward"] = False
