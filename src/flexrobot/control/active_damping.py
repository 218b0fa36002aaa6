"""Active damping of the links through the drives: strain gauges at the root of each driven link, strain-rate
output feedback designed on the linearised robot under the *sampled* servo (modal damping injection).

Sensor. A gauge pair on the surface of driven link i at x_g (a tenth of its length from the clamped end, the
floating frame's origin) measures the bending strain in the link's two bending planes,

    eps_y = (d / 2) d^2 u_y / dx^2,   eps_z = (d / 2) d^2 u_z / dx^2      (Euler-Bernoulli, d the diameter)

linear in the elastic coordinates: eps_i = S q_f,i with S from the second derivatives of the beam's cubic
Hermite interpolation (:func:`flexrobot.sensors.root_strain_matrix`). The plant reports the true strains (6,) in its measurement
(``Measurement.strain``); :class:`flexrobot.sensors.Sensors` adds the gauges' noise and bandwidth and forms the
strain rate.

Feedback. tau_damp = -K eps_dot (K: 3 x 6, N m s per unit strain). The loop is non-collocated (the links sit
between the drive torque and the gauge), so K is not chosen by a passivity argument but on the linearised
robot closed by the servo *as the controller runs it* (:class:`SampledServoLoop`): the plant discretised with
a zero-order hold over the control period, the servo's PD on the encoders' filtered backward-difference rate,
the gauges' amplifier low-pass and the strain rate through the same rate filter (:class:`flexrobot.sensors.Sensors`).
One control period maps the augmented state by P(K) = P_0 + U K V, so a mode z_k (right and left eigenvectors
phi_k, psi_k; psi_k^H phi_k = 1) moves to first order by dz_k = (psi_k^H U) K (V phi_k) = b K c, and
K_ij proportional to -Re(conj(z_k) b_i c_j) shrinks |z_k| at the fastest rate. The direction of K is the sum of
these over the target and the modes of its band, each normalised (the modes weigh equally, however far the
feedback reaches each): the target's damping grows with the gain while the other modes see an indefinite
perturbation (spill-over). The gain is the one with the best damping of the band on a geometric sequence,
capped at half the first gain at which an eigenvalue of P reaches the unit circle (a gain margin of 2 in the
sampled linear model): this eigenvalue check is the stability argument for the non-collocated loop, repeated at the other loads and
points in docs/control.md (it is local: the linearisation about the static equilibrium).

The continuous-time design (the PD closed in continuous time, no sampling or filters) gives the opposite sign on
the paper robot: its gain (about 560 N m s per unit strain) moved the ~56 Hz pair from 0.23 to 0.45 damping in
continuous time but destabilised the sampled loop (the simulation diverged at k = 3 in 58 ms, measured): the
rate filter, the hold and the amplifier lag the strain rate by about 60 degrees at the pair's frequency.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import FlexrobotError
from ..sensors import root_strain_matrix

#: Modes above this (Hz) are not targeted (the strain gauges' and the loop's bandwidth).
MAX_TARGET_HZ = 150.0
#: Gain search: ratio of the geometric sequence and its number of steps.
GAIN_RATIO = 1.5
STEPS = 60
#: Relative half-width of the frequency band around the target: its modes are damped together (the symmetric
#: robot's modes come in pairs, split by a few per cent away from the workspace centre: 55.8 / 59.2 Hz at the
#: paper circle's start) and the band's least damping ratio is what the gain search maximises.
BAND = 0.15
#: "Lightly damped" for the choice of the first mode to damp.
LIGHT_DAMPING = 0.3
#: A mode of the band is reached by the feedback if its modal gain |psi^H U| |V phi| is at least this fraction of
#: the band's largest.
REACH = 0.1


def strain_rows(lin, link) -> np.ndarray:
    """The root strains (6,) as rows on the linearised robot's minimal coordinates z (6, n_z).

    Parameters
    ----------
    lin : LinearizedRobot
        The linearised robot (:func:`flexrobot.linearize`).
    link : FlexibleLinkModel
        The driven link (gives the gauges' strain matrix).

    Examples
    --------
    >>> import numpy as np
    >>> from dataclasses import replace
    >>> from flexrobot.config import default_config
    >>> from flexrobot.linearization import linearize
    >>> from flexrobot.system import RobotModel
    >>> cfg = default_config()
    >>> coarse = replace(cfg, fem=replace(cfg.fem, elements=1))   # one beam element per link: fast
    >>> lin = linearize(coarse, (0.1, 0.0, -0.7))
    >>> link = RobotModel.from_config(coarse).link
    >>> strain_rows(lin, link).shape   # two strains per link on 3 drives + 3 x 6 elastic coordinates
    (6, 21)
    """
    s = root_strain_matrix(link)
    ne = s.shape[1]
    nz = lin.mass.shape[0]
    out = np.zeros((6, nz))
    for i in range(3):
        out[2 * i:2 * i + 2, 3 + i * ne:3 + (i + 1) * ne] = s
    return out


def servo_closed_loop(lin, kp_Nm_rad, kd_Nm_s_rad) -> np.ndarray:
    """A of the linearised robot with the drive PD tau = -K_P theta - K_D theta_dot closed in continuous time
    (deviations): the limit of :class:`SampledServoLoop` as the period and the filters' lags go to zero.

    Parameters
    ----------
    lin : LinearizedRobot
        The linearised robot.
    kp_Nm_rad, kd_Nm_s_rad : float or array_like (3,)
        The servo's stiffness (N m/rad) and damping (N m s/rad).

    Examples
    --------
    >>> import numpy as np
    >>> from dataclasses import replace
    >>> from flexrobot.config import default_config
    >>> from flexrobot.linearization import linearize
    >>> from flexrobot.system import RobotModel
    >>> cfg = default_config()
    >>> coarse = replace(cfg, fem=replace(cfg.fem, elements=1))   # one beam element per link: fast
    >>> lin = linearize(coarse, (0.1, 0.0, -0.7))
    >>> link = RobotModel.from_config(coarse).link
    >>> a = servo_closed_loop(lin, 6000.0, 130.0)
    >>> a.shape, bool(np.linalg.eigvals(a).real.max() < 0.0)   # the servo alone is stable
    ((42, 42), True)
    """
    nz = lin.mass.shape[0]
    c_pos = np.zeros((3, 2 * nz))
    c_pos[:, :3] = np.eye(3)
    c_vel = np.zeros((3, 2 * nz))
    c_vel[:, nz:nz + 3] = np.eye(3)
    return lin.A - lin.B @ (np.asarray(kp_Nm_rad) * np.eye(3) @ c_pos + np.asarray(kd_Nm_s_rad) * np.eye(3) @ c_vel)


class SampledServoLoop:
    """The linearised robot under the sampled servo and the strain-rate feedback: one control period as a matrix.

    State after the measurement at t_k: (x_k, theta_k, r_k, f_k, rho_k): the plant's deviations, the encoder
    angles, their filtered rate r_k = (1 - a) r_k-1 + a (theta_k - theta_k-1)/T, the gauges' amplified strains
    f_k = f_k-1 + b (eps_k - f_k-1) and their filtered rate rho_k (the same filter as r_k), exactly as
    :class:`flexrobot.sensors.Sensors` forms them. The torque tau_k = -K_P theta_k - K_D r_k - K rho_k is held
    over [t_k, t_k+1] (zero-order hold; the closed loop applies it at once).

    Parameters
    ----------
    lin : LinearizedRobot
    link : FlexibleLinkModel
        Gives the gauges' strain rows.
    kp_Nm_rad, kd_Nm_s_rad : float
        The servo's PD (equivalent drive stiffness and damping).
    period_s : float
        The control period T (s).
    velocity_filter_hz, strain_filter_hz : float
        The rate filter's and the gauges' amplifier's cut-offs (Hz), as :class:`flexrobot.sensors.SensorModel`.
    rate_observer_hz : float, optional
        With it, the servo's rate is the model-based observer's
        (:class:`~flexrobot.control.rate_observer.DriveRateObserver`, this bandwidth) instead of the filtered difference: r_k is then the observer's rate and the state gains its
        angle and model-error estimates (3 + 3); its model acceleration is ``drive_inertia``^-1 tau_k.
    drive_inertia : array (3, 3), optional
        The observer's model inertia M0 (kg m^2), needed with ``rate_observer_hz``.
    rate_observer_order : {2, 3}
        The observer with or without its model-error state (its d block is then held at 0).
    rate_split : (float, float) or (float, float, float), optional
        (f_s Hz, beta[, alpha]): the servo's rate is beta r_k + (alpha - beta) y_k (alpha = 1 by default), y the
        second-order Butterworth low-pass
        (:class:`~flexrobot.control.low_pass.SecondOrderLowPass`, cut-off f_s) of r
        (:class:`~flexrobot.control.asmnn_plus.ASMNNPlus`'s ``rate_split_hz``, ``rate_split_high``,
        ``rate_split_low``); the state gains the filter's output y_k and its two delays (3 + 6).

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.linearization import linearize
    >>> from flexrobot.system import RobotModel
    >>> cfg = default_config().with_fem(elements=2)
    >>> loop = SampledServoLoop(linearize(cfg, np.array([0.0, 0.0, -0.7])), RobotModel.from_config(cfg).link,
    ...                         6000.0, 130.0, 1e-3, 200.0, 500.0)
    >>> bool(loop.spectral_radius(np.zeros((3, 6))) < 1.0)   # the servo alone is stable
    True
    """

    def __init__(self, lin, link, kp_Nm_rad, kd_Nm_s_rad, period_s, velocity_filter_hz, strain_filter_hz,
                 rate_observer_hz=None, drive_inertia=None, rate_observer_order: int = 3, rate_split=None):
        from scipy.linalg import expm

        from .low_pass import low_pass_coefficients

        from .rate_observer import observer_gain, transition

        n = lin.A.shape[0]
        nz = n // 2
        self.period_s = float(period_s)
        t = self.period_s
        aug = np.zeros((n + 3, n + 3))
        aug[:n, :n], aug[:n, n:] = lin.A, lin.B
        hold = expm(aug * t)
        ad, bd = hold[:n, :n], hold[:n, n:]
        c_theta = np.zeros((3, n))
        c_theta[:, :3] = np.eye(3)
        c_strain = np.zeros((6, n))
        c_strain[:, :nz] = strain_rows(lin, link)
        a = t / (t + 1.0 / (2.0 * np.pi * velocity_filter_hz))  # Sensors' rate filter
        b = 1.0 - np.exp(-2.0 * np.pi * strain_filter_hz * t)  # the amplifier
        observer = rate_observer_hz is not None
        base = n + 18 + (6 if observer else 0)
        size = base + (9 if rate_split is not None else 0)
        ix, ith, ir = slice(0, n), slice(n, n + 3), slice(n + 3, n + 6)
        i_f, irho = slice(n + 6, n + 12), slice(n + 12, n + 18)
        i_obs = [slice(n + 18, n + 21), ir, slice(n + 21, n + 24)]  # the observer's angle, rate (in r), model error
        i_y, i_s1, i_s2 = slice(base, base + 3), slice(base + 3, base + 6), slice(base + 6, base + 9)
        if observer:
            gain = observer_gain(rate_observer_hz, t, rate_observer_order)
            correct = np.eye(3) - np.outer(gain, [1.0, 0.0, 0.0])
            f_obs = correct @ transition(t)  # per drive: x_k+1 = F x_k + g a_k + L theta_k+1
            if rate_observer_order == 2:
                f_obs[:, 2] = f_obs[2, :] = 0.0  # no model-error state: d = 0
            g_obs = correct @ np.array([0.5 * t * t, t, 0.0])
            inv_inertia = np.linalg.inv(np.asarray(drive_inertia, dtype=float))

        def propagate(rows_x, rows_tau):  # the other blocks of step k+1 from x_k+1's rows and the held torque's
            p = np.zeros((size, rows_x.shape[1]))
            p[ix] = rows_x
            p[ith] = c_theta @ rows_x
            if observer:
                for j in range(3):
                    p[i_obs[j]] = gain[j] * p[ith] + g_obs[j] * (inv_inertia @ rows_tau)
            else:
                p[ir] = a / t * p[ith]
            p[i_f] = b * c_strain @ rows_x
            p[irho] = a / t * p[i_f]
            return p

        torque = np.zeros((3, size))
        torque[:, ith] = -np.asarray(kp_Nm_rad) * np.eye(3)
        torque[:, ir] = -np.asarray(kd_Nm_s_rad) * np.eye(3)
        if rate_split is not None:  # the rate beta r + (alpha - beta) y
            beta, alpha = float(rate_split[1]), float(rate_split[2]) if len(rate_split) > 2 else 1.0
            torque[:, i_y] = (alpha - beta) * torque[:, ir]
            torque[:, ir] *= beta
        rows = bd @ torque
        rows[:, ix] += ad
        p0 = propagate(rows, torque)
        if observer:
            for j in range(3):
                for k in range(3):
                    p0[i_obs[j], i_obs[k]] += f_obs[j, k] * np.eye(3)
        else:
            p0[ir, ith] -= a / t * np.eye(3)
            p0[ir, ir] += (1 - a) * np.eye(3)
        p0[i_f, i_f] += (1 - b) * np.eye(6)
        p0[irho, i_f] -= a * b / t * np.eye(6)  # f_k+1 - f_k = b (eps_k+1 - f_k)
        p0[irho, irho] += (1 - a) * np.eye(6)
        u = propagate(-bd, -np.eye(3))  # U (size, 3): P(K) = P0 + U K V
        if rate_split is not None:  # direct form II transposed on r_k+1 (its rows are final above)
            bf, af = low_pass_coefficients(float(rate_split[0]), t)
            eye3 = np.eye(3)
            for m in (p0, u):
                r_new = m[ir].copy()
                m[i_y] = bf[0] * r_new
                m[i_s1] = (bf[1] - af[1] * bf[0]) * r_new
                m[i_s2] = (bf[2] - af[2] * bf[0]) * r_new
            p0[i_y, i_s1] += eye3  # y_k+1 = b0 r_k+1 + s1_k
            p0[i_s1, i_s1] += -af[1] * eye3  # s1_k+1 = b1 r - a1 y + s2_k
            p0[i_s1, i_s2] += eye3
            p0[i_s2, i_s1] += -af[2] * eye3  # s2_k+1 = b2 r - a2 y
        self.p0 = p0
        self.input_map = u
        self.output_rows = np.zeros((6, size))  # V: rho_k
        self.output_rows[:, irho] = np.eye(6)

    def matrix(self, gain_matrix) -> np.ndarray:
        """P(K): the augmented state's map over one control period.

        Parameters
        ----------
        gain_matrix : array_like (3, 6)
            K, N m s per unit strain: the drive torques from the gauges' filtered strain rates.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.linearization import linearize
        >>> from flexrobot.system import RobotModel
        >>> cfg = default_config().with_fem(elements=1)
        >>> loop = SampledServoLoop(linearize(cfg, np.array([0.0, 0.0, -0.7])), RobotModel.from_config(cfg).link,
        ...                         6000.0, 130.0, 1e-3, 200.0, 500.0)
        >>> bool(np.array_equal(loop.matrix(np.zeros((3, 6))), loop.p0))   # K = 0: the servo alone
        True
        """
        return self.p0 + self.input_map @ np.asarray(gain_matrix, dtype=float) @ self.output_rows

    def spectral_radius(self, gain_matrix) -> float:
        """max |z| of P(K) (< 1: the sampled linear loop is stable).

        Parameters
        ----------
        gain_matrix : array_like (3, 6)
            K, N m s per unit strain.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.linearization import linearize
        >>> from flexrobot.system import RobotModel
        >>> cfg = default_config().with_fem(elements=1)
        >>> loop = SampledServoLoop(linearize(cfg, np.array([0.0, 0.0, -0.7])), RobotModel.from_config(cfg).link,
        ...                         6000.0, 130.0, 1e-3, 200.0, 500.0)
        >>> bool(loop.spectral_radius(np.zeros((3, 6))) < 1.0)
        True
        """
        return float(np.max(np.abs(np.linalg.eigvals(self.matrix(gain_matrix)))))

    def modes(self, gain_matrix, min_hz: float = 2.0):
        """(z, s, right, left): the oscillatory eigenvalues of P(K) with 2 pi min_hz < Im s < 0.9 pi / T, where
        s = log(z) / T is their continuous-time equivalent, by natural frequency |s|, with right and left
        eigenvectors.

        Parameters
        ----------
        gain_matrix : array_like (3, 6)
            K, N m s per unit strain.
        min_hz : float
            Lowest frequency kept (Hz).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.linearization import linearize
        >>> from flexrobot.system import RobotModel
        >>> cfg = default_config().with_fem(elements=1)
        >>> loop = SampledServoLoop(linearize(cfg, np.array([0.0, 0.0, -0.7])), RobotModel.from_config(cfg).link,
        ...                         6000.0, 130.0, 1e-3, 200.0, 500.0)
        >>> z, s, right, left = loop.modes(np.zeros((3, 6)))
        >>> bool(np.all(np.abs(z) < 1.0)), bool(np.all(np.diff(np.abs(s)) >= 0.0))   # stable, by frequency
        (True, True)
        """
        z, right = np.linalg.eig(self.matrix(gain_matrix))
        left = np.linalg.inv(right)
        with np.errstate(divide="ignore", invalid="ignore"):  # z = 0: the measured blocks' deadbeat part
            s = np.log(z.astype(complex)) / self.period_s
        keep = np.nonzero((s.imag > 2 * np.pi * min_hz) & (s.imag < 0.9 * np.pi / self.period_s))[0]
        keep = keep[np.argsort(np.abs(s[keep]))]
        return z[keep], s[keep], right[:, keep], left[keep, :]

    def damping_ratios(self, gain_matrix, min_hz: float = 2.0):
        """(frequency Hz, damping ratio) of the oscillatory modes of P(K), by frequency.

        Parameters
        ----------
        gain_matrix : array_like (3, 6)
            K, N m s per unit strain.
        min_hz : float
            Lowest frequency kept (Hz).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.linearization import linearize
        >>> from flexrobot.system import RobotModel
        >>> cfg = default_config().with_fem(elements=1)
        >>> loop = SampledServoLoop(linearize(cfg, np.array([0.0, 0.0, -0.7])), RobotModel.from_config(cfg).link,
        ...                         6000.0, 130.0, 1e-3, 200.0, 500.0)
        >>> f_hz, zeta = loop.damping_ratios(np.zeros((3, 6)))
        >>> bool(np.all((zeta > 0.0) & (zeta < 1.0)))
        True
        """
        _, s, _, _ = self.modes(gain_matrix, min_hz)
        return np.abs(s) / (2 * np.pi), -s.real / np.abs(s)


def elastic_modes(a: np.ndarray, min_hz: float = 2.0):
    """Eigenvalues (upper half-plane, above ``min_hz``) by frequency, with right and left eigenvectors.

    Parameters
    ----------
    a : ndarray (N, N)
        A state matrix.
    min_hz : float
        Lowest frequency kept (Hz).

    Examples
    --------
    >>> s, right, left = elastic_modes(np.array([[0.0, 1.0], [-(2 * np.pi * 10.0) ** 2, 0.0]]))
    >>> round(float(s[0].imag / (2 * np.pi)), 6), bool(np.isclose(left[0] @ right[:, 0], 1.0))   # 10 Hz
    (10.0, True)
    """
    s, right = np.linalg.eig(a)
    left = np.linalg.inv(right)  # rows: left eigenvectors with psi^H phi = 1 (as rows of V^-1)
    keep = np.nonzero((s.imag > 2 * np.pi * min_hz))[0]
    keep = keep[np.argsort(s.imag[keep])]
    return s[keep], right[:, keep], left[keep, :]


def damping_ratios(a: np.ndarray, min_hz: float = 2.0):
    """(frequency Hz, damping ratio) of the oscillatory modes of ``a`` above ``min_hz``, by frequency.

    Parameters
    ----------
    a : ndarray (N, N)
        A state matrix.
    min_hz : float
        Lowest frequency kept (Hz).

    Examples
    --------
    >>> w, zeta = 2 * np.pi * 10.0, 0.05
    >>> f, z = damping_ratios(np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]]))
    >>> f.round(6), z.round(6)   # Hz; 1
    (array([10.]), array([0.05]))
    """
    s, _, _ = elastic_modes(a, min_hz)
    return np.abs(s) / (2 * np.pi), -s.real / np.abs(s)


def damping_ratio(z, period_s: float) -> float:
    """The damping ratio of the sampled eigenvalue z (s = log(z) / T).

    Parameters
    ----------
    z : complex
        An eigenvalue of a one-period map.
    period_s : float
        The period T (s).

    Examples
    --------
    >>> s = complex(-0.05 * 2 * np.pi * 10.0, 2 * np.pi * 10.0 * np.sqrt(1 - 0.05 ** 2))   # 10 Hz, zeta 0.05
    >>> round(damping_ratio(np.exp(s * 1e-3), 1e-3), 6)
    0.05
    """
    s = np.log(complex(z)) / period_s
    return float(-s.real / abs(s))


def follow(tracked, eigenvalues):
    """Each of ``tracked`` replaced by the nearest of ``eigenvalues`` not taken yet (a continuation step).

    Parameters
    ----------
    tracked : sequence of complex
        The eigenvalues followed so far.
    eigenvalues : sequence of complex
        The eigenvalues at the next gain.

    Examples
    --------
    >>> follow([1.0 + 1.0j, 0.5], [0.52, 0.9 + 1.1j, 3.0])
    [(0.9+1.1j), 0.52]
    """
    free = list(eigenvalues)
    out = []
    for z0 in tracked:
        j = int(np.argmin(np.abs(np.asarray(free) - z0)))
        out.append(free.pop(j))
    return out


def design_strain_damping(loop: SampledServoLoop, mode="first", gain: float | None = None, margin: float = 0.5):
    """The strain-rate feedback K (3, 6) of the module docstring on the sampled servo loop ``loop``.

    Parameters
    ----------
    loop : SampledServoLoop
        The linearised robot under the sampled servo.
    mode : int or "first" or None
        Which oscillatory mode of the servo loop (index by frequency, above 2 Hz) to damp; "first": the lowest
        damped less than :data:`LIGHT_DAMPING`; None: the least damped one below :data:`MAX_TARGET_HZ`.
    gain : float, optional
        g (K = g times the unit direction); default: the gain of the sequence with the best least damping of
        the target's group (their eigenvalues followed from gain to gain), capped at ``margin`` times the first
        gain that destabilises P(K).
    margin : float
        The cap as a fraction of the stability limit (1/2: a gain margin of 2).

    Returns
    -------
    K : (3, 6), N m s; the target's index in :meth:`SampledServoLoop.modes`; the stability limit g_max (inf if
    none was found on the sequence) and the chosen g.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.linearization import linearize
    >>> from flexrobot.system import RobotModel
    >>> cfg = default_config().with_fem(elements=1)
    >>> loop = SampledServoLoop(linearize(cfg, np.array([0.0, 0.0, -0.7])), RobotModel.from_config(cfg).link,
    ...             6000.0, 130.0, 1e-3, 200.0, 500.0)
    >>> k, mode, limit, g = design_strain_damping(loop)
    >>> k.shape, bool(loop.spectral_radius(k) < 1.0), bool(g <= 0.5 * limit)   # stable, gain margin 2
    ((3, 6), True, True)
    """
    zero = np.zeros((3, 6))
    z, s, right, left = loop.modes(zero)
    zeta = -s.real / np.abs(s)
    # each mode's modal gain |psi^H U| |V phi|: how far the feedback reaches it
    reach = np.array([np.linalg.norm(left[k] @ loop.input_map) * np.linalg.norm(loop.output_rows @ right[:, k])
                      for k in range(len(s))])
    if mode is None:
        mode = int(np.argmin(np.where(np.abs(s) < 2 * np.pi * MAX_TARGET_HZ, zeta, np.inf)))
    elif mode == "first":
        lightly = zeta < LIGHT_DAMPING  # the reach is measured among these (a servo with a rate filter has
        # well-damped filter modes near the links' pair that the feedback reaches far better: 61-67 Hz, zeta ~1)
        light = np.nonzero(lightly & (reach >= REACH * reach[lightly].max(initial=0.0)))[0]
        if not len(light):
            raise FlexrobotError(f"strain damping: no oscillatory mode damped less than {LIGHT_DAMPING}")
        mode = int(light[0])
    f_target = abs(s[mode])
    band = np.nonzero((np.abs(np.abs(s) - f_target) < BAND * f_target) & ((zeta < LIGHT_DAMPING) | (np.arange(len(s)) == mode)))[0]
    # the band's lightly damped modes the feedback reaches (the others, e.g. the 78 Hz mode the drives barely move,
    # or the well-damped modes of the rate split's filter, are left out of the direction and of the damping measure)
    group = [k for k in band if reach[k] >= REACH * reach[band].max()]
    direction = np.zeros((3, 6))
    for k in group:
        b = left[k] @ loop.input_map  # psi^H U (3,)
        c = loop.output_rows @ right[:, k]  # V phi (6,)
        term = -np.real(np.conj(z[k]) * np.outer(b, c))  # d|z_k| / dK_ij = Re(conj(z_k) b_i c_j) / |z_k|
        direction += term / np.linalg.norm(term)
    direction /= np.linalg.norm(direction)
    limit = np.inf
    if gain is None:
        # a geometric sequence from a gain that moves the target by ~1e-4 of |z| to first order, following the
        # group's eigenvalues from gain to gain (nearest neighbour), until P(K) has an eigenvalue on or outside
        # the unit circle; keep the gain with the best least damping of the group below half that limit
        b = left[mode] @ loop.input_map
        unit = 1.0 / max(abs(b @ direction @ (loop.output_rows @ right[:, mode])), 1e-300)
        tracked, g, candidates = [z[k] for k in group], 1e-4 * unit, []
        for _ in range(STEPS):
            eig = np.linalg.eigvals(loop.matrix(g * direction))
            if np.max(np.abs(eig)) >= 1.0:
                limit = g
                break
            tracked = follow(tracked, eig)
            candidates.append((min(damping_ratio(zk, loop.period_s) for zk in tracked), g))
            g *= GAIN_RATIO
        # the loop without the feedback (g = 0) unless a candidate below the cap damps the group better
        start = (min(damping_ratio(z[k], loop.period_s) for k in group), 0.0)
        gain = max([start] + [c for c in candidates if c[1] <= margin * limit])[1]
    return gain * direction, mode, limit, gain


@njit(cache=True)
def damping_torque_kernel(gain, rate, out):
    """tau_damp = -K eps_dot into ``out`` (3,), N m (:class:`StrainRateDamping`; the compiled law's too)."""
    for i in range(3):
        d = 0.0
        for j in range(rate.shape[0]):
            d += -gain[i, j] * rate[j]
        out[i] = d


class StrainRateDamping:
    """tau_damp = -K eps_dot (N m) from the measured strain rates (6,), or zero without gauges.

    Parameters
    ----------
    gain_matrix : array_like (3, 6)
        K (N m s per unit strain).

    Examples
    --------
    >>> from flexrobot.sensors import Measurement
    >>> damping = StrainRateDamping(np.ones((3, 6)))
    >>> m = Measurement(0.0, np.zeros(3), np.zeros(3), strain_rate_1_s=np.full(6, 1e-3))
    >>> damping.torque(m)   # N m
    array([-0.006, -0.006, -0.006])
    """

    def __init__(self, gain_matrix):
        self.K = np.asarray(gain_matrix, dtype=float)
        if self.K.shape != (3, 6):
            raise FlexrobotError(f"strain damping gain: expected a 3 x 6 matrix, got {self.K.shape}")

    def torque(self, measurement) -> np.ndarray:
        """-K eps_dot (3,), N m; zero if the measurement has no strain rates.

        Parameters
        ----------
        measurement : Measurement
            Its ``strain_rate_1_s`` (6,), formed by the sensors.

        Examples
        --------
        >>> from flexrobot.sensors import Measurement
        >>> StrainRateDamping(np.ones((3, 6))).torque(Measurement(0.0, np.zeros(3), np.zeros(3)))   # no gauges
        array([0., 0., 0.])
        """
        rate = measurement.strain_rate_1_s
        out = np.zeros(3)
        if rate is not None:
            rate = np.array(rate, dtype=float)
            if rate.shape != (6,):
                raise FlexrobotError(f"strain damping: expected 6 strain rates, got shape {rate.shape}")
            damping_torque_kernel(self.K, rate, out)
        return out
