"""Adaptive sliding mode neural network control (ASMNN, paper Sections 4.4-4.5), with corrected signs.

    tau     = tau_0(t) + tau_f + tau_d                                        (structure of Eq. 26)
    tau_0   = nominal inverse dynamics along the desired trajectory          (Eq. 12; the rigid nominal model,
              or the flexible one: ``RunSpec.feedforward``, :mod:`flexrobot.control.feedforward`)
    tau_f   = -M0(theta) [c e_dot + k1 sig(s) + k2 s],  s = e_dot + c e        (Eqs. 16-17)
    tau_d   = W_hat_i^T h(x_i) per drive i, x_i = [e_i, e_dot_i, three trajectory inputs]   (Eqs. 19-21;
              default the desired platform position P_d,x, P_d,y, P_d,z; the paper's P_d,i, P_d_dot,i,
              P_d_ddot,i is ``trajectory_input="task"``, see TRAJECTORY_INPUTS)
    W_hat_dot_i = -gamma h(x_i) s_i - sigma W_hat_i   (Eq. 22 with e = theta - theta_d; optional leakage sigma)

With V = 1/2 s^T M s + 1/(2 gamma) sum_i ||W_hat_i - W_i*||^2 (M the plant's reduced inertia),
V_dot <= -(k1 lambda_min(M0) - ||eps||) ||s|| - k2 lambda_min(M0) ||s||^2 when sigma = 0 (docs/control.md).
The paper's Eq. 22 reads W_hat_dot = +r s h: that is the same law for the error e = theta_d - theta; with
its own e = x_1 - x_d (Eq. 15) the sign must be minus, as the paper itself writes after Eq. 28.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import FlexrobotError
from .base import gain_scalar
from .rbf import N_INPUTS, PAPER_WIDTH, RBFNetwork, train_momentum
from .sliding_mode import (
    DEFAULT_BOUNDARY_LAYER_RAD_S,
    DEFAULT_C_1_S,
    DEFAULT_K1_RAD_S2,
    DEFAULT_K2_1_S,
    SlidingModeController,
)

#: Default adaptation gain gamma (N m/rad: weights in N m, s in rad/s), tuned (docs/control.md): with
#: sum_k h_k^2 ~ 2 the adaptation acts like an integral of s, i.e. a PI term of gain gamma' ~ 2 gamma on e
#: and c gamma' on its integral; the payload mode at 5x load (12x the nominal inertia, damped only by the
#: collocated 130 N m s/rad) becomes unstable near c gamma' ~ 1e5, gamma = 100 keeps a factor ~5.
DEFAULT_GAMMA_NM_RAD = 100.0
#: Default projection radius of each drive's weight vector (N m): a safety net (a run's summary lists the
#: weights' final norms, ``weight_norms_Nm``; in the report's runs they stay below it).
DEFAULT_W_MAX_NM = 2000.0
#: Default number of hidden units (the paper's choice, Table 3).
DEFAULT_HIDDEN_UNITS = 5
#: Default number of offline training samples (the paper's NS).
DEFAULT_TRAINING_SAMPLES = 5000

#: Trajectory part of the network input of drive i (columns 3-5 of x_i = [e_i, e_dot_i, ., ., .]):
#: ``"position"`` (the default), the desired platform position (P_d,x, P_d,y, P_d,z): the torque the nominal
#: model misses is mostly a function of the configuration (the mass error's and, under payload, the payload's
#: weight J^-T m g), which a network of this input generalises from one trajectory to another; pretrained once
#: on the unloaded robot (the report's default) it starts without the payload's part, which the online
#: adaptation (Eq. 22) has to learn; ``"task"``, the paper's (P_d, P_d_dot, P_d_ddot) along
#: axis i (drive i takes axis i; on a horizontal circle drive 3 then sees constant inputs); ``"drive"``, the
#: drive's own desired angle, rate and acceleration (the x_d of Eq. 15). docs/control.md compares them.
TRAJECTORY_INPUTS = ("position", "task", "drive")

#: Default normalisation x_n = clip((x - offset) / scale, -INPUT_CLIP, INPUT_CLIP) of the network input,
#: so that the base width b = 2 is measured in units of the inputs' working ranges (with raw SI inputs
#: |x| << b and the Gaussians are nearly constant). Columns: e, e_dot, then the trajectory part.
#: e and e_dot are scaled by 0.5 rad and 5 rad/s, ten times their largest values in a run, so that the
#: network is (nearly) a function of the desired motion, as the ideal compensation at e = 0 is, and its
#: implicit feedback gain W^T dh/de stays far below the sliding-mode gains (docs/control.md).
#: ``"position"``: offset the workspace centre (0, 0, -0.7) m, scale 0.1 m (the paper circle's radius);
#: ``"task"``: the same offset in the P_d column, scales 0.1 m, 0.2 m/s, 0.4 m/s^2 (the paper circle's radius,
#: speed, acceleration); ``"drive"``: offset 0.26 rad, scales 0.2 rad, 0.4 rad/s, 0.8 rad/s^2 (the drive
#: angles' range on the paper circle, 0.08-0.45 rad, and its rates and accelerations).
INPUT_NORMALISATION = {
    "position": (np.array([0.0, 0.0, 0.0, 0.0, -0.7]), np.array([0.5, 5.0, 0.1, 0.1, 0.1])),
    "task": (np.array([0.0, 0.0, 0.0, 0.0, 0.0]), np.array([0.5, 5.0, 0.1, 0.2, 0.4])),
    "drive": (np.array([0.0, 0.0, 0.26, 0.0, 0.0]), np.array([0.5, 5.0, 0.2, 0.4, 0.8])),
}
WORKSPACE_CENTRE_M = np.array([0.0, 0.0, -0.7])
#: Clip of the normalised inputs: keeps every unit alive in a large transient.
INPUT_CLIP = 2.0


def _radical_inverse(k: int, base: int) -> float:
    x, f = 0.0, 1.0 / base
    while k > 0:
        x += f * (k % base)
        k //= base
        f /= base
    return x


def asmnn_centers(n_hidden: int) -> np.ndarray:
    """Default unit centres of the ASMNN network (n_hidden, 5), in normalised inputs.

    Unit 0 at the origin; units k >= 1 at e = e_dot = 0 and the trajectory part at 2 z_k - 1, z_k the k-th
    point of the Halton sequence in bases 2, 3, 5 (deterministic, evenly spread over [-1, 1]^3, where the
    normalised desired motion lives). Centres on the diagonal a (1, ..., 1) (:func:`default_centers`) make
    every unit a function of the one projection x . (1, ..., 1), in which a circle's position and
    acceleration cancel: such a network cannot represent the first harmonic of the motion.

    Parameters
    ----------
    n_hidden : int
        Hidden units (>= 1).

    Examples
    --------
    >>> asmnn_centers(3).round(3)
    array([[ 0.   ,  0.   ,  0.   ,  0.   ,  0.   ],
           [ 0.   ,  0.   ,  0.   , -0.333, -0.6  ],
           [ 0.   ,  0.   , -0.5  ,  0.333, -0.2  ]])
    """
    from .rbf import check_hidden_units

    n = check_hidden_units(n_hidden)
    c = np.zeros((n, N_INPUTS))
    for k in range(1, n):
        c[k, 2:] = [2.0 * _radical_inverse(k, b) - 1.0 for b in (2, 3, 5)]
    return c


def lyapunov(s, W_tilde, gamma, mass_matrix=None) -> float:
    """The Lyapunov function of the ASMNN loop.

    V = 1/2 s^T M s + 1/(2 gamma) tr(W_tilde^T W_tilde)   (M = identity if ``mass_matrix`` is None,
    which is the paper's Eq. 27 with Gamma = gamma I).

    Parameters
    ----------
    s : array (3,)
        Sliding variable (rad/s).
    W_tilde : array (n_hidden, 3)
        Weight error W_hat - W* (N m).
    gamma : float
        Adaptation gain (> 0).
    mass_matrix : array (3, 3), optional
        The plant's reduced inertia M(theta) (kg m^2).

    Returns
    -------
    float
        V (J when ``mass_matrix`` is given).

    Examples
    --------
    >>> lyapunov([1.0, 0.0, 0.0], np.ones((5, 3)), gamma=3.0)   # 1/2 + 15 / (2 x 3)
    3.0
    """
    s = np.asarray(s, dtype=float)
    gamma = gain_scalar("gamma", gamma, positive=True)
    m = np.eye(len(s)) if mass_matrix is None else np.asarray(mass_matrix, dtype=float)
    w = np.asarray(W_tilde, dtype=float)
    return 0.5 * float(s @ m @ s) + 0.5 * float(np.sum(w * w)) / gamma


@njit(cache=True)
def network_kernel(e, e_dot, s, d0, d1, d2, by_axis, offset, scale, clip, centers, widths, use_network,
                   dt_s, gamma, leakage, w_max, weights, w_dot, have_w_dot, x, h, tau_d):
    """One call of the ASMNN's network (Eqs. 19-22), its state in arrays: the normalised inputs ``x`` (3, 5),
    row i = clip(([e_i, e_dot_i, trajectory part] - offset_i) / scale), the trajectory part (d0, d1, d2)[i] per
    axis if ``by_axis`` else d0 (the desired platform centre, :data:`TRAJECTORY_INPUTS`), no clip if ``clip`` <= 0;
    if ``use_network``: the Euler step W_hat += W_dot dt (if ``have_w_dot``) and the projection ||W_hat_i|| <=
    w_max (if w_max > 0), the units h (3, n) = exp(-||x_i - c_k||^2 / b_k^2), tau_d_i =
    W_hat_i^T h(x_i) and the next W_dot = -gamma h s - sigma W_hat (s: the sliding variable (3,), rad/s).
    ``tau_d`` is zero without the network."""
    n = centers.shape[0]
    for i in range(3):
        x[i, 0], x[i, 1] = e[i], e_dot[i]
        if by_axis:
            x[i, 2], x[i, 3], x[i, 4] = d0[i], d1[i], d2[i]
        else:
            x[i, 2], x[i, 3], x[i, 4] = d0[0], d0[1], d0[2]
        for j in range(5):
            x[i, j] = (x[i, j] - offset[i, j]) / scale[j]
            if clip > 0.0:
                x[i, j] = min(max(x[i, j], -clip), clip)
    if not use_network:
        tau_d[:] = 0.0
        return
    if have_w_dot:
        for k in range(n):
            for i in range(3):
                weights[k, i] += w_dot[k, i] * dt_s
        if w_max > 0.0:
            for i in range(3):
                norm2 = 0.0
                for k in range(n):
                    norm2 += weights[k, i] * weights[k, i]
                factor = min(1.0, w_max / max(np.sqrt(norm2), 1e-300))
                for k in range(n):
                    weights[k, i] *= factor
    for i in range(3):
        acc = 0.0
        for k in range(n):
            d2_ik = 0.0
            for j in range(5):
                diff = x[i, j] - centers[k, j]
                d2_ik += diff * diff
            h[i, k] = np.exp(-d2_ik / widths[k] ** 2)
            acc += weights[k, i] * h[i, k]
        tau_d[i] = acc
    for k in range(n):
        for i in range(3):
            w_dot[k, i] = -gamma * (h[i, k] * s[i]) - leakage * weights[k, i]


class ASMNN(SlidingModeController):
    """tau_0 + sliding mode through the nominal inertia + adaptive RBF network (5-n-1 per drive).

    Parameters
    ----------
    reference : Reference
        The desired motion.
    model : NominalModel
        The nominal model (tau_0 and M0).
    n_hidden : int
        Hidden units per drive (>= 1).
    c_1_s, k1_rad_s2, k2_1_s, boundary_layer_rad_s
        Sliding mode parameters, see :class:`~flexrobot.control.sliding_mode.SlidingModeController`.
        Default: the boundary layer of ``smc-bl`` (None: the paper's pure s/||s|| switching).
    gamma_Nm_rad : float
        Adaptation gain gamma (>= 0; 0 freezes the weights).
    leakage_1_s : float
        sigma-modification sigma (1/s, >= 0): W_hat_dot gets -sigma W_hat.
    w_max_Nm : float or None
        Projection: each drive's weight vector is kept in the ball ||W_hat_i|| <= w_max_Nm (None: off).
    width : float
        Base width b of the Gaussian units (the paper's 2).
    centers : array (n_hidden, 5), optional
        Unit centres, in normalised inputs (default: :func:`asmnn_centers`).
    trajectory_input : {"position", "task", "drive"}
        Trajectory part of the input (default the desired platform position), see :data:`TRAJECTORY_INPUTS`.
    input_scale : float or array (5,), optional
        x_n = (x - input_offset) / input_scale before the units. Default :data:`INPUT_NORMALISATION`;
        1 with ``input_offset=0`` is the paper's raw SI input.
    input_offset : float or array (5,) or (3, 5), optional
        Default :data:`INPUT_NORMALISATION` (``"task"``: the workspace centre in the P_d column, drive i
        taking axis i).
    input_clip : float or None
        The normalised inputs are clipped to [-input_clip, input_clip] (None: no clip).
    weights : array (n_hidden, 3), optional
        Initial (e.g. pretrained) weights; default zeros. :meth:`reset` returns to them.
    use_network : bool
        False: no tau_d (the ``asmnn-no-network`` ablation).
    record : bool
        Keep a log of (t, x, tau, theta, theta_dot) for offline pretraining (:func:`pretraining_samples`).
    tau0, tau0_dt_s, inertia, measurement, control_rate_hz
        As in :class:`~flexrobot.control.sliding_mode.SlidingModeController`. With
        ``measurement="platform"`` or ``"fused"`` the network input and s use that error.

    Attributes
    ----------
    weights : ndarray (n_hidden, 3)
        The current weights W_hat (column i: drive i).
    last_s : ndarray (3,)
        Sliding variable at the last call.
    log : list of dict
        The recorded samples (if ``record``).

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> nominal = RigidModel(default_config())
    >>> from flexrobot.sensors import Measurement
    >>> theta, theta_dot, _ = reference.joint(0.0)
    >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
    >>> asmnn = ASMNN(reference, nominal)   # untrained: zero weights
    >>> asmnn.weights.shape, asmnn.trajectory_input
    ((5, 3), 'position')
    """

    name = "asmnn"

    def __init__(
        self,
        reference,
        model,
        n_hidden: int = DEFAULT_HIDDEN_UNITS,
        c_1_s=DEFAULT_C_1_S,
        k1_rad_s2: float = DEFAULT_K1_RAD_S2,
        k2_1_s: float = DEFAULT_K2_1_S,
        boundary_layer_rad_s=DEFAULT_BOUNDARY_LAYER_RAD_S,
        gamma_Nm_rad: float = DEFAULT_GAMMA_NM_RAD,
        leakage_1_s: float = 0.0,
        w_max_Nm=DEFAULT_W_MAX_NM,
        width: float = PAPER_WIDTH,
        centers=None,
        trajectory_input: str = "position",
        input_scale=None,
        input_offset=None,
        input_clip=INPUT_CLIP,
        weights=None,
        use_network: bool = True,
        record: bool = False,
        tau0=None,
        tau0_dt_s: float = 1e-3,
        inertia: str = "desired",
        measurement: str = "encoders",
        control_rate_hz: float = 1000.0,
    ):
        if trajectory_input not in TRAJECTORY_INPUTS:
            raise FlexrobotError(f"trajectory_input '{trajectory_input}': expected one of {', '.join(TRAJECTORY_INPUTS)}")
        self.trajectory_input = trajectory_input
        self.network = RBFNetwork(N_INPUTS, n_hidden, width, asmnn_centers(n_hidden) if centers is None else centers)
        default_offset, default_scale = INPUT_NORMALISATION[trajectory_input]
        scale = default_scale if input_scale is None else np.asarray(input_scale, dtype=float)
        if not (np.all(np.isfinite(scale)) and np.all(scale > 0.0)):
            raise FlexrobotError(f"ASMNN input_scale {input_scale!r}: must be > 0")
        if input_offset is None:
            offset = np.tile(default_offset, (3, 1))
            if trajectory_input == "task":
                offset[:, 2] = WORKSPACE_CENTRE_M
        else:
            offset = np.asarray(input_offset, dtype=float)
        self.input_scale = np.broadcast_to(scale, (N_INPUTS,)).copy()
        self.input_clip = None if input_clip is None else gain_scalar("input_clip", input_clip, positive=True)
        self.input_offset = np.broadcast_to(offset, (3, N_INPUTS)).copy()
        self.gamma = gain_scalar("gamma_Nm_rad", gamma_Nm_rad)
        self.leakage = gain_scalar("leakage_1_s", leakage_1_s)
        self.w_max = None if w_max_Nm is None else gain_scalar("w_max_Nm", w_max_Nm, positive=True)
        shape = (self.network.n_hidden, 3)
        self.initial_weights = np.zeros(shape) if weights is None else np.array(weights, dtype=float)
        if self.initial_weights.shape != shape:
            raise FlexrobotError(f"ASMNN weights: expected shape {shape} (hidden units x drives), got {self.initial_weights.shape}")
        self.use_network = bool(use_network)
        # the kernel's encodings of the optional parameters (<= 0: off)
        self._clip = -1.0 if self.input_clip is None else self.input_clip
        self._w_max = -1.0 if self.w_max is None else self.w_max
        self.record = bool(record)
        super().__init__(reference, model, c_1_s, k1_rad_s2, k2_1_s, boundary_layer_rad_s, tau0, tau0_dt_s,
                         inertia, measurement, control_rate_hz)

    def reset(self) -> None:
        """Back to the initial weights; clear the log.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> asmnn = ASMNN(reference, nominal)
        >>> asmnn.weights += 1.0
        >>> asmnn.reset()
        >>> float(abs(asmnn.weights).max())
        0.0
        """
        super().reset()
        self.weights = self.initial_weights.copy()
        self._w_dot = np.zeros_like(self.weights)
        self._have_w_dot = False
        self._x = np.zeros((3, N_INPUTS))  # the network input of the last call
        self._h = np.zeros((3, self.network.n_hidden))
        self.log = []

    def network_input(self, t_s: float, e: np.ndarray, e_dot: np.ndarray) -> np.ndarray:
        """Normalised x (3, 5): row i = ([e_i, e_dot_i, trajectory part] - offset_i) / scale, clipped; the
        trajectory part is P_d (``"position"``), (P_d,i, P_d_dot,i, P_d_ddot,i) (``"task"``, paper Section 5.3)
        or (theta_d,i, theta_d_dot,i, theta_d_ddot,i) (``"drive"``), see :data:`TRAJECTORY_INPUTS`.

        Parameters
        ----------
        t_s : float
            Time (s), for the desired motion.
        e, e_dot : ndarray (3,)
            Tracking error (rad) and its rate (rad/s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> asmnn = ASMNN(reference, nominal)
        >>> asmnn.network_input(0.0, np.zeros(3), np.zeros(3))[0]   # P_d = (0.1, 0, -0.7) m normalised
        array([0., 0., 1., 0., 0.])
        """
        x = np.empty((3, N_INPUTS))
        self._network(t_s, e, e_dot, np.zeros(3), False, 0.0, x, np.empty(3))
        return x

    def _network(self, t_s, e, e_dot, s, use_network, dt_s, x, tau_d) -> None:
        """:func:`network_kernel` on this controller's state (the trajectory part from the reference)."""
        if self.trajectory_input == "position":
            p_d = np.array(self.reference.task(t_s)[0], dtype=float)
            desired = (p_d, p_d, p_d)
        else:
            desired = self.reference.joint(t_s) if self.trajectory_input == "drive" else self.reference.task(t_s)
            desired = tuple(np.array(d, dtype=float) for d in desired)  # writable copies: one kernel signature
        net = self.network
        network_kernel(np.array(e, dtype=float), np.array(e_dot, dtype=float), np.array(s, dtype=float), *desired,
                       self.trajectory_input != "position", self.input_offset, self.input_scale, self._clip,
                       net.centers, net.widths, use_network, float(dt_s), self.gamma, self.leakage,
                       self._w_max, self.weights, self._w_dot, self._have_w_dot, x, self._h, tau_d)

    def compensation(self, t_s, dt_s, e, e_dot, s) -> np.ndarray:
        """tau_d = W_hat_i^T h(x_i) (3,), N m, after the Euler step of the adaptive law (Eq. 22) over ``dt_s``.

        Parameters
        ----------
        t_s : float
            Time (s).
        dt_s : float
            Time since the previous call (s): the step of the weights' law.
        e, e_dot : ndarray (3,)
            Tracking error (rad) and its rate (rad/s).
        s : ndarray (3,)
            Sliding variable (rad/s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> asmnn = ASMNN(reference, nominal)
        >>> asmnn.compensation(0.0, 0.0, np.zeros(3), np.zeros(3), np.zeros(3))   # zero weights (N m)
        array([0., 0., 0.])
        """
        tau_d = np.empty(3)
        self._network(t_s, e, e_dot, s, self.use_network, dt_s, self._x, tau_d)
        self._have_w_dot = self._have_w_dot or self.use_network
        return tau_d

    def compiled(self, times_s):
        """The compiled law (:mod:`flexrobot.control.compiled`) at the control instants ``times_s`` (s): the
        sliding law's tables and the network's trajectory inputs, the weights and W_dot in :attr:`weights` and
        its W_dot array (updated in place); with ``record`` the log is rebuilt after the run. None with
        ``inertia="measured"`` or for a subclass with another law (``ASMNNPlus`` offers its own).

        Parameters
        ----------
        times_s : ndarray (n,)
            The control instants (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> law = ASMNN(reference, RigidModel(default_config())).compiled(np.array([0.0, 0.001]))
        >>> law.tables[4][0]   # the network's trajectory input: P_d (m)
        array([ 0.1,  0. , -0.7])
        """
        from .compiled import own_law
        from .sliding_mode import _SLIDING_METHODS

        if not (own_law(self, ASMNN, ("torque", "compensation", "_network"))
                and own_law(self, SlidingModeController, tuple(m for m in _SLIDING_METHODS
                                                                if m not in ("torque", "compensation")))):
            return None
        return self._compiled_network(np.asarray(times_s, dtype=float))

    def _compiled_network(self, times, extra_finish=None, **slots):
        """The ASMNN's :class:`~flexrobot.control.compiled.CompiledLaw` at the control instants ``times`` (s) (see
        :meth:`compiled`; ``slots``: a subclass's law code and slots, ``extra_finish(calls, times_s, law)``: its
        write-back), or None where it is not compiled."""
        from .compiled import F_BY_AXIS, F_NETWORK, F_RECORD, F_USE_NETWORK

        table = self._table(times)
        if self.trajectory_input == "position":
            desired = (table[3], table[3], table[3])
        else:
            desired = table[:3] if self.trajectory_input == "drive" else table[3:6]
        flags = [F_NETWORK] + ([F_USE_NETWORK] if self.use_network else []) + (
            [F_BY_AXIS] if self.trajectory_input != "position" else []) + ([F_RECORD] if self.record else [])
        net = self.network

        def finish(calls, times_run, law):
            self._have_w_dot = bool(law.state[5][0])
            if self.record:
                rows = law.state[6]
                self.log.extend({"t_s": float(times_run[k]), "x": rows[k, :15].reshape(3, 5).copy(),
                                 "tau_Nm": rows[k, 15:18].copy(), "theta1_rad": rows[k, 18:21].copy(),
                                 "theta1_dot_rad_s": rows[k, 21:24].copy()} for k in range(calls))
            if extra_finish is not None:
                extra_finish(calls, times_run, law)

        law = self._compiled_sliding(
            times, extra_finish=finish, desired=desired, flags=flags,
            floats=(self.gamma, self.leakage, self._w_max, self._clip),
            network=(self.input_offset, self.input_scale, net.centers, net.widths), weights=self.weights,
            w_dot=self._w_dot, x=self._x, h=self._h, record=self.record, **slots)
        if law is not None:
            law.state[5][0] = int(self._have_w_dot)
        return law

    def torque(self, t_s: float, measurement) -> np.ndarray:
        """Drive torques (3,), N m: tau_0 + tau_f + tau_d (recorded if ``record``).

        Parameters
        ----------
        t_s : float
            Time of the sample (s).
        measurement : Measurement
            The tracking error (and the encoders' angles and rates).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> asmnn = ASMNN(reference, nominal)
        >>> bool(np.allclose(asmnn.torque(0.0, on_track), asmnn.tau0(0.0)))   # on track, untrained: tau_0
        True
        """
        tau = super().torque(t_s, measurement)
        if self.record:
            self.log.append({
                "t_s": float(t_s), "x": self._x.copy(), "tau_Nm": tau.copy(),
                "theta1_rad": np.array(measurement.theta1_rad, dtype=float),
                "theta1_dot_rad_s": np.array(measurement.theta1_dot_rad_s, dtype=float),
            })
        return tau


def pretraining_samples(log, model):
    """Training data for the network from a recorded closed-loop run.

    The target of drive i is the torque that the nominal model fails to explain,
    d_hat = tau - tau_model(theta, theta_dot, theta_ddot) over each hold interval (the torque is held over
    it): theta_ddot is the difference of the encoder rates across the interval divided by its length, and
    theta, theta_dot are the means of the interval's end values (second order in the period). At e = 0
    the ideal network output is exactly this mismatch (docs/control.md).

    Parameters
    ----------
    log : list of dict
        :attr:`ASMNN.log` of a run with ``record=True``.
    model : NominalModel
        The nominal model.

    Returns
    -------
    x : ndarray (N, 3, 5)
        Network inputs.
    targets_Nm : ndarray (N, 3)
        d_hat per drive.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> nominal = RigidModel(default_config())
    >>> from flexrobot.sensors import Measurement
    >>> def simulate(controller):   # a stand-in for a closed loop: 5 control periods on track
    ...     for k in range(5):
    ...         t = 1e-3 * k
    ...         theta, theta_dot, _ = controller.reference.joint(t)
    ...         zero = np.zeros(3)
    ...         controller.torque(t, Measurement(t, theta, theta_dot, error_rad=zero, error_dot_rad_s=zero))
    >>> recorder = ASMNN(reference, nominal, record=True)
    >>> simulate(recorder)
    >>> x, targets = pretraining_samples(recorder.log, nominal)
    >>> x.shape, targets.shape   # one sample per hold interval
    ((4, 3, 5), (4, 3))
    """
    if len(log) < 3:
        raise FlexrobotError("pretraining: the recorded run has fewer than 3 samples")
    t = np.array([r["t_s"] for r in log])
    theta = np.array([r["theta1_rad"] for r in log])
    theta_dot = np.array([r["theta1_dot_rad_s"] for r in log])
    tau = np.array([r["tau_Nm"] for r in log])
    x = np.array([r["x"] for r in log])
    theta_ddot = np.diff(theta_dot, axis=0) / np.diff(t)[:, None]
    theta_mid = 0.5 * (theta[1:] + theta[:-1])
    theta_dot_mid = 0.5 * (theta_dot[1:] + theta_dot[:-1])
    batch = getattr(model, "torques_batch", None)  # the project's RigidModel: all samples at once
    if batch is not None:
        targets = tau[:-1] - batch(theta_mid, theta_dot_mid, theta_ddot)
    else:
        targets = np.array([tau[k] - model.torques(theta_mid[k], theta_dot_mid[k], theta_ddot[k])
                            for k in range(len(t) - 1)])
    return x[:-1], targets


@dataclass
class PretrainResult:
    """Outcome of :func:`fit_network` / :func:`pretrain`.

    Attributes
    ----------
    weights : ndarray (n_hidden, 3)
        Pretrained weights (pass as ``weights=`` to :class:`ASMNN`).
    training : list of TrainingResult
        One per drive (error index per step, steps to target).
    samples : int
        Training samples used (NS).

    Examples
    --------
    >>> PretrainResult(np.zeros((5, 3))).samples
    0
    """

    weights: np.ndarray
    training: list = field(default_factory=list)
    samples: int = 0


def fit_network(network: RBFNetwork, x, targets, n_samples: int = DEFAULT_TRAINING_SAMPLES, seed: int = 0,
                **train_kwargs) -> PretrainResult:
    """Offline training of the three drives' weights by gradient descent with momentum (Eqs. 24-25).

    Parameters
    ----------
    network : RBFNetwork
        Gives the units (centres, widths); its weights are not changed.
    x : array (N, 3, 5)
        Inputs per sample and drive.
    targets : array (N, 3)
        Targets per sample and drive (N m).
    n_samples : int
        NS: at most this many samples, drawn without replacement with ``seed`` if there are more.
    seed : int
        Seed of the sample draw and of the training.
    **train_kwargs
        Passed to :func:`~flexrobot.control.rbf.train_momentum` (eta, alpha, max_steps, target_error, ...).

    Returns
    -------
    PretrainResult

    Examples
    --------
    >>> network = RBFNetwork(N_INPUTS, 3, centers=asmnn_centers(3))
    >>> result = fit_network(network, np.zeros((10, 3, 5)), np.ones((10, 3)), max_steps=200)
    >>> result.weights.round(3)   # each drive's three weights, trained on 10 samples of f = 1 N m
    array([[0.383, 0.383, 0.383],
           [0.341, 0.341, 0.341],
           [0.347, 0.347, 0.347]])
    """
    x = np.asarray(x, dtype=float)
    targets = np.asarray(targets, dtype=float)
    rng = np.random.default_rng(seed)
    idx = np.arange(len(x)) if len(x) <= n_samples else np.sort(rng.choice(len(x), n_samples, replace=False))
    train_kwargs.setdefault("initial_weights", np.zeros(network.n_hidden))
    results = [train_momentum(network.hidden(x[idx, i, :]), targets[idx, i], seed=seed, **train_kwargs) for i in range(3)]
    return PretrainResult(np.column_stack([r.weights for r in results]), results, len(idx))


def record_pretraining(simulate, reference, model, **asmnn_kwargs):
    """Record a run of the untrained ASMNN on a training trajectory: the samples of the offline training.

    Parameters
    ----------
    simulate : callable
        ``simulate(controller)`` runs the closed loop on ``controller.reference.trajectory`` (its return value
        is ignored).
    reference : Reference
        The training trajectory's reference (use one that is not the test trajectory).
    model : NominalModel
        The nominal model.
    **asmnn_kwargs
        Parameters of the :class:`ASMNN` that records the run (n_hidden, gains, measurement, ...).

    Returns
    -------
    x : ndarray (N, 3, 5)
        Network inputs per sample and drive.
    targets : ndarray (N, 3)
        The torque the nominal model misses (N m), per sample and drive.
    t_s : ndarray (N,)
        Times of the samples (s).

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> nominal = RigidModel(default_config())
    >>> from flexrobot.sensors import Measurement
    >>> def simulate(controller):   # a stand-in for a closed loop: 5 control periods on track
    ...     for k in range(5):
    ...         t = 1e-3 * k
    ...         theta, theta_dot, _ = controller.reference.joint(t)
    ...         zero = np.zeros(3)
    ...         controller.torque(t, Measurement(t, theta, theta_dot, error_rad=zero, error_dot_rad_s=zero))
    >>> x, targets, t_s = record_pretraining(simulate, reference, nominal)
    >>> x.shape, t_s
    ((4, 3, 5), array([0.   , 0.001, 0.002, 0.003]))
    """
    asmnn_kwargs.pop("weights", None)
    controller = ASMNN(reference, model, record=True, **asmnn_kwargs)
    controller.name = "asmnn-recording"
    simulate(controller)
    x, targets = pretraining_samples(controller.log, model)
    return x, targets, np.array([r["t_s"] for r in controller.log[:-1]])


def pretrain(simulate, reference, model, n_samples: int = DEFAULT_TRAINING_SAMPLES, seed: int = 0, train=None,
             **asmnn_kwargs) -> PretrainResult:
    """Pretrain the network on a recorded run of the untrained ASMNN on a training trajectory
    (:func:`record_pretraining`, then :func:`fit_network`).

    Parameters
    ----------
    simulate, reference, model, **asmnn_kwargs
        As in :func:`record_pretraining`.
    n_samples, seed
        As in :func:`fit_network`.
    train : dict, optional
        Keyword arguments of :func:`~flexrobot.control.rbf.train_momentum`.

    Returns
    -------
    PretrainResult

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> nominal = RigidModel(default_config())
    >>> from flexrobot.sensors import Measurement
    >>> def simulate(controller):   # a stand-in for a closed loop: 5 control periods on track
    ...     for k in range(5):
    ...         t = 1e-3 * k
    ...         theta, theta_dot, _ = controller.reference.joint(t)
    ...         zero = np.zeros(3)
    ...         controller.torque(t, Measurement(t, theta, theta_dot, error_rad=zero, error_dot_rad_s=zero))
    >>> result = pretrain(simulate, reference, nominal, train={"max_steps": 10})
    >>> result.weights.shape, result.samples
    ((5, 3), 4)
    """
    x, targets, _ = record_pretraining(simulate, reference, model, **asmnn_kwargs)
    network = RBFNetwork(N_INPUTS, asmnn_kwargs.get("n_hidden", DEFAULT_HIDDEN_UNITS),
                         asmnn_kwargs.get("width", PAPER_WIDTH),
                         asmnn_centers(asmnn_kwargs.get("n_hidden", DEFAULT_HIDDEN_UNITS)))
    return fit_network(network, x, targets, n_samples, seed, **(train or {}))
