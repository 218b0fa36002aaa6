"""Sliding mode control on top of the feedforward (paper Eqs. 12, 16, 17), through the nominal inertia.

    s     = e_dot + c e                                          (Eq. 16, c > 0)
    tau   = tau_0(t) + tau_f                                     (Eq. 12 + sliding term)
    tau_f = -M0(theta) [ c e_dot + k1 sig(s) + k2 s ]

On the nominal model, and while theta is near theta_d, this gives the paper's reaching law
s_dot = -k1 s/||s|| - k2 s (Eq. 17): the first term is the equivalent control (it cancels c e_dot in
s_dot = e_ddot + c e_dot), the others are the reaching law mapped to torque by M0. The paper's Eq. 26
writes tau_f = +M_Delta (k1 s/||s|| + k2 s): M_Delta = M - M0 is unknown, and the + sign drives s away
from zero with e = theta - theta_d; docs/control.md has the corrected argument.

sig(s) is the vector unit direction s/||s|| (Eq. 17 as printed, not a per-axis sign): with the full,
coupled M0 it keeps s^T M0 sig(s) = s^T M0 s/||s|| > 0, which the Lyapunov argument needs. The gains
k1 (rad/s^2) and k2 (1/s) are therefore isotropic scalars. The boundary-layer variant replaces
s/||s|| by s/max(||s||, phi) (continuous; linear inside the ball ||s|| < phi).
On the nominal model the linear part has the closed-loop poles -c and -k2.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import FlexrobotError
from .base import Controller, gain_scalar, gain_vector, require_model
from .feedforward import make_tau0

#: the methods whose law the compiled sliding law reproduces
_SLIDING_METHODS = ("torque", "sliding_torque", "nominal_inertia", "compensation")

#: Default sliding-surface slope c (1/s) and reaching gains k1 (rad/s^2), k2 (1/s), tuned for the paper
#: robot (docs/control.md, "Tuning"): the collocated damping M0 (c + k2) ~ 0.7 x 185 = 130 N m s/rad is a
#: third of the measured discrete-time limit (about 400 N m s/rad: 1 kHz, 200 Hz rate filter, the drive's
#: local inertia); c = 90 and k2 = 95 maximise the stiffness M0 c k2 ~ 6000 N m/rad under that budget
#: and were selected on the tuning circle; k1 M0 ~ 2 N m (friction level) is the switching amplitude.
DEFAULT_C_1_S = 90.0
DEFAULT_K1_RAD_S2 = 3.0
DEFAULT_K2_1_S = 95.0
#: Default boundary-layer width phi of ``smc-bl`` and ``asmnn`` (rad/s of s): inside the layer the switching
#: adds the linear gain k1/phi = 60 1/s to k2 (still within the damping budget).
DEFAULT_BOUNDARY_LAYER_RAD_S = 0.05


def reaching_direction(s: np.ndarray, boundary_layer_rad_s=None) -> np.ndarray:
    """The switching direction of the reaching law (Eq. 17).

    Parameters
    ----------
    s : array (3,)
        Sliding variable (rad/s).
    boundary_layer_rad_s : float or None
        None: s/||s|| (0 at s = 0). phi > 0: s/max(||s||, phi).

    Returns
    -------
    ndarray (3,)
        A vector of norm <= 1 parallel to s.

    Examples
    --------
    >>> reaching_direction(np.array([3.0, 0.0, 4.0]))   # s/||s||
    array([0.6, 0. , 0.8])
    >>> reaching_direction(np.array([0.03, 0.0, 0.04]), boundary_layer_rad_s=0.1)   # inside the layer: s/phi
    array([0.3, 0. , 0.4])
    """
    s = np.asarray(s, dtype=float)
    return s * reaching_scale(s, -1.0 if boundary_layer_rad_s is None else float(boundary_layer_rad_s))


@njit(cache=True)
def reaching_scale(s, boundary_layer) -> float:
    """sig(s) = reaching_scale(s, phi) s: 1/||s|| (0 at s = 0) if ``boundary_layer`` <= 0, else 1/max(||s||, phi)."""
    norm = np.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
    if boundary_layer > 0.0:
        return 1.0 / max(norm, boundary_layer)
    return 1.0 / norm if norm > 0.0 else 0.0


@njit(cache=True)
def sliding_torque_kernel(m0, c, k1, k2, boundary_layer, e_dot, s, out):
    """tau_f = -M0 [c e_dot + k1 sig(s) + k2 s] (3,), N m, into ``out`` (Eqs. 16-17): the compiled law of
    :meth:`SlidingModeController.sliding_torque`. ``boundary_layer`` <= 0: sig(s) = s/||s|| (0 at s = 0), else
    s/max(||s||, boundary_layer) (:func:`reaching_direction`)."""
    scale = reaching_scale(s, boundary_layer)
    v0 = c[0] * e_dot[0] + k1 * (s[0] * scale) + k2 * s[0]
    v1 = c[1] * e_dot[1] + k1 * (s[1] * scale) + k2 * s[1]
    v2 = c[2] * e_dot[2] + k1 * (s[2] * scale) + k2 * s[2]
    for r in range(3):
        out[r] = -(m0[r, 0] * v0 + m0[r, 1] * v1 + m0[r, 2] * v2)


class SlidingModeController(Controller):
    """tau_0 plus sliding mode through the nominal inertia (Eqs. 12, 16, 17).

    Parameters
    ----------
    reference : Reference
        The desired motion.
    model : NominalModel
        The nominal model (tau_0 and M0).
    c_1_s : float or array (3,)
        Sliding surface slope c (1/s), > 0.
    k1_rad_s2 : float
        Switching gain k1 (rad/s^2), >= 0.
    k2_1_s : float
        Linear reaching gain k2 (1/s), >= 0.
    boundary_layer_rad_s : float or None
        None: pure s/||s|| switching; phi > 0: boundary layer of width phi.
    tau0 : Tau0Table, optional
        A shared feedforward table.
    tau0_dt_s : float
        Grid step of a feedforward table built here (s).
    inertia : {"desired", "measured"}
        Where M0 is evaluated: at the desired configuration theta_d(t) (default; computed with tau_0, in
        advance) or at the measured theta (one forward kinematics per call). Any symmetric positive
        definite M0 keeps the Lyapunov argument (docs/control.md); near the trajectory both are equal to
        first order.
    measurement : {"encoders", "platform", "fused"}
        Source of the error in s.
    control_rate_hz : float
        Calls per second.

    Attributes
    ----------
    last_s : ndarray (3,)
        The sliding variable at the last call (rad/s).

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
    >>> smc = SlidingModeController(reference, nominal)
    >>> smc.c, smc.k1, smc.k2   # 1/s, rad/s^2, 1/s
    (array([90., 90., 90.]), 3.0, 95.0)
    """

    name = "smc"

    def __init__(
        self,
        reference,
        model,
        c_1_s=DEFAULT_C_1_S,
        k1_rad_s2: float = DEFAULT_K1_RAD_S2,
        k2_1_s: float = DEFAULT_K2_1_S,
        boundary_layer_rad_s=None,
        tau0=None,
        tau0_dt_s: float = 1e-3,
        inertia: str = "desired",
        measurement: str = "encoders",
        control_rate_hz: float = 1000.0,
    ):
        super().__init__(reference, control_rate_hz, measurement)
        self.model = require_model(model, self.name)
        if inertia not in ("desired", "measured"):
            raise FlexrobotError(f"inertia '{inertia}': expected 'desired' or 'measured'")
        self.inertia = inertia
        self.c = gain_vector("c_1_s", c_1_s, positive=True)
        self.k1 = gain_scalar("k1_rad_s2", k1_rad_s2)
        self.k2 = gain_scalar("k2_1_s", k2_1_s)
        if boundary_layer_rad_s is not None and not (np.isfinite(boundary_layer_rad_s) and boundary_layer_rad_s > 0):
            raise FlexrobotError(f"boundary layer width {boundary_layer_rad_s!r} rad/s: must be > 0 (or None)")
        self.boundary_layer_rad_s = None if boundary_layer_rad_s is None else float(boundary_layer_rad_s)
        self._boundary_layer = -1.0 if boundary_layer_rad_s is None else self.boundary_layer_rad_s
        self.tau0 = make_tau0(reference, model, tau0, tau0_dt_s, self.name)
        self.reset()

    def reset(self) -> None:
        """Forget the last sliding variable.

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
        >>> smc = SlidingModeController(reference, nominal)
        >>> smc.reset()
        >>> smc.last_s
        array([0., 0., 0.])
        """
        super().reset()
        self.last_s = np.zeros(3)

    def nominal_inertia(self, t_s: float, theta: np.ndarray) -> np.ndarray:
        """M0 (3, 3), kg m^2, at theta_d(t_s) or at the measured ``theta`` (see ``inertia``).

        Parameters
        ----------
        t_s : float
            Time (s).
        theta : ndarray (3,)
            Measured drive angles (rad).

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
        >>> smc = SlidingModeController(reference, nominal)
        >>> bool(np.allclose(smc.nominal_inertia(0.0, theta), nominal.mass_matrix(theta)))   # on track
        True
        """
        if self.inertia == "desired":
            return self.tau0.inertia(t_s)
        return self.model.mass_matrix(theta)

    def sliding_torque(self, theta: np.ndarray, e_dot: np.ndarray, s: np.ndarray, t_s: float = 0.0) -> np.ndarray:
        """tau_f = -M0 [c e_dot + k1 sig(s) + k2 s] (3,), N m.

        Parameters
        ----------
        theta : ndarray (3,)
            Measured drive angles (rad).
        e_dot : ndarray (3,)
            Error rate (rad/s).
        s : ndarray (3,)
            Sliding variable (rad/s).
        t_s : float
            Time (s), for M0 at theta_d(t).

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
        >>> smc = SlidingModeController(reference, nominal)
        >>> smc.sliding_torque(theta, np.zeros(3), np.zeros(3)) + 0.0   # on the surface at rest: nothing (N m)
        array([0., 0., 0.])
        """
        out = np.empty(3)
        sliding_torque_kernel(np.asarray(self.nominal_inertia(t_s, theta), dtype=float), self.c, self.k1, self.k2,
                              self._boundary_layer, e_dot, s, out)
        return out

    def compensation(self, t_s: float, dt_s: float, e: np.ndarray, e_dot: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Extra torque tau_d added to tau_0 + tau_f (none here; the network in ASMNN).

        Parameters
        ----------
        t_s : float
            Time (s).
        dt_s : float
            Time since the previous call (s).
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
        >>> smc = SlidingModeController(reference, nominal)
        >>> smc.compensation(0.0, 0.001, np.zeros(3), np.zeros(3), np.zeros(3))
        array([0., 0., 0.])
        """
        return np.zeros(3)

    def torque(self, t_s: float, measurement) -> np.ndarray:
        """Drive torques (3,), N m: tau_0 + tau_f (+ tau_d).

        Parameters
        ----------
        t_s : float
            Time of the sample (s).
        measurement : Measurement
            The tracking error (and the encoders' angles).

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
        >>> smc = SlidingModeController(reference, nominal)
        >>> bool(np.allclose(smc.torque(0.0, on_track), smc.tau0(0.0)))   # on track: tau_0 alone
        True
        """
        dt = self._elapsed_s(t_s)
        e, e_dot = self.tracking_error(measurement)
        s = e_dot + self.c * e
        self.last_s = s
        theta = measurement.theta1_rad
        return self.tau0(t_s) + self.sliding_torque(theta, e_dot, s, t_s) + self.compensation(t_s, dt, e, e_dot, s)

    def compiled(self, times_s):
        """The compiled law (:mod:`flexrobot.control.compiled`) at the control instants ``times_s`` (s): the
        tau_0 and M0(theta_d) tables; None with ``inertia="measured"`` or for a subclass with another law.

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
        >>> law = SlidingModeController(reference, RigidModel(default_config())).compiled(np.array([0.0]))
        >>> law.params[1][:3]   # k1 (rad/s^2), k2 (1/s), no boundary layer
        array([ 3., 95., -1.])
        """
        from .compiled import own_law

        if not own_law(self, SlidingModeController, _SLIDING_METHODS):
            return None
        return self._compiled_sliding(np.asarray(times_s, dtype=float))

    def _compiled_sliding(self, times, extra_finish=None, **network):
        """The sliding law's :class:`~flexrobot.control.compiled.CompiledLaw` (``network``: the ASMNN's slots and
        the floats after k1, k2, phi, and a subclass's law ``code`` and slots; ``extra_finish(calls, times_s, law)``:
        its write-back), or None where it is not compiled (``inertia="measured"``)."""
        from .compiled import LAW_SLIDING, compiled_law

        if self.inertia != "desired":
            return None
        tau0, inertia = self.tau0.at(times)
        law = None

        def finish(calls, times_run):
            self._finish_compiled(calls, times_run)
            self.last_s = law.state[0].copy()
            if extra_finish is not None:
                extra_finish(calls, times_run, law)

        floats = (self.k1, self.k2, self._boundary_layer) + tuple(network.pop("floats", ()))
        law = compiled_law(network.pop("code", LAW_SLIDING), len(times), finish, tau0=tau0, inertia=inertia, gains=(self.c,),
                           floats=floats, vector=np.array(self.last_s, dtype=float), **network)
        return law
