"""The drawing of the robot: links' ends at the kinematics' joint points, tips at the computed deflection
and on the platform's Hooke points (the closure), shape functions; runs keep their states; animate CLI."""

import numpy as np
import pytest

from flexrobot.animation import RobotAnimation, link_centreline, nice_scale, robot_geometry
from flexrobot.cli import main
from flexrobot.config import default_config
from flexrobot.dynamics import PrescribedDriveRun, RobotPlant
from flexrobot.kinematics import Kinematics
from flexrobot.results import Results
from flexrobot.system import RobotModel
from flexrobot.trajectories import smooth_circle

CFG = default_config()
POINT = np.array([0.1, 0.0, -0.7])


def test_rigid_state_ends_at_the_kinematics_joint_points():
    model = RobotModel.from_config(CFG)
    kin = Kinematics(CFG)
    theta = kin.inverse(POINT)
    g = robot_geometry(model, model.rigid_coordinates(theta, POINT), scale=50.0)
    for chain, th, drawn in zip(kin.chains, theta, g["chains"]):
        a, c, d, b = chain.joint_points(th)
        np.testing.assert_allclose(drawn["rigid"], [a, c, d], atol=1e-15)
        np.testing.assert_allclose(drawn["driven"][0], d, atol=1e-15)
        np.testing.assert_allclose(drawn["driven"][-1], b, atol=1e-12)  # no deflection: the rigid tip
        np.testing.assert_allclose(b, POINT + chain.platform_point, atol=1e-12)  # the IK's closure


def test_deformed_state_puts_the_tip_at_the_computed_deflection_and_on_the_platform():
    plant = RobotPlant(CFG.with_load(3), POINT)  # static equilibrium: the links bend under the payload
    q, model = plant.state.q, plant.model
    deflection = model.tip_deflection(q)
    assert np.abs(deflection).max() > 1e-4
    for scale in (1.0, 20.0):
        g = robot_geometry(model, q, scale)
        for i, chain in enumerate(Kinematics(CFG).chains):
            theta = q[i * model.n_chain:i * model.n_chain + 3]
            d, frame = chain.joint_points(theta)[2], chain.driven_frame(theta)
            tip = d + frame @ (np.array([chain.l3_m, 0.0, 0.0]) + scale * deflection[i])
            np.testing.assert_allclose(g["chains"][i]["driven"][-1], tip, atol=1e-12)
    g = robot_geometry(model, q, 1.0)
    tips = np.array([ch["driven"][-1] for ch in g["chains"]])
    np.testing.assert_allclose(tips, g["platform"], atol=1e-9)  # the closure holds at the equilibrium


def test_centreline_interpolates_the_nodes_with_the_beam_shape_functions():
    model = RobotModel.from_config(CFG)
    link = model.link
    eta = np.random.default_rng(0).normal(size=link.n_coordinates) * 1e-3
    line = link_centreline(link, eta, points_per_element=4)
    nodes = line[::4]  # every element's end
    le = link.mesh.element_length_m
    for k, node in enumerate(nodes[1:], start=1):
        np.testing.assert_allclose(node, [k * le + eta[6 * (k - 1)], eta[6 * (k - 1) + 1], eta[6 * (k - 1) + 2]],
                                   atol=1e-15)
    np.testing.assert_allclose(nodes[0], 0.0, atol=1e-15)  # clamped at D


def test_nice_scale():
    assert nice_scale(1e-4, 0.8) == 500.0  # 0.08 * 0.8 m / 0.1 mm = 640 -> 500
    assert nice_scale(0.0, 0.8) == 1.0 and nice_scale(1.0, 0.8) == 1.0


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    PrescribedDriveRun(CFG.with_load(3), smooth_circle(), 0.05).run().save(out, plots=False)
    return out


@pytest.mark.slow
def test_a_run_keeps_its_states_and_config(run_dir):
    res = Results.load(run_dir)
    assert res.states["q"].shape == (6, 87)  # every 10 ms of 50 ms
    np.testing.assert_allclose(res.states["t_s"], np.arange(6) * 0.01, atol=1e-12)
    assert "load_factor = 3.0" in res.config_toml
    anim = RobotAnimation.from_run(run_dir)
    assert anim.max_tip_deflection_m > 1e-4 and anim.scale == nice_scale(anim.max_tip_deflection_m, 0.8)
    assert "<script" in anim._repr_html_()  # displays in a notebook


@pytest.mark.slow
def test_cli_animate_writes_gif_and_still(run_dir, tmp_path, capsys):
    out = tmp_path / "robot.gif"
    assert main(["animate", str(run_dir), "--scale", "100", "--out", str(out)]) == 0
    assert out.stat().st_size > 0 and out.with_suffix(".png").stat().st_size > 0
    assert "x100" in capsys.readouterr().out
    assert main(["animate", str(tmp_path)]) == 2
    assert "no states.npz" in capsys.readouterr().err


def test_a_closed_loop_run_keeps_the_plants_states_and_config():
    from flexrobot.runs import RunSpec, simulate

    res = simulate(RunSpec(controller="pid", trajectory="smooth-circle", t_end_s=0.03, load=3.0, config=CFG))
    assert res.states["q"].shape == (3, 87) and not res.states["rigid"]
    np.testing.assert_allclose(res.states["q"][0][72 + 9:72 + 12], res.p_m[0])
    assert "load_factor = 3.0" in res.config_toml and "drive_coulomb_Nm = 0.3" in res.config_toml  # the plant's
