"""Co-simulation: our controllers closing the loop around the Exudyn plant (the paper's ADAMS/Control)."""

from dataclasses import replace

import numpy as np
import pytest

from flexrobot.runs import Run, RunSpec

pytest.importorskip("exudyn")


# observed over 0.3 s of the smooth circle with the unit payload (mm): the peak platform error, and the largest
# difference from the same run on our own plant. The paper-gain PID (K_P = 100 N m/rad) sags under gravity
# along Z and is still sinking at 0.3 s; the ASMNN law holds the platform within ~1.5 mm.
@pytest.mark.slow
@pytest.mark.parametrize("name,gains,peak_mm,engines_mm", [
    ("pid", (), 61.3, 0.063),
    ("asmnn", (("weights", np.zeros((5, 3)).tolist()),), 1.48, 0.015),
])
def test_cosimulation_with_exudyn_agrees_with_our_plant(name, gains, peak_mm, engines_mm):
    spec = RunSpec(controller=name, trajectory="smooth-circle", t_end_s=0.3, load=1.0, gains=gains)
    res = Run(replace(spec, engine="exudyn")).run()
    assert len(res.t_s) == 300 and np.all(np.isfinite(res.p_m)) and res.info["engine"] == "exudyn"
    dev = np.abs(res.deviation_mm)
    assert 0.5 * peak_mm < dev.max() < 2.0 * peak_mm
    ours = Run(spec).run()
    assert np.abs(ours.deviation_mm - res.deviation_mm).max() < 2.0 * engines_mm
    if name == "asmnn":  # held: the last third's error is half the first two thirds' (observed 0.74 / 1.48 mm)
        assert dev[-100:].max() < dev[:200].max()
