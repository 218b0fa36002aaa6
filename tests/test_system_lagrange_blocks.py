"""The Lagrange equations of the assembled system checked row block by row block, each at its own scale.

M q_ddot - F must equal d/dt(dT/dq_dot) - dT/dq + dV/dq (paper Eq. 7; T, V from :meth:`RobotModel.energy`,
differentiated by central differences). With 1 cm random elastic offsets the elastic rows carry forces of
~1e6 N while the chains' rigid rows (the drive and passive joint equations) carry 6-11 N and the platform's
~300 N: one tolerance scaled by the largest would leave the rigid-elastic coupling terms of the rigid rows
(Coriolis 2 omega x v_rel, centrifugal, the inertia shape integrals) unchecked. Each block's residual is
compared with the largest term of that block; the finite differences' own error, observed: rigid rows
< 1.5e-7, elastic rows < 3.3e-10, platform < 2.5e-9 of their scales. A halved Coriolis term 2 omega x v_rel
leaves 3e-2 in the rigid rows and 5e-7 in the elastic ones; a wrong sign of the sections' transverse rotary
inertia's gyroscopic term (~1e-5 kg m^2) leaves 7e-7 to 5e-6 in the rigid rows.
"""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.kinematics import Kinematics
from flexrobot.system import RobotModel

#: per block: relative tolerance (2 x the finite differences' error observed over the cases below)
TOLERANCE = {"rigid": 3e-7, "elastic": 7e-10, "platform": 5e-9}


def _blocks(model):
    nc, n = model.n_chain, model.n_coordinates
    out = []
    for i in range(3):
        out.append((f"chain {i + 1} rigid", "rigid", slice(i * nc, i * nc + 3)))
        if model.n_elastic:
            out.append((f"chain {i + 1} elastic", "elastic", slice(i * nc + 3, (i + 1) * nc)))
    out.append(("platform", "platform", slice(3 * nc, n)))
    return out


def _lagrange_terms(model, q, v, acc, eps=1e-6, h=1e-5, eps_v=1.0):
    """The terms of both sides. T is exactly quadratic in q_dot (1/2 q_dot^T M(q) q_dot), so its central
    difference in q_dot is exact for any step: a unit step keeps the rounding error of dT/dq_dot at ~1e-16 T,
    which the time difference (h = 1e-5 s) would otherwise amplify to ~1e-5 of the rigid rows."""
    n = model.n_coordinates
    eye = np.eye(n)

    def kinetic(qq, vv):
        return model.energy(qq, vv)["kinetic_J"]

    def potential(qq):
        e = model.energy(qq, np.zeros(n))
        return e["gravity_J"] + e["strain_J"]

    def dt_dv(qq, vv):
        return np.array([(kinetic(qq, vv + eps_v * e) - kinetic(qq, vv - eps_v * e)) / (2 * eps_v) for e in eye])

    ddt = (dt_dv(q + h * v + 0.5 * h * h * acc, v + h * acc) - dt_dv(q - h * v + 0.5 * h * h * acc, v - h * acc)) / (2 * h)
    dt_dq = np.array([(kinetic(q + eps * e, v) - kinetic(q - eps * e, v)) / (2 * eps) for e in eye])
    dv_dq = np.array([(potential(q + eps * e) - potential(q - eps * e)) / (2 * eps) for e in eye])
    mass, force = model.mass_matrix_and_forces(q, v)
    for s in model.elastic_slices():  # Rayleigh damping is not in T or V
        force[s] += model.link.damping @ v[s]
    return mass @ acc, force, ddt, dt_dq, dv_dq


@pytest.mark.parametrize("rigid,modes,seed", [(True, 0, 0), (False, 0, 0), (False, 2, 0), (False, 0, 5)])
def test_every_row_block_satisfies_the_lagrange_equations_at_its_own_scale(rigid, modes, seed):
    cfg = default_config().with_load(3).with_fem(elements=2, modes=modes)
    model = RobotModel.from_config(cfg, rigid=rigid)
    rng = np.random.default_rng(seed)
    p = np.array([0.05, 0.03, -0.7])
    n = model.n_coordinates
    q = model.rigid_coordinates(Kinematics(cfg).inverse(p), p) + 1e-2 * rng.normal(size=n)
    v, acc = rng.normal(size=n), rng.normal(size=n)
    m_acc, force, ddt, dt_dq, dv_dq = _lagrange_terms(model, q, v, acc)
    residual = (m_acc - force) - (ddt - dt_dq + dv_dq)
    failures = []
    for name, kind, s in _blocks(model):
        scale = max(np.abs(x[s]).max() for x in (m_acc, force, ddt, dt_dq, dv_dq))
        error = np.abs(residual[s]).max() / scale
        if not error < TOLERANCE[kind]:
            failures.append(f"{name}: {error:.2e} of {scale:.3g}")
    assert not failures, failures


def test_the_sections_transverse_rotary_inertia_terms_are_lagrange_of_their_energy():
    """The kernel's terms in the sections' transverse rotary inertia I_t (kg m^2), alone: M and F of the model
    minus M and F with I_t = 0. The driven link of chain i turns at omega = beta_dot t_i + theta3_dot e2 (beta =
    theta1 + theta2); across its axis x = cos th3 n0 + sin th3 t_i that is theta3_dot (along e2) and
    beta_dot cos th3 (along the section's third axis), so T_t = 1/2 I_t (beta_dot^2 cos^2 th3 + theta3_dot^2)
    per chain. Its Lagrange terms (finite differences of T_t) against the difference of the kernel's, at
    theta3 = 0.6 rad, where cos th3 and 1 / cos th3 differ by half (the whole model's Lagrange test above sees
    these ~1e-5 kg m^2 terms only near theta3 = 0, below its rigid rows' tolerance)."""
    from flexrobot.system import _P_IT, _evaluate_kernel

    model = RobotModel.from_config(default_config().with_fem(elements=2))
    n, nc, nk = model.n_coordinates, model.n_chain, model.n_closure
    kd = model.kernel_data
    i_t = kd[11][_P_IT]
    assert i_t > 0.0

    def terms(par, q, v):
        mass, force = np.zeros((n, n)), np.zeros(n)
        _evaluate_kernel(*kd[:11], par, q, v, np.zeros(3), True, False, mass, force, np.zeros(nk),
                         np.zeros((nk, n)), np.zeros(1))
        return mass, force

    rng = np.random.default_rng(3)
    q, v, acc = 0.3 * rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    q[2::nc][:3] = 0.6  # theta3 of each chain
    without = kd[11].copy()
    without[_P_IT] = 0.0
    (m1, f1), (m0, f0) = terms(kd[11], q, v), terms(without, q, v)
    lhs = (m1 - m0) @ acc - (f1 - f0)

    def kinetic(qq, vv):
        return sum(0.5 * i_t * ((vv[o] + vv[o + 1]) ** 2 * np.cos(qq[o + 2]) ** 2 + vv[o + 2] ** 2)
                   for o in (0, nc, 2 * nc))

    eye, h = np.eye(n), 1e-6
    def dt_dv(qq, vv):  # exact: T_t is quadratic in the rates
        return np.array([kinetic(qq, vv + e) - kinetic(qq, vv - e) for e in eye]) / 2.0
    ddt = (dt_dv(q + h * v + 0.5 * h * h * acc, v + h * acc) - dt_dv(q - h * v + 0.5 * h * h * acc, v - h * acc)) / (2 * h)
    dt_dq = np.array([kinetic(q + h * e, v) - kinetic(q - h * e, v) for e in eye]) / (2 * h)
    rhs = ddt - dt_dq
    scale = np.abs(rhs).max()
    assert scale > 1e-6  # the terms are there (I_t ~ 1e-5 kg m^2, rates ~ 1 rad/s)
    # observed 1.05e-10 of the terms' 4.3e-4 (the time difference's rounding); 1 / cos th3 for cos th3 in the
    # gyroscopic term leaves 0.33 of the scale, its sign flipped 1.4
    assert np.abs(lhs - rhs).max() < 3e-10 * scale, (lhs[:3], rhs[:3])
