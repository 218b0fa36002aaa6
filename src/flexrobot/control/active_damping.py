"""Active damping of the links through the drives: strain gauges at the root of each driven link, strain-rate
output feedback designed on the linearised robot (modal damping injection).

Sensor. A gauge pair on the surface of driven link i at x_g (a tenth of its length from the clamped end, the
floating frame's origin) measures the bending strain in the link's two bending planes,

    eps_y = (d / 2) d^2 u_y / dx^2,   eps_z = (d / 2) d^2 u_z / dx^2      (Euler-Bernoulli, d the diameter)

linear in the elastic coordinates: eps_i = S q_f,i with S from the second derivatives of the beam's cubic
Hermite interpolation (:func:`flexrobot.sensors.root_strain_matrix`). The plant reports the true strains (6,) in its measurement
(``Measurement.strain``); :class:`flexrobot.sensors.Sensors` adds the gauges' noise and bandwidth and forms the
strain rate.

Feedback. tau_damp = -K eps_dot (K: 3 x 6, N m s per unit strain). The loop is non-collocated (the links sit
between the drive torque and the gauge), so K is not chosen by a passivity argument but on the linearised
closed loop x_dot = A_s x + B tau, the servo's PD already closed (:func:`servo_closed_loop`): with mode k's
right and left eigenvectors (phi_k, psi_k; psi_k^H phi_k = 1) and eigenvalue s_k, the output feedback moves it
to first order by ds_k = -b K c, b = psi_k^H B, c = C_eps_dot phi_k, and K proportional to Re(conj(b) conj(c)^T)
(summed over the target and its partner of the same frequency) gives Re(ds_k) = -sum_ij Re(b_i c_j)^2 <= 0:
the target's damping grows with the gain while the other modes see an indefinite perturbation (spill-over).
The gain is chosen on a geometric sequence as the one with the best damping of the target's frequency band while every
closed-loop eigenvalue of the linearised robot keeps a negative real part, times a margin (1/2); the
stability argument for the non-collocated loop is this eigenvalue check, repeated at the other loads and
points in docs/control.md (it is local: the linearisation about the static equilibrium).
"""

from __future__ import annotations

import numpy as np

from ..errors import FlexrobotError
from ..sensors import root_strain_matrix

#: Modes above this (Hz) are not targeted (the strain gauges' and the loop's bandwidth).
MAX_TARGET_HZ = 150.0
#: Gain search: ratio of the geometric sequence and its number of steps.
GAIN_RATIO = 1.5
STEPS = 60
#: ... stopped after this many gains without a better damping.
PATIENCE = 4
#: Relative frequency difference of the modes of one pair, and the band in which the damping is measured.
PAIR_TOLERANCE = 0.02
BAND = 0.15
#: "Lightly damped" for the choice of the first mode to damp.
LIGHT_DAMPING = 0.3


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
    """A of the linearised robot with the drive PD tau = -K_P theta - K_D theta_dot closed (deviations).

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


def design_strain_damping(lin, link, kp_Nm_rad, kd_Nm_s_rad, mode=None, gain: float | None = None,
                          margin: float = 0.5):
    """The strain-rate feedback K (3, 6) of the module docstring for the servo loop of the linearised robot.

    Parameters
    ----------
    lin : LinearizedRobot
    link : FlexibleLinkModel
        Gives the gauges' strain rows.
    kp_Nm_rad, kd_Nm_s_rad : float or (3,)
        The servo's PD (equivalent drive stiffness and damping).
    mode : int, optional
        Which oscillatory mode (index by frequency, above 2 Hz) to damp; default the least damped one below
        :data:`MAX_TARGET_HZ`.
    gain : float, optional
        g; default: ``margin`` times the gain of a geometric sequence (times a unit scale) with the best damping
        near the target's frequency while every closed-loop eigenvalue is stable.
    margin : float
        That factor (module docstring: 1/2).

    Returns
    -------
    K : (3, 6), closed-loop A (the servo and the damping), the servo-only A, the index of the damped mode.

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
    >>> k, a_closed, a_servo, mode = design_strain_damping(lin, link, 6000.0, 130.0, mode="first")
    >>> k.shape, bool(np.linalg.eigvals(a_closed).real.max() < 0.0)   # N m s per unit strain; still stable
    ((3, 6), True)
    """
    a_servo = servo_closed_loop(lin, kp_Nm_rad, kd_Nm_s_rad)
    nz = lin.mass.shape[0]
    c_rate = np.zeros((6, 2 * nz))
    c_rate[:, nz:] = strain_rows(lin, link)
    s, right, left = elastic_modes(a_servo)
    if mode is None:  # the least damped oscillatory mode below MAX_TARGET_HZ
        zeta = np.where(np.abs(s) < 2 * np.pi * MAX_TARGET_HZ, -s.real / np.abs(s), np.inf)
        mode = int(np.argmin(zeta))
    elif mode == "first":  # the lowest oscillatory mode damped less than LIGHT_DAMPING
        mode = int(np.nonzero(-s.real / np.abs(s) < LIGHT_DAMPING)[0][0])
    # the target mode and its partners of (nearly) the same frequency: the symmetric robot's modes come in pairs,
    # and first-order perturbation of a double eigenvalue acts on its two-dimensional eigenspace
    f_target = abs(s[mode])
    group = np.nonzero(np.abs(np.abs(s) - f_target) < PAIR_TOLERANCE * f_target)[0]
    direction = np.zeros((3, 6))
    for k in group:
        b = left[k] @ lin.B  # psi^H B (3,)
        c = c_rate @ right[:, k]  # (6,)
        term = np.real(np.outer(np.conj(b), np.conj(c)))
        direction += term / np.linalg.norm(term)
    direction /= np.linalg.norm(direction)

    def closed(g):
        return a_servo - lin.B @ (g * direction) @ c_rate

    def band_damping(a):  # the least damping ratio of the eigenvalues near the target frequency
        eig = np.linalg.eigvals(a)
        near = eig[(eig.imag > 0) & (np.abs(np.abs(eig) - f_target) < BAND * f_target)]
        return float(np.min(-near.real / np.abs(near))) if len(near) else 1.0

    if gain is None:
        # a geometric sequence of gains (from one that moves the target by ~0.01 1/s to first order) until an
        # eigenvalue leaves the left half-plane; keep the gain with the best damping near the target
        b = left[mode] @ lin.B
        unit = 1.0 / max(abs(b @ direction @ (c_rate @ right[:, mode])), 1e-300)
        best, gain, g, worse = band_damping(a_servo), 0.0, 0.01 * unit, 0
        for _ in range(STEPS):
            a = closed(g)
            if np.max(np.linalg.eigvals(a).real) >= 0.0 or worse == PATIENCE:
                break
            zeta = band_damping(a)
            best, gain, worse = (zeta, g, 0) if zeta > best else (best, gain, worse + 1)
            g *= GAIN_RATIO
        gain *= margin
    return gain * direction, closed(gain), a_servo, mode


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
        if rate is None:
            return np.zeros(3)
        return -self.K @ rate
