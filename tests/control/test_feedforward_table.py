"""tau_0 (paper Eq. 12) on its grid: the nominal inverse dynamics at the nodes, linear in between, held before
t = 0 and after the last given sample; the inertia at the nearest node; the batch precomputation equals the
node-by-node one; state/load; validations. A stand-in model whose inertia depends on the angles, no closed loop."""

import numpy as np
import pytest

from flexrobot.control.feedforward import FeedforwardController, Tau0Table, make_tau0
from flexrobot.errors import FlexrobotError

DT = 1e-3


class AngleModel:
    """tau = M(theta) theta_ddot + D theta_dot + g(theta), M(theta) = M + diag(theta) (kg m^2)."""

    M = np.array([[0.4, 0.08, 0.08], [0.08, 0.35, 0.08], [0.08, 0.08, 0.45]])
    D = np.array([0.5, 0.4, 0.6])

    def mass_matrix(self, theta):
        return self.M + np.diag(theta)

    def h(self, theta, theta_dot):
        return self.D * theta_dot - 12.0 * np.cos(theta)

    def torques(self, theta, theta_dot, theta_ddot):
        return self.mass_matrix(theta) @ theta_ddot + self.h(theta, theta_dot)


class BatchModel(AngleModel):
    def drive_dynamics_batch(self, theta, theta_dot):
        return np.array([self.mass_matrix(t) for t in theta]), np.array([self.h(*a) for a in zip(theta, theta_dot)])


@pytest.fixture()
def ref(standin):
    r = standin.AnalyticReference(omega_rad_s=20.0)  # fast enough that neighbouring nodes differ
    r.tabulate = lambda times: None  # the reference's cache: nothing to do for closed forms
    return r


def test_nodes_are_the_inverse_dynamics_and_linear_in_between(ref):
    model = AngleModel()
    table = Tau0Table(ref, model, DT)
    for k in (0, 3, 17):
        np.testing.assert_allclose(table(k * DT), model.torques(*ref.joint(k * DT)), rtol=1e-14)
    t = 5.3 * DT
    expected = 0.7 * model.torques(*ref.joint(5 * DT)) + 0.3 * model.torques(*ref.joint(6 * DT))
    np.testing.assert_allclose(table(t), expected, rtol=1e-10)
    np.testing.assert_allclose(table(-0.5), model.torques(*ref.joint(0.0)), rtol=1e-14)  # before t = 0
    np.testing.assert_allclose(table((8 - 1e-12) * DT), table(8 * DT), rtol=1e-14)  # a rounding below a node
    assert not np.allclose(table(5 * DT), table(6 * DT))


def test_inertia_is_the_nominal_inertia_at_the_nearest_node(ref):
    model = AngleModel()
    table = Tau0Table(ref, model, DT)
    for t, k in ((2.4 * DT, 2), (2.6 * DT, 3), (-1.0, 0)):
        np.testing.assert_allclose(table.inertia(t), model.mass_matrix(ref.joint(k * DT)[0]), rtol=1e-14)


def test_given_samples_are_interpolated_and_held_after_the_last(ref):
    model = AngleModel()
    samples = np.arange(12.0).reshape(4, 3)
    table = Tau0Table.from_samples(ref, model, DT, samples)
    assert table.source == "flexible"
    np.testing.assert_allclose(table(1.5 * DT), 0.5 * (samples[1] + samples[2]), rtol=1e-12)
    np.testing.assert_array_equal(table(10 * DT), samples[-1])  # held
    np.testing.assert_allclose(table.inertia(9 * DT), model.mass_matrix(ref.joint(3 * DT)[0]), rtol=1e-14)
    np.testing.assert_allclose(table.inertia(1 * DT), model.mass_matrix(ref.joint(1 * DT)[0]), rtol=1e-14)
    for bad in (np.zeros((0, 3)), np.zeros((4, 2)), np.zeros(3), np.array([[0.0, np.nan, 0.0]])):
        with pytest.raises(FlexrobotError, match="feedforward samples"):
            Tau0Table.from_samples(ref, model, DT, bad)


def test_batch_precomputation_equals_the_nodes(ref):
    one, batch = Tau0Table(ref, AngleModel(), DT), Tau0Table(ref, BatchModel(), DT)
    batch.precompute(10.5 * DT)
    assert sorted(batch.state()["tau0"]) == list(range(12))  # 0 .. ceil(t_end / dt)
    for k in range(12):
        np.testing.assert_allclose(batch(k * DT), one(k * DT), rtol=1e-13)
        np.testing.assert_allclose(batch.inertia(k * DT), one.inertia(k * DT), rtol=1e-14)
    one.precompute(3 * DT)
    assert sorted(one.state()["tau0"]) == list(range(12))  # node by node, nothing twice
    given = Tau0Table.from_samples(ref, BatchModel(), DT, np.ones((3, 3)))
    given.precompute(5 * DT)  # given samples are never recomputed from the model; their inertias in one batch
    np.testing.assert_array_equal(given(2 * DT), np.ones(3))
    assert sorted(given.state()["inertia"]) == [0, 1, 2]  # up to the last sample, whatever t_end_s
    for k in range(3):
        np.testing.assert_allclose(given.inertia(k * DT), one.inertia(k * DT), rtol=1e-14)


def test_at_is_the_table_point_by_point(ref):
    """at() (the compiled loop's tables) batches what it needs and gives __call__'s and inertia()'s values."""
    times = np.array([0.0, 2.5 * DT, 4 * DT, 7.2 * DT])
    for make in (lambda m: Tau0Table(ref, m, DT), lambda m: Tau0Table.from_samples(ref, m, DT, np.ones((5, 3)))):
        tau, inertia = make(BatchModel()).at(times)
        one = make(AngleModel())
        for i, t in enumerate(times):
            np.testing.assert_allclose(tau[i], one(t), rtol=1e-13)
            np.testing.assert_allclose(inertia[i], one.inertia(t), rtol=1e-14)


@pytest.mark.parametrize("given", [False, True], ids=["model", "samples"])
def test_at_is_the_same_table_call_by_call_bit_for_bit(ref, given):
    """at()'s arrays against the same table's __call__ and inertia(), bit for bit: before t = 0, on a node,
    within 1e-9 of one on either side, between nodes, half-way (the nearest node rounds half to even), after the
    last given sample (held); no times, no rows."""
    times = DT * np.array([-3.0, 0.0, 1.0, 2.0 + 5e-10, 3.0 - 5e-10, 3.3, 2.5, 3.5, 4.5, 9.7, 12.0])
    table = (Tau0Table.from_samples(ref, AngleModel(), DT, np.arange(18.0).reshape(6, 3)) if given
             else Tau0Table(ref, BatchModel(), DT))
    tau, inertia = table.at(times)
    np.testing.assert_array_equal(tau, [table(t) for t in times])
    np.testing.assert_array_equal(inertia, [table.inertia(t) for t in times])
    assert [a.shape for a in table.at([])] == [(0, 3), (0, 3, 3)]


def test_state_and_load_hand_the_table_over(ref):
    table = Tau0Table.from_samples(ref, AngleModel(), DT, np.arange(9.0).reshape(3, 3), source="test")
    table.inertia(0.0)
    copy = Tau0Table(ref, AngleModel(), DT).load(table.state())
    assert copy.source == "test"
    np.testing.assert_array_equal(copy(5 * DT), table(5 * DT))  # held after the last, as the original
    with pytest.raises(FlexrobotError, match="grid step"):
        Tau0Table(ref, AngleModel(), 2 * DT).load(table.state())


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), float("inf")])
def test_grid_step_must_be_positive_and_finite(ref, dt):
    with pytest.raises(FlexrobotError, match="grid step"):
        Tau0Table(ref, AngleModel(), dt)


def test_feedforward_controller_is_the_table(ref):
    table = Tau0Table(ref, AngleModel(), DT)
    ctrl = FeedforwardController(ref, AngleModel(), tau0=table)
    assert ctrl.tau0 is table and make_tau0(ref, None, table, DT, "x") is table
    np.testing.assert_allclose(ctrl.torque(4.5 * DT, None), table(4.5 * DT), rtol=1e-15)
    with pytest.raises(FlexrobotError, match="needs model"):
        FeedforwardController(ref, None)
