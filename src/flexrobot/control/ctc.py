"""Computed torque (inverse-dynamics) control with the nominal model.

tau = M0(theta)(theta_d_ddot - K_d e_dot - K_p e) + h0(theta, theta_dot),

evaluated as one call of the nominal inverse dynamics, ``model.torques(theta, theta_dot, a)`` with the
commanded acceleration a. On the nominal model the error obeys e_ddot + K_d e_dot + K_p e = 0 per drive,
so K_p (1/s^2) and K_d (1/s) are accelerations per unit error: K_p = omega^2, K_d = 2 zeta omega.
The configuration (theta, theta_dot) always comes from the encoders; the error may come from the platform.
"""

from __future__ import annotations

import numpy as np

from ..errors import FlexrobotError
from .base import Controller, gain_vector, require_model

#: Default gains of the computed torque controller (1/s^2, 1/s), tuned (docs/control.md): K_d = 185 1/s
#: gives the same collocated damping M0 K_d ~ 130 N m s/rad as the sliding mode controllers (a third of the
#: discrete-time limit), K_p selected on the tuning circle.
DEFAULT_CTC_KP_1_S2 = 15000.0
DEFAULT_CTC_KD_1_S = 185.0


class ComputedTorqueController(Controller):
    """Computed torque control (nominal feedback linearisation plus PD on the error).

    Parameters
    ----------
    reference : Reference
        The desired motion.
    model : NominalModel
        The nominal model.
    kp_1_s2, kd_1_s : float or array (3,), optional
        Error gains (1/s^2, 1/s), > 0. Default :data:`DEFAULT_CTC_KP_1_S2`, :data:`DEFAULT_CTC_KD_1_S`.
    measurement : {"encoders", "platform", "fused"}
        Source of the error.
    control_rate_hz : float
        Calls per second.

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
    >>> ComputedTorqueController(reference, nominal).kp   # 1/s^2
    array([15000., 15000., 15000.])
    """

    name = "ctc"

    def __init__(self, reference, model, kp_1_s2=None, kd_1_s=None, measurement="encoders",
                 control_rate_hz=1000.0):
        super().__init__(reference, control_rate_hz, measurement)
        self.model = require_model(model, self.name)
        self.kp = gain_vector("kp_1_s2", DEFAULT_CTC_KP_1_S2 if kp_1_s2 is None else kp_1_s2)
        self.kd = gain_vector("kd_1_s", DEFAULT_CTC_KD_1_S if kd_1_s is None else kd_1_s)
        if not np.all(self.kp > 0.0) or not np.all(self.kd > 0.0):
            raise FlexrobotError("computed torque: kp_1_s2 and kd_1_s must be > 0 (the error dynamics need both)")

    def reset(self) -> None:
        """Forget the previous run: the nominal model's forward kinematics starts from its start point again (its
        ``restart``, if it has one), so that a run does not depend on where the last one ended.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> ComputedTorqueController(Reference(Kinematics(default_config()), paper_circle()),
        ...                          RigidModel(default_config())).reset()
        """
        super().reset()
        restart = getattr(self.model, "restart", None)
        if restart is not None:
            restart()

    def torque(self, t_s: float, measurement) -> np.ndarray:
        """Drive torques (3,), N m: the nominal inverse dynamics at the commanded acceleration.

        Parameters
        ----------
        t_s : float
            Time of the sample (s).
        measurement : Measurement
            The tracking error (and the encoders' configuration).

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
        >>> tau = ComputedTorqueController(reference, nominal).torque(0.0, on_track)
        >>> bool(np.allclose(tau, nominal.torques(*reference.joint(0.0))))   # on track: the nominal tau_0
        True
        """
        self._elapsed_s(t_s)
        e, e_dot = self.tracking_error(measurement)
        theta_ddot_d = self.reference.joint(t_s)[2]
        a = theta_ddot_d - self.kd * e_dot - self.kp * e
        theta = measurement.theta1_rad
        theta_dot = measurement.theta1_dot_rad_s
        return np.asarray(self.model.torques(theta, theta_dot, a), dtype=float)

    def compiled(self, times_s):
        """The compiled law (:mod:`flexrobot.control.compiled`): the nominal model's kernel (its forward
        kinematics warm-started from the model's last platform centre, as :meth:`torque` does) and
        theta_d_ddot at each control instant ``times_s`` (s); None if the nominal model has no compiled form
        (a user's own) or a subclass has another :meth:`torque`.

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
        >>> law = ComputedTorqueController(reference, RigidModel(default_config())).compiled(np.array([0.0]))
        >>> law.params[0][:2, 0]   # K_p (1/s^2), K_d (1/s)
        array([15000.,   185.])
        """
        from .compiled import LAW_CTC, compiled_law, own_law

        nominal = getattr(self.model, "compiled", None)
        if (nominal is None or not all(hasattr(self.model, m) for m in ("refuse", "forget"))
                or not own_law(self, ComputedTorqueController, ("torque",))):
            return None
        times = np.asarray(times_s, dtype=float)
        acc = self._table(times)[2]

        def finish(calls, times_run):
            self._finish_compiled(calls, times_run)
            self.model.forget()

        return compiled_law(LAW_CTC, len(times), finish, acc=acc, gains=(self.kp, self.kd), nominal=nominal(),
                            refuse=self.model.refuse)
