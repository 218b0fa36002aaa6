"""Contracts of control/base.py that the closed-loop tests cannot see: the shared reference cannot be written
through, a measurement without the full tracking error is refused, gains are validated per axis."""

import numpy as np
import pytest

from flexrobot.control.base import Controller, gain_scalar, gain_vector
from flexrobot.errors import FlexrobotError
from flexrobot.sensors import Measurement


@pytest.mark.parametrize("tabulated", [False, True])
def test_reference_values_are_read_only(reference, tabulated):
    """Several controllers and tau_0 tables share one reference: none may change what another reads."""
    if tabulated:
        reference.tabulate([0.5, 0.501])
    for arr in (*reference.joint(0.5), *reference.task(0.5), reference.drive_jacobian(0.5)):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 1.0


@pytest.mark.parametrize("missing", ["error_rad", "error_dot_rad_s"])
def test_a_measurement_without_the_tracking_error_or_its_rate_is_refused(missing):
    given = {"error_rad": np.zeros(3), "error_dot_rad_s": np.zeros(3)}
    given[missing] = None
    m = Measurement(0.0, np.zeros(3), np.zeros(3), **given)
    with pytest.raises(FlexrobotError, match="no tracking error"):
        Controller.tracking_error(m)


def test_gains_are_validated_per_axis():
    np.testing.assert_array_equal(gain_vector("k", 2.0), [2.0, 2.0, 2.0])
    np.testing.assert_array_equal(gain_vector("k", [1.0, 0.0, 3.0]), [1.0, 0.0, 3.0])
    for bad, match in (([1.0, 2.0], "expected a number or 3"), ([1.0, np.nan, 1.0], "finite"),
                       ([1.0, -1e-9, 1.0], ">= 0")):
        with pytest.raises(FlexrobotError, match=match):
            gain_vector("k", bad)
    with pytest.raises(FlexrobotError, match="> 0"):
        gain_vector("k", [1.0, 0.0, 1.0], positive=True)
    assert gain_scalar("k", 0.0) == 0.0
    for bad, kw, match in (([1.0], {}, "one number"), (np.inf, {}, "finite"), (-1.0, {}, ">= 0"),
                           (0.0, {"positive": True}, "> 0")):
        with pytest.raises(FlexrobotError, match=match):
            gain_scalar("k", bad, **kw)


def test_elapsed_time_is_the_time_since_the_previous_call(reference):
    """What the laws integrate with (PID's integral, ASMNN's adaptation): 0 at the first call, then t_k - t_k-1."""
    ctrl = Controller(reference)
    assert [ctrl._elapsed_s(t) for t in (0.1, 0.3, 0.35)] == pytest.approx([0.0, 0.2, 0.05], abs=1e-15)
    ctrl.reset()
    assert ctrl._elapsed_s(0.5) == 0.0
