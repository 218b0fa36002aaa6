"""The registry of controllers: every name, in one table (the CLI, the sweeps and the report read it).

A row says which class a name builds, the arguments the name fixes, what the controller needs before it can
run, and the measurement it uses by default (docs/control.md):

* ``"nominal"``: the nominal model (the paper's M0, C0, K0, G0), built by the run from the scenario;
* ``"tau0"``: the feedforward table tau_0(t) of Eq. 12 along the test trajectory;
* ``"pretraining"``: network weights from a recorded run on the training trajectory (Eqs. 24-25);
* ``"tuning"``: PID gains selected by closed-loop runs on the tuning trajectory;
* ``"payload"``: the payload regressor along the reference (``regressor=``, for the identification);
* ``"deflection"``: the quasi-static deflection compensation along the trajectory (``compensation=``);
* ``"damping"``: the strain-rate feedback gain designed on the linearised robot (``damping_gain=``);
* ``"friction"``: the drives' friction identified on the pretraining recording (``friction=``).

Examples
--------
>>> from flexrobot.control.registry import CONTROLLERS
>>> CONTROLLERS["ctc"].needs
('nominal',)
>>> CONTROLLERS["pid"].measurement
'encoders'
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from types import MappingProxyType

from ..errors import FlexrobotError
from .asmnn import ASMNN
from .asmnn_plus import (PLUS_SOFT_BOUNDARY_LAYER_RAD_S, PLUS_SOFT_K2_1_S, PLUS_SOFT_RAMP_S, PLUS_SPLIT_BOOST_MAX,
                         PLUS_SPLIT_HIGH, PLUS_SPLIT_HZ, ASMNNPlus)
from .base import check_rate
from .ctc import ComputedTorqueController
from .feedforward import FeedforwardController
from .pid import PAPER_PID, PIDController
from .sliding_mode import DEFAULT_BOUNDARY_LAYER_RAD_S, SlidingModeController

#: What a controller may need before it runs (see the module docstring).
NEEDS = ("nominal", "tau0", "pretraining", "tuning", "payload", "deflection", "damping", "friction")

_PAPER_GAINS = {"kp_Nm_rad": PAPER_PID["kp"], "ki_Nm_rad_s": PAPER_PID["ki"], "kd_Nm_s_rad": PAPER_PID["kd"]}


@dataclass(frozen=True)
class ControllerSpec:
    """One row of the registry.

    Attributes
    ----------
    cls : type
        The controller class; called as ``cls(reference, **arguments)``.
    summary : str
        One line for ``--help`` and the docs.
    fixed : mapping
        Arguments the name fixes (a user's parameters may override all but those of an ablation's defining
        switch, which are listed in ``locked``).
    needs : tuple of str
        Of :data:`NEEDS`.
    measurement : {"encoders", "platform", "fused"}
        The default measurement (the paper experiments' choice).
    locked : tuple of str
        Arguments of ``fixed`` that define the name and cannot be overridden.
    kind : {"controller", "open-loop", "ablation"}
        A closed-loop controller, the feedforward alone, or an ablation of the ASMNN.

    Examples
    --------
    >>> row = CONTROLLERS["smc-bl"]
    >>> row.cls.__name__, row.needs, row.kind
    ('SlidingModeController', ('nominal', 'tau0'), 'controller')
    """

    cls: type
    summary: str
    fixed: dict = field(default_factory=dict)
    needs: tuple = ()
    measurement: str = "fused"
    locked: tuple = ()
    kind: str = "controller"

    def __post_init__(self):
        object.__setattr__(self, "fixed", MappingProxyType(dict(self.fixed)))
        unknown = set(self.needs) - set(NEEDS)
        if unknown:
            raise ValueError(f"unknown needs {unknown}")


_MODEL = ("nominal", "tau0")
_PLUS = _MODEL + ("pretraining", "payload", "deflection", "damping")
_SPLIT = {"rate_split_hz": PLUS_SPLIT_HZ, "rate_split_high": PLUS_SPLIT_HIGH, "payload_boost_max": PLUS_SPLIT_BOOST_MAX}

#: name -> ControllerSpec: the only list of controller names.
CONTROLLERS = {
    "feedforward": ControllerSpec(FeedforwardController, "tau_0 of Eq. 12 alone, open loop", needs=_MODEL,
                                  measurement="encoders", kind="open-loop"),
    "pid": ControllerSpec(PIDController, "PID with the paper's gains on the encoders, no feedforward (Fig. 20)",
                          fixed={**_PAPER_GAINS, "feedforward": False}, measurement="encoders", locked=("feedforward",)),
    "pid-ff": ControllerSpec(PIDController, "the paper's PID plus the feedforward tau_0",
                             fixed={**_PAPER_GAINS, "feedforward": True}, needs=_MODEL, measurement="encoders",
                             locked=("feedforward",)),
    "pid-tuned": ControllerSpec(PIDController, "PID + tau_0 with gains selected on the tuning trajectory",
                                fixed={"feedforward": True}, needs=_MODEL + ("tuning",), locked=("feedforward",)),
    "ctc": ControllerSpec(ComputedTorqueController, "computed torque on the nominal model", needs=("nominal",)),
    "smc": ControllerSpec(SlidingModeController, "sliding mode, pure switching s/||s|| (Eqs. 16-17)", needs=_MODEL),
    "smc-bl": ControllerSpec(SlidingModeController, "sliding mode with a boundary layer",
                             fixed={"boundary_layer_rad_s": DEFAULT_BOUNDARY_LAYER_RAD_S}, needs=_MODEL),
    "asmnn": ControllerSpec(ASMNN, "adaptive sliding mode + pretrained RBF network (the paper's controller)",
                            needs=_MODEL + ("pretraining",)),
    "asmnn-no-network": ControllerSpec(ASMNN, "ablation: no network (tau_d = 0)", fixed={"use_network": False},
                                       needs=_MODEL, locked=("use_network",), kind="ablation"),
    "asmnn-no-pretrain": ControllerSpec(ASMNN, "ablation: zero initial weights, online adaptation only",
                                        fixed={"weights": None}, needs=_MODEL, locked=("weights",), kind="ablation"),
    "asmnn-no-sliding": ControllerSpec(ASMNN, "ablation: no switching term (k1 = 0)", fixed={"k1_rad_s2": 0.0},
                                       needs=_MODEL + ("pretraining",), locked=("k1_rad_s2",), kind="ablation"),
    "asmnn-pure": ControllerSpec(ASMNN, "ablation: the paper's pure s/||s|| switching instead of the boundary layer",
                                 fixed={"boundary_layer_rad_s": None}, needs=_MODEL + ("pretraining",),
                                 locked=("boundary_layer_rad_s",), kind="ablation"),
    "asmnn-plus": ControllerSpec(ASMNNPlus, "ASMNN + payload identification + deflection compensation + strain-rate "
                                 "damping (network pretrained without payload)", needs=_PLUS, kind="controller"),
    "asmnn-plus-no-id": ControllerSpec(ASMNNPlus, "ablation of asmnn-plus: no payload identification",
                                       needs=tuple(n for n in _PLUS if n != "payload"), kind="ablation"),
    "asmnn-plus-no-deflection": ControllerSpec(ASMNNPlus, "ablation of asmnn-plus: no deflection compensation",
                                               needs=tuple(n for n in _PLUS if n != "deflection"), kind="ablation"),
    "asmnn-plus-no-damping": ControllerSpec(ASMNNPlus, "ablation of asmnn-plus: no strain-rate damping",
                                            needs=tuple(n for n in _PLUS if n != "damping"), kind="ablation"),
    "asmnn-plus-no-network": ControllerSpec(ASMNNPlus, "ablation of asmnn-plus: no network (tau_d = 0)",
                                            fixed={"use_network": False}, locked=("use_network",),
                                            needs=tuple(n for n in _PLUS if n != "pretraining"), kind="ablation"),
    "asmnn-plus-split": ControllerSpec(ASMNNPlus, "asmnn-plus with the error rate split (the full rate below 30 Hz, "
                                       "boosted with the identified payload, half above) and without the strain-rate "
                                       "damping (unstable together)",
                                       fixed=_SPLIT,
                                       needs=tuple(n for n in _PLUS if n != "damping"), kind="controller"),
    "asmnn-plus-soft": ControllerSpec(ASMNNPlus, "asmnn-plus-split with the drives' friction (identified on the "
                                      "pretraining recording) fed forward at the reference's rate and a softer sliding "
                                      "loop (boundary layer 0.5 rad/s, k2 = 70 1/s)",
                                      fixed={**_SPLIT, "boundary_layer_rad_s": PLUS_SOFT_BOUNDARY_LAYER_RAD_S,
                                             "k2_1_s": PLUS_SOFT_K2_1_S, "compensation_ramp_s": PLUS_SOFT_RAMP_S},
                                      needs=tuple(n for n in _PLUS if n != "damping") + ("friction",), kind="controller"),
    "asmnn-plus-shaped": ControllerSpec(ASMNNPlus, "asmnn-plus with a ZV shaper of the reference at the first mode",
                                        fixed={"input_shaper": "zv"}, needs=_PLUS, kind="ablation"),
    "smc-id": ControllerSpec(ASMNNPlus, "sliding mode + payload identification alone", fixed={"use_network": False},
                             locked=("use_network",), needs=_MODEL + ("payload",)),
    "smc-deflection": ControllerSpec(ASMNNPlus, "sliding mode + quasi-static deflection compensation alone",
                                     fixed={"use_network": False}, locked=("use_network",), needs=_MODEL + ("deflection",)),
    "smc-damping": ControllerSpec(ASMNNPlus, "sliding mode + strain-rate damping of the links alone",
                                  fixed={"use_network": False}, locked=("use_network",), needs=_MODEL + ("damping",)),
}

#: The registry's names, in table order.
CONTROLLER_NAMES = tuple(CONTROLLERS)


def controller_spec(name: str) -> ControllerSpec:
    """The registry row of ``name``; FlexrobotError listing the known names otherwise.

    Parameters
    ----------
    name : str
        A controller name.

    Examples
    --------
    >>> controller_spec("asmnn").needs
    ('nominal', 'tau0', 'pretraining')
    >>> controller_spec("lqr")   # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: unknown controller 'lqr' (known: feedforward, pid, pid-ff, ...)
    """
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise FlexrobotError(f"unknown controller '{name}' (known: {', '.join(CONTROLLER_NAMES)})") from None


def make_controller(name: str, reference, model=None, tau0=None, weights=None, tuning=None, **params):
    """Build the controller ``name`` of the registry.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLER_NAMES`.
    reference : flexrobot.control.Reference
        The desired motion.
    model : NominalModel, optional
        The nominal model (needed by every controller that lists "nominal").
    tau0 : Tau0Table, optional
        A shared feedforward table (built from ``model`` if not given).
    weights : array (n_hidden, 3), optional
        Pretrained network weights ("pretraining").
    tuning : flexrobot.control.PIDTuning, optional
        Selected PID gains ("tuning").
    **params
        The controller's own parameters (gains, ``measurement``, ``control_rate_hz``, ...), overriding the
        registry's defaults. Without ``measurement`` the class's default ("encoders") applies; a run
        (:class:`flexrobot.runs.Run`) passes the registry's ``measurement``.

    Returns
    -------
    Controller

    Raises
    ------
    FlexrobotError
        Unknown name, unknown or locked argument, a need not supplied, a bad gain or rate.

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> ref = Reference(Kinematics(default_config()), paper_circle())
    >>> make_controller("pid", ref).measurement
    'encoders'
    """
    spec = controller_spec(name)
    locked = set(spec.locked) & set(params)
    if locked:
        raise FlexrobotError(f"controller '{name}': {', '.join(sorted(locked))} is fixed by the name")
    if "control_rate_hz" in params:
        check_rate(params["control_rate_hz"])
    kwargs = {**spec.fixed, **params}
    kwargs.pop("input_shaper", None)  # an option of the reference, applied by the run (flexrobot.runs)
    if "nominal" in spec.needs:
        if model is None:
            raise FlexrobotError(f"controller '{name}' needs model= (the nominal model)")
        kwargs["model"] = model
    if "tau0" in spec.needs and tau0 is not None and spec.cls is not ComputedTorqueController:
        kwargs["tau0"] = tau0
    if "pretraining" in spec.needs:
        if weights is None:
            raise FlexrobotError(f"controller '{name}' needs pretrained weights= (n_hidden x 3); "
                                 f"a run (flexrobot.runs) pretrains them, or use asmnn-no-pretrain")
        kwargs["weights"] = weights
    for need, key in (("payload", "regressor"), ("deflection", "compensation"), ("damping", "damping_gain"),
                      ("friction", "friction")):
        if need in spec.needs and kwargs.get(key) is None:
            raise FlexrobotError(f"controller '{name}' needs {key}=; a run (flexrobot.runs) builds it")
    if "tuning" in spec.needs:
        if tuning is None:
            raise FlexrobotError(f"controller '{name}' needs tuning= (a PIDTuning); a run (flexrobot.runs) selects it")
        kwargs.update(tuning.gains)
    try:
        inspect.signature(spec.cls).bind(reference, **kwargs)
    except TypeError as err:
        raise FlexrobotError(f"controller '{name}': {err}") from None
    controller = spec.cls(reference, **kwargs)
    controller.name = name
    return controller
