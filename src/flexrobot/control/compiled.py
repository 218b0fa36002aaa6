"""The registry controllers' laws as one compiled call per control period, their state in arrays.

The compiled closed loop (:func:`flexrobot.simulation.closed_loop`) calls :func:`law_kernel` once per period
with what a controller's ``compiled(times_s)`` returned (a :class:`CompiledLaw`): the law's code, tables of
the desired motion at the run's control instants (tau_0, M0(theta_d), ...), its parameters and its state. The
laws are the controllers' own kernels (``pid_kernel``, ``sliding_torque_kernel``, ``network_kernel``, the
nominal model's ``drive_dynamics_kernel``; for ``asmnn-plus`` (LAW_PLUS) also ``composite_step_kernel``,
``reference_prediction_kernel``, ``damping_torque_kernel``, ``sag_payload_kernel``) in the order of the Python
methods they replace, so both paths give the same torques, bit for bit. A controller without ``compiled`` (a user's own), or whose ``compiled`` returns None (a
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
* nominal: the nominal model's kernel data (:meth:`~flexrobot.inverse_dynamics.RigidModel.compiled`), or None;
* plus (``asmnn-plus`` and its relatives, :class:`~flexrobot.control.asmnn_plus.ASMNNPlus`; empty for the other laws):
  floats (:data:`PLUS_FLOATS`), flags (:data:`PLUS_FLAGS`), rows (n, 7, 3) per control period k (:data:`PLUS_ROWS`:
  the base reference's theta_d and theta_dot_d, Y_d, the estimator's prediction at the hold interval's middle
  ending at k: tau_0, Y and the reference's theta_d_ddot at the nearest grid point, the friction feedforward),
  matrices (n, 3, 3, 3) (:data:`PLUS_MATRICES`: M_p at k, M0 and M_p at the middle), the strain-rate gain K (3, 6), the
  compensation's knots (n_k,) and cubic coefficients without and with its reference mass (4, n_k - 1, 3) each, the
  sag's J (3, 3) and vectors (4, 3) at t = 0 (P_d, theta_d, the offset without payload, the offset per kg); its
  state: scalars (:data:`PLUS_SCALARS`), vectors (9, 3) (:data:`PLUS_VECTORS`), the payload estimate at each call (n,).
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
from numba import njit

from ..inverse_dynamics import drive_dynamics_kernel, drive_torques_kernel
from .active_damping import damping_torque_kernel
from .asmnn import network_kernel
from .deflection import _blended_cubic, sag_payload_kernel, smooth_step_kernel
from .payload_id import composite_step_kernel, reference_prediction_kernel
from .pid import pid_kernel
from .sliding_mode import sliding_torque_kernel

#: the laws' codes
LAW_PID, LAW_CTC, LAW_SLIDING, LAW_PLUS = 0, 1, 2, 3
#: the params' flags
F_TASK, F_FEEDFORWARD, F_NETWORK, F_USE_NETWORK, F_BY_AXIS, F_RECORD = range(6)
#: the params' floats
K1, K2, BOUNDARY_LAYER, GAMMA, LEAKAGE, W_MAX, CLIP = range(7)
#: columns of a record row
RECORD_COLUMNS = 24
#: the plus slots' floats: the estimator's gamma_p (1/s), gamma_t, y_0 (N m/kg), filter (Hz), mass range (kg); the
#: rate split's beta, alpha, boost cap; the compensation's ramp (s) and reference mass (kg); the payload without
#: identification (kg); the split's low-pass b0, b1, b2, a1, a2
PLUS_FLOATS = ("gamma_p", "gamma_t", "y0", "filter_hz", "mass_min", "mass_max", "split_high", "split_low",
               "boost_max", "ramp_s", "reference_mass", "payload", "b0", "b1", "b2", "a1", "a2")
(P_GAMMA_P, P_GAMMA_T, P_Y0, P_FILTER_HZ, P_MASS_MIN, P_MASS_MAX, P_SPLIT_HIGH, P_SPLIT_LOW, P_BOOST_MAX, P_RAMP_S,
 P_REFERENCE_MASS, P_PAYLOAD, P_B0, P_B1, P_B2, P_A1, P_A2) = range(len(PLUS_FLOATS))
#: the plus slots' flags: identification, its start from the sag, compensation, strain-rate damping, rate split,
#: payload regressor
PLUS_FLAGS = ("estimator", "sag", "compensation", "damping", "split", "regressor")
P_ESTIMATOR, P_SAG, P_COMPENSATION, P_DAMPING, P_SPLIT, P_REGRESSOR = range(len(PLUS_FLAGS))
PLUS_ROWS = ("theta_d", "theta_dot_d", "regressor", "tau0_mid", "regressor_mid", "acc_mid", "friction")
R_THETA_D, R_THETA_DOT_D, R_REGRESSOR, R_TAU0_MID, R_REGRESSOR_MID, R_ACC_MID, R_FRICTION = range(len(PLUS_ROWS))
PLUS_MATRICES = ("regressor_inertia", "inertia_mid", "regressor_inertia_mid")
M_REGRESSOR, M_INERTIA_MID, M_REGRESSOR_MID = range(len(PLUS_MATRICES))
#: the plus state's scalars: m_hat (kg), the last call's time (s), flags: a last call, the prediction's filters
#: started, a torque held, the split's filter started
PLUS_SCALARS = ("mass", "last_t", "have_last", "filters", "held", "split_started")
S_MASS, S_LAST_T, S_HAVE_LAST, S_FILTERS, S_HELD, S_SPLIT_STARTED = range(len(PLUS_SCALARS))
#: the plus state's vectors: the last call's theta and theta_dot, the filtered r and Y, the torque held and the
#: part of it that the model explains (tau_d + tau_fr), the split filter's two states, the network's tau_d
PLUS_VECTORS = ("last_theta", "last_theta_dot", "r_f", "y_f", "held", "explained", "split0", "split1", "tau_d")
(V_LAST_THETA, V_LAST_THETA_DOT, V_R_F, V_Y_F, V_HELD, V_EXPLAINED, V_SPLIT0, V_SPLIT1,
 V_TAU_D) = range(len(PLUS_VECTORS))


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
    plus : tuple of ndarray
        The plus slots (module docstring; empty but for LAW_PLUS).
    outputs : callable, optional
        ``outputs(calls) -> dict``: the controller's own time series (``outputs()`` of the Python loop) over the
        first ``calls`` calls, one array per name; None: none.
    reference : object, optional
        The reference whose drive angles the law moves at each call (:func:`plus_reference_kernel`; the
        compensated reference of LAW_PLUS): sensors that read this very object follow it; None: none.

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
    plus: tuple = ()
    outputs: Callable | None = None
    reference: object = None


def compiled_law(code: int, n: int, finish, tau0=None, inertia=None, g=None, acc=None, desired=None, gains=None,
                 floats=None, flags=(), network=None, vector=None, weights=None, w_dot=None, x=None, h=None,
                 record=False, nominal=None, refuse=None, plus=None, outputs=None, reference=None) -> CompiledLaw:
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
    plus : tuple, optional
        The plus slots (:func:`plus_slots`); default: empty.
    outputs, reference : optional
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
    return CompiledLaw(code, tables, params, state, nominal, finish, refuse, plus_slots(0) if plus is None else plus,
                       outputs, reference)


def plus_slots(n: int, floats=None, flags=(), rows=None, matrices=None, damping_gain=None, compensation=None,
               sag=None) -> tuple:
    """The plus slots (module docstring) of a run of ``n`` control periods, zero where not given.

    Parameters
    ----------
    n : int
        Control periods (rows of the per-period tables).
    floats : dict, optional
        Values by name (:data:`PLUS_FLOATS`).
    flags : iterable of int
        The flags set (P_ESTIMATOR, ...).
    rows, matrices : dict, optional
        Per-period tables by name (:data:`PLUS_ROWS`: (n, 3); :data:`PLUS_MATRICES`: (n, 3, 3)).
    damping_gain : array (3, 6), optional
        K (N m s).
    compensation : tuple, optional
        (knots (n_k,), coefficients without and with the reference mass (4, n_k - 1, 3)).
    sag : tuple, optional
        (J (3, 3) rad/m, vectors (4, 3)) at t = 0.

    Examples
    --------
    >>> slots = plus_slots(2, floats={"payload": 5.4}, rows={"friction": np.ones((2, 3))})
    >>> float(slots[0][P_PAYLOAD]), slots[2][:, R_FRICTION].tolist(), slots[-1].shape
    (5.4, [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]], (2,))
    """
    f = np.zeros(len(PLUS_FLOATS))
    for name, value in (floats or {}).items():
        f[PLUS_FLOATS.index(name)] = value
    fl = np.zeros(len(PLUS_FLAGS), dtype=np.int64)
    fl[list(flags)] = 1
    r = np.zeros((n, len(PLUS_ROWS), 3))
    for name, value in (rows or {}).items():
        r[:, PLUS_ROWS.index(name)] = value
    mt = np.zeros((n, len(PLUS_MATRICES), 3, 3))
    for name, value in (matrices or {}).items():
        mt[:, PLUS_MATRICES.index(name)] = value
    knots, c_lo, c_hi = compensation if compensation is not None else (np.zeros(2), np.zeros((4, 1, 3)),
                                                                       np.zeros((4, 1, 3)))
    jac, vectors = sag if sag is not None else (np.zeros((3, 3)), np.zeros((4, 3)))
    gain = np.zeros((3, 6)) if damping_gain is None else damping_gain
    c = [np.ascontiguousarray(a, dtype=float) for a in (gain, knots, c_lo, c_hi, jac, vectors)]
    return (f, fl, r, mt, *c, np.zeros(len(PLUS_SCALARS)), np.zeros((len(PLUS_VECTORS), 3)), np.zeros(n))


@njit(cache=True)
def law_kernel(code, k, t_s, dt_s, meas, tables, params, state, nominal, plus, tau):
    """The law ``code`` at control period ``k`` (time ``t_s``, ``dt_s`` since the previous call) into ``tau``
    (3,), N m, from the sensors' output ``meas`` (theta, theta_dot, P, P_dot, e, e_dot: 3 each, then the gauges'
    strains and strain rates); the state advances in place. Returns 0, or the nominal model's status (its forward
    kinematics failed)."""
    tau0_tab, g_tab, acc_tab = tables[0], tables[2], tables[3]
    gains, flags = params[0], params[2]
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
    if code == LAW_PLUS:
        _plus_law(k, t_s, dt_s, meas, tables, params, state, plus, tau)
        return 0
    _sliding_law(k, dt_s, meas, tables, params, state, tau, np.zeros(3))
    return 0


@njit(cache=True)
def _sliding_law(k, dt_s, meas, tables, params, state, tau, td):
    """Sliding mode (Eqs. 16-17) on tau_0, with the ASMNN's network (Eqs. 19-22, its tau_d into ``td``) when it has
    one, into ``tau``; the record row if asked."""
    tau0_tab, m0_tab, d0_tab, d1_tab, d2_tab = tables[0], tables[1], tables[4], tables[5], tables[6]
    gains, floats, flags = params[0], params[1], params[2]
    vector = state[0]
    e, e_dot = meas[12:15], meas[15:18]
    s = np.empty(3)
    for i in range(3):
        s[i] = e_dot[i] + gains[0, i] * e[i]
        vector[i] = s[i]
    tf = np.empty(3)
    sliding_torque_kernel(m0_tab[k], gains[0], floats[K1], floats[K2], floats[BOUNDARY_LAYER], e_dot, s, tf)
    td[:] = 0.0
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


@njit(cache=True)
def _plus_payload(plus):
    """The payload the plus law uses now (kg): identified, or the given one (:meth:`ASMNNPlus.payload_kg`)."""
    return plus[10][S_MASS] if plus[1][P_ESTIMATOR] == 1 else plus[0][P_PAYLOAD]


@njit(cache=True)
def plus_reference_kernel(code, k, t_s, plus, theta_d, theta_dot_d):
    """The plus law's compensated drive references at the sensors' read ``k`` (time ``t_s``) into ``theta_d``,
    ``theta_dot_d`` (3,): the base reference plus the ramped offsets at the current payload
    (:meth:`~flexrobot.control.deflection.CompensatedReference.joint`); nothing for another law or without the
    compensation."""
    if code != LAW_PLUS or plus[1][P_COMPENSATION] == 0:
        return
    f, rows = plus[0], plus[2]
    out = np.empty((3, 3))
    _blended_cubic(plus[5], plus[6], plus[7], t_s, _plus_payload(plus) / f[P_REFERENCE_MASS], out)
    ramp = f[P_RAMP_S]
    ramping = ramp > 0.0 and t_s < ramp
    w = np.empty(3)
    if ramping:
        smooth_step_kernel(t_s, ramp, w)
    for i in range(3):
        o, o_dot = out[0, i], out[1, i]
        if ramping:
            o, o_dot = w[0] * out[0, i], w[1] * out[0, i] + w[0] * out[1, i]
        theta_d[i] = rows[k, R_THETA_D, i] + o
        theta_dot_d[i] = rows[k, R_THETA_DOT_D, i] + o_dot


@njit(cache=True)
def _plus_law(k, t_s, dt_s, meas, tables, params, state, plus, tau):
    """:meth:`ASMNNPlus.torque <flexrobot.control.asmnn_plus.ASMNNPlus.torque>` in its order: the estimate's start
    from the sag, the composite adaptive law (:meth:`~flexrobot.control.payload_id.PayloadEstimator.update`), the rate
    split, the sliding law with the network, m_hat Y_d, the strain-rate damping, the friction feedforward."""
    f, fl, rows, mats, gain = plus[0], plus[1], plus[2], plus[3], plus[4]
    sc, vec = plus[10], plus[11]
    theta, theta_dot = meas[0:3], meas[3:6]
    estimating = fl[P_ESTIMATOR] == 1
    if estimating and sc[S_HELD] == 0.0 and fl[P_SAG] == 1:  # payload_from_sag at the first call
        sv = plus[9]
        sc[S_MASS] = min(max(sag_payload_kernel(plus[8], meas[6:9], sv[0], theta, sv[1], sv[2], sv[3]),
                             f[P_MASS_MIN]), f[P_MASS_MAX])
    if estimating:
        if sc[S_HAVE_LAST] == 1.0 and sc[S_HELD] == 1.0 and t_s > sc[S_LAST_T]:
            dt = t_s - sc[S_LAST_T]
            acc, tau_model, r, y = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
            for i in range(3):
                acc[i] = (theta_dot[i] - vec[V_LAST_THETA_DOT, i]) / dt - rows[k, R_ACC_MID, i]
            reference_prediction_kernel(rows[k, R_TAU0_MID], mats[k, M_INERTIA_MID], rows[k, R_REGRESSOR_MID],
                                        mats[k, M_REGRESSOR_MID], acc, tau_model, y)
            for i in range(3):
                r[i] = (vec[V_HELD, i] - vec[V_EXPLAINED, i]) - tau_model[i]
            sc[S_MASS] = composite_step_kernel(sc[S_MASS], dt, r, y, rows[k, R_REGRESSOR], state[0], True,
                                               f[P_GAMMA_P], f[P_GAMMA_T], f[P_Y0], f[P_FILTER_HZ], f[P_MASS_MIN],
                                               f[P_MASS_MAX], sc[S_FILTERS] == 1.0, vec[V_R_F], vec[V_Y_F])
            sc[S_FILTERS] = 1.0
        sc[S_LAST_T], sc[S_HAVE_LAST] = t_s, 1.0
        for i in range(3):
            vec[V_LAST_THETA, i], vec[V_LAST_THETA_DOT, i] = theta[i], theta_dot[i]
    m = _plus_payload(plus)
    seen = meas.copy()
    if fl[P_SPLIT] == 1:  # split_rate with low_share
        boost = 1.0
        if f[P_BOOST_MAX] > 1.0 and fl[P_REGRESSOR] == 1 and m > 0.0:
            m0, mp = tables[1][k], mats[k, M_REGRESSOR]
            loaded, bare = 0.0, 0.0
            for i in range(3):
                loaded += m0[i, i] + m * mp[i, i]
                bare += m0[i, i]
            boost = min(f[P_BOOST_MAX], np.sqrt(loaded / bare))
        alpha, beta = f[P_SPLIT_LOW] * boost, f[P_SPLIT_HIGH]
        b0, b1, b2, a1, a2 = f[P_B0], f[P_B1], f[P_B2], f[P_A1], f[P_A2]
        for i in range(3):
            u = meas[15 + i]
            if sc[S_SPLIT_STARTED] == 0.0:  # at rest on the first sample
                vec[V_SPLIT0, i], vec[V_SPLIT1, i] = u - b0 * u, b2 * u - a2 * u
            low = b0 * u + vec[V_SPLIT0, i]
            vec[V_SPLIT0, i], vec[V_SPLIT1, i] = b1 * u - a1 * low + vec[V_SPLIT1, i], b2 * u - a2 * low
            rate = beta * u + (alpha - beta) * low
            seen[15 + i] = rate
            seen[3 + i] = theta_dot[i] + rate - u
        sc[S_SPLIT_STARTED] = 1.0
    td = np.empty(3)
    _sliding_law(k, dt_s, seen, tables, params, state, tau, td)
    if fl[P_REGRESSOR] == 1 and m != 0.0:
        for i in range(3):
            tau[i] = tau[i] + m * rows[k, R_REGRESSOR, i]
    n_strain = (meas.shape[0] - 18) // 2
    if fl[P_DAMPING] == 1 and n_strain > 0:
        d = np.empty(3)
        damping_torque_kernel(gain, meas[18 + n_strain:], d)
        for i in range(3):
            tau[i] = tau[i] + d[i]
    for i in range(3):
        tau[i] = tau[i] + rows[k, R_FRICTION, i]
        vec[V_HELD, i], vec[V_EXPLAINED, i] = tau[i], td[i] + rows[k, R_FRICTION, i]
        vec[V_TAU_D, i] = td[i]
    sc[S_HELD] = 1.0
    plus[12][k] = m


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
