"""The driven link's M and F from its inertia shape integrals equal the sums over its mass points.

``system._driven_link_inertia`` evaluates the link's sums sum m_p J_p^T J_p and sum m_p J_p^T (g - v_p) from
the inertia shape integrals (Shabana, ch. 5); here they are summed point by point in the global frame, as the
kernel did before (J_p's columns t x (r_p - A_i), t x (r_p - C_i), e2 x rho_p, A N_p; v_p = a_D + alpha x
rho_p + omega x (omega x rho_p) + 2 omega x A N_p eta_dot), at random frames, rates and large deformations
(eta ~ 1 cm, so the quadratic terms in eta count). Observed: agreement to 3.5e-15 of each output's largest
entry (full FE, Craig-Bampton, rigid).
"""

import numpy as np
import pytest

from flexrobot.bodies.flexible_link import FlexibleLinkModel, rigid_driven_link
from flexrobot.config import default_config
from flexrobot.system import RobotModel, _driven_link_inertia

#: relative to each output's largest entry (observed: 3.5e-15 over 20 random states of each case)
TOL = 1e-14


def _point_sums(link, frame, t, e2, base, cpt, dpt, omega, avp, a_d, grav, eta, etad):
    """The sums over the link's points, each point's Jacobian and acceleration written out."""
    ne = eta.size
    mrr, fr, m_re, f_e, pot = np.zeros((3, 3)), np.zeros(3), np.zeros((3, ne)), np.zeros(ne), 0.0
    for x, w, n_p in zip(link.x_m, link.mass_weight_kg, link.n_disp):
        rho = frame @ (np.array([x, 0.0, 0.0]) + n_p @ eta)
        r = dpt + rho
        jac = np.array([np.cross(t, r - base), np.cross(t, r - cpt), np.cross(e2, rho)])
        elastic = frame @ n_p  # (3, ne)
        vp = a_d + np.cross(avp, rho) + np.cross(omega, np.cross(omega, rho)) + 2.0 * np.cross(omega, elastic @ etad)
        gv = grav - vp
        mrr += w * jac @ jac.T
        fr += w * jac @ gv
        m_re += w * jac @ elastic
        f_e += w * elastic.T @ gv
        pot += w * r @ grav
    return mrr, fr, m_re, f_e, pot


def _random_inputs(rng, ne):
    frame, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    frame[:, 0] *= np.sign(np.linalg.det(frame))  # a rotation
    t = rng.normal(size=3)
    t /= np.linalg.norm(t)
    vectors = [0.5 * rng.normal(size=3) for _ in range(4)]  # e2, A_i, C_i, D (m)
    rates = [3.0 * rng.normal(size=3) for _ in range(3)]  # omega, alpha (rad/s, rad/s^2), a_D (m/s^2)
    grav = np.array([0.0, 0.0, -9.81])
    return frame, t, vectors, rates, grav, 1e-2 * rng.normal(size=ne), rng.normal(size=ne)


@pytest.mark.parametrize("elements, modes, rigid", [(4, 0, False), (2, 0, False), (4, 4, False), (4, 0, True)])
def test_shape_integrals_give_the_point_sums(elements, modes, rigid):
    config = default_config().with_fem(elements=elements, modes=modes)
    model = RobotModel.from_config(config, rigid=rigid)
    link = rigid_driven_link(config) if rigid else FlexibleLinkModel.from_config(config)
    kd = model.kernel_data
    ne = model.n_elastic
    rng = np.random.default_rng(elements + 10 * modes)
    for _ in range(5):
        frame, t, (e2, base, cpt, dpt), (omega, avp, a_d), grav, eta, etad = _random_inputs(rng, ne)
        mrr, fr, f_e = np.zeros((3, 3)), np.zeros(3), np.zeros(ne)
        rows = np.zeros((3, ne + 3))  # the kernel writes into a view of M's rows
        # its Python source (py_func): the formula is what is checked here, and a direct call would compile the
        # kernel for this test alone (the compiled kernel runs inside every evaluation of the model's tests)
        pot = _driven_link_inertia.py_func(kd[10][7:13], kd[2], kd[3], kd[4], kd[11], frame, t, e2, base, cpt, dpt, omega,
                                   avp, a_d, grav, eta, etad, mrr, fr, rows[:, 3:], f_e, np.empty((2, 3, 3, ne)),
                                   np.empty((14, 3)), np.empty((3, 3, 3)))
        ref = _point_sums(link, frame, t, e2, base, cpt, dpt, omega, avp, a_d, grav, eta, etad)
        for got, want in zip((mrr, fr, rows[:, 3:], f_e, pot), ref):
            if np.size(want):  # (the rigid link has no elastic rows)
                assert np.abs(np.asarray(got) - want).max() <= TOL * np.abs(want).max()


def test_shape_integrals_hold_the_links_mass_and_centre():
    link = FlexibleLinkModel.from_config(default_config())
    (m, s_x, s_xx), _, _ = link.inertia_shape_integrals()
    length = link.length_m
    assert m == pytest.approx(1.5, rel=1e-12)  # the paper's 1.5 kg link
    assert s_x == pytest.approx(m * length / 2, rel=1e-12)  # uniform: centre at L / 2
    assert s_xx == pytest.approx(m * length**2 / 3, rel=1e-12)  # about its root: m L^2 / 3
