"""Active damping on a small linear stand-in robot (three drives, each coupled by its inertia to the elastic
coordinates of its link; no linearisation of the robot, so fast with the JIT off).

The one-period map of the sampled servo loop is checked against the loop stepped in time as its docstring
specifies it (exact zero-order hold of the plant, the encoders' filtered backward-difference rate, the gauges'
amplifier and filtered strain rate, the drive-rate observer of flexrobot.control.rate_observer); the continuous
PD loop against the second-order pencil; the design's gain against its contract (more damping for the target,
a gain margin of 2, the other sign less damping); the feedback's sign and shape."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.linalg import expm

from flexrobot.config import default_config
from flexrobot.control.active_damping import (SampledServoLoop, StrainRateDamping, damping_ratio, damping_ratios,
                                              design_strain_damping, elastic_modes, follow, servo_closed_loop,
                                              strain_rows)
from flexrobot.control.rate_observer import DriveRateObserver
from flexrobot.errors import FlexrobotError
from flexrobot.sensors import Measurement, root_strain_matrix
from flexrobot.system import RobotModel

T = 1e-3
KP, KD = 6000.0, 130.0


@pytest.fixture(scope="module")
def standin():
    """x = (z, z_dot), z = (3 drive angles, 3 x ne elastic coordinates): M z_ddot + D z_dot + K z = E tau."""
    link = RobotModel.from_config(default_config().with_fem(elements=1)).link
    ne = root_strain_matrix(link).shape[1]
    nz = 3 + 3 * ne
    rng = np.random.default_rng(7)
    mass = np.eye(nz)
    mass[:3, :3] = np.diag([0.5, 0.45, 0.55])
    for i in range(3):
        c = 0.08 * rng.standard_normal(ne)
        mass[i, 3 + i * ne:3 + (i + 1) * ne] = c
        mass[3 + i * ne:3 + (i + 1) * ne, i] = c
    omega = 2 * np.pi * np.linspace(30.0, 140.0, 3 * ne)
    stiffness = np.zeros((nz, nz))
    stiffness[3:, 3:] = np.diag(omega ** 2)
    damping = np.zeros((nz, nz))
    damping[3:, 3:] = np.diag(2 * 0.01 * omega)
    e = np.zeros((nz, 3))
    e[:3] = np.eye(3)
    minv = np.linalg.inv(mass)
    a = np.block([[np.zeros((nz, nz)), np.eye(nz)], [-minv @ stiffness, -minv @ damping]])
    b = np.vstack([np.zeros((nz, 3)), minv @ e])
    lin = SimpleNamespace(A=a, B=b, mass=mass)
    return lin, link, SimpleNamespace(M=mass, K=stiffness, D=damping, E=e, ne=ne, nz=nz)


def test_strain_rows_put_each_links_gauges_on_its_elastic_coordinates(standin):
    lin, link, p = standin
    rows = strain_rows(lin, link)
    s = root_strain_matrix(link)
    assert rows.shape == (6, p.nz)
    for i in range(3):
        z = np.zeros(p.nz)
        z[:3] = 1.0  # drive angles bend nothing
        q_f = np.sin(np.arange(p.ne) + i)
        z[3 + i * p.ne:3 + (i + 1) * p.ne] = q_f
        eps = rows @ z
        np.testing.assert_allclose(eps[2 * i:2 * i + 2], s @ q_f, rtol=1e-14)
        np.testing.assert_array_equal(np.delete(eps, [2 * i, 2 * i + 1]), 0.0)


def test_continuous_pd_loop_has_the_eigenvalues_of_the_second_order_pencil(standin):
    """Each eigenpair (s, phi) of A - B (K_P C_theta + K_D C_theta_dot) satisfies
    (s^2 M + s (D + K_D E E^T) + K + K_P E E^T) phi_z = 0."""
    lin, _, p = standin
    a = servo_closed_loop(lin, KP, KD)
    s, v = np.linalg.eig(a)
    ee = p.E @ p.E.T
    for k in range(len(s)):
        phi = v[:p.nz, k]
        res = (s[k] ** 2 * p.M + s[k] * (p.D + KD * ee) + p.K + KP * ee) @ phi
        scale = abs(s[k]) ** 2 * np.abs(p.M).max() + KP + abs(s[k]) * KD + np.abs(p.K).max()
        assert np.abs(res).max() < 1e-9 * scale * np.abs(phi).max()
    assert s.real.max() < 0.0
    # per-axis gains: drive 2 without the servo keeps its rigid-body pole at 0
    s2 = np.linalg.eigvals(servo_closed_loop(lin, np.array([KP, KP, 0.0]), np.array([KD, KD, 0.0])))
    assert np.abs(s2).min() < 1e-6


def _step_in_time(lin, link, gain, z0, steps, velocity_hz, strain_hz, observer=None, inertia=None):
    """The loop of SampledServoLoop's docstring stepped in time; returns the augmented states."""
    n = lin.A.shape[0]
    nz = n // 2
    aug = np.zeros((n + 3, n + 3))
    aug[:n, :n], aug[:n, n:] = lin.A, lin.B
    hold = expm(aug * T)
    ad, bd = hold[:n, :n], hold[:n, n:]
    rows = strain_rows(lin, link)
    a = T / (T + 1.0 / (2 * np.pi * velocity_hz))
    b = 1.0 - np.exp(-2 * np.pi * strain_hz * T)
    x, th, r, f, rho = z0[:n], z0[n:n + 3], z0[n + 3:n + 6], z0[n + 6:n + 12], z0[n + 12:n + 18]
    if observer is not None:
        observer.state = np.vstack([z0[n + 18:n + 21], r, z0[n + 21:n + 24]])
    out = []
    for _ in range(steps):
        tau = -KP * th - KD * r - gain @ rho
        x = ad @ x + bd @ tau
        th_new = x[:3]
        if observer is None:
            r = (1 - a) * r + a * (th_new - th) / T
        else:
            r = observer.update(th_new, np.linalg.solve(inertia, tau))
        th = th_new
        f_new = f + b * (rows @ x[:nz] - f)
        rho = (1 - a) * rho + a * (f_new - f) / T
        f = f_new
        state = [x, th, r, f, rho]
        if observer is not None:
            state += [observer.state[0], observer.state[2]]
        out.append(np.concatenate(state))
    return out


@pytest.mark.parametrize("order", [None, 3, 2])
def test_one_period_map_is_the_sampled_loop_stepped_in_time(standin, order):
    """P(K) = P0 + U K V applied k times = the loop stepped k times, with the encoders' filtered rate or the
    drive-rate observer (order 3: with its model-error state; 2: without) as the servo's rate."""
    lin, link, p = standin
    rng = np.random.default_rng(11)
    gain = 200.0 * rng.standard_normal((3, 6))
    kwargs = {} if order is None else dict(rate_observer_hz=60.0, drive_inertia=p.M[:3, :3], rate_observer_order=order)
    loop = SampledServoLoop(lin, link, KP, KD, T, 200.0, 500.0, **kwargs)
    size = loop.p0.shape[0]
    assert size == lin.A.shape[0] + 18 + (0 if order is None else 6)
    z = rng.standard_normal(size) * 1e-3
    if order == 2:
        z[-3:] = 0.0  # no model-error state
    observer = None if order is None else DriveRateObserver(60.0, T, order)
    stepped = _step_in_time(lin, link, gain, z, 6, 200.0, 500.0, observer, p.M[:3, :3])
    pk = loop.matrix(gain)
    for k in range(6):
        z = pk @ z
        np.testing.assert_allclose(z, stepped[k], rtol=0, atol=1e-9 * np.abs(stepped[k]).max())
    np.testing.assert_array_equal(loop.matrix(np.zeros((3, 6))), loop.p0)


def test_design_damps_the_target_with_a_gain_margin_of_two(standin):
    """On the stand-in: the design's gain raises the damping of the first lightly damped mode it reaches
    (followed as the gain grows), at most half the first gain that destabilises the sampled loop (which the
    limit really does); the opposite sign lowers the damping; an explicit gain is used as given."""
    lin, link, _ = standin
    loop = SampledServoLoop(lin, link, KP, KD, T, 200.0, 500.0)
    k, mode, limit, g = design_strain_damping(loop)
    z, s, _, _ = loop.modes(np.zeros((3, 6)))
    zeta0 = damping_ratio(z[mode], T)
    assert zeta0 < 0.3 and g > 0.0
    assert np.isfinite(limit) and g <= 0.5 * limit
    assert loop.spectral_radius(k) < 1.0 <= loop.spectral_radius(k * limit / g * 1.001)

    def tracked(gain):
        zz = [z[mode]]
        for t in np.linspace(0.0, 1.0, 30)[1:]:
            zz = follow(zz, np.linalg.eigvals(loop.matrix(t * gain)))
        return damping_ratio(zz[0], T)

    assert tracked(k) > zeta0 + 1e-3
    assert tracked(-k) < zeta0
    np.testing.assert_allclose(np.linalg.norm(k), g, rtol=1e-12)  # K = g times a unit direction
    k2, mode2, limit2, g2 = design_strain_damping(loop, mode=mode, gain=0.3 * g)
    assert mode2 == mode and g2 == 0.3 * g and limit2 == np.inf
    np.testing.assert_allclose(k2, 0.3 * k, rtol=1e-9, atol=1e-12 * np.abs(k).max())
    # the least damped mode below the gauges' bandwidth (mode=None)
    _, mode_none, _, _ = design_strain_damping(loop, mode=None, gain=1.0)
    zeta = -s.real / np.abs(s)
    below = np.abs(s) < 2 * np.pi * 150.0
    assert mode_none == int(np.argmin(np.where(below, zeta, np.inf)))


def test_no_lightly_damped_mode_is_an_error(standin):
    lin, link, p = standin
    heavy = SimpleNamespace(A=lin.A.copy(), B=lin.B, mass=lin.mass)
    nz = p.nz
    heavy.A[nz:, nz:] -= np.linalg.solve(p.M, 2 * 2 * np.pi * 140.0 * np.eye(nz))  # every mode over-damped
    loop = SampledServoLoop(heavy, link, KP, KD, T, 200.0, 500.0)
    with pytest.raises(FlexrobotError, match="no oscillatory mode damped less than"):
        design_strain_damping(loop)


def test_modes_and_damping_ratios_of_known_oscillators():
    """Two decoupled oscillators (10 Hz at 5 %, 40 Hz at 2 %) and a real pole: the continuous and the sampled
    (exp(A T)) descriptions give the frequencies and damping ratios, by frequency; left and right
    eigenvectors are biorthonormal."""
    blocks = []
    for f, zeta in ((40.0, 0.02), (10.0, 0.05)):
        w = 2 * np.pi * f
        blocks.append(np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]]))
    a = np.zeros((5, 5))
    a[:2, :2], a[2:4, 2:4], a[4, 4] = blocks[0], blocks[1], -50.0
    f, zeta = damping_ratios(a)
    np.testing.assert_allclose(f, [10.0, 40.0], rtol=1e-12)
    np.testing.assert_allclose(zeta, [0.05, 0.02], rtol=1e-10)
    s, right, left = elastic_modes(a)
    np.testing.assert_allclose(left @ right, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(a @ right, right * s, atol=1e-9 * np.abs(a).max())
    assert len(elastic_modes(a, min_hz=20.0)[0]) == 1
    for k in range(2):
        assert damping_ratio(np.exp(s[k] * T), T) == pytest.approx(zeta[k], rel=1e-10)


def test_follow_takes_each_eigenvalue_once():
    assert follow([1.0, 1.01], [1.005, 3.0]) == [1.005, 3.0]
    assert follow([2.0j, -2.0j], [-1.9j, 2.1j, 0.0]) == [2.1j, -1.9j]


def test_strain_rate_feedback_opposes_the_strain_rate():
    k = np.zeros((3, 6))
    k[0, 0], k[1, 3], k[2, 5] = 100.0, 50.0, -20.0
    damping = StrainRateDamping(k)
    rate = np.array([1e-3, 0.0, 0.0, 2e-3, 0.0, 1e-3])
    m = Measurement(0.0, np.zeros(3), np.zeros(3), strain_rate_1_s=rate)
    np.testing.assert_allclose(damping.torque(m), [-0.1, -0.1, 0.02], rtol=1e-14)
    for shape in ((6, 3), (3, 5), (3,)):
        with pytest.raises(FlexrobotError, match="3 x 6"):
            StrainRateDamping(np.zeros(shape))


def test_modes_keep_the_band_between_min_hz_and_the_sampling_limit(standin):
    """``modes(K, min_hz)``: the oscillatory eigenvalues with 2 pi min_hz < Im s < 0.9 pi / T, by |s|; a higher
    min_hz drops exactly the modes below it (here the stand-in's elastic modes from 30 Hz on)."""
    lin, link, _ = standin
    loop = SampledServoLoop(lin, link, KP, KD, T, 200.0, 500.0)
    z_all = np.linalg.eigvals(loop.matrix(np.zeros((3, 6))))
    s_all = np.log(z_all[np.abs(z_all) > 0].astype(complex)) / T
    for min_hz in (2.0, 25.0, 60.0):
        z, s, right, left = loop.modes(np.zeros((3, 6)), min_hz)
        want = np.sort(np.abs(s_all[(s_all.imag > 2 * np.pi * min_hz) & (s_all.imag < 0.9 * np.pi / T)]))
        np.testing.assert_allclose(np.abs(s), want, rtol=1e-9)
        np.testing.assert_allclose(np.exp(s * T), z, rtol=1e-12)
    f2, _ = loop.damping_ratios(np.zeros((3, 6)), 2.0)
    f60, _ = loop.damping_ratios(np.zeros((3, 6)), 60.0)
    assert np.any(f2 < 50.0) and 0 < len(f60) < len(f2) - 3  # 30, 36, 43, 50 Hz dropped


# -- the design's comparisons at their boundaries, on loops with known eigenvalues ------------------------------


#: the diagonal loops' period (s): a power of two, so that s = log(z) / T_EXACT adds no rounding
T_EXACT = 2.0 ** -10


def _diagonal_loop(z, input_map=None, output_rows=None):
    """A sampled loop of period T_EXACT whose one-period map is P(K) = diag(z) + U K V (its matrices set
    directly): at K = 0 its eigenvalues are z exactly (LAPACK returns a diagonal matrix's entries) and its
    eigenvectors the unit vectors; U, V default to ones (every mode reached)."""
    n = len(z)
    loop = object.__new__(SampledServoLoop)
    loop.period_s = T_EXACT
    loop.p0 = np.diag(np.asarray(z, dtype=complex))
    loop.input_map = np.ones((n, 3)) if input_map is None else input_map
    loop.output_rows = np.ones((6, n)) if output_rows is None else output_rows
    return loop


def _sampled(hz, zeta):
    """z = exp(s T_EXACT) of a mode of natural frequency ``hz`` and damping ratio ``zeta``."""
    w = 2 * np.pi * hz
    return np.exp(complex(-zeta * w, w * np.sqrt(1 - zeta ** 2)) * T_EXACT)


def _exactly(z0, quantity, target):
    """z within ulps of z0 (its modulus and angle moved) such that quantity(s), s = log(z) / T_EXACT computed as
    the loop computes it, equals ``target`` exactly."""
    angle, radius = np.angle(z0), abs(z0)
    for i in range(-20, 21):
        for k in range(-40, 41):
            z = (radius + i * np.spacing(radius)) * np.exp(1j * (angle + k * np.spacing(angle)))
            if quantity(np.log(np.array([z]).astype(complex))[0] / T_EXACT) == target:
                return z
    raise AssertionError("no such z")


def test_the_modes_band_is_open_at_min_hz_and_at_the_sampling_limit():
    """``modes``: 2 pi min_hz < Im s < 0.9 pi / T, both strict (a mode exactly on either end is left out), as
    ``elastic_modes``' Im s > 2 pi min_hz."""
    low = _exactly(np.exp(complex(-10.0, 2 * np.pi * 40.0) * T_EXACT), lambda s: s.imag, 2 * np.pi * 40.0)
    high = _exactly(np.exp(complex(-10.0, 0.9 * np.pi / T_EXACT) * T_EXACT), lambda s: s.imag, 0.9 * np.pi / T_EXACT)
    inside = _sampled(100.0, 0.05)
    z, s, _, _ = _diagonal_loop([low, inside, high]).modes(np.zeros((3, 6)), min_hz=40.0)
    np.testing.assert_array_equal(z, [inside])
    assert len(_diagonal_loop([low, high]).modes(np.zeros((3, 6)), min_hz=39.0)[0]) == 1  # the low one
    a = np.diag([complex(-1.0, 2 * np.pi * 40.0), complex(-1.0, 2 * np.pi * 41.0)])
    s, _, _ = elastic_modes(a, min_hz=40.0)
    np.testing.assert_array_equal(s, [a[1, 1]])


def test_the_least_damped_target_is_strictly_below_max_target_hz():
    """``mode=None``: a lighter mode exactly at |s| = 2 pi MAX_TARGET_HZ is above the gauges' band; the target
    is the least damped mode below it."""
    from flexrobot.control.active_damping import MAX_TARGET_HZ

    edge = _exactly(_sampled(MAX_TARGET_HZ, 0.01), np.abs, 2 * np.pi * MAX_TARGET_HZ)
    loop = _diagonal_loop([_sampled(100.0, 0.05), edge, _sampled(60.0, 0.2)])
    z, _, _, _ = loop.modes(np.zeros((3, 6)))
    _, mode, _, _ = design_strain_damping(loop, mode=None, gain=1.0)
    assert z[mode] == _sampled(100.0, 0.05)


def test_a_mode_reached_at_exactly_reach_of_the_best_counts():
    """The reach |psi^H U| |V phi| of a mode at exactly REACH times the best: the lowest lightly damped such
    mode is the "first" target, and a band mode at that reach joins the group (its term enters K, with the
    target's weight: the terms are normalised before the sum; here they fall on K_00 and K_11)."""
    from flexrobot.control.active_damping import REACH

    z = [_sampled(50.0, 0.05), _sampled(100.0, 0.05), _sampled(105.0, 0.05)]
    for scale, first, in_group in ((REACH, 0, True), (np.nextafter(REACH, 0.0), 1, False)):
        u, v = np.zeros((3, 3)), np.zeros((6, 3))
        u[0, 0], u[1, 0], u[2, 1] = scale, 1.0, scale  # mode 0 and mode 2 at `scale` of mode 1's reach
        v[0, 0], v[0, 1], v[1, 2] = 1.0, 1.0, 1.0
        loop = _diagonal_loop(z, u, v)
        assert design_strain_damping(loop, gain=1.0)[1] == first
        k, mode, _, _ = design_strain_damping(loop, mode=1, gain=1.0)
        assert (k[1, 1] != 0.0) == in_group and k[0, 0] != 0.0
        if in_group:
            assert abs(k[1, 1]) == pytest.approx(abs(k[0, 0]), rel=1e-12)


def test_the_stability_limit_is_the_first_gain_with_an_eigenvalue_on_the_unit_circle():
    """One mode z0 = x0 + i y0 moved along the real axis by the gain (U, V pick it: P(g K) = z0 - g): the
    design's geometric sequence g_k = 1e-4 GAIN_RATIO^k (the unit gain is 1 here) reaches |z| = 1 exactly at
    g_24; that gain is the stability limit (|z| = 1 is not stable) where the search stops, and the cap
    margin * limit is inclusive:
    a margin that makes it equal to the chosen gain keeps that gain."""
    from flexrobot.control.active_damping import GAIN_RATIO

    gains = [1e-4]
    for _ in range(30):
        gains.append(gains[-1] * GAIN_RATIO)
    x0 = gains[24] - 0.95
    x = x0 - gains[24]
    y0 = np.sqrt(1.0 - x * x)
    y0 = next(y for y in y0 + np.spacing(y0) * np.arange(-20, 21) if np.abs(np.array([complex(x, y)]))[0] == 1.0)
    u, v = np.zeros((1, 3)), np.zeros((6, 1))
    u[0, 0], v[0, 0] = 1.0, 1.0
    loop = _diagonal_loop([complex(x0, y0)], u, v)
    assert abs(complex(x0, y0)) < 1.0 and all(abs(complex(x0 - g, y0)) < 1.0 for g in gains[:24])
    matrices = []
    loop.matrix = lambda gain_matrix: matrices.append(gain_matrix) or SampledServoLoop.matrix(loop, gain_matrix)
    k, mode, limit, g = design_strain_damping(loop, mode=0)
    assert limit == gains[24]
    assert len(matrices) == 1 + 25  # K = 0 for the modes, then g_0 .. g_24: the search stops at the limit
    assert k[0, 0] < 0.0 and g in gains and g <= 0.5 * limit
    margin = g / limit
    margin = next(m for m in margin + np.spacing(margin) * np.arange(-20, 21) if m * limit == g)
    assert design_strain_damping(loop, mode=0, margin=margin)[3] == g
    assert design_strain_damping(loop, mode=0, margin=np.nextafter(margin, 0.0))[3] < g
