"""Controllers of the flexible parallel robot (paper Section 4) and their registry.

>>> ctrl = make_controller("smc-bl", reference=Reference(kinematics, trajectory), model=nominal)  # doctest: +SKIP
>>> tau_Nm = ctrl.torque(t_s, {"t_s": t_s, "theta1_rad": th, "theta1_dot_rad_s": thd})        # doctest: +SKIP

Names: feedforward, pid, pid-ff, pid-tuned, ctc, smc, smc-bl, asmnn, and the ablations
asmnn-no-network, asmnn-no-pretrain, asmnn-no-sliding. See docs/control.md.
"""

from __future__ import annotations

import inspect

from ..errors import FlexrobotError
from .asmnn import ASMNN, PretrainResult, lyapunov, pretrain
from .base import Controller, NominalModel, Reference, check_rate
from .ctc import ComputedTorqueController
from .excitation import LissajousTrajectory
from .excitation import training_trajectory as default_training_trajectory
from .feedforward import FeedforwardController, Tau0Table
from .pid import (
    DEFAULT_RULE_BANDWIDTH_HZ,
    PIDController,
    PIDTuning,
    nominal_drive_inertia,
    paper_pid_gains,
    pid_gains_from_bandwidth,
    tune_pid,
    tuning_trajectory,
)
from .rbf import RBFNetwork, train_momentum
from .sliding_mode import DEFAULT_BOUNDARY_LAYER_RAD_S, SlidingModeController


def _check_arguments(cls, name, kwargs):
    """Refuse unknown or missing arguments of ``cls`` with a clear message (before any costly work)."""
    try:
        inspect.signature(cls).bind(**kwargs)
    except TypeError as err:
        raise FlexrobotError(f"controller '{name}': {err}") from None


def _build(cls, name, kwargs):
    """``cls(**kwargs)`` with the registry name."""
    _check_arguments(cls, name, kwargs)
    controller = cls(**kwargs)
    controller.name = name
    return controller


def _pid(name, kw, feedforward):
    unit = kw.pop("paper_gain_unit", "rad")
    gains = paper_pid_gains(unit)
    gains.update(kw)
    return _build(PIDController, name, {**gains, "feedforward": feedforward})


def _pid_tuned(name, kw):
    tuning = kw.pop("tuning", None)
    simulate = kw.pop("simulate", None)
    bandwidth_hz = kw.pop("bandwidth_hz", DEFAULT_RULE_BANDWIDTH_HZ)
    trajectory = kw.pop("tuning_trajectory", None) or tuning_trajectory(jump_start=True)
    reference, model = kw.get("reference"), kw.get("model")
    if reference is None or model is None:
        raise FlexrobotError(f"controller '{name}' needs reference= and model=")
    _check_arguments(PIDController, name, kw)
    if tuning is None and simulate is not None:
        tuning = tune_pid(model, reference.kinematics, simulate, trajectory, measurement=kw.get("measurement", "encoders"),
                          control_rate_hz=kw.get("control_rate_hz", 1000.0))
    if tuning is not None:
        gains = tuning.gains
    else:  # the rule alone, on the tuning trajectory
        inertia = nominal_drive_inertia(model, Reference(reference.kinematics, trajectory), 2.0)
        gains = pid_gains_from_bandwidth(inertia, bandwidth_hz)
    return _build(PIDController, name, {**kw, **gains, "feedforward": True})


def _asmnn(name, kw, **fixed):
    """ASMNN with pretrained weights: ``weights=`` given, or pretrained by ``simulate=`` on a training trajectory."""
    simulate = kw.pop("simulate", None)
    training_trajectory = kw.pop("training_trajectory", None)
    training_reference = kw.pop("training_reference", None)
    _check_arguments(ASMNN, name, {**kw, **fixed})
    if kw.get("weights") is None:
        if simulate is None:
            raise FlexrobotError(
                f"controller '{name}' needs pretrained weights= (n_hidden x 3) or simulate= to pretrain them "
                f"(use asmnn-no-pretrain for zero initial weights)"
            )
        reference = kw.get("reference")
        if reference is None or kw.get("model") is None:
            raise FlexrobotError(f"controller '{name}' needs reference= and model=")
        if training_reference is None:
            training_reference = Reference(reference.kinematics, training_trajectory or default_training_trajectory())
        opts = {k: v for k, v in kw.items() if k not in ("reference", "model", "tau0")}
        kw["weights"] = pretrain(simulate, training_reference, kw["model"], **opts).weights
    return _build(ASMNN, name, {**kw, **fixed})


#: name -> builder(name, kwargs)
_BUILDERS = {
    "feedforward": lambda n, kw: _build(FeedforwardController, n, kw),
    "pid": lambda n, kw: _pid(n, kw, feedforward=False),
    "pid-ff": lambda n, kw: _pid(n, kw, feedforward=True),
    "pid-tuned": _pid_tuned,
    "ctc": lambda n, kw: _build(ComputedTorqueController, n, kw),
    "smc": lambda n, kw: _build(SlidingModeController, n, kw),
    "smc-bl": lambda n, kw: _build(
        SlidingModeController, n, {"boundary_layer_rad_s": DEFAULT_BOUNDARY_LAYER_RAD_S, **kw}),
    "asmnn": _asmnn,
    "asmnn-no-network": lambda n, kw: _build(ASMNN, n, {**kw, "use_network": False}),
    "asmnn-no-pretrain": lambda n, kw: _build(ASMNN, n, {**kw, "weights": None}),
    "asmnn-no-sliding": lambda n, kw: _asmnn(n, kw, k1_rad_s2=0.0),
}

#: The registry's names.
CONTROLLER_NAMES = tuple(_BUILDERS)


def make_controller(name: str, **kwargs) -> Controller:
    """Build a controller by its registry name.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLER_NAMES`.
    **kwargs
        ``reference=`` (a :class:`Reference`, always), ``model=`` (the nominal model, for every
        controller but ``pid``), and the controller's own parameters. Extra keywords:
        ``pid``/``pid-ff``: ``paper_gain_unit`` ("rad" or "deg"); ``pid-tuned``: ``tuning``
        (a :class:`PIDTuning`), or ``simulate`` (+ ``tuning_trajectory``) to run :func:`tune_pid`, else
        the rule at ``bandwidth_hz``; ``asmnn``/``asmnn-no-sliding``: ``weights`` or ``simulate``
        (+ ``training_trajectory``, default :func:`~flexrobot.control.excitation.training_trajectory`, or a
        ready ``training_reference``)
        to pretrain (the default training trajectory is :func:`~flexrobot.control.excitation.training_trajectory`).

    Returns
    -------
    Controller

    Raises
    ------
    FlexrobotError
        Unknown name, unknown or missing argument, negative gain, hidden units < 1, control rate <= 0.
    """
    if name not in _BUILDERS:
        raise FlexrobotError(f"unknown controller '{name}' (known: {', '.join(CONTROLLER_NAMES)})")
    if "control_rate_hz" in kwargs:
        check_rate(kwargs["control_rate_hz"])
    return _BUILDERS[name](name, dict(kwargs))


__all__ = [
    "ASMNN",
    "CONTROLLER_NAMES",
    "ComputedTorqueController",
    "Controller",
    "FeedforwardController",
    "LissajousTrajectory",
    "NominalModel",
    "PIDController",
    "PIDTuning",
    "PretrainResult",
    "RBFNetwork",
    "Reference",
    "SlidingModeController",
    "Tau0Table",
    "lyapunov",
    "make_controller",
    "paper_pid_gains",
    "pid_gains_from_bandwidth",
    "pretrain",
    "train_momentum",
    "tune_pid",
    "tuning_trajectory",
]
