"""The compiled control laws (numba kernels, state in arrays) give the torques of the Python laws they replaced.

The Python laws below are the references of this test only: the sliding mode of Eqs. 16-17 and the ASMNN's
network and adaptation (Eqs. 19-22), as written before the laws were compiled. Measurements are recorded from
a closed-loop run on the flexible plant and replayed through both.
"""

import numpy as np
import pytest

from flexrobot.control.asmnn import ASMNN
from flexrobot.control.sliding_mode import SlidingModeController
from flexrobot.runs import Run, RunSpec


class PythonASMNN:
    """The ASMNN law (and, with ``use_network=False``, the sliding mode law) in plain numpy."""

    def __init__(self, ctrl):
        self.c = ctrl
        self.weights = getattr(ctrl, "initial_weights", np.zeros((1, 3))).copy()
        self.w_dot, self.t_prev = None, None

    def network_input(self, t, e, e_dot):
        c = self.c
        if getattr(c, "trajectory_input", "position") == "position":
            x = np.column_stack([e, e_dot, np.broadcast_to(c.reference.task(t)[0], (3, 3))])
        else:
            desired = c.reference.joint(t) if c.trajectory_input == "drive" else c.reference.task(t)
            x = np.column_stack([e, e_dot, *desired])
        x = (x - c.input_offset) / c.input_scale
        return np.clip(x, -c.input_clip, c.input_clip) if c.input_clip is not None else x

    def torque(self, t, meas):
        c = self.c
        dt = 0.0 if self.t_prev is None else t - self.t_prev
        self.t_prev = t
        e, e_dot = meas.error_rad, meas.error_dot_rad_s
        s = e_dot + c.c * e
        norm = float(np.linalg.norm(s))
        if c.boundary_layer_rad_s is None:
            sig = s / norm if norm > 0.0 else np.zeros(3)
        else:
            sig = s / max(norm, c.boundary_layer_rad_s)
        tau = c.tau0(t) - c.tau0.inertia(t) @ (c.c * e_dot + c.k1 * sig + c.k2 * s)
        if not isinstance(c, ASMNN) or not c.use_network:
            return tau
        x = self.network_input(t, e, e_dot)
        if self.w_dot is not None:
            self.weights = self.weights + self.w_dot * dt
            if c.w_max is not None:
                norms = np.linalg.norm(self.weights, axis=0)
                self.weights = self.weights * np.minimum(1.0, c.w_max / np.maximum(norms, 1e-300))
        h = c.network.hidden(x)
        tau_d = np.sum(self.weights.T * h, axis=1)
        self.w_dot = -c.gamma * (h * s[:, None]).T - c.leakage * self.weights
        return tau + tau_d


@pytest.fixture(scope="module")
def recorded():
    """A short run of the untrained ASMNN on the flexible plant (3x payload, platform error); its measurements."""
    run = Run(RunSpec(controller="asmnn-no-pretrain", load=3.0, t_end_s=0.3, trajectory="smooth-circle",
                      measurement="fused"))
    seen, torque = [], run.controller.torque
    run.controller.torque = lambda t, m: seen.append((t, m)) or torque(t, m)
    run.run()
    return run, seen


CASES = {
    "smc": dict(cls=SlidingModeController),
    "smc-bl": dict(cls=SlidingModeController, boundary_layer_rad_s=0.05),
    "asmnn": dict(cls=ASMNN),
    "asmnn-pure-leaky-projected": dict(cls=ASMNN, boundary_layer_rad_s=None, leakage_1_s=0.5, w_max_Nm=0.3),
    "asmnn-task-unclipped": dict(cls=ASMNN, trajectory_input="task", input_clip=None, n_hidden=7),
    "asmnn-drive": dict(cls=ASMNN, trajectory_input="drive", gamma_Nm_rad=1e4),
    "asmnn-no-network": dict(cls=ASMNN, use_network=False),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_law_gives_the_python_laws_torques(recorded, case):
    run, seen = recorded
    kwargs = dict(CASES[case])
    cls = kwargs.pop("cls")
    if cls is ASMNN:
        n = kwargs.get("n_hidden", 5)
        kwargs["weights"] = np.random.default_rng(3).normal(0.0, 2.0, (n, 3))
    ctrl = cls(run.reference, run.nominal, tau0=run.controller.tau0, measurement="fused", **kwargs)
    ref = PythonASMNN(ctrl)
    ctrl.reset()
    got = np.array([ctrl.torque(t, m) for t, m in seen])
    want = np.array([ref.torque(t, m) for t, m in seen])
    assert np.abs(want).max() > 1.0  # N m: the torques are not trivially small
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    if cls is ASMNN and ctrl.use_network:
        np.testing.assert_allclose(ctrl.weights, ref.weights, rtol=0, atol=1e-12 * np.abs(ref.weights).max())
        assert np.abs(ctrl.weights - ctrl.initial_weights).max() > 1e-6  # the weights adapted


class PythonPID:
    """The PID law in plain numpy (drive or task space, with or without tau_0)."""

    def __init__(self, ctrl):
        self.c, self.integral, self.t_prev = ctrl, np.zeros(3), None

    def torque(self, t, meas):
        c = self.c
        dt = 0.0 if self.t_prev is None else t - self.t_prev
        self.t_prev = t
        e, e_dot = meas.error_rad, meas.error_dot_rad_s
        self.integral = self.integral + e * dt
        if c.gain_space == "task":
            g = np.linalg.inv(c.reference.drive_jacobian(t))
            tau = -g.T @ (c.kp * (g @ e) + c.ki * (g @ self.integral) + c.kd * (g @ e_dot))
        else:
            tau = -c.kp * e - c.ki * self.integral - c.kd * e_dot
        return tau + c.tau0(t) if c.tau0 is not None else tau


@pytest.mark.parametrize("gain_space, feedforward", [("drive", False), ("drive", True), ("task", True)])
def test_compiled_pid_gives_the_python_laws_torques(recorded, gain_space, feedforward):
    from flexrobot.control.pid import PIDController

    run, seen = recorded
    gains = ({"kp_Nm_rad": [100.0, 150.0, 100.0], "ki_Nm_rad_s": 50.0, "kd_Nm_s_rad": 48.0} if gain_space == "drive"
             else {"kp_Nm_rad": 4e4, "ki_Nm_rad_s": 2e3, "kd_Nm_s_rad": 300.0})
    ctrl = PIDController(run.reference, **gains, model=run.nominal, feedforward=feedforward,
                         tau0=run.controller.tau0 if feedforward else None, measurement="fused", gain_space=gain_space)
    ref = PythonPID(ctrl)
    ctrl.reset()
    got = np.array([ctrl.torque(t, m) for t, m in seen])
    want = np.array([ref.torque(t, m) for t, m in seen])
    assert np.abs(want).max() > 0.01
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    np.testing.assert_allclose(ctrl.integral_rad_s, ref.integral, rtol=0, atol=1e-15)


def _numpy_train_momentum(h, y, eta, alpha, max_steps, target_error, stop_at_target, w, batch_size, seed):
    """The offline training (Eqs. 24-25) as it was before the compiled kernel (numpy per update)."""
    rng = np.random.default_rng(seed)
    w_prev = w.copy()

    def error_index(weights):
        r = h @ weights - y
        return 0.5 * float(np.mean(r * r))

    errors = [error_index(w)]
    reached = 0 if target_error is not None and errors[0] <= target_error else None
    for step in range(1, max_steps + 1):
        if reached is not None and stop_at_target:
            break
        idx = slice(None) if batch_size is None else rng.choice(len(y), size=min(batch_size, len(y)), replace=False)
        hb, yb = h[idx], y[idx]
        grad = hb.T @ (hb @ w - yb) / len(yb)
        w, w_prev = w - eta * grad + alpha * (w - w_prev), w
        errors.append(error_index(w))
        if reached is None and target_error is not None and errors[-1] <= target_error:
            reached = step
    return w, np.array(errors), reached


@pytest.mark.parametrize("batch_size, target, stop", [(None, None, False), (None, 0.24, True), (64, 0.24, False)])
def test_compiled_training_gives_the_numpy_trainings_weights_and_errors(batch_size, target, stop):
    from flexrobot.control.rbf import train_momentum

    rng = np.random.default_rng(5)
    x = rng.uniform(-1.0, 1.0, (2000, 5))
    h = np.exp(-((x[:, None, :] - rng.uniform(-1, 1, (5, 5))) ** 2).sum(axis=-1) / 4.0)
    y = np.sin(3.0 * x[:, 0]) + x[:, 2] * x[:, 3]
    w0 = np.zeros(5)
    got = train_momentum(h, y, eta=0.2, alpha=0.8, max_steps=800, target_error=target, stop_at_target=stop,
                         initial_weights=w0, batch_size=batch_size, seed=4)
    w, errors, reached = _numpy_train_momentum(h, y, 0.2, 0.8, 800, target, stop, w0, batch_size, seed=4)
    assert got.steps_to_target == reached and got.steps == len(errors) - 1
    np.testing.assert_allclose(got.weights, w, rtol=0, atol=1e-12 * np.abs(w).max())
    np.testing.assert_allclose(got.error_index, errors, rtol=1e-12, atol=0)
    assert errors[-1] < 0.8 * errors[0]  # it trained
