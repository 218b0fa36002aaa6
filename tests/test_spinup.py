"""The spin-up beam (spinup.py) of Kane, Ryan & Banerjee (J. Guidance 10(2), 1987): bounded with geometric
stiffening, divergent without (their point), and the same as Exudyn's geometrically exact planar beam
(an independent formulation: exact kinematics, no added stiffening term)."""

import numpy as np
import pytest

from flexrobot.spinup import KRB_FINAL_RATE_RAD_S, KRB_RAMP_S, hub_angle, krb_mesh, simulate_spinup
from flexrobot.fem.modes import cantilever_modes


def test_spinup_law_is_smooth_and_consistent():
    t = np.linspace(0.0, 20.0, 4001)
    theta, rate, acc = hub_angle(t, 4.0, 15.0)
    h = t[1] - t[0]
    assert np.allclose(np.gradient(theta, h)[1:-1], rate[1:-1], atol=1e-4)
    assert np.allclose(np.gradient(rate, h)[1:-1], acc[1:-1], atol=1e-3)
    assert rate[0] == 0.0 and acc[0] == 0.0 and rate[-1] == 4.0
    assert np.isclose(hub_angle(15.0, 4.0, 15.0)[0], 4.0 * 7.5)  # continuous at T_s: Omega_s (T_s - T_s/2)


def test_final_rate_exceeds_first_bending_frequency():
    f1 = cantilever_modes(krb_mesh(10))["bending_hz"][0]
    assert 2 * np.pi * f1 == pytest.approx(3.516 * np.sqrt(566.72 / 0.20188) / 64, rel=2e-3)  # 2.91 rad/s
    assert KRB_FINAL_RATE_RAD_S > 2 * np.pi * f1


def test_stiffened_beam_stays_bounded_and_linear_diverges():
    stiff = simulate_spinup(t_end_s=25.0, n_elements=6, step_s=1e-2)
    assert stiff.status == "ok"
    # measured: peak -0.535 m at 6.8 s (Exudyn's exact beam, 10 elements: -0.533 m); after the spin-up it
    # oscillates by ~8 mm about the straight shape
    assert -0.56 < stiff.tip_transverse_m.min() < -0.51
    assert np.abs(stiff.tip_transverse_m[stiff.t_s > KRB_RAMP_S + 1]).max() < 0.02
    linear = simulate_spinup(t_end_s=25.0, n_elements=6, step_s=1e-2, stiffening=False)
    assert linear.status.startswith("diverged") and linear.t_s[-1] < 12.0
    assert abs(linear.tip_transverse_m[-1]) > 8.0  # beyond the beam's length


def test_spinup_matches_exudyn_geometrically_exact_beam():
    pytest.importorskip("exudyn")
    from flexrobot.engines.exudyn_engine import spinup_exudyn

    t_end = 5.0
    t, axial, transverse = spinup_exudyn(KRB_FINAL_RATE_RAD_S, KRB_RAMP_S, t_end, n_elements=6, step_s=1e-2)
    ours = simulate_spinup(t_end_s=t_end, n_elements=6, step_s=1e-2)
    peak = np.abs(transverse).max()
    assert peak > 0.4
    # measured: 0.64 % of the peak (transverse), both engines at the same mesh and step
    assert np.abs(np.interp(ours.t_s, t, transverse) - ours.tip_transverse_m).max() < 0.01 * peak
    assert np.abs(np.interp(ours.t_s, t, axial) - ours.tip_axial_m).max() < 0.02 * np.abs(axial).max()


def test_cli_spinup_writes_timeseries(tmp_path, capsys):
    from flexrobot.cli import main

    assert main(["spinup", "--t-end", "1", "--elements", "4", "--step", "0.01", "--out", str(tmp_path)]) == 0
    with open(tmp_path / "timeseries.csv") as fh:
        assert fh.readline().strip() == "t_s,hub_angle_rad,tip_axial_m,tip_transverse_m"
    assert (tmp_path / "spinup.png").is_file() and (tmp_path / "summary.json").is_file()
