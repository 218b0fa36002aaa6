"""The assembled constrained system of the robot: M(q), forces, closure constraints and their Jacobian.

Coordinates (SPEC section 3a), ``q = [chain 1 | chain 2 | chain 3 | P | alpha]`` with, per chain,
``[theta_1, theta_2, theta_3, eta]`` (eta: the driven link's elastic coordinates, empty for the rigid
model), the platform centre P (m) and its Cardan angles alpha (rad).

Each chain is a set of mass points (the two-point rules of the rigid rods and the Gauss points of the
flexible link), each with r_p(q), J_p = dr_p/dq and the velocity-product acceleration (J_p_dot q_dot). The
Lagrange equations (paper Eq. 7) of  T = 1/2 sum m_p |J_p q_dot|^2 + (section rotary energy)  give

    M = sum m_p J_p^T J_p + M_rot,        F = sum m_p J_p^T (g - J_p_dot q_dot) + F_rot - K q_f - g(q_f) - C q_f_dot

(SPEC section 3a; Shabana, "Dynamics of Multibody Systems", ch. 5; g: the geometric stiffening of
fem/geometric.py, if ``fem.geometric_stiffening``), so the rigid-elastic coupling
(inertia shape integrals, Coriolis and centrifugal terms) is in M and F in full. The closed loops add,
per chain, the tip closure r_tip(q) = P + R_P r_p u_i (3 equations) and the Hooke condition
a4 . a5 = 0 (1 equation); with multipliers lambda the equations of motion are (paper Eq. 10)

    M(q) q_ddot + Phi_q^T lambda = F(q, q_dot, t) + B tau.

Evaluation (docs/performance.md). All of M, F, Phi and Phi_q come from one compiled kernel
(:func:`_evaluate_kernel`) that computes each chain's frames once and loops over the rods' mass points. A
point of the driven link, r = r_D + A (x_bar + N_p eta), has the Jacobian [t x (r - A_i), t x (r - C_i),
e2 x rho, A N_p], so the chain's mass matrix splits into

* the elastic-elastic block  sum m_p N_p^T N_p + sum J_p N_t,p^T N_t,p, constant (A is orthonormal): the
  link's mass matrix in its own coordinates, precomputed once;
* the rigid-rigid (3 x 3) and rigid-elastic (3 x n_e) blocks, sum m_p (A^T j_k)^T N_p, which depend on q:
  they and the link's part of F are polynomials in eta and eta_dot whose coefficients are the link's
  inertia shape integrals (Shabana, sec. 5.4), precomputed once (:func:`_driven_link_inertia`): the
  evaluation does not loop over the link's Gauss points (the second integrals S_dc are stored on their
  non-zeros: an element's DOFs couple with its own; the Craig-Bampton modes are dense but few).

:meth:`RobotModel.evaluate` fills a :class:`RobotData` workspace (the model itself is immutable; the
workspace holds the preallocated buffers, as in Pinocchio's Model/Data split); the methods
:meth:`~RobotModel.mass_matrix_and_forces`, :meth:`~RobotModel.constraints`,
:meth:`~RobotModel.constraint_jacobian` and :meth:`~RobotModel.energy` are thin wrappers around the same
kernel that return new arrays. ``mass_matrix_and_forces(q, ...)`` computes Phi and Phi_q in the same pass
and keeps them for the next ``constraints(q)`` / ``constraint_jacobian(q)`` at the same q (the order in
which the integrator asks for them).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .bodies.flexible_link import FlexibleLinkModel, rigid_driven_link
from .bodies.platform import (PlatformModel, cardan_rate_matrix_into, cardan_rotation_into,
                              platform_dynamics_into)
from .bodies.rigid_link import RodModel
from .chain import chains_from_config
from .fem.geometric import axial_forces_into, element_force_into, geometric_energy, geometric_tangent_into

#: the Newton matrix's geometric stiffness is refreshed when an element's axial force has changed by more than
#: this fraction of EI / L_e^2 (its stiffness then moves by ~0.1 % of the element's bending stiffness)
TANGENT_REFRESH_FRACTION = 1e-3

CLOSURE_PER_CHAIN = 4

# layout of the kernel's scalar parameter vector
_P_L1, _P_L2, _P_L3, _P_MP, _P_JT, _P_IT, _P_VD, _P_CD, _P_CS, _P_VP, _P_G, _P_IP = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 13
_P_GS = 22  # 4 scalars of the geometric stiffening (EA, L_e, elements, slope rows per element); EA = 0: off
_P_LM = 26  # the driven link's m, s_x, s_xx (its inertia shape integrals' scalars)
_N_PAR = 29
#: first row of ``evecs`` holding the driven link's inertia shape integrals S_c, S_xc (:func:`_driven_link_inertia`)
_SHAPE_ROW = 7
#: first row of ``evecs`` holding the geometric stiffening's strain rows (fem/geometric.py)
_GS_ROW = 13


@njit(cache=True)
def _cross_into(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def _body(frame, x, out):
    """out = A^T x: the components of x (3,) in the frame A (its columns ``frame``)."""
    for b in range(3):
        out[b] = frame[0, b] * x[0] + frame[1, b] * x[1] + frame[2, b] * x[2]


@njit(cache=True)
def _gram(m, s1, s2, a, c, b, d):
    """sum_p m_p (a x (c + u_p)) . (b x (d + u_p)) from m = sum m_p, s1 = sum m_p u_p, s2 = sum m_p u_p u_p^T;
    with (a x x) . (b x y) = (a . b)(x . y) - (a . y)(b . x) it is

        (a . b)(m c . d + c . s1 + d . s1 + tr s2) - [m (a . d)(b . c) + (a . d)(b . s1) + (a . s1)(b . c) + a^T s2 b].
    """
    ab, ad, bc = _dot3(a, b), _dot3(a, d), _dot3(b, c)
    as2b = 0.0
    for i in range(3):
        as2b += a[i] * (s2[i, 0] * b[0] + s2[i, 1] * b[1] + s2[i, 2] * b[2])
    return (ab * (m * _dot3(c, d) + _dot3(c, s1) + _dot3(d, s1) + s2[0, 0] + s2[1, 1] + s2[2, 2])
            - (m * ad * bc + ad * _dot3(b, s1) + _dot3(a, s1) * bc + as2b))


@njit(cache=True)
def _driven_link_inertia(s_first, pair_ptr, pair_col, pair_val, par, frame, t, e2, base, cpt, dpt, omega, avp, a_d, grav,
                         eta, etad, mrr, fr, m_re, f_e, uv, lvec, lmat):
    """Add the driven link's sums over its mass points to a chain's M and F, from the link's inertia shape
    integrals, and return sum m_p r_p . g (J; its gravitational potential is minus that).

    The points r_p = D + A u_p, u_p = x_bar_p + N_p eta (A = ``frame``, D = ``dpt``), have, in the frame A, the
    rigid Jacobian columns j_k = a_k x (c_k + u_p) (a_0 = a_1 = A^T t, a_2 = A^T e2; c_0 = A^T (D - A_i),
    c_1 = A^T (D - C_i), c_2 = 0), the elastic columns N_p, and the velocity-product acceleration
    v_p = a_D + alpha x u_p + omega x (omega x u_p) + 2 omega x N_p eta_dot (in A; alpha = ``avp``: the
    velocity-product part of the frame's angular acceleration). The sums M = sum m_p J_p^T J_p and
    F = sum m_p J_p^T (g - v_p) (module docstring; Shabana, "Dynamics of Multibody Systems", 4th ed.,
    sec. 5.4-5.5) are polynomials in eta, eta_dot with the link's inertia shape integrals as coefficients
    (:meth:`~flexrobot.bodies.flexible_link.FlexibleLinkModel.inertia_shape_integrals`: ``s_first`` (6, n) =
    S_c, S_xc; S_dc[j, k] as a sparse matrix with rows (3 d + c) n + k and columns j, compressed rows
    ``pair_ptr``, ``pair_col``, ``pair_val``; ``par[_P_LM:_P_LM + 3]`` = m, s_x, s_xx):

        s1 = sum m_p u_p = (s_x, 0, 0) + S eta,       U[d, c, :] = sum m_p u_p[d] N_p[c, :] = delta_d0 S_xc + eta^T S_dc,
        s2[d, c] = sum m_p u_p[d] u_p[c] = delta_c0 (delta_d0 s_xx + S_xd eta) + U[d, c, :] . eta,
        V[d, c, :] = sum m_p (N_p eta_dot)[d] N_p[c, :] = eta_dot^T S_dc,     W[d, c] = U[d, c, :] . eta_dot,

    and with g0 = A^T (g - a_D), L x = -alpha x x - omega x (omega x x) (the part of g - v_p linear in u_p):

        M_kl   += (a_k, c_k, a_l, c_l) of :func:`_gram`,
        M_k,e  += a_k . (c_k x S[:, e] + P[:, e]),                   P[i, e] = eps_ijl U[j, l, e],
        F_k    += a_k . (c_k x G + T),   G = sum m_p (g - v_p) = m g0 + L s1 - 2 omega x S eta_dot,
                  T = sum m_p u_p x (g - v_p) = s1 x g0 + eps_ijk (L s2)[k, j] - 2 (omega tr W - W^T omega),
        F_e    += g0 . S[:, e] + L[c, d] U[d, c, e] - 2 omega . Q[:, e],   Q[i, e] = eps_ijl V[j, l, e],

    the same sums as point by point, in another order (equal to rounding; ``tests/test_system_invariants.py``),
    at a cost independent of the number of points. ``mrr`` (3 x 3), ``fr`` (3,): the chain's rigid block and
    rows, added to (``mrr`` symmetric on exit); ``m_re`` (3 x n), ``f_e`` (n,): its rigid-elastic rows of M
    and elastic rows of F, added to; ``uv`` (2, 3, 3, n), ``lvec`` (14, 3), ``lmat`` (3, 3, 3): scratch.
    """
    ne = eta.shape[0]
    m, sx, sxx = par[_P_LM], par[_P_LM + 1], par[_P_LM + 2]
    tb, cb, cc, e2b, zero, omb, avb = lvec[0], lvec[1], lvec[2], lvec[3], lvec[4], lvec[5], lvec[6]
    g0, gb, s1, s1d, gsum, tsum, tmp = lvec[7], lvec[8], lvec[9], lvec[10], lvec[11], lvec[12], lvec[13]
    s2, w2, lin = lmat[0], lmat[1], lmat[2]
    u, vd = uv[0], uv[1]
    _body(frame, t, tb)
    _body(frame, e2, e2b)
    _body(frame, omega, omb)
    _body(frame, avp, avb)
    _body(frame, grav, gb)
    for a in range(3):
        zero[a] = 0.0
        tmp[a] = dpt[a] - base[a]
    _body(frame, tmp, cb)
    for a in range(3):
        tmp[a] = dpt[a] - cpt[a]
    _body(frame, tmp, cc)
    for a in range(3):
        tmp[a] = grav[a] - a_d[a]
    _body(frame, tmp, g0)
    # the deformed link's first and second moments
    for d in range(3):
        s1[d] = sx if d == 0 else 0.0
        s1d[d] = 0.0
        for k in range(ne):
            s1[d] += s_first[d, k] * eta[k]
            s1d[d] += s_first[d, k] * etad[k]
        for c in range(3):
            for k in range(ne):
                row = (3 * d + c) * ne + k
                acc = s_first[3 + c, k] if d == 0 else 0.0
                accd = 0.0
                for z in range(pair_ptr[row], pair_ptr[row + 1]):
                    acc += pair_val[z] * eta[pair_col[z]]
                    accd += pair_val[z] * etad[pair_col[z]]
                u[d, c, k] = acc
                vd[d, c, k] = accd
    for d in range(3):
        y = sxx if d == 0 else 0.0
        for k in range(ne):
            y += s_first[3 + d, k] * eta[k]
        for c in range(3):
            acc = y if c == 0 else 0.0
            accd = 0.0
            for k in range(ne):
                acc += u[d, c, k] * eta[k]
                accd += u[d, c, k] * etad[k]
            s2[d, c] = acc
            w2[d, c] = accd
    # rigid-rigid block: upper triangle, then its mirror
    mrr[0, 0] += _gram(m, s1, s2, tb, cb, tb, cb)
    mrr[0, 1] += _gram(m, s1, s2, tb, cb, tb, cc)
    mrr[0, 2] += _gram(m, s1, s2, tb, cb, e2b, zero)
    mrr[1, 1] += _gram(m, s1, s2, tb, cc, tb, cc)
    mrr[1, 2] += _gram(m, s1, s2, tb, cc, e2b, zero)
    mrr[2, 2] += _gram(m, s1, s2, e2b, zero, e2b, zero)
    for a in range(3):
        for b in range(a):
            mrr[a, b] = mrr[b, a]
    # L = -skew(alpha) - omega omega^T + |omega|^2 I
    om2 = _dot3(omb, omb)
    for i in range(3):
        for j in range(3):
            lin[i, j] = -omb[i] * omb[j] + (om2 if i == j else 0.0)
    lin[0, 1] += avb[2]
    lin[1, 0] -= avb[2]
    lin[0, 2] -= avb[1]
    lin[2, 0] += avb[1]
    lin[1, 2] += avb[0]
    lin[2, 1] -= avb[0]
    # G and T, the rigid rows' forces
    _cross_into(omb, s1d, tmp)
    for i in range(3):
        gsum[i] = m * g0[i] + lin[i, 0] * s1[0] + lin[i, 1] * s1[1] + lin[i, 2] * s1[2] - 2.0 * tmp[i]
    _cross_into(s1, g0, tsum)
    trw = w2[0, 0] + w2[1, 1] + w2[2, 2]
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        ls_kj = lin[k, 0] * s2[0, j] + lin[k, 1] * s2[1, j] + lin[k, 2] * s2[2, j]
        ls_jk = lin[j, 0] * s2[0, k] + lin[j, 1] * s2[1, k] + lin[j, 2] * s2[2, k]
        tsum[i] += ls_kj - ls_jk - 2.0 * (omb[i] * trw - (w2[0, i] * omb[0] + w2[1, i] * omb[1] + w2[2, i] * omb[2]))
    _cross_into(cb, gsum, tmp)
    fr[0] += tb[0] * (tmp[0] + tsum[0]) + tb[1] * (tmp[1] + tsum[1]) + tb[2] * (tmp[2] + tsum[2])
    _cross_into(cc, gsum, tmp)
    fr[1] += tb[0] * (tmp[0] + tsum[0]) + tb[1] * (tmp[1] + tsum[1]) + tb[2] * (tmp[2] + tsum[2])
    fr[2] += _dot3(e2b, tsum)
    # rigid-elastic rows of M and elastic rows of F; (c x S[:, e]) . a = S[:, e] . (a x c)
    tcb, tcc = s1d, tmp  # free now: t x c_0, t x c_1
    _cross_into(tb, cb, tcb)
    _cross_into(tb, cc, tcc)
    for e in range(ne):
        p0 = u[1, 2, e] - u[2, 1, e]  # P[:, e]
        p1 = u[2, 0, e] - u[0, 2, e]
        p2 = u[0, 1, e] - u[1, 0, e]
        sc0, sc1, sc2 = s_first[0, e], s_first[1, e], s_first[2, e]
        pt = tb[0] * p0 + tb[1] * p1 + tb[2] * p2
        m_re[0, e] += tcb[0] * sc0 + tcb[1] * sc1 + tcb[2] * sc2 + pt
        m_re[1, e] += tcc[0] * sc0 + tcc[1] * sc1 + tcc[2] * sc2 + pt
        m_re[2, e] += e2b[0] * p0 + e2b[1] * p1 + e2b[2] * p2
        fl = g0[0] * sc0 + g0[1] * sc1 + g0[2] * sc2
        for c in range(3):
            fl += lin[c, 0] * u[0, c, e] + lin[c, 1] * u[1, c, e] + lin[c, 2] * u[2, c, e]
        fl -= 2.0 * (omb[0] * (vd[1, 2, e] - vd[2, 1, e]) + omb[1] * (vd[2, 0, e] - vd[0, 2, e])
                     + omb[2] * (vd[0, 1, e] - vd[1, 0, e]))
        f_e[e] += fl
    return m * _dot3(dpt, grav) + _dot3(s1, gb)


@njit(cache=True)
def _evaluate_kernel(geo, rods, pair_ptr, pair_col, pair_val, gs_nz, m_ee, kc_ptr, kc_col, kc_val, evecs, par, q, v,
                     tau, do_dynamics, do_constraints, mass, force, phi, phi_q, scalars):
    """Fill M (n x n), F (n,), the chains' gravitational potential ``scalars[0]`` (if ``do_dynamics``) and
    Phi (12,), Phi_q (12 x n) (if ``do_constraints``).

    Only the entries that can be non-zero are written (the diagonal blocks of M, the chain and platform
    columns of Phi_q's rows): the other entries of the outputs must be zero on entry.

    geo (3, 4, 3): per chain u_i, t_i, A_i, r_p u_i;  rods (4, 2): driving link positions and weights,
    intermediate link positions and weights;  pair_ptr, pair_col, pair_val: the driven link's second inertia
    shape integrals S_dc, compressed rows (:func:`_driven_link_inertia`);  gs_nz: the non-zero columns of the
    geometric stiffening's strain rows (:attr:`~flexrobot.fem.geometric.GeometricStiffening.row_nonzeros`);  m_ee (n_e, n_e): the constant elastic mass block;  kc_ptr, kc_col, kc_val (nnz, 2): the stiffness and
    damping matrices (rows compressed, their common non-zeros);  evecs (13 + r, n_e): tip displacement (3),
    tip rotation (3) per coordinate, sum J_p N_t,p, the first inertia shape integrals S_c, S_xc (6), then the r strain rows of the geometric stiffening
    (:class:`flexrobot.fem.geometric.GeometricStiffening`, used if ``par[_P_GS] > 0``);  par: scalars
    (see ``_P_*``).
    """
    ne = m_ee.shape[0]
    nc = 3 + ne
    ps = 3 * nc
    l1, l2, l3 = par[_P_L1], par[_P_L2], par[_P_L3]
    grav = par[_P_G:_P_G + 3]
    jt_sum, it = par[_P_JT], par[_P_IT]

    vec = np.empty((38, 3))  # 3-vector temporaries (views, one allocation)
    e1, e2, n0, cpt, dpt = vec[0], vec[1], vec[2], vec[3], vec[4]
    r, dr, omega, avp, a_d = vec[5], vec[6], vec[7], vec[8], vec[9]
    vp, gv, tmp, tmp2, fr = vec[10], vec[11], vec[12], vec[13], vec[14]
    att, a5, a4, a4b, ubt = vec[15], vec[16], vec[17], vec[18], vec[19]
    rho_t, tip, fa5, rgm = vec[20], vec[21], vec[22], vec[23]
    lvec = vec[24:]  # the driven link's (_driven_link_inertia)
    uv = np.empty((2, 3, 3, ne))
    gs_scratch = np.empty(max(1, int(par[_P_GS + 3])))  # the geometric stiffening's slopes of one element
    mat = np.empty((10, 3, 3))  # 3x3 temporaries
    frame = mat[0]  # columns d, y = e2 x d, e2
    jac = mat[1]  # rows: the three rigid columns j_0, j_1, j_2 of the tip's Jacobian
    mrr, inertia, rot, rg, gmat = mat[2], mat[3], mat[4], mat[5], mat[6]
    lmat = mat[7:]

    if do_constraints:
        alpha = q[ps + 3:ps + 6]
        cardan_rotation_into(alpha, rot)
        cardan_rate_matrix_into(alpha, gmat)
        for i in range(3):
            for j in range(3):
                rg[i, j] = rot[i, 0] * gmat[0, j] + rot[i, 1] * gmat[1, j] + rot[i, 2] * gmat[2, j]
    epot = 0.0

    for ch in range(3):
        o = ch * nc
        u, t, base = geo[ch, 0], geo[ch, 1], geo[ch, 2]
        th1, th2, th3 = q[o], q[o + 1], q[o + 2]
        beta = th1 + th2
        c1, s1, cb, sb = np.cos(th1), np.sin(th1), np.cos(beta), np.sin(beta)
        c3, s3 = np.cos(th3), np.sin(th3)
        for k in range(3):
            zk = 1.0 if k == 2 else 0.0
            e1[k] = c1 * u[k] - s1 * zk
            e2[k] = cb * u[k] - sb * zk
            n0[k] = -sb * u[k] - cb * zk
            frame[k, 0] = c3 * n0[k] + s3 * t[k]
            frame[k, 1] = c3 * t[k] - s3 * n0[k]
            frame[k, 2] = e2[k]
            cpt[k] = base[k] + l1 * e1[k]
            dpt[k] = cpt[k] + l2 * e2[k]
        eta = q[o + 3:o + nc]

        if do_dynamics:
            etad = v[o + 3:o + nc]
            w1, wb, w3 = v[o], v[o] + v[o + 1], v[o + 2]
            for a in range(3):
                fr[a] = 0.0
                for b in range(3):
                    mrr[a, b] = 0.0
                for b in range(ne):
                    mass[o + a, o + 3 + b] = 0.0
            for b in range(ne):
                force[o + 3 + b] = 0.0

            # driving link (rigid rod): r = A_i + x e1
            for k in range(rods.shape[1]):
                x, w = rods[0, k], rods[1, k]
                for a in range(3):
                    dr[a] = x * e1[a]
                    vp[a] = -x * w1 * w1 * e1[a]
                    gv[a] = grav[a] - vp[a]
                _cross_into(t, dr, tmp)
                mrr[0, 0] += w * _dot3(tmp, tmp)
                fr[0] += w * _dot3(tmp, gv)
                epot -= w * (_dot3(base, grav) + _dot3(dr, grav))
            # intermediate link (rigid rod): r = C_i + x e2
            for k in range(rods.shape[1]):
                x, w = rods[2, k], rods[3, k]
                for a in range(3):
                    dr[a] = l1 * e1[a] + x * e2[a]
                    tmp2[a] = x * e2[a]
                    vp[a] = -l1 * w1 * w1 * e1[a] - x * wb * wb * e2[a]
                    gv[a] = grav[a] - vp[a]
                _cross_into(t, dr, tmp)
                _cross_into(t, tmp2, r)
                mrr[0, 0] += w * _dot3(tmp, tmp)
                mrr[0, 1] += w * _dot3(tmp, r)
                mrr[1, 1] += w * _dot3(r, r)
                fr[0] += w * _dot3(tmp, gv)
                fr[1] += w * _dot3(r, gv)
                epot -= w * (_dot3(base, grav) + _dot3(dr, grav))

            # driven link: r = D_i + rho, rho = A (x_bar + N_p eta), from its inertia shape integrals
            for a in range(3):
                omega[a] = wb * t[a] + w3 * e2[a]
                avp[a] = w3 * wb * n0[a]
                a_d[a] = -l1 * w1 * w1 * e1[a] - l2 * wb * wb * e2[a]
            epot -= _driven_link_inertia(evecs[_SHAPE_ROW:_GS_ROW], pair_ptr, pair_col, pair_val, par, frame, t, e2, base, cpt, dpt, omega, avp,
                                         a_d, grav, eta, etad, mrr, fr, mass[o:o + 3, o + 3:o + nc],
                                         force[o + 3:o + nc], uv, lvec, lmat)
            # rotary inertia of the sections: torsion (spin s3 beta_dot + N_t eta_dot) and transverse
            twist = evecs[6]
            s_sum = jt_sum * s3 * wb
            for b in range(ne):
                s_sum += twist[b] * etad[b]
            rate = c3 * w3 * wb
            for a in range(2):
                for b in range(2):
                    mrr[a, b] += s3 * s3 * jt_sum + it * c3 * c3
                fr[a] -= rate * s3 * jt_sum + c3 * w3 * s_sum - 2.0 * it * c3 * s3 * w3 * wb
            mrr[2, 2] += it
            fr[2] += c3 * wb * s_sum - it * c3 * s3 * wb * wb
            for b in range(ne):
                mass[o, o + 3 + b] += s3 * twist[b]
                mass[o + 1, o + 3 + b] += s3 * twist[b]
                force[o + 3 + b] -= rate * twist[b]

            # elastic and Rayleigh damping forces (constant matrices in the floating frame)
            for a in range(ne):
                s = 0.0
                for z in range(kc_ptr[a], kc_ptr[a + 1]):
                    b = kc_col[z]
                    s += kc_val[z, 0] * eta[b] + kc_val[z, 1] * etad[b]
                force[o + 3 + a] -= s
            # geometric stiffening: the nonlinear part of the axial strain energy (fem/geometric.py)
            if ne and par[_P_GS] > 0.0:
                strain_rows, gs_par = evecs[_GS_ROW:], par[_P_GS:_P_GS + 4]
                for e in range(int(par[_P_GS + 2])):
                    element_force_into(strain_rows, gs_nz, gs_par, eta, force[o + 3:o + nc], -1.0, e, gs_scratch)
            # joint friction and drive torque
            fr[0] -= par[_P_VD] * v[o]
            if par[_P_CD] > 0.0:
                fr[0] -= par[_P_CD] * np.tanh(v[o] / par[_P_CS])
            fr[1] -= par[_P_VP] * v[o + 1]
            fr[2] -= par[_P_VP] * v[o + 2]
            fr[0] += tau[ch]

            for a in range(3):
                force[o + a] = fr[a]
                for b in range(3):
                    mass[o + a, o + b] = mrr[a, b]
                for b in range(ne):
                    mass[o + 3 + b, o + a] = mass[o + a, o + 3 + b]
            for a in range(ne):
                for b in range(ne):
                    mass[o + 3 + a, o + 3 + b] = m_ee[a, b]

        if do_constraints:
            ubt[0], ubt[1], ubt[2] = l3, 0.0, 0.0
            r0, r1 = 0.0, 0.0
            for b in range(ne):
                ubt[0] += evecs[0, b] * eta[b]
                ubt[1] += evecs[1, b] * eta[b]
                ubt[2] += evecs[2, b] * eta[b]
                r0 += evecs[3, b] * eta[b]
                r1 += evecs[4, b] * eta[b]
            a4b[0], a4b[1], a4b[2] = r1, -r0, 1.0  # (e_z + theta x e_z)
            for a in range(3):
                rho_t[a] = frame[a, 0] * ubt[0] + frame[a, 1] * ubt[1] + frame[a, 2] * ubt[2]
                a4[a] = frame[a, 0] * a4b[0] + frame[a, 1] * a4b[1] + frame[a, 2] * a4b[2]
                tip[a] = dpt[a] + rho_t[a]
                att[a] = rot[a, 0] * geo[ch, 3, 0] + rot[a, 1] * geo[ch, 3, 1] + rot[a, 2] * geo[ch, 3, 2]
                a5[a] = rot[a, 0] * t[0] + rot[a, 1] * t[1] + rot[a, 2] * t[2]
            row = CLOSURE_PER_CHAIN * ch
            for a in range(3):
                phi[row + a] = tip[a] - q[ps + a] - att[a]
            phi[row + 3] = _dot3(a4, a5)
            for a in range(3):
                dr[a] = tip[a] - base[a]
                tmp2[a] = tip[a] - cpt[a]
            _cross_into(t, dr, jac[0])
            _cross_into(t, tmp2, jac[1])
            _cross_into(e2, rho_t, jac[2])
            for a in range(3):
                for k in range(3):
                    phi_q[row + a, o + k] = jac[k, a]
                for b in range(ne):
                    phi_q[row + a, o + 3 + b] = (frame[a, 0] * evecs[0, b] + frame[a, 1] * evecs[1, b]
                                                 + frame[a, 2] * evecs[2, b])
                for b in range(3):
                    phi_q[row + a, ps + b] = -1.0 if a == b else 0.0
            _cross_into(t, a4, tmp)
            hooke_beta = _dot3(tmp, a5)
            phi_q[row + 3, o] = hooke_beta
            phi_q[row + 3, o + 1] = hooke_beta
            _cross_into(e2, a4, tmp)
            phi_q[row + 3, o + 2] = _dot3(tmp, a5)
            for b in range(3):
                fa5[b] = frame[0, b] * a5[0] + frame[1, b] * a5[1] + frame[2, b] * a5[2]
            for b in range(ne):
                phi_q[row + 3, o + 3 + b] = fa5[0] * evecs[4, b] - fa5[1] * evecs[3, b]
            phi_q[row + 3, ps:ps + 3] = 0.0
            # d(R r)/d alpha = -skew(R r) R G, so the gap's derivative is +skew(R r) R G
            _cross_into(a5, a4, tmp)
            for m in range(3):
                for a in range(3):
                    rgm[a] = rg[a, m]
                _cross_into(att, rgm, tmp2)  # skew(att) @ rg[:, m]
                for a in range(3):
                    phi_q[row + a, ps + 3 + m] = tmp2[a]
                phi_q[row + 3, ps + 3 + m] = _dot3(tmp, rgm)

    if do_dynamics:
        scalars[0] = epot
        for a in range(3):
            for b in range(3):
                inertia[a, b] = par[_P_IP + 3 * a + b]
        platform_dynamics_into(par[_P_MP], inertia, grav, q[ps + 3:ps + 6],
                               v[ps + 3:ps + 6], mass, force, ps)


@njit(cache=True)
def elastic_tangent_stiffness_kernel(kc_ptr, kc_col, kc_val, evecs, gs_nz, par, q, tk):
    """Write each chain's elastic block of K_t(q) = -dF_elastic/dq into ``tk`` (n x n; other entries left
    untouched): the driven link's elastic stiffness K (constant in the floating frame) plus, with geometric
    stiffening (``par[_P_GS] > 0``), its Hessian K_g(eta) (:func:`~flexrobot.fem.geometric.geometric_tangent_into`:
    the axial force times the classical geometric stiffness plus the stretching terms). The one definition of
    the iteration matrix's stiffness: :meth:`RobotModel.tangent_stiffness_into` and the compiled step loop call it.
    """
    ne = kc_ptr.shape[0] - 1
    nc = 3 + ne
    for ch in range(3):
        o = ch * nc + 3
        for a in range(ne):
            for b in range(ne):
                tk[o + a, o + b] = 0.0
            for z in range(kc_ptr[a], kc_ptr[a + 1]):
                tk[o + a, o + kc_col[z]] = kc_val[z, 0]
        if ne and par[_P_GS] > 0.0:
            geometric_tangent_into(evecs[_GS_ROW:], gs_nz, par[_P_GS:_P_GS + 4], q[o:o + ne], tk[o:o + ne, o:o + ne])


@njit(cache=True)
def tangent_stiffness_damping_kernel(kc_ptr, kc_col, kc_val, evecs, gs_nz, par, q, v, tk, tc):
    """Fill K_t and C_t (n x n, zero outside the chains' diagonal blocks on entry) of the Newton iteration
    matrix at (q, v): per chain the elastic tangent stiffness (:func:`elastic_tangent_stiffness_kernel`,
    with the geometric stiffening), the link's Rayleigh damping, the joints' viscous friction and the slope
    of the drive's smoothed Coulomb friction c_d tanh(omega / omega_s), d/d omega = (c_d / omega_s)
    (1 - tanh^2(omega / omega_s)).

    The iteration matrix only steers Newton's convergence, not its solution.
    """
    elastic_tangent_stiffness_kernel(kc_ptr, kc_col, kc_val, evecs, gs_nz, par, q, tk)
    ne = kc_ptr.shape[0] - 1
    nc = 3 + ne
    for ch in range(3):
        o = ch * nc
        for a in range(ne):
            for z in range(kc_ptr[a], kc_ptr[a + 1]):
                tc[o + 3 + a, o + 3 + kc_col[z]] = kc_val[z, 1]
        slope = 0.0
        if par[_P_CD] > 0.0:
            th = np.tanh(v[o] / par[_P_CS])
            slope = par[_P_CD] / par[_P_CS] * (1.0 - th * th)
        tc[o, o] = par[_P_VD] + slope
        tc[o + 1, o + 1] = par[_P_VP]
        tc[o + 2, o + 2] = par[_P_VP]


@njit(cache=True)
def _evaluate_batch_kernel(geo, rods, pair_ptr, pair_col, pair_val, gs_nz, m_ee, kc_ptr, kc_col, kc_val, evecs, par, qs,
                           vs,
                           taus, masses, forces):
    """masses[k], forces[k] = M(qs[k]), F(qs[k], vs[k]) + B taus[k] for every row k (:func:`_evaluate_kernel`)."""
    nk = CLOSURE_PER_CHAIN * 3
    phi, phi_q, scalars = np.zeros(nk), np.zeros((nk, 0)), np.zeros(1)
    for k in range(qs.shape[0]):
        _evaluate_kernel(geo, rods, pair_ptr, pair_col, pair_val, gs_nz, m_ee, kc_ptr, kc_col, kc_val, evecs, par,
                         qs[k], vs[k], taus[k], True, False, masses[k], forces[k], phi, phi_q, scalars)


@njit(cache=True)
def axial_forces_kernel(evecs, gs_nz, par, q, n_chain, out):
    """out[ch, e] = axial force N_e (N) of element e of chain ch's driven link at q (geometric stiffening on)."""
    for ch in range(3):
        axial_forces_into(evecs[_GS_ROW:], gs_nz, par[_P_GS:_P_GS + 4], q[ch * n_chain + 3:(ch + 1) * n_chain], out[ch])


@njit(cache=True)
def axial_forces_moved(now, record, tol):
    """True if an axial force in ``now`` differs from ``record`` (both 3 x elements, N) by more than ``tol``
    (N), or ``record`` holds NaN."""
    for ch in range(now.shape[0]):
        for e in range(now.shape[1]):
            if not abs(now[ch, e] - record[ch, e]) <= tol:
                return True
    return False


class RobotData:
    """Preallocated outputs of :meth:`RobotModel.evaluate` (the mutable half of the Model/Data split).

    Parameters
    ----------
    n : int
        Number of coordinates.
    n_closure : int
        Closure constraint rows (12 for the robot), filled by the kernel.
    extra_rows : int
        Further constraint rows after them, left to the caller (e.g. the rows of prescribed drives, set once).

    Attributes
    ----------
    mass : ndarray (n, n)
        M(q).
    force : ndarray (n,)
        F(q, q_dot) + B tau.
    phi : ndarray (n_closure + extra_rows,)
        Closure residual.
    phi_q : ndarray (n_closure + extra_rows, n)
        Its Jacobian.

    Examples
    --------
    >>> data = RobotData(87, 12, extra_rows=3)
    >>> data.mass.shape, data.phi_q.shape
    ((87, 87), (15, 87))
    """

    def __init__(self, n: int, n_closure: int, extra_rows: int = 0):
        self.mass = np.zeros((n, n))
        self.force = np.zeros(n)
        self.phi = np.zeros(n_closure + extra_rows)
        self.phi_q = np.zeros((n_closure + extra_rows, n))
        self.scalars = np.zeros(1)

    @property
    def gravity_potential_J(self) -> float:
        """The links' gravitational potential (J, platform excluded) of the last evaluation.

        Examples
        --------
        >>> RobotData(87, 12).gravity_potential_J   # nothing evaluated yet
        0.0
        """
        return float(self.scalars[0])


def _as_vector(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64)


@njit(cache=True)
def strain_energy_kernel(q, starts, n_elastic, stiffness, rows, nonzeros, parameters, geometric):
    """The driven links' strain energy (J): per chain 1/2 eta^T K eta (+ the geometric part when ``geometric``),
    eta = q[start:start + n_elastic], the sum of :meth:`FlexibleLinkModel.strain_energy_J` over the chains in one
    call (the same terms, summed in the same order as q @ K @ q)."""
    u = 0.0
    for start in starts:
        eta = q[start:start + n_elastic]
        linear = 0.0
        for k in range(n_elastic):
            w = 0.0
            for j in range(n_elastic):
                w += eta[j] * stiffness[j, k]
            linear += w * eta[k]
        link = 0.5 * linear
        if geometric:
            link += geometric_energy(rows, nonzeros, parameters, np.ascontiguousarray(eta))
        u += link
    return u


@dataclass(frozen=True, eq=False)
class RobotModel:
    """Constant description of the robot's equations (built once from a configuration: :meth:`from_config`).

    Attributes
    ----------
    config : RobotConfig
        The robot it was built from.
    rigid : bool
        Rigid driven links (no elastic coordinates).
    link : FlexibleLinkModel
        The driven link (beam elements or modes; a rigid rod's model if ``rigid``).
    driving, intermediate : RodModel
        The rigid driving and intermediate links.
    platform : PlatformModel
        The platform with its payload.
    gravity : ndarray (3,)
        Gravity acceleration (m/s^2).
    radial, tangential : ndarray (3, 3)
        Per chain the unit vectors u_i and t_i of its base frame.
    base : ndarray (3, 3)
        Per chain the base joint A_i (m).
    attach : ndarray (3, 3)
        Per chain the platform attachment r_p u_i in platform coordinates (m).

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> model = RobotModel.from_config(default_config())
    >>> model.n_coordinates, model.n_closure, model.rigid   # 3 chains x (3 joints + 24 elastic) + 6
    (87, 12, False)
    """

    config: object
    rigid: bool
    link: FlexibleLinkModel
    driving: RodModel
    intermediate: RodModel
    platform: PlatformModel
    gravity: np.ndarray
    radial: np.ndarray      # (3 chains, 3) u_i
    tangential: np.ndarray  # (3 chains, 3) t_i
    base: np.ndarray        # (3 chains, 3) A_i
    attach: np.ndarray      # (3 chains, 3) r_p u_i in platform coordinates
    _sizes: tuple = field(init=False, repr=False, compare=False)
    _drive_index: np.ndarray = field(init=False, repr=False, compare=False)
    _kernel_data: tuple = field(init=False, repr=False, compare=False)
    _strain_energy_terms: tuple = field(init=False, repr=False, compare=False)
    _scratch: RobotData = field(init=False, repr=False, compare=False)
    _memo: list = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        ne = self.link.n_coordinates
        object.__setattr__(self, "_sizes", (ne, 3 + ne, 3 * (3 + ne) + 6))
        object.__setattr__(self, "_drive_index", np.arange(3) * (3 + ne))
        object.__setattr__(self, "_kernel_data", self._build_kernel_data())
        geo = self.link.geometric
        object.__setattr__(self, "_strain_energy_terms", (
            np.array([sl.start for sl in self.elastic_slices()], dtype=np.int64), ne,
            np.ascontiguousarray(self.link.stiffness, dtype=float), np.zeros((1, 1)) if geo is None else geo.rows,
            np.zeros((1, 1), dtype=np.int64) if geo is None else geo.row_nonzeros,
            np.zeros(4) if geo is None else geo.parameters, geo is not None))
        # placeholders for the outputs a wrapper does not ask the kernel for (never written), and its scalars
        object.__setattr__(self, "_scratch", RobotData(0, 0))
        # [(q bytes, Phi, Phi_q)] of the last evaluation that computed the constraints: the integrator and
        # the run loop ask for M, F, Phi and Phi_q at the same q one after the other
        object.__setattr__(self, "_memo", [None])

    @classmethod
    def from_config(cls, config, rigid: bool = False) -> "RobotModel":
        """The model of a robot configuration.

        Parameters
        ----------
        config : RobotConfig
            The robot (geometry, masses, driven-link FE mesh, friction, payload).
        rigid : bool
            Rigid driven links (no elastic coordinates).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> RobotModel.from_config(default_config(), rigid=True).n_coordinates   # 3 chains x 3 joints + 6
        15
        """
        chains = chains_from_config(config)
        link = rigid_driven_link(config) if rigid else FlexibleLinkModel.from_config(config)
        return cls(
            config=config,
            rigid=rigid,
            link=link,
            driving=RodModel(config.driving_link.mass_kg, config.driving_link.length_m),
            intermediate=RodModel(config.intermediate_link.mass_kg, config.intermediate_link.length_m),
            platform=PlatformModel.from_config(config),
            gravity=config.gravity,
            radial=np.array([c.u for c in chains]),
            tangential=np.array([c.t for c in chains]),
            base=np.array([c.base_point for c in chains]),
            attach=np.array([c.platform_point for c in chains]),
        )

    def _build_kernel_data(self) -> tuple:
        """The constant arrays of :func:`_evaluate_kernel`."""
        link, ne = self.link, self.link.n_coordinates
        geo = np.ascontiguousarray(np.stack((self.radial, self.tangential, self.base, self.attach), axis=1),
                                   dtype=np.float64)
        rods = np.array([self.driving.positions_m, self.driving.weights_kg,
                         self.intermediate.positions_m, self.intermediate.weights_kg], dtype=np.float64)
        scalars, s_first, second = link.inertia_shape_integrals()
        pairs = np.transpose(second, (0, 1, 3, 2)).reshape(9 * ne, ne)  # rows (3 d + c) n + k, columns j
        rows, cols = np.nonzero(pairs)
        pair_ptr = np.searchsorted(rows, np.arange(9 * ne + 1)).astype(np.int64)
        pair_col, pair_val = cols.astype(np.int64), np.ascontiguousarray(pairs[rows, cols], dtype=np.float64)
        n_disp = np.asarray(link.n_disp, dtype=np.float64)
        # constant elastic-elastic block: sum m_p N_p^T N_p + sum J_p N_t,p^T N_t,p (= link.mass)
        m_ee = (np.einsum("p,pia,pib->ab", link.mass_weight_kg, n_disp, n_disp)
                + np.einsum("p,pa,pb->ab", link.twist_weight_kg_m2, link.n_twist, link.n_twist))
        m_ee = np.ascontiguousarray(0.5 * (m_ee + m_ee.T), dtype=np.float64).reshape(ne, ne)
        k_ee = np.asarray(link.stiffness, dtype=np.float64).reshape(ne, ne)
        c_ee = np.asarray(link.damping, dtype=np.float64).reshape(ne, ne)
        rows, cols = np.nonzero((k_ee != 0.0) | (c_ee != 0.0))
        kc_ptr = np.searchsorted(rows, np.arange(ne + 1)).astype(np.int64)
        kc_col = cols.astype(np.int64)
        kc_val = np.ascontiguousarray(np.column_stack((k_ee[rows, cols], c_ee[rows, cols])), dtype=np.float64)
        gs = link.geometric
        strain_rows = np.zeros((0, ne)) if gs is None else gs.rows
        gs_nz = np.zeros((0, 1), dtype=np.int64) if gs is None else gs.row_nonzeros
        evecs = np.ascontiguousarray(np.vstack((link.tip_disp, link.tip_rot,
                                                (link.twist_weight_kg_m2 @ link.n_twist).reshape(1, ne),
                                                s_first.reshape(6, ne), strain_rows)), dtype=np.float64)
        fr = self.config.friction
        par = np.zeros(_N_PAR)
        par[_P_L1], par[_P_L2], par[_P_L3] = self.driving.length_m, self.intermediate.length_m, link.length_m
        par[_P_MP] = self.platform.mass_kg
        par[_P_JT] = float(np.sum(link.twist_weight_kg_m2))
        par[_P_IT] = link.transverse_rotary_inertia_kg_m2
        par[_P_VD], par[_P_CD] = fr.drive_viscous_Nm_s_rad, fr.drive_coulomb_Nm
        par[_P_CS], par[_P_VP] = fr.coulomb_smoothing_rad_s, fr.passive_viscous_Nm_s_rad
        par[_P_G:_P_G + 3] = self.gravity
        par[_P_IP:_P_IP + 9] = np.asarray(self.platform.inertia_kg_m2, dtype=float).ravel()
        if gs is not None:
            par[_P_GS:_P_GS + 4] = gs.parameters
        par[_P_LM:_P_LM + 3] = scalars
        return (geo, rods, pair_ptr, pair_col, pair_val, gs_nz, m_ee, kc_ptr, kc_col, kc_val, evecs, par, np.zeros(3))

    # -- sizes and indices ------------------------------------------------------------------------
    @property
    def n_elastic(self) -> int:
        """Elastic coordinates per chain.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.n_elastic   # 4 beam elements, 6 DOFs per node, the clamped root removed
        24
        """
        return self._sizes[0]

    @property
    def n_chain(self) -> int:
        """Coordinates per chain: theta_1, theta_2, theta_3 and the elastic ones.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.n_chain
        27
        """
        return self._sizes[1]

    @property
    def n_coordinates(self) -> int:
        """Number n of coordinates q: three chains, the platform centre and its Cardan angles.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.n_coordinates == 3 * model.n_chain + 6
        True
        """
        return self._sizes[2]

    @property
    def n_closure(self) -> int:
        """Closure constraints: per chain the tip-to-platform gap (3) and the Hooke condition (1).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.n_closure
        12
        """
        return 3 * CLOSURE_PER_CHAIN

    @property
    def drive_indices(self) -> np.ndarray:
        """Index of theta_i1 in q for each chain.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.drive_indices
        array([ 0, 27, 54])
        """
        return self._drive_index.copy()

    @property
    def platform_slice(self) -> slice:
        """Where the platform centre P (m) is in q.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.platform_slice
        slice(81, 84, None)
        """
        return slice(3 * self.n_chain, 3 * self.n_chain + 3)

    @property
    def rotation_slice(self) -> slice:
        """Where the platform's Cardan angles alpha (rad) are in q.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.rotation_slice
        slice(84, 87, None)
        """
        return slice(3 * self.n_chain + 3, 3 * self.n_chain + 6)

    @property
    def kernel_data(self) -> tuple:
        """The constant arrays of :func:`_evaluate_kernel` (its first 12 arguments, then a zero tau), in its order.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> len(model.kernel_data)
        13
        """
        return self._kernel_data

    @property
    def block_bounds(self) -> np.ndarray:
        """[number of blocks, first index of each block..., n]: the diagonal blocks of M, K_t and C_t (one
        per chain, then the platform's six coordinates).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.block_bounds
        array([ 4,  0, 27, 54, 81, 87])
        """
        nc, n = self.n_chain, self.n_coordinates
        return np.array([4, 0, nc, 2 * nc, 3 * nc, n], dtype=np.int64)

    def elastic_slices(self):
        """Where each chain's elastic coordinates eta are in q.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.elastic_slices()[0]
        slice(3, 27, None)
        """
        return [slice(i * self.n_chain + 3, (i + 1) * self.n_chain) for i in range(3)]

    # -- evaluation -------------------------------------------------------------------------------
    def workspace(self, extra_rows: int = 0) -> RobotData:
        """New preallocated buffers for :meth:`evaluate` (allocate once, reuse every step).

        Parameters
        ----------
        extra_rows : int
            Further constraint rows after the closure's 12, which :meth:`evaluate` leaves untouched.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.workspace(extra_rows=3).phi.shape
        (15,)
        """
        return RobotData(self.n_coordinates, self.n_closure, extra_rows)

    def evaluate(self, q, v=None, tau=None, out: RobotData | None = None, dynamics: bool = True,
                 constraints: bool = True) -> RobotData:
        """M, F and Phi, Phi_q in one pass of the compiled kernel, written into ``out`` and returned.

        Parameters
        ----------
        q : array_like (n,)
            Coordinates.
        v : array_like (n,), optional
            Their rates q_dot (None: as ``q``, only meaningful with ``dynamics=False``).
        tau : array_like (3,), optional
            Drive torques (N m, about +t_i) included in F; None: 0.
        out : RobotData, optional
            A :meth:`workspace` to write into; new if None.
        dynamics : bool
            Compute M and F.
        constraints : bool
            Compute Phi and Phi_q.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> import numpy as np
        >>> from flexrobot.kinematics import Kinematics
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> q = model.rigid_coordinates(Kinematics(default_config()).inverse(p), p)
        >>> data = model.evaluate(q, np.zeros(model.n_coordinates))
        >>> bool(np.abs(data.phi).max() < 1e-12), data.mass.shape   # the rigid IK closes the loops
        (True, (87, 87))
        """
        if out is None:
            out = self.workspace()
        self._run_kernel(_as_vector(q), v, tau, dynamics, constraints, out.mass, out.force, out.phi, out.phi_q,
                         out.scalars)
        return out

    def _run_kernel(self, q, v, tau, dynamics, constraints, mass, force, phi, phi_q, scalars):
        kd = self._kernel_data
        v = q if v is None else _as_vector(v)
        tau = kd[12] if tau is None else _as_vector(tau)
        _evaluate_kernel(kd[0], kd[1], kd[2], kd[3], kd[4], kd[5], kd[6], kd[7], kd[8], kd[9], kd[10], kd[11],
                         q, v, tau, dynamics, constraints, mass, force, phi, phi_q, scalars)

    # -- dynamics ---------------------------------------------------------------------------------
    def mass_matrix_and_forces(self, q, v, tau=None):
        """Mass matrix M(q) (n x n) and force vector F(q, q_dot) + B tau (n,) (paper Eq. 7).

        F holds gravity, quadratic velocity (Coriolis, centrifugal) forces, elastic and Rayleigh damping
        forces of the links, joint friction and the drive torques.

        Parameters
        ----------
        q, v : array_like (n,)
            Coordinates and their rates.
        tau : array_like (3,), optional
            Drive torques (N m, about +t_i); None: 0.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> import numpy as np
        >>> mass, force = model.mass_matrix_and_forces(np.zeros(87), np.zeros(87))
        >>> bool(np.allclose(mass, mass.T)), force.shape
        (True, (87,))
        """
        n, nk = self.n_coordinates, self.n_closure
        mass, force, phi, phi_q = np.zeros((n, n)), np.zeros(n), np.zeros(nk), np.zeros((nk, n))
        q = _as_vector(q)
        self._run_kernel(q, v, tau, True, True, mass, force, phi, phi_q, self._scratch.scalars)
        self._memo[0] = (q.tobytes(), phi, phi_q)  # the constraints at q come with the same pass
        return mass, force

    def mass_matrices_and_forces(self, qs, vs, taus=None):
        """:meth:`mass_matrix_and_forces` for N states at once, one compiled loop over the kernel.

        Parameters
        ----------
        qs, vs : array_like (N, n)
            Coordinates and their rates.
        taus : array_like (N, 3), optional
            Drive torques (N m); None: 0.

        Returns
        -------
        masses : ndarray (N, n, n)
        forces : ndarray (N, n)

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> import numpy as np
        >>> masses, forces = model.mass_matrices_and_forces(np.zeros((2, 87)), np.zeros((2, 87)))
        >>> masses.shape, bool(np.allclose(masses[0], model.mass_matrix_and_forces(np.zeros(87), np.zeros(87))[0]))
        ((2, 87, 87), True)
        """
        qs = np.ascontiguousarray(qs, dtype=np.float64).reshape(-1, self.n_coordinates)
        vs = np.ascontiguousarray(vs, dtype=np.float64).reshape(qs.shape)
        n_s, n = qs.shape
        taus = np.zeros((n_s, 3)) if taus is None else np.ascontiguousarray(taus, dtype=np.float64).reshape(n_s, 3)
        masses, forces = np.zeros((n_s, n, n)), np.zeros((n_s, n))
        _evaluate_batch_kernel(*self._kernel_data[:12], qs, vs, taus, masses, forces)
        return masses, forces

    @property
    def geometric_stiffening(self) -> bool:
        """Whether the driven links have the geometric (axial-force) stiffening (``fem.geometric_stiffening``).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.geometric_stiffening   # on in the paper's robot (SPEC: fem.geometric_stiffening)
        True
        """
        return self.link.geometric is not None

    @property
    def axial_force_elements(self) -> int:
        """Elements with an axial force of their own per driven link (0 without geometric stiffening).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> model.axial_force_elements   # one per beam element
        4
        """
        gs = self.link.geometric
        return 0 if gs is None else int(gs.parameters[2])

    @property
    def tangent_refresh_tol_N(self) -> float:
        """Change of an element's axial force (N) after which the iteration matrix's geometric stiffness is
        refreshed: ``TANGENT_REFRESH_FRACTION`` EI / L_e^2 (inf without geometric stiffening).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> round(model.tangent_refresh_tol_N, 1)
        65.2
        """
        gs = self.link.geometric
        if gs is None:
            return float("inf")
        sec = self.link.mesh.section
        return (TANGENT_REFRESH_FRACTION * sec.elastic_modulus_Pa * min(sec.second_moment_y_m4, sec.second_moment_z_m4)
                / gs.element_length_m**2)

    def tangent_stiffness_into(self, q, out: np.ndarray) -> np.ndarray:
        """Elastic tangent stiffness K_t(q) = -dF_elastic/dq written into ``out`` (n x n), returned.

        Each chain's elastic block is the link's K plus, with geometric stiffening, its Hessian K_g(eta)
        (:func:`elastic_tangent_stiffness_kernel`, the definition the compiled step loop also uses); the other
        entries of ``out`` are left untouched (zero them, or start from :meth:`tangent_stiffness_damping`).

        Parameters
        ----------
        q : array_like (n,)
            Coordinates.
        out : ndarray (n, n)
            Where to write it.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> import numpy as np
        >>> k = model.tangent_stiffness_into(np.zeros(87), np.zeros((87, 87)))
        >>> bool(np.allclose(k[3:27, 3:27], model.link.stiffness))   # at q = 0: the link's K
        True
        """
        kd = self._kernel_data
        elastic_tangent_stiffness_kernel(kd[7], kd[8], kd[9], kd[10], kd[5], kd[11], _as_vector(q), out)
        return out

    def refresh_tangent_stiffness(self, q, out: np.ndarray, axial_N: np.ndarray) -> bool:
        """Keep ``out`` (n x n) at K_t(q) to within a tolerance, for a modified-Newton iteration matrix.

        ``axial_N`` (3 chains x :attr:`axial_force_elements`, the caller's record; NaN at first) holds the
        elements' axial forces at the last refresh. :meth:`tangent_stiffness_into` is called (and True
        returned) only if one of them has changed since by more than :attr:`tangent_refresh_tol_N`; otherwise
        ``out`` is left as it is (so a factorisation of the unchanged elastic blocks can be reused). No-op
        without stiffening.

        Parameters
        ----------
        q : array_like (n,)
            Coordinates.
        out : ndarray (n, n)
            The iteration matrix's stiffness, kept up to date.
        axial_N : ndarray (3, axial_force_elements)
            The axial forces (N) at the last refresh, updated when refreshed.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> import numpy as np
        >>> axial = np.full((3, model.axial_force_elements), np.nan)   # never refreshed
        >>> model.refresh_tangent_stiffness(np.zeros(87), np.zeros((87, 87)), axial), float(axial.max())
        (True, 0.0)
        >>> model.refresh_tangent_stiffness(np.zeros(87), np.zeros((87, 87)), axial)   # nothing moved
        False
        """
        if not self.geometric_stiffening:
            return False
        q = _as_vector(q)
        kd = self._kernel_data
        now = np.empty_like(axial_N)
        axial_forces_kernel(kd[10], kd[5], kd[11], q, self.n_chain, now)
        if not axial_forces_moved(now, axial_N, self.tangent_refresh_tol_N):
            return False
        axial_N[:, :] = now
        self.tangent_stiffness_into(q, out)
        return True

    def tangent_stiffness_damping(self, q=None, v=None):
        """K_t ~ -dF/dq and C_t ~ -dF/dq_dot (n x n) of the Newton iteration matrix, at (q, v) (None: 0).

        Elastic tangent stiffness (with the geometric stiffening at q; at q = 0 it is the link's K), Rayleigh
        damping, viscous friction and the slope of the smoothed Coulomb friction at the drive's velocity
        (:func:`tangent_stiffness_damping_kernel`, the one definition the compiled step loop also calls); the
        other configuration-dependent parts (inertia, gravity) are left out (small against M / (beta h^2) at
        the step sizes used).

        Parameters
        ----------
        q, v : array_like (n,), optional
            Coordinates and their rates (None: zeros).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> k, c = model.tangent_stiffness_damping()
        >>> k.shape, float(c[0, 0])   # the drive's viscous friction (N m s/rad)
        ((87, 87), 0.0)
        """
        n = self.n_coordinates
        k, c = np.zeros((n, n)), np.zeros((n, n))
        q = np.zeros(n) if q is None else _as_vector(q)
        v = np.zeros(n) if v is None else _as_vector(v)
        kd = self._kernel_data
        tangent_stiffness_damping_kernel(kd[7], kd[8], kd[9], kd[10], kd[5], kd[11], q, v, k, c)
        return k, c

    # -- closure constraints ----------------------------------------------------------------------
    def _constraint_data(self, q):
        """(Phi, Phi_q) at q (not to be modified): from the last evaluation if it was at the same q."""
        q = _as_vector(q)
        key = q.tobytes()
        memo = self._memo[0]  # one tuple: read and replaced atomically, never modified
        if memo is not None and memo[0] == key:
            return memo[1], memo[2]
        nk, s = self.n_closure, self._scratch
        phi, phi_q = np.zeros(nk), np.zeros((nk, self.n_coordinates))
        self._run_kernel(q, None, None, False, True, s.mass, s.force, phi, phi_q, s.scalars)
        self._memo[0] = (key, phi, phi_q)
        return phi, phi_q

    def constraints(self, q) -> np.ndarray:
        """Closure residual (12,): per chain the tip-to-platform gap (m, 3) and a4 . a5 (1).

        Parameters
        ----------
        q : array_like (n,)
            Coordinates.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> import numpy as np
        >>> model.constraints(np.zeros(87)).shape
        (12,)
        """
        return self._constraint_data(q)[0].copy()

    def constraint_jacobian(self, q) -> np.ndarray:
        """Phi_q (12 x n) of :meth:`constraints`.

        Parameters
        ----------
        q : array_like (n,)
            Coordinates.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> import numpy as np
        >>> q, dq = np.zeros(87), 1e-7 * np.ones(87)
        >>> fd = (model.constraints(q + dq) - model.constraints(q - dq)) / 2.0
        >>> bool(np.allclose(model.constraint_jacobian(q) @ dq, fd, atol=1e-12))
        True
        """
        return self._constraint_data(q)[1].copy()

    # -- energy and outputs -----------------------------------------------------------------------
    def energy(self, q, v) -> dict:
        """Kinetic, gravitational and strain energy (J), and their sum.

        Parameters
        ----------
        q, v : array_like (n,)
            Coordinates and their rates.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> import numpy as np
        >>> e = model.energy(np.zeros(87), np.zeros(87))
        >>> sorted(e), e["kinetic_J"], e["strain_J"]   # at rest, undeformed
        (['gravity_J', 'kinetic_J', 'strain_J', 'total_J'], 0.0, 0.0)
        """
        data = self.evaluate(q, v, constraints=False)
        q, v = _as_vector(q), _as_vector(v)
        p = q[self.platform_slice]
        potential = data.gravity_potential_J - self.platform.mass_kg * float(self.gravity @ p)
        strain = self.strain_energy_J(q)
        kinetic = 0.5 * float(v @ data.mass @ v)
        return {"kinetic_J": kinetic, "gravity_J": potential, "strain_J": strain,
                "total_J": kinetic + potential + strain}

    def strain_energy_J(self, q) -> float:
        """The driven links' strain energy (J), in compiled code: the sum over the chains of
        :meth:`FlexibleLinkModel.strain_energy_J` (1/2 eta^T K eta, plus the geometric part when the model has it).

        Parameters
        ----------
        q : array_like (n,)
            Coordinates.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> q = np.zeros(87); q[3:27] = 1e-5
        >>> bool(np.isclose(model.strain_energy_J(q), model.link.strain_energy_J(q[3:27])))
        True
        """
        return float(strain_energy_kernel(np.ascontiguousarray(q, dtype=np.float64), *self._strain_energy_terms))

    @property
    def strain_energy_terms(self) -> tuple:
        """The constant arguments of :func:`strain_energy_kernel` after ``q``, in its order (chains' elastic
        starts, their count, K, then the geometric stiffening's rows, row non-zeros, parameters and its switch).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> len(RobotModel.from_config(default_config()).strain_energy_terms)
        7
        """
        return self._strain_energy_terms

    def rigid_coordinates(self, theta: np.ndarray, p: np.ndarray) -> np.ndarray:
        """q for given joint angles and platform centre, no elastic deformation, R_P = I.

        Parameters
        ----------
        theta : array_like (3, 3)
            Joint angles theta_1, theta_2, theta_3 of each chain (rad), e.g. :meth:`Kinematics.inverse`.
        p : array_like (3,)
            Platform centre (m).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> import numpy as np
        >>> q = model.rigid_coordinates(np.ones((3, 3)), np.array([0.1, 0.0, -0.7]))
        >>> q[model.platform_slice], q[model.drive_indices]
        (array([ 0.1,  0. , -0.7]), array([1., 1., 1.]))
        """
        q = np.zeros(self.n_coordinates)
        for i in range(3):
            q[i * self.n_chain:i * self.n_chain + 3] = theta[i]
        q[self.platform_slice] = p
        return q

    def tip_deflection(self, q) -> np.ndarray:
        """Elastic displacement of each driven link's tip in its floating frame (3 chains x 3, m).

        Parameters
        ----------
        q : array_like (n,)
            Coordinates.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RobotModel.from_config(default_config())
        >>> import numpy as np
        >>> model.tip_deflection(np.zeros(87)).shape
        (3, 3)
        """
        if not self.n_elastic:
            return np.zeros((3, 3))
        qc = q[: 3 * self.n_chain].reshape(3, self.n_chain)
        return qc[:, 3:] @ self.link.tip_disp.T
