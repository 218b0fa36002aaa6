"""Fixtures shared by the test directories (the project runs pytest with --import-mode=importlib, so test modules
cannot import one another)."""

from types import SimpleNamespace

import numpy as np
import pytest


def _plus_state(controller):
    """What an ASMNNPlus carries from one call to the next (and after a run): the network's and the sliding law's
    state, the held torques, the payload log, the estimator's filters and last sample, the rate split's filter."""
    est = controller.estimator
    state = {name: getattr(controller, name) for name in ("weights", "_w_dot", "last_s", "_t_prev_s", "_have_w_dot",
                                                          "_tau_held", "_tau_d_held", "_tau_d", "_x", "_h")}
    state["payload_log"] = np.array(controller.payload_log)
    if est is not None:
        state.update(mass=est.mass_kg, r_f=est._r_f, y_f=est._y_f, last_t=est._last[0], last_theta=est._last[1],
                     last_theta_dot=est._last[2])
    if controller.rate_split is not None:
        state["split"] = controller.rate_split.state
    return state


@pytest.fixture(scope="session")
def plus():
    """Helpers for asmnn-plus's tests: ``plus.state(controller)``, the controller's state as a dict of arrays."""
    return SimpleNamespace(state=_plus_state)
