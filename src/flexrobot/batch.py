"""Many torque-driven plants of one robot model stepped together: one compiled call for N plants (issue 8).

A :class:`PlantBatch` holds N independent plants of one :class:`~flexrobot.dynamics.RobotPlant` model. What they
share is immutable: the model's kernel data (the :class:`~flexrobot.system.RobotModel`: geometry, links, payload,
friction, damping), the generalized-alpha coefficients and Newton settings (:class:`~flexrobot.dynamics.RunOptions`)
and M's block structure. What each plant owns is preallocated once, stacked along a first axis of length N: its
state (q, q_dot, q_ddot, a, lambda, time) and its step's workspace (M, F, Phi, Phi_q, the factors, the Newton
counters), :attr:`~flexrobot.stepper.Stepper.OWN_ARGUMENTS` of the plant's stepper.

:meth:`PlantBatch.advance` runs the N plants' steps over an interval with each plant's torques held, in one numba
function: a loop over the plants calling, for each, the very step of :meth:`RobotPlant.advance
<flexrobot.dynamics.RobotPlant.advance>` (:func:`flexrobot.stepper._advance`) on its own arrays. A plant in a batch
therefore follows the same trajectory, bit for bit, as the same plant advanced alone with the same torques.
A plant whose step fails (Newton does not converge, a non-finite state, a singular matrix) stops there with
its last converged state and its message; the others go on (:attr:`PlantBatch.failed`, :meth:`PlantBatch.check`).

The loop over the plants is sequential: with ``numba.prange`` on the project's 2 shared cores the results were
the same and the throughput lower at every N (docs/performance.md, "Batched runs").
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
from numba import njit

from .dynamics import plant_measure_kernel, plant_measurement
from .errors import FlexrobotError, SimulationError
from .integrators import IntegratorState
from .stepper import _OK, Stepper, _advance, failure_message

#: Columns of :meth:`PlantBatch.measure` before the strains: drive angles (rad), drive rates (rad/s), platform
#: centre (m), its velocity (m/s); then the root strains (:func:`~flexrobot.sensors.strain_output`), if any.
MEASURE_COLUMNS = (tuple(f"theta1_{i}_rad" for i in "123") + tuple(f"theta1_dot_{i}_rad_s" for i in "123")
                   + tuple(f"p{axis}_m" for axis in "xyz") + tuple(f"p_dot{axis}_m_s" for axis in "xyz"))


#: Where ``last`` (:func:`~flexrobot.stepper._advance`'s, argument 38 of :meth:`Stepper.kernel_arguments`) is
#: among the plant's own arrays: the failed step's last corrections, for its message.
_LAST = Stepper.OWN_ARGUMENTS.index(38)


@njit(cache=True)
def _advance_batch(shared, own, tau, n_steps, active, k, status):
    """:func:`flexrobot.stepper._advance` of ``n_steps`` steps for each plant p with ``active[p]`` and
    ``status[p] == _OK``, from grid step ``k[p]`` with the torques ``tau[p]`` (1, 3) held (N m), no log. ``shared``:
    the entries of :meth:`Stepper.kernel_arguments` that are not :attr:`Stepper.OWN_ARGUMENTS`; ``own``: those,
    stacked over the plants. Updates ``k[p]`` by the steps done and ``status[p]`` by the step's status; returns
    the number of plants whose status is not _OK."""
    kd, drive, drive_index, coef, tol, max_iter, bounds, heads, ee_ptr, ee_col, log_q, log_lam, refresh_tol = shared
    (q, v, acc, a, lam, mass, force, phi, phi_q, scalars, tk, tc, hf, hw, hprev, touch, wt, sf, u_ptr, u_col, lu, piv,
     flags, q1, v1, acc1, lam1, sol, last, counters, axial, axial_now) = own
    failed = 0
    for p in range(q.shape[0]):
        if not active[p] or status[p] != _OK:
            failed += status[p] != _OK
            continue
        counters[p, 2] = 0
        status[p] = _advance(kd, drive, drive_index, k[p], tau[p], n_steps, coef, tol, max_iter, q[p], v[p], acc[p],
                             a[p], lam[p], mass[p], force[p], phi[p], phi_q[p], scalars[p], tk[p], tc[p], bounds, heads,
                             ee_ptr, ee_col, hf[p], hw[p], hprev[p], touch[p], wt[p], sf[p], u_ptr[p], u_col[p], lu[p],
                             piv[p], flags[p], q1[p], v1[p], acc1[p], lam1[p], sol[p], last[p], 0, log_q, log_lam,
                             counters[p], axial[p], axial_now[p], refresh_tol)
        k[p] += counters[p, 2]
        failed += status[p] != _OK
    return failed


@njit(cache=True)
def _measure_batch(q, v, drive_index, platform_start, strain_rows, out):
    """:func:`~flexrobot.dynamics.plant_measure_kernel` of every plant: ``out[p]`` from q[p], v[p]."""
    for p in range(q.shape[0]):
        plant_measure_kernel(q[p], v[p], drive_index, platform_start, strain_rows, out[p])


def _differences(a, b) -> list:
    """The names of the top-level fields in which two configurations differ."""
    return [f.name for f in fields(a) if getattr(a, f.name) != getattr(b, f.name)]


class PlantBatch:
    """N torque-driven plants of one robot model, advanced together in one compiled call (see the module).

    Parameters
    ----------
    plants : sequence of RobotPlant
        The plants, N >= 1; their states (and their steppers' workspaces) are copied, so each plant continues in
        the batch exactly as it would alone. They may be in different states (other start points, times) but
        must share the model: the same :class:`~flexrobot.config.RobotConfig` (geometry, links, payload, friction,
        damping, FE mesh), rigid or flexible alike, and the same numerical options (step, rho_inf, Newton
        tolerance and iterations). A mixed batch is refused (FlexrobotError naming the plant and what differs).

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.dynamics import RobotPlant
    >>> plants = [RobotPlant(default_config(), np.array([x, 0.0, -0.7])) for x in (0.0, 0.1)]
    >>> batch = PlantBatch(plants)
    >>> tau = np.array([p.holding_torques for p in plants])   # N m, holding each plant at rest
    >>> batch.advance(0.002, tau)
    >>> batch.t, batch.failed   # s
    (array([0.002, 0.002]), array([False, False]))
    >>> batch.measure()[:, 6:9].round(4) + 0.0   # the platform centres (m)
    array([[ 0. ,  0. , -0.7],
           [ 0.1,  0. , -0.7]])
    """

    def __init__(self, plants):
        plants = list(plants)
        if not plants:
            raise FlexrobotError("PlantBatch: no plants (N = 0); give at least one RobotPlant")
        first = plants[0]
        self._first = first
        self._check(0, first)
        #: The plants' shared equations (:class:`~flexrobot.system.RobotModel`).
        self.model = first.model
        #: The plants' robot (:class:`~flexrobot.config.RobotConfig`).
        self.config = first.config
        #: The integrator step h (s).
        self.step_s = first.stepper.h
        self.max_iter = first.stepper.max_iter
        args = first.stepper.kernel_arguments(first.state)
        own = set(Stepper.OWN_ARGUMENTS)
        self._shared = tuple(x for j, x in enumerate(args) if j not in own)
        n = len(plants)
        self._own = tuple(np.zeros((n,) + args[j].shape, dtype=args[j].dtype) for j in Stepper.OWN_ARGUMENTS)
        self._k = np.zeros(n, dtype=np.int64)
        self._status = np.zeros(n, dtype=np.int64)
        self._held = np.zeros((n, 1, 3))
        self._all = np.ones(n, dtype=np.bool_)
        self._errors = {}
        rows = first._strain_rows
        self._strain_rows = rows
        self._measure_args = (self.model.drive_indices.astype(np.int64), int(self.model.platform_slice.start),
                              np.ascontiguousarray(np.zeros((0, self.model.n_coordinates)) if rows is None else rows,
                                                   dtype=float))
        for i, plant in enumerate(plants):
            self.load(i, plant)

    def __len__(self) -> int:
        return len(self._k)

    def _check(self, i, plant) -> None:
        """FlexrobotError unless ``plant`` can be plant ``i`` of this batch (a RobotPlant of the same model)."""
        if getattr(getattr(plant, "stepper", None), "kernel_arguments", None) is None:
            raise FlexrobotError(f"PlantBatch: plant {i} ({type(plant).__name__}) has no compiled stepper; only "
                                 f"flexrobot.dynamics.RobotPlant plants can be batched")
        first = self._first
        what = []
        if plant.model.rigid != first.model.rigid:
            what.append("rigid" if plant.model.rigid else "flexible")
        if plant.config != first.config:
            what.append("robot (" + ", ".join(_differences(plant.config, first.config)) + ")")
        a, b = plant.stepper, first.stepper
        if (a.h, a.p.rho_inf, a.tol, a.max_iter) != (b.h, b.p.rho_inf, b.tol, b.max_iter):
            what.append("numerical options (step, rho_inf, Newton tolerance or iterations)")
        if what:
            raise FlexrobotError(f"PlantBatch: plant {i} differs from plant 0 in its {'; '.join(what)}: the plants "
                                 f"of a batch share one model (the same RobotConfig: geometry, links, payload, "
                                 f"friction, damping, mesh; rigid or not) and the same numerical options")

    def _index(self, i) -> int:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < len(self):
            raise FlexrobotError(f"PlantBatch: plant index {i!r}: expected a whole number in [0, {len(self)})")
        return int(i)

    def load(self, i: int, plant) -> None:
        """Make plant ``i`` a copy of ``plant`` (its state and its stepper's workspace), e.g. a plant just reset.

        Parameters
        ----------
        i : int
            The batch's plant, in [0, N).
        plant : RobotPlant
            Of the batch's model (else FlexrobotError).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> batch = PlantBatch([plant])
        >>> batch.advance(0.001, np.zeros((1, 3)))
        >>> batch.load(0, plant)   # back to the plant's state
        >>> batch.t
        array([0.])
        """
        i = self._index(i)
        self._check(i, plant)
        args = plant.stepper.kernel_arguments(plant.state)
        for stacked, j in zip(self._own, Stepper.OWN_ARGUMENTS):
            stacked[i] = args[j]
        self._k[i] = int(round(plant.state.t / self.step_s))
        self._status[i] = _OK
        self._errors.pop(i, None)

    def advance(self, duration_s: float, tau_Nm, active=None) -> None:
        """Advance each plant by ``duration_s`` with its drive torques held (zero-order hold), in one compiled call.

        A plant whose step fails stops at its last converged step (:attr:`failed`, :attr:`errors`); a failed
        plant is not advanced again until it is :meth:`load`-ed.

        Parameters
        ----------
        duration_s : float
            The interval (s), a whole number of steps h (e.g. a control period).
        tau_Nm : array_like (N, 3)
            Each plant's drive torques (N m).
        active : array_like of bool (N,), optional
            The plants to advance (default: all); the others keep their state and time.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> batch = PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))] * 2)
        >>> batch.advance(0.003, np.zeros((2, 3)), active=[True, False])
        >>> batch.t   # s
        array([0.003, 0.   ])
        >>> batch.advance(0.001, np.zeros(3))
        Traceback (most recent call last):
        ...
        flexrobot.errors.FlexrobotError: PlantBatch.advance: tau_Nm has shape (3,); expected (2, 3), one row of drive torques (N m) per plant
        """
        n = len(self)
        steps = int(round(float(duration_s) / self.step_s))
        if not (steps >= 0 and abs(steps * self.step_s - float(duration_s)) <= 1e-9 * max(self.step_s, abs(duration_s))):
            raise FlexrobotError(f"PlantBatch.advance: duration_s = {duration_s!r} must be >= 0 and a whole number of "
                                 f"steps of {self.step_s:g} s")
        tau = np.asarray(tau_Nm, dtype=float)
        if tau.shape != (n, 3):
            raise FlexrobotError(f"PlantBatch.advance: tau_Nm has shape {tau.shape}; expected ({n}, 3), one row of "
                                 f"drive torques (N m) per plant")
        if active is None:
            mask = self._all
        else:
            mask = np.asarray(active)
            if mask.shape != (n,) or mask.dtype != np.bool_:
                raise FlexrobotError(f"PlantBatch.advance: active must be {n} booleans, got {mask.dtype} {mask.shape}")
        self._held[:, 0, :] = tau
        failed = _advance_batch(self._shared, self._own, self._held, steps, mask, self._k, self._status)
        if failed == len(self._errors):
            return
        for i in np.flatnonzero(self._status != _OK):
            if i not in self._errors:
                last = self._own[_LAST][i]
                message = failure_message(int(self._status[i]), (self._k[i] + 1) * self.step_s, self.max_iter, last)
                self._errors[int(i)] = message

    @property
    def t(self) -> np.ndarray:
        """Each plant's time (s), (N,): its last converged step.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))]).t
        array([0.])
        """
        return self._k * self.step_s

    @property
    def failed(self) -> np.ndarray:
        """Which plants have stopped on a failed step (N,) bool.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))]).failed
        array([False])
        """
        return self._status != _OK

    @property
    def errors(self) -> dict:
        """The failed plants' messages: index -> "t = ... s: what failed" (:meth:`Stepper.conclude
        <flexrobot.stepper.Stepper.conclude>`'s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))]).errors
        {}
        """
        return dict(self._errors)

    def check(self) -> None:
        """SimulationError naming every failed plant (index, time, cause), if any has failed.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))]).check()   # none has failed
        """
        if self._errors:
            raise SimulationError(f"{len(self._errors)} of {len(self)} plants failed: "
                                  + "; ".join(f"plant {i}: {self._errors[i]}" for i in sorted(self._errors)))

    @property
    def q(self) -> np.ndarray:
        """The plants' coordinates (N, n), a read-only view of the batch's state.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))]).q.shape
        (1, 87)
        """
        return self._view(0)

    @property
    def v(self) -> np.ndarray:
        """The plants' velocities (N, n), a read-only view of the batch's state.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> float(np.abs(PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))]).v).max())   # at rest
        0.0
        """
        return self._view(1)

    def _view(self, j):
        view = self._own[j].view()
        view.setflags(write=False)
        return view

    def state(self, i: int) -> IntegratorState:
        """Plant ``i``'s state (t, q, q_dot, q_ddot, a, lambda): a copy.

        Parameters
        ----------
        i : int
            The plant, in [0, N).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> bool((PlantBatch([plant]).state(0).q == plant.state.q).all())
        True
        """
        i = self._index(i)
        q, v, acc, a, lam = (self._own[j][i].copy() for j in range(5))
        return IntegratorState(t=float(self._k[i] * self.step_s), q=q, v=v, acc=acc, a=a, lam=lam)

    def measure(self) -> np.ndarray:
        """The plants' true measurements (N, 12 + n_strain): the columns :data:`MEASURE_COLUMNS`, then the root
        strains (as :meth:`RobotPlant.measure <flexrobot.dynamics.RobotPlant.measure>`, through the compiled
        loop's kernel :func:`~flexrobot.dynamics.plant_measure_kernel`).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))]).measure().shape   # 6 strains
        (1, 18)
        """
        out = np.empty((len(self), len(MEASURE_COLUMNS) + self._measure_args[2].shape[0]))
        _measure_batch(self._own[0], self._own[1], *self._measure_args, out)
        return out

    def member(self, i: int) -> "BatchMember":
        """Plant ``i`` seen as one plant (:class:`BatchMember`).

        Parameters
        ----------
        i : int
            The plant, in [0, N).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))]).member(0).t
        0.0
        """
        return BatchMember(self, self._index(i))


class BatchMember:
    """One plant of a :class:`PlantBatch` as its own reader sees it: time, state (views of the batch's arrays, not
    copies), model and measurement (:meth:`RobotPlant.measure <flexrobot.dynamics.RobotPlant.measure>`'s). The
    batch advances it.

    Parameters
    ----------
    batch : PlantBatch
        The batch.
    index : int
        The plant's index in it.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.dynamics import RobotPlant
    >>> batch = PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))])
    >>> member = batch.member(0)
    >>> batch.advance(0.002, np.zeros((1, 3)))
    >>> member.t, member.measure().t_s   # s
    (0.002, 0.002)
    """

    def __init__(self, batch: PlantBatch, index: int):
        self._batch, self.index = batch, index
        self.model = batch.model
        own = batch._own
        self._state = IntegratorState(t=0.0, q=own[0][index], v=own[1][index], acc=own[2][index], a=own[3][index],
                                      lam=own[4][index])

    @property
    def t(self) -> float:
        """The plant's time (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))]).member(0).t
        0.0
        """
        return float(self._batch._k[self.index] * self._batch.step_s)

    @property
    def state(self) -> IntegratorState:
        """The plant's state, its arrays views of the batch's (read them, do not write them).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))]).member(0).state.q.shape
        (87,)
        """
        self._state.t = self.t
        return self._state

    def measure(self):
        """The plant's true :class:`~flexrobot.sensors.Measurement` (:func:`~flexrobot.dynamics.plant_measurement`).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> PlantBatch([RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))]).member(0).measure().strain.shape
        (6,)
        """
        return plant_measurement(self.model, self._batch._strain_rows, self.state)


__all__ = ["MEASURE_COLUMNS", "BatchMember", "PlantBatch"]
