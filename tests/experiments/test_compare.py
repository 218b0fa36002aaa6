"""Our model against Exudyn on short runs: the issue's tolerances, rigid and flexible."""

import pytest

from flexrobot.config import default_config
from flexrobot.experiments.compare import compare_case


@pytest.mark.parametrize("load", [0.0, 3.0])
@pytest.mark.parametrize("rigid", [True, False])
def test_engines_agree_within_the_tolerances(rigid, load):
    c = compare_case(default_config().with_load(load), 0.2, rigid)
    assert c.passed, (c.torque_rms_diff_rel, c.position_max_diff_m, c.deviation_max_diff_rel)
    if rigid:
        assert c.torque_rms_diff_rel.max() < 1e-5  # far inside the 0.1 % asked for
        assert c.position_max_diff_m < 1e-9
