"""The registry controllers' laws as one compiled call per control period, their state in arrays.

The compiled closed loop (:func:`flexrobot.simulation.closed_loop`) calls :func:`law_kernel` once per period
with what a controller's ``compiled(times_s)`` returned (a :class:`CompiledLaw`): the law's code, tables of
the desired motion at the run's control instants (tau_0, M0(theta_d), ...), its parameters and its state. The
laws are the controllers' own kernels (``pid_kernel``, ``sliding_torque_kernel``, ``network_kernel``, the
nominal model's ``drive_dynamics_kernel``) in the order of the Python methods they replace, so both paths give
the same torques. A controller without ``compiled`` (a user's own), or whose ``compiled`` returns None (a
subclass with another law, a variant not compiled), runs on the Python loop, at Python speed.

Layout of the tuples (every slot present for every law, unused ones empty, so that one compiled loop serves
all laws):

* tables (per control period k): tau_0 (n, 3) N m, M0(theta_d) (n, 3, 3) kg m^2, g = dP/dtheta_1 (n, 3, 3) m/rad,
  theta_d_ddot (n, 3) rad/s^2, the network's trajectory inputs d0, d1, d2 (n, 3);
* params: gains (3, 3) (PID: K_P, K_I, K_D rows; CTC: K_p, K_d; sliding: c), floats (7,) (k1, k2, phi, gamma,
  sigma, w_max, clip; <= 0: off), flags (6,) int (task space, feedforward, network, use_network, by axis,
  record), the network's input offset (3, 5), scale (5,), centres (n_h, 5), widths (n_h,);
* state: a 3-vector (PID: integral of e, rad s; sliding: the last s, rad/s), weights (n_h, 3), W_dot (n_h, 3),
  x (3, 5), h (3, n_h), flags (2,) int (W_dot valid), the record rows (n, 24) of an ASMNN with ``record``:
  x (15), tau (3), theta (3), theta_dot (3);
* nominal: the nominal model's kernel data (:meth:`~flexrobot.inverse_dynamics.RigidModel.compiled`), or None.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
from numba import njit

from ..inverse_dynamics import drive_dynamics_kernel, drive_torques_kernel
from .asmnn import network_kernel
from .pid import pid_kernel
from .sliding_mode import sliding_torque_kernel

#: the laws' codes
LAW_PID, LAW_CTC, LAW_SLIDING = 0, 1, 2
#: the params' flags
F_TASK, F_FEEDFORWARD, F_NETWORK, F_USE_NETWORK, F_BY_AXIS, F_RECORD = range(6)
#: the params' floats
K1, K2, BOUNDARY_LAYER, GAMMA, LEAKAGE, W_MAX, CLIP = range(7)
#: columns of a record row
RECORD_COLUMNS = 24


class CompiledLaw(NamedTuple):
    """A controller's law for the compiled loop (module docstring).

    Parameters
    ----------
    code : int
        LAW_PID, LAW_CTC or LAW_SLIDING.
    tables, params, state : tuple of ndarray
        As laid out in the module docstring.
    nominal : tuple or None
        The nominal model's kernel data (CTC).
    finish : callable
        ``finish(calls, times_s)``: after ``calls`` calls at ``times_s[:calls]``, put what the arrays do not hold
        back into the controller (the last call's time, the last s, the record log).
    refuse : callable, optional
        ``refuse(theta1)``: raises the error of a failed nominal model at the measured drive angles (CTC).

    Examples
    --------
    >>> law = compiled_law(LAW_SLIDING, 2, lambda calls, times: None)
    >>> law.code == LAW_SLIDING, law.nominal is None
    (True, True)
    """

    code: int
    tables: tuple
    params: tuple
    state: tuple
    nominal: tuple | None
    finish: Callable
    refuse: Callable | None = None


def compiled_law(code: int, n: int, finish, tau0=None, inertia=None, g=None, acc=None, desired=None, gains=None,
                 floats=None, flags=(), network=None, vector=None, weights=None, w_dot=None, x=None, h=None,
                 record=False, nominal=None, refuse=None) -> CompiledLaw:
    """A :class:`CompiledLaw` with the given slots, empty arrays of the right shape elsewhere.

    Parameters
    ----------
    code : int
        The law.
    n : int
        Control periods of the run (rows of the tables).
    finish : callable
        See :class:`CompiledLaw`.
    tau0, inertia, g, acc, desired
        Tables: (n, 3), (n, 3, 3), (n, 3, 3), (n, 3), the tuple (d0, d1, d2) of (n, 3).
    gains : array (k <= 3, 3)
        Gain rows (module docstring).
    floats : sequence (<= 7), optional
        k1, k2, phi, gamma, sigma, w_max, clip in this order (the missing ones -1: off).
    flags : iterable of int
        The flags set (F_TASK, ...).
    network : tuple, optional
        (offset (3, 5), scale (5,), centres (n_h, 5), widths (n_h,)).
    vector, weights, w_dot, x, h : ndarray, optional
        The state arrays (updated in place by the loop).
    record : bool
        Rows for the record log.
    nominal : tuple, optional
        The nominal model's kernel data.
    refuse : callable, optional
        See :class:`CompiledLaw`.

    Examples
    --------
    >>> law = compiled_law(LAW_PID, 4, lambda calls, times: None, gains=np.ones((3, 3)))
    >>> [a.shape for a in law.tables][:2], law.params[2]
    ([(4, 3), (4, 3, 3)], array([0, 0, 0, 0, 0, 0]))
    """
    def rows(a, shape):
        return np.zeros((n,) + shape) if a is None else np.ascontiguousarray(a, dtype=float).reshape((n,) + shape)

    d = (None, None, None) if desired is None else desired
    tables = (rows(tau0, (3,)), rows(inertia, (3, 3)), rows(g, (3, 3)), rows(acc, (3,)),
              rows(d[0], (3,)), rows(d[1], (3,)), rows(d[2], (3,)))
    g3 = np.zeros((3, 3))
    if gains is not None:
        gains = np.asarray(gains, dtype=float)
        g3[:len(gains)] = gains
    f = np.full(7, -1.0)
    if floats is not None:
        f[:len(floats)] = floats
    fl = np.zeros(6, dtype=np.int64)
    fl[list(flags)] = 1
    offset, scale, centers, widths = network if network is not None else (
        np.zeros((3, 5)), np.ones(5), np.zeros((0, 5)), np.zeros(0))
    params = (g3, f, fl, np.ascontiguousarray(offset, dtype=float), np.ascontiguousarray(scale, dtype=float),
              np.ascontiguousarray(centers, dtype=float), np.ascontiguousarray(widths, dtype=float))
    nh = centers.shape[0]
    state = (np.zeros(3) if vector is None else vector,
             np.zeros((nh, 3)) if weights is None else weights, np.zeros((nh, 3)) if w_dot is None else w_dot,
             np.zeros((3, 5)) if x is None else x, np.zeros((3, nh)) if h is None else h,
             np.zeros(2, dtype=np.int64), np.zeros((n if record else 0, RECORD_COLUMNS)))
    return CompiledLaw(code, tables, params, state, nominal, finish, refuse)


@njit(cache=True)
def law_kernel(code, k, t_s, dt_s, meas, tables, params, state, nominal, tau):
    """The law ``code`` at control period ``k`` (time ``t_s``, ``dt_s`` since the previous call) into ``tau``
    (3,), N m, from the sensors' output ``meas`` (theta, theta_dot, P, P_dot, e, e_dot: 3 each, then the gauges);
    the state advances in place. Returns 0, or the nominal model's status (its forward kinematics failed)."""
    tau0_tab, m0_tab, g_tab, acc_tab, d0_tab, d1_tab, d2_tab = tables
    gains, floats, flags = params[0], params[1], params[2]
    vector = state[0]
    e, e_dot = meas[12:15], meas[15:18]
    if code == LAW_PID:
        pid_kernel(e, e_dot, dt_s, gains[0], gains[1], gains[2], flags[F_TASK] == 1, g_tab[k], vector, tau)
        if flags[F_FEEDFORWARD] == 1:
            for i in range(3):
                tau[i] = tau[i] + tau0_tab[k, i]
        return 0
    if code == LAW_CTC:
        if nominal is not None:
            a = np.empty(3)
            for i in range(3):
                a[i] = acc_tab[k, i] - gains[1, i] * e_dot[i] - gains[0, i] * e[i]
            (geo, lengths, limits, kd, n_chain, m_platform, gravity, p, theta, a_inv, q, v, mass, force, m_x, h_x,
             vps, w, m_d, h_d) = nominal
            status = drive_dynamics_kernel(geo, lengths, limits, kd, n_chain, m_platform, gravity, meas[0:3],
                                           meas[3:6], p, theta, a_inv, q, v, mass, force, m_x, h_x, vps, w, m_d, h_d)
            if status != 0:
                return status
            drive_torques_kernel(m_d, h_d, a, tau)
        return 0
    # sliding mode (Eqs. 16-17) on tau_0, with the ASMNN's network (Eqs. 19-22) when it has one
    s = np.empty(3)
    for i in range(3):
        s[i] = e_dot[i] + gains[0, i] * e[i]
        vector[i] = s[i]
    tf = np.empty(3)
    sliding_torque_kernel(m0_tab[k], gains[0], floats[K1], floats[K2], floats[BOUNDARY_LAYER], e_dot, s, tf)
    td = np.zeros(3)
    if flags[F_NETWORK] == 1:
        weights, w_dot, x, h, sflags = state[1], state[2], state[3], state[4], state[5]
        network_kernel(e, e_dot, s, d0_tab[k], d1_tab[k], d2_tab[k], flags[F_BY_AXIS] == 1, params[3], params[4],
                       floats[CLIP], params[5], params[6], flags[F_USE_NETWORK] == 1, dt_s, floats[GAMMA],
                       floats[LEAKAGE], floats[W_MAX], weights, w_dot, sflags[0] == 1, x, h, td)
        if flags[F_USE_NETWORK] == 1:
            sflags[0] = 1
    for i in range(3):
        tau[i] = (tau0_tab[k, i] + tf[i]) + td[i]
    if flags[F_RECORD] == 1:
        row = state[6][k]
        x = state[3]
        for i in range(3):
            for j in range(5):
                row[5 * i + j] = x[i, j]
            row[15 + i], row[18 + i], row[21 + i] = tau[i], meas[i], meas[3 + i]
    return 0


def own_law(controller, cls, names) -> bool:
    """True if ``controller``'s methods ``names`` are ``cls``'s (a subclass that changes one, or a method replaced
    on the instance, e.g. wrapped to record the calls, is another law, which the compiled kernel does not
    reproduce).

    Parameters
    ----------
    controller : object
        The controller.
    cls : type
        The class whose law the kernel reproduces.
    names : tuple of str
        The methods that make the law.

    Examples
    --------
    >>> class A:
    ...     def torque(self): pass
    >>> class B(A):
    ...     def torque(self): pass
    >>> wrapped = A()
    >>> wrapped.torque = lambda: None
    >>> own_law(A(), A, ("torque",)), own_law(B(), A, ("torque",)), own_law(wrapped, A, ("torque",))
    (True, False, False)
    """
    return all(getattr(type(controller), name) is getattr(cls, name) and name not in vars(controller)
               for name in names)
