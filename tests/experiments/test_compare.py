"""Our model against Exudyn on short runs: the issue's tolerances, rigid and flexible."""

import pytest

from flexrobot.config import default_config
from flexrobot.experiments.compare import compare_case

pytest.importorskip("exudyn")
pytestmark = pytest.mark.slow  # each case runs both engines (3-45 s)


# observed over 0.2 s (4 elements): the largest torque difference over the chains (rigid: RMS, flexible: max,
# relative to the RMS torque) and the platform's position difference (m). The rigid engines agree to round-off
# on the position and far inside the 0.1 % asked for on the torques; the bounds are twice these.
OBSERVED = {(True, 0.0): (3.8e-8, None), (True, 3.0): (8.5e-9, None),
            (False, 0.0): (9.2e-6, 1.36e-7), (False, 3.0): (3.8e-5, 4.9e-7)}


@pytest.mark.parametrize("load", [0.0, 3.0])
@pytest.mark.parametrize("rigid", [True, False])
def test_engines_agree_within_the_tolerances(rigid, load):
    c = compare_case(default_config().with_load(load), 0.2, rigid)
    assert c.passed, (c.torque_rms_diff_rel, c.position_max_diff_m, c.deviation_max_diff_rel)
    torque, position = OBSERVED[rigid, load]
    if rigid:
        assert c.torque_rms_diff_rel.max() < 2.0 * torque
        assert c.position_max_diff_m < 1e-13  # observed 4e-15 m
    else:
        assert c.torque_max_diff_rel.max() < 2.0 * torque
        assert c.position_max_diff_m < 2.0 * position


def test_paper_circle_velocity_jump_within_its_tolerance():
    """The paper circle starts at full speed: with geometric stiffening the two engines agree on the start
    (the linear model's gap there was its missing stiffening; docs/model.md, Validation)."""
    from flexrobot.trajectories import paper_circle

    c = compare_case(default_config().with_load(3.0), 0.3, False, trajectory=paper_circle())
    assert c.tolerance_key == "flexible, paper circle"
    assert c.passed, (c.torque_max_diff_rel, c.deviation_max_diff_rel)
    # measured (0.3 s, 8 el.): deviation 0.81 / 0.42 / 0.29 % of peak, torques 0.16 % of RMS; the linear
    # model: 10.6 / 4.0 / 3.2 % and 2.0 %
    assert c.deviation_max_diff_rel.max() < 0.01
    linear = compare_case(default_config().with_load(3.0).with_fem(geometric_stiffening=False), 0.3, False,
                          trajectory=paper_circle())
    assert not linear.passed
