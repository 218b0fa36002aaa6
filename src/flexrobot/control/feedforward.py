"""Feedforward compensation tau_0 (paper Eq. 12): nominal inverse dynamics along the desired trajectory.

tau_0(t) = M0(theta_d) theta_d_ddot + h0(theta_d, theta_d_dot), evaluated on a time grid t_k = k dt and
linearly interpolated between the grid points. It depends only on the reference and the nominal model,
so it is computed in advance (:meth:`Tau0Table.precompute`) or, equivalently, once per grid point on
first use.

Two nominal models give tau_0 (``RunSpec.feedforward``):

* "rigid": the rigid nominal model's inverse dynamics (M0, C0, G0; no K0), evaluated here;
* "flexible": the paper's rigid-flexible coupled nominal model (M0, C0, K0, G0): the drive torques of a
  prescribed-drive run of the nominal *flexible* robot along theta_d(t) (its multipliers,
  :func:`flexrobot.runs.flexible_tau0_samples`), handed to :meth:`Tau0Table.from_samples`.
"""

from __future__ import annotations

import numpy as np

from ..errors import FlexrobotError
from .base import Controller, require_model


class Tau0Table:
    """tau_0 on a uniform time grid, interpolated linearly (paper Eq. 12).

    Parameters
    ----------
    reference : Reference
        The desired motion (drive angles from the inverse kinematics).
    model : NominalModel
        The nominal model; its ``torques`` is the inverse dynamics.
    dt_s : float
        Grid step (s); 1 ms matches the default control rate, so no interpolation error at the calls.

    Notes
    -----
    Before t = 0 the value at t = 0 is used. Grid values are computed once and kept.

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
    >>> table = Tau0Table(reference, nominal)
    >>> table(0.0).round(2)   # N m: the nominal torques at the circle's start
    array([-13.6 , -11.57, -11.57])
    >>> bool(np.allclose(table(0.0005), 0.5 * (table(0.0) + table(0.001))))   # linear between the nodes
    True
    """

    #: "rigid" (tau_0 from ``model.torques``) or "flexible" (given samples, :meth:`from_samples`).
    source = "rigid"

    def __init__(self, reference, model, dt_s: float = 1e-3):
        if not (np.isfinite(dt_s) and dt_s > 0.0):
            raise FlexrobotError(f"feedforward grid step {dt_s!r} s: must be > 0")
        self.reference = reference
        self.model = model
        self.dt_s = float(dt_s)
        self._values = {}
        self._inertia = {}
        self._last = None  # index of the last given sample (from_samples), None: computed from the model

    @classmethod
    def from_samples(cls, reference, model, dt_s: float, tau0_Nm, source: str = "flexible") -> "Tau0Table":
        """A table of given tau_0 samples, e.g. the drive torques of the nominal flexible robot (Eq. 12 with
        K0); after the last sample its value is held. The inertia M0(theta_d) (:meth:`inertia`) is still the
        rigid ``model``'s.

        Parameters
        ----------
        reference : Reference
            The desired motion.
        model : NominalModel
            The rigid nominal model (for M0).
        dt_s : float
            Grid step t_k = k dt_s of the samples (s).
        tau0_Nm : array_like (K, 3)
            The samples (N m).
        source : str
            Where they come from (``"flexible"``: the nominal flexible robot).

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
        >>> given = Tau0Table.from_samples(reference, nominal, 1e-3, [[1.0, 2.0, 3.0], [2.0, 3.0, 4.0]])
        >>> given(0.0005), given(1.0), given.source   # interpolated; held after the last sample
        (array([1.5, 2.5, 3.5]), array([2., 3., 4.]), 'flexible')
        """
        tau = np.asarray(tau0_Nm, dtype=float)
        if tau.ndim != 2 or tau.shape[1] != 3 or not len(tau) or not np.all(np.isfinite(tau)):
            raise FlexrobotError(f"feedforward samples: expected finite (K, 3) torques, got shape {tau.shape}")
        table = cls(reference, model, dt_s)
        table._values = {k: tau[k] for k in range(len(tau))}
        table._last = len(tau) - 1
        table.source = source
        return table

    def _node(self, k: int) -> np.ndarray:
        if self._last is not None:
            k = min(k, self._last)
            if k not in self._inertia:
                self._inertia[k] = np.asarray(self.model.mass_matrix(self.reference.joint(k * self.dt_s)[0]),
                                              dtype=float)
            return self._values[k]
        if k not in self._values:
            theta, theta_dot, theta_ddot = self.reference.joint(k * self.dt_s)
            self._values[k] = np.asarray(self.model.torques(theta, theta_dot, theta_ddot), dtype=float)
            # right after torques() at the same angles: the model's state cache makes this free
            self._inertia[k] = np.asarray(self.model.mass_matrix(theta), dtype=float)
        return self._values[k]

    def inertia(self, t_s: float) -> np.ndarray:
        """M0(theta_d(t)) (3, 3), kg m^2: the nominal inertia at the desired configuration, at the grid point
        nearest to ``t_s`` (computed with tau_0, so it costs nothing extra).

        Parameters
        ----------
        t_s : float
            Time (s).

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
        >>> table = Tau0Table(reference, nominal)
        >>> bool(np.allclose(table.inertia(0.0), nominal.mass_matrix(reference.joint(0.0)[0])))
        True
        """
        k = int(round(max(float(t_s), 0.0) / self.dt_s))
        if self._last is not None:
            k = min(k, self._last)
        self._node(k)
        return self._inertia[k]

    def state(self) -> dict:
        """The grid values computed so far (to hand a table to another process, :meth:`load`).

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
        >>> table = Tau0Table(reference, nominal)
        >>> table.precompute(0.002)
        >>> sorted(table.state()["tau0"])   # grid indices k of t_k = k dt_s
        [0, 1, 2]
        """
        return {"dt_s": self.dt_s, "tau0": dict(self._values), "inertia": dict(self._inertia), "last": self._last,
                "source": self.source}

    def load(self, state: dict) -> "Tau0Table":
        """Adopt grid values from :meth:`state` of a table on the same reference and model.

        Parameters
        ----------
        state : dict
            A :meth:`state`.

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
        >>> table = Tau0Table(reference, nominal)
        >>> table.precompute(0.002)
        >>> copy = Tau0Table(reference, nominal).load(table.state())
        >>> bool(np.array_equal(copy(0.001), table(0.001)))
        True
        """
        if abs(state["dt_s"] - self.dt_s) > 1e-15:
            raise FlexrobotError(f"feedforward table: grid step {state['dt_s']} s, expected {self.dt_s} s")
        self._values.update(state["tau0"])
        self._inertia.update(state["inertia"])
        self._last, self.source = state.get("last"), state.get("source", "rigid")
        return self

    def precompute(self, t_end_s: float) -> None:
        """Evaluate the grid from 0 to ``t_end_s`` (inclusive) now: in one batch (the reference's
        ``tabulate``, the model's ``drive_dynamics_batch``) if the model offers it, else node by node; of given
        samples (:meth:`from_samples`) only their inertias.

        Parameters
        ----------
        t_end_s : float
            Last time of the grid (s).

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
        >>> table = Tau0Table(reference, nominal)
        >>> table.precompute(0.01)
        >>> len(table.state()["tau0"])   # t_k = 0, 1, ..., 10 ms
        11
        """
        last = int(np.ceil(t_end_s / self.dt_s))
        if self._last is None:
            ks = [k for k in range(last + 1) if k not in self._values]
        else:
            ks = [k for k in range(min(last, self._last) + 1) if k not in self._inertia]
        batch = getattr(self.model, "drive_dynamics_batch", None)
        if batch is None or not ks:
            for k in ks:
                self._node(k)
            return
        times = self.dt_s * np.array(ks)
        self.reference.tabulate(times)
        joint = [self.reference.joint(t) for t in times]
        theta, theta_dot, theta_ddot = (np.array([j[i] for j in joint]) for i in range(3))
        inertia, h = batch(theta, theta_dot)
        if self._last is None:
            tau = (inertia @ theta_ddot[..., None])[..., 0] + h
            for i, k in enumerate(ks):
                self._values[k] = tau[i]
        for i, k in enumerate(ks):
            self._inertia[k] = inertia[i]

    def at(self, times_s):
        """tau_0 (n, 3), N m, and M0(theta_d) (n, 3, 3), kg m^2, at each of ``times_s`` (s): the values of
        :meth:`__call__` and :meth:`inertia` (for the compiled closed loop's tables).

        Parameters
        ----------
        times_s : array_like (n,)
            Times (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> table = Tau0Table(Reference(Kinematics(default_config()), paper_circle()), RigidModel(default_config()))
        >>> tau, inertia = table.at([0.0, 0.0015])
        >>> bool(np.array_equal(tau[1], table(0.0015))), inertia.shape
        (True, (2, 3, 3))
        """
        times = np.asarray(times_s, dtype=float).ravel()
        if not len(times):
            return np.zeros((0, 3)), np.zeros((0, 3, 3))
        self.precompute(float(times.max()) + self.dt_s)  # the interpolation's right node too
        x = np.maximum(times, 0.0) / self.dt_s
        k = np.floor(x).astype(np.int64)
        frac = (x - k)[:, None]
        nearest = np.rint(x).astype(np.int64)  # round() of inertia(): half to even
        nodes = range(max(int(k.max()) + 1, int(nearest.max())) + 1)
        values = np.array([self._node(j) for j in nodes])  # (held after the last given sample)
        inertias = np.array([self._inertia[j if self._last is None else min(j, self._last)] for j in nodes])
        lo, hi = values[k], values[k + 1]
        # __call__'s three cases: on a node, on the next one, between them (the same arithmetic)
        tau = np.where(frac < 1e-9, lo, np.where(frac > 1.0 - 1e-9, hi, (1.0 - frac) * lo + frac * hi))
        return tau, inertias[nearest]

    def __call__(self, t_s: float) -> np.ndarray:
        """tau_0 (3,), N m, at ``t_s`` (linear interpolation on the grid)."""
        x = max(float(t_s), 0.0) / self.dt_s
        k = int(np.floor(x))
        frac = x - k
        if frac < 1e-9:
            return self._node(k).copy()
        if frac > 1.0 - 1e-9:
            return self._node(k + 1).copy()
        return (1.0 - frac) * self._node(k) + frac * self._node(k + 1)


class FeedforwardController(Controller):
    """Open loop: tau = tau_0(t) (paper Eq. 12), no feedback.

    Parameters
    ----------
    reference : Reference
        The desired motion.
    model : NominalModel
        The nominal model.
    tau0 : Tau0Table, optional
        A shared table (built from ``reference`` and ``model`` if not given).
    tau0_dt_s : float
        Grid step of the table built here (s).
    control_rate_hz : float
        Calls per second.
    measurement : {"encoders", "platform", "fused"}
        Declared for the sensors; not used.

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
    >>> FeedforwardController(reference, nominal).torque(0.0, None).round(2)   # N m
    array([-13.6 , -11.57, -11.57])
    """

    name = "feedforward"

    def __init__(self, reference, model, tau0=None, tau0_dt_s: float = 1e-3, control_rate_hz: float = 1000.0,
                 measurement: str = "encoders"):
        super().__init__(reference, control_rate_hz, measurement)
        self.tau0 = make_tau0(reference, model, tau0, tau0_dt_s, self.name)

    def torque(self, t_s: float, measurement) -> np.ndarray:
        """tau_0(t_s) (3,), N m; the measurement is not used.

        Parameters
        ----------
        t_s : float
            Time (s).
        measurement : Measurement or None
            Ignored (open loop).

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
        >>> controller = FeedforwardController(reference, nominal)
        >>> bool(np.array_equal(controller.torque(0.001, None), controller.tau0(0.001)))
        True
        """
        return self.tau0(t_s)


    def compiled(self, times_s):
        """The compiled law (:mod:`flexrobot.control.compiled`): the PID law with zero gains on the tau_0 table
        (-0 e + tau_0 = tau_0 exactly); None for a subclass with another :meth:`torque`.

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
        >>> law = FeedforwardController(reference, RigidModel(default_config())).compiled(np.array([0.0]))
        >>> law.tables[0].round(2)   # N m
        array([[-13.6 , -11.57, -11.57]])
        """
        from .compiled import F_FEEDFORWARD, LAW_PID, compiled_law, own_law

        if not own_law(self, FeedforwardController, ("torque",)):
            return None
        times = np.asarray(times_s, dtype=float)
        return compiled_law(LAW_PID, len(times), lambda calls, times_run: None, tau0=self.tau0.at(times)[0],
                            gains=np.zeros((3, 3)), flags=[F_FEEDFORWARD])


def make_tau0(reference, model, tau0, tau0_dt_s: float, who: str):
    """The given table, or a new one from ``reference`` and ``model`` (which is then required).

    Parameters
    ----------
    reference : Reference
        The desired motion.
    model : NominalModel or None
        The nominal model.
    tau0 : Tau0Table or None
        A shared table, returned as it is if given.
    tau0_dt_s : float
        Grid step of a new table (s).
    who : str
        The controller's name (for the error message).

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
    >>> make_tau0(reference, nominal, None, 1e-3, "feedforward").dt_s
    0.001
    >>> make_tau0(reference, None, None, 1e-3, "feedforward")
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: controller 'feedforward' needs model= (the nominal model, e.g. inverse_dynamics.RigidModel)
    """
    if tau0 is not None:
        return tau0
    return Tau0Table(reference, require_model(model, who), tau0_dt_s)
