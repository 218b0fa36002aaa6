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
