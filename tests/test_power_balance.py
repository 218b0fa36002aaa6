"""The plant's power balance with joint friction and structural damping: dE = W_drive - D (paper Eq. 7 with
non-conservative forces; SPEC sections 3a, 5).

The torque-driven robot (drives free, torques held per step) moves under gravity with viscous and smoothed
Coulomb friction at the drives, viscous friction at the passive joints and Rayleigh damping in the links.
Over the run, the change of T + V_gravity + V_strain must equal the drive work (exact for a torque held over
a step: tau . delta theta_1) minus the dissipation, integrated by the trapezoidal rule from the rates:

    D = int  c_v theta1_dot^2 + c_c tanh(theta1_dot / omega_s) theta1_dot + c_p (theta2_dot^2 + theta3_dot^2)
             + eta_dot^T C eta_dot  dt.

The balance holds to a few 1e-6 of D, so a wrong sign of any dissipative term (which turns its dissipation
into an energy source) breaks it by twice its share, far more (the structural damping's share is the
smallest, 3e-5 of D: the vibration that the torque step at t = 0 excites).
"""

import dataclasses

import numpy as np
import pytest

from flexrobot.config import DampingConfig, FrictionConfig, default_config
from flexrobot.dynamics import RobotPlant, RunOptions

P0_M = (0.05, 0.03, -0.7)
FRICTION = FrictionConfig(drive_viscous_Nm_s_rad=2.0, drive_coulomb_Nm=1.5, passive_viscous_Nm_s_rad=1.0,
                          coulomb_smoothing_rad_s=0.5)
DAMPING = DampingConfig(rayleigh_alpha_1_s=100.0, rayleigh_beta_s=1e-3)
#: the balance's residual / the dissipated energy: generalized-alpha's energy error (second order) and the
#: trapezoidal rule's at h = 0.5 ms (observed 2.4e-6)
TOL_REL = 5e-6


def _balance(cfg, h=5e-4, t_end=0.3, level=0.6):
    """Energy change, drive work and the dissipation terms (J) at every step of a run with the torque held at
    ``level`` x the holding torques: the robot sinks (and vibrates: the torque steps at t = 0). The torque is
    constant, so the drive work is exact and the scheme's balance has no O(h) term from a torque that
    changes between steps."""
    plant = RobotPlant(cfg, P0_M, options=RunOptions(step_s=h, rho_inf=1.0))
    model, fr = plant.model, cfg.friction
    drives = model.drive_indices
    passive = np.concatenate([drives + 1, drives + 2])
    slices = list(model.elastic_slices())
    damping = model.link.damping

    def powers(v):
        w1 = v[drives]
        return np.array([fr.drive_viscous_Nm_s_rad * w1 @ w1,
                         fr.drive_coulomb_Nm * np.tanh(w1 / fr.coulomb_smoothing_rad_s) @ w1,
                         fr.passive_viscous_Nm_s_rad * v[passive] @ v[passive],
                         sum(v[s] @ damping @ v[s] for s in slices)])

    e0 = plant.energy()["total_J"]
    theta, p_prev = plant.state.q[drives].copy(), powers(plant.state.v)
    work, dissipated, rows = 0.0, np.zeros(4), []
    for k in range(1, int(round(t_end / h)) + 1):
        tau = level * plant.holding_torques
        plant.advance(k * h, tau)
        theta_new = plant.state.q[drives].copy()
        work += tau @ (theta_new - theta)
        p_new = powers(plant.state.v)
        dissipated += 0.5 * h * (p_prev + p_new)
        theta, p_prev = theta_new, p_new
        rows.append((plant.energy()["total_J"] - e0, work, *dissipated))
    return np.array(rows)


@pytest.fixture(scope="module")
def balance():
    cfg = dataclasses.replace(default_config(), friction=FRICTION, damping=DAMPING)
    return _balance(cfg)


def test_energy_change_is_drive_work_minus_dissipation(balance):
    d_energy, work, diss = balance[:, 0], balance[:, 1], balance[:, 2:]
    total = diss.sum(axis=1)
    residual = d_energy - (work - total)
    # the robot really moves (J), and each dissipation, counted with the wrong sign, would miss by > 4 x TOL
    assert np.abs(d_energy).max() > 1.0 and total[-1] > 1.0
    assert np.all(2 * diss[-1] > 4 * TOL_REL * total[-1]), diss[-1] / total[-1]
    assert np.abs(residual).max() < TOL_REL * total[-1], np.abs(residual).max() / total[-1]


@pytest.mark.parametrize("term", ["drive_viscous", "drive_coulomb", "passive_viscous", "rayleigh"])
def test_a_flipped_dissipation_breaks_the_balance(balance, term):
    """The test above is sensitive: counting any one dissipation with the wrong sign misses by 2 x its share."""
    d_energy, work, diss = balance[:, 0], balance[:, 1], balance[:, 2:].copy()
    j = ["drive_viscous", "drive_coulomb", "passive_viscous", "rayleigh"].index(term)
    diss[:, j] *= -1.0
    assert np.abs(d_energy - (work - diss.sum(axis=1))).max() > 10 * TOL_REL * balance[-1, 2:].sum()
