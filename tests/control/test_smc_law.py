"""The sliding-mode and computed-torque laws against their closed-form error dynamics on the stand-in plant.

The plant is the nominal model itself (no gravity mismatch, no friction mismatch), so with the paper's law
tau = tau_0 - M0 (c e_dot + k1 sig(s) + k2 s) the sliding variable obeys s_dot = -k1 sig(s) - k2 s exactly
(up to the zero-order hold at 10 kHz): with k1 = 0, s(t) = s0 exp(-k2 t) and the error has the poles -c and
-k2; with k2 = 0, ||s|| falls at the rate k1 (finite-time reaching); in the boundary layer the decay rate is
k2 + k1 / phi. The stand-in's inertia (about 0.4 kg m^2, coupled) is far from the identity, so a law that
forgets M0 (or uses it wrongly) misses these rates by a factor ~2.5. Computed torque with the model at the
measured state gives e_ddot + kd e_dot + kp e = 0.
"""

import numpy as np
import pytest

from flexrobot.control.ctc import ComputedTorqueController
from flexrobot.control.sliding_mode import SlidingModeController
from flexrobot.errors import FlexrobotError

RATE_HZ = 10000.0
C_1_S, K2_1_S = 15.0, 40.0
S0 = np.array([0.3, -0.2, 0.25])  # rad/s
#: relative tolerance of the closed forms: the zero-order hold costs about k2 T / 2 = 0.2 % (observed 0.1-0.25 %)
TOL = 4e-3
E0 = np.array([0.01, -0.02, 0.015])  # rad


def _run(standin, controller, e0, e_dot0, t_end_s, plant_model=None):
    ref = controller.reference
    theta_d, theta_d_dot, _ = ref.joint(0.0)
    plant = standin.Plant(plant_model or controller.model)
    out = standin.run(controller, plant, t_end_s, theta_d + e0, theta_d_dot + e_dot0, substeps=1)
    joint = [ref.joint(t) for t in out["t_s"]]
    e = out["theta"] - np.array([j[0] for j in joint])
    e_dot = out["theta_dot"] - np.array([j[1] for j in joint])
    return out["t_s"], e, e_dot


def _smc(standin, **kw):
    model = standin.Model(viscous_Nm_s_rad=0.0, gravity_depends_on_angle=False)
    return SlidingModeController(standin.AnalyticReference(), model, control_rate_hz=RATE_HZ, **kw)


def test_sliding_variable_decays_at_k2_and_the_error_has_the_poles_c_and_k2(standin):
    smc = _smc(standin, c_1_s=C_1_S, k1_rad_s2=0.0, k2_1_s=K2_1_S)
    # off the surface, e(0) = 0: s = s0 exp(-k2 t), e = s0 (exp(-c t) - exp(-k2 t)) / (k2 - c)
    t, e, e_dot = _run(standin, smc, np.zeros(3), S0, 0.2)
    s = e_dot + C_1_S * e
    np.testing.assert_allclose(s, np.outer(np.exp(-K2_1_S * t), S0), rtol=0, atol=TOL * np.abs(S0).max())
    expected = np.outer((np.exp(-C_1_S * t) - np.exp(-K2_1_S * t)) / (K2_1_S - C_1_S), S0)
    np.testing.assert_allclose(e, expected, rtol=0, atol=TOL * np.abs(expected).max())
    # on the surface, s(0) = 0: it stays there and e = e0 exp(-c t)
    t, e, _ = _run(standin, smc, E0, -C_1_S * E0, 0.2)
    np.testing.assert_allclose(e, np.outer(np.exp(-C_1_S * t), E0), rtol=0, atol=TOL * np.abs(E0).max())


def test_switching_term_reaches_the_surface_in_finite_time(standin):
    """k2 = 0: d||s||/dt = -k1, s keeps its direction, and reaches 0 at ||s0|| / k1."""
    k1 = 2.0
    smc = _smc(standin, c_1_s=C_1_S, k1_rad_s2=k1, k2_1_s=0.0)
    t, e, e_dot = _run(standin, smc, np.zeros(3), S0, 0.3)
    s = e_dot + C_1_S * e
    norm0 = np.linalg.norm(S0)
    before = t < 0.8 * norm0 / k1
    np.testing.assert_allclose(np.linalg.norm(s[before], axis=1), norm0 - k1 * t[before], atol=2e-3 * norm0)
    np.testing.assert_allclose(s[before] / np.linalg.norm(s[before], axis=1)[:, None], np.tile(S0 / norm0,
                               (before.sum(), 1)), atol=1e-3)
    assert np.linalg.norm(s[t > 1.2 * norm0 / k1], axis=1).max() < 0.01 * norm0  # on the surface (chattering)


def test_boundary_layer_is_linear_with_gain_k2_plus_k1_over_phi(standin):
    k1, phi = 3.0, 0.5  # ||s0|| = 0.44 < phi: inside the layer from the start
    smc = _smc(standin, c_1_s=C_1_S, k1_rad_s2=k1, k2_1_s=10.0, boundary_layer_rad_s=phi)
    t, e, e_dot = _run(standin, smc, np.zeros(3), S0, 0.1)
    s = e_dot + C_1_S * e
    np.testing.assert_allclose(s, np.outer(np.exp(-(10.0 + k1 / phi) * t), S0), atol=TOL * np.abs(S0).max())


def test_measured_inertia_gives_the_same_law_on_a_constant_inertia(standin):
    smc = _smc(standin, c_1_s=C_1_S, k1_rad_s2=0.0, k2_1_s=K2_1_S, inertia="measured")
    t, e, e_dot = _run(standin, smc, np.zeros(3), S0, 0.1)
    np.testing.assert_allclose(e_dot + C_1_S * e, np.outer(np.exp(-K2_1_S * t), S0), atol=TOL * np.abs(S0).max())


def test_computed_torque_error_has_the_poles_of_kp_and_kd(standin):
    """e_ddot + kd e_dot + kp e = 0 with kp = 100, kd = 25: poles -5 and -20, on the full stand-in (gravity
    cos(theta), viscous friction), which the model at the measured state cancels."""
    model = standin.Model()
    ctc = ComputedTorqueController(standin.AnalyticReference(), model, kp_1_s2=100.0, kd_1_s=25.0,
                                   control_rate_hz=RATE_HZ)
    e_dot0 = np.array([0.2, 0.1, -0.3])
    t, e, _ = _run(standin, ctc, E0, e_dot0, 0.5)
    # e = A exp(-5 t) + B exp(-20 t), A + B = e0, -5 A - 20 B = e_dot0
    b = -(e_dot0 + 5.0 * E0) / 15.0
    expected = np.outer(np.exp(-5.0 * t), E0 - b) + np.outer(np.exp(-20.0 * t), b)
    np.testing.assert_allclose(e, expected, atol=1.5e-3 * np.abs(expected).max())  # observed 0.03-0.1 %


def test_a_wrong_inertia_in_the_plant_breaks_the_rates(standin):
    """The checks above are sensitive: a plant with twice the nominal inertia misses them by far."""
    model = standin.Model(viscous_Nm_s_rad=0.0, gravity_depends_on_angle=False)
    heavy = standin.Model(inertia_kg_m2=2 * standin.BASE_INERTIA_KG_M2, coupling_kg_m2=0.16,
                          viscous_Nm_s_rad=0.0, gravity_depends_on_angle=False)
    smc = SlidingModeController(standin.AnalyticReference(), model, c_1_s=C_1_S, k1_rad_s2=0.0, k2_1_s=K2_1_S,
                                control_rate_hz=RATE_HZ)
    t, e, e_dot = _run(standin, smc, np.zeros(3), S0, 0.1, plant_model=heavy)
    assert np.abs(e_dot + C_1_S * e - np.outer(np.exp(-K2_1_S * t), S0)).max() > 10 * TOL * np.abs(S0).max()
    ctc = ComputedTorqueController(standin.AnalyticReference(), model, kp_1_s2=100.0, kd_1_s=25.0,
                                   control_rate_hz=RATE_HZ)
    e_dot0 = np.array([0.2, 0.1, -0.3])
    t, e, _ = _run(standin, ctc, E0, e_dot0, 0.5, plant_model=heavy)
    b = -(e_dot0 + 5.0 * E0) / 15.0
    expected = np.outer(np.exp(-5.0 * t), E0 - b) + np.outer(np.exp(-20.0 * t), b)
    assert np.abs(e - expected).max() > 10 * 1.5e-3 * np.abs(expected).max()


def test_inertia_option_evaluates_m0_where_it_says(standin):
    """inertia="desired": M0(theta_d(t)) (with tau_0, in advance); "measured": M0 at the measured angles."""

    class Varying(standin.Model):
        def mass_matrix(self, theta1):
            return self.M * (1.0 + 0.5 * np.sin(theta1[0]))

    ref = standin.AnalyticReference()
    theta = ref.joint(0.01)[0] + np.array([0.3, 0.0, 0.0])
    for inertia, at in (("desired", ref.joint(0.01)[0]), ("measured", theta)):
        smc = SlidingModeController(ref, Varying(), inertia=inertia)
        np.testing.assert_allclose(smc.nominal_inertia(0.01, theta), Varying().mass_matrix(at), rtol=1e-12)


@pytest.mark.parametrize("gains", [{"kp_1_s2": 0.0}, {"kd_1_s": 0.0}, {"kp_1_s2": [100.0, 0.0, 100.0]}])
def test_computed_torque_refuses_a_zero_gain(standin, gains):
    """Both kp and kd > 0 on every axis, or the error dynamics have a pole at 0."""
    with pytest.raises(FlexrobotError, match="must be > 0"):
        ComputedTorqueController(standin.AnalyticReference(), standin.Model(), **gains)
