"""What a controller sees: the measurement, the sensor model, and the tracking error formed from it.

The sensors stand between the plant and the controller in the closed loop (paper Fig. 20; SPEC section 4):
the plant tells its true state as a :class:`Measurement`, :class:`Sensors` adds white noise, estimates the
rates as a drive's velocity observer would, and forms the tracking error in drive coordinates that the
controller's declared ``measurement`` asks for:

* ``"encoders"``: e = theta_1 - theta_1d (paper Eq. 15, rad), from the drive encoders only;
* ``"platform"``: the platform-centre error mapped into drive coordinates, e = J(P_d) (P - P_d),
  J = d(theta_1)/dP (rad/m), from a platform sensor (laser tracker, camera);
* ``"fused"``: encoder error above ``fusion_hz``, platform error below (a complementary filter): with
  delta = J(P_d)(P - P_d) - (theta_1 - theta_1d) (the elastic deviation seen in drive coordinates, plus the
  tracker's noise), e = e_enc + delta_f, e_dot = e_enc_dot + d(delta_f)/dt, delta_f the first-order low-pass
  of delta. Above the cut-off the loop is collocated (the drive's own angle and rate, which cannot
  destabilise the elastic modes); below it the loop corrects the platform's elastic sag.

Examples
--------
>>> import numpy as np
>>> from flexrobot.sensors import Measurement, SensorModel
>>> m = Measurement(t_s=0.0, theta1_rad=np.zeros(3), theta1_dot_rad_s=np.zeros(3))
>>> m.platform_m is None
True
>>> SensorModel().encoder_noise_rad
5e-06
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from .errors import FlexrobotError

#: How a controller forms its tracking error (see the module docstring).
MEASUREMENTS = ("encoders", "platform", "fused")


@dataclass(frozen=True)
class Measurement:
    """One sample of what the sensors tell, at time ``t_s``.

    Attributes
    ----------
    t_s : float
        Time of the sample (s).
    theta1_rad, theta1_dot_rad_s : ndarray (3,)
        Drive angles (rad) and rates (rad/s) of the three chains.
    platform_m, platform_dot_m_s : ndarray (3,) or None
        Platform centre (m) and its velocity (m/s); None when no platform sensor is read.
    error_rad, error_dot_rad_s : ndarray (3,) or None
        The tracking error in drive coordinates and its rate, formed by :class:`Sensors` for the controller's
        declared measurement; None in the plant's true measurement.
    strain, strain_rate_1_s : ndarray (6,) or None
        Bending strain at the root of the driven links (eps_y, eps_z of links 1, 2, 3; :func:`root_strain_matrix`)
        and its rate (1/s, formed by :class:`Sensors`); None for a plant without strain gauges.

    Examples
    --------
    >>> m = Measurement(t_s=0.0, theta1_rad=np.zeros(3), theta1_dot_rad_s=np.zeros(3))
    >>> m.error_rad is None
    True
    """

    t_s: float
    theta1_rad: np.ndarray
    theta1_dot_rad_s: np.ndarray
    platform_m: np.ndarray | None = None
    platform_dot_m_s: np.ndarray | None = None
    error_rad: np.ndarray | None = None
    error_dot_rad_s: np.ndarray | None = None
    strain: np.ndarray | None = None
    strain_rate_1_s: np.ndarray | None = None


@dataclass(frozen=True)
class SensorModel:
    """Noise and filters of the sensors (the plant's, unknown to nothing: they are what is measured).

    Attributes
    ----------
    encoder_noise_rad, platform_noise_m : float
        Standard deviations of white measurement noise (rad, m).
    velocity_filter_hz : float
        Rates are estimated like a drive's velocity observer: backward differences of the noisy samples through
        a first-order low-pass filter with this cut-off (Hz).
    fusion_hz : float
        Cut-off of the complementary filter of ``measurement="fused"`` (Hz): a tenth of the first elastic mode
        at 5x payload (about 12 Hz), below the loop's bandwidth.
    strain_noise : float
        Standard deviation of the strain gauges' white noise (strain; 0.2 microstrain: a bridge amplifier).
    strain_filter_hz : float
        Bandwidth of the gauges' amplifier (first-order low-pass, Hz); their rate is the backward difference of
        the filtered strain through the same rate filter as the encoders.
    seed : int
        Seed of the measurement noise.

    Examples
    --------
    >>> SensorModel(encoder_noise_rad=0.0, platform_noise_m=0.0).fusion_hz
    1.0
    >>> SensorModel(fusion_hz=0.0)
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: sensors: fusion_hz = 0.0: must be finite and > 0
    """

    encoder_noise_rad: float = 5e-6
    platform_noise_m: float = 1e-5
    velocity_filter_hz: float = 200.0
    fusion_hz: float = 1.0
    strain_noise: float = 2e-7
    strain_filter_hz: float = 500.0
    seed: int = 0

    def __post_init__(self):
        for key in ("encoder_noise_rad", "platform_noise_m", "strain_noise"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0.0):
                raise FlexrobotError(f"sensors: {key} = {value!r}: must be finite and >= 0")
        for key in ("velocity_filter_hz", "fusion_hz", "strain_filter_hz"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value > 0.0):
                raise FlexrobotError(f"sensors: {key} = {value!r}: must be finite and > 0")


class Sensors:
    """Noisy encoders and platform sensor, filtered rates, and the tracking error (module docstring).

    Parameters
    ----------
    model : SensorModel
        Noise and filters.
    period_s : float
        Sampling period (s): the control period.
    reference : flexrobot.control.Reference
        The desired motion (the error is formed against it).
    measurement : {"encoders", "platform", "fused"}
        The controller's declared measurement.

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> sensors = Sensors(SensorModel(encoder_noise_rad=0.0), 1e-3, reference, measurement="encoders")
    >>> theta_d, theta_dot_d, _ = reference.joint(0.0)
    >>> true = Measurement(0.0, theta_d + 1e-3, theta_dot_d, np.array([0.1, 0.0, -0.7]), np.zeros(3))
    >>> sensors.read(true).error_rad.round(12)   # rad: the encoders' 1 mrad offset
    array([0.001, 0.001, 0.001])
    """

    def __init__(self, model: SensorModel, period_s: float, reference, measurement: str = "encoders"):
        if measurement not in MEASUREMENTS:
            raise FlexrobotError(f"measurement '{measurement}': expected one of {', '.join(MEASUREMENTS)}")
        self.model, self.period_s, self.reference, self.measurement = model, float(period_s), reference, measurement
        tau_f = 1.0 / (2.0 * np.pi * model.velocity_filter_hz)
        self._smoothing = self.period_s / (self.period_s + tau_f)
        self._strain_smoothing = 1.0 - np.exp(-2.0 * np.pi * model.strain_filter_hz * self.period_s)
        self._parameters = np.array([model.encoder_noise_rad, model.platform_noise_m, model.strain_noise,
                                     self._smoothing, self.period_s, self._strain_smoothing,
                                     2.0 * np.pi * model.fusion_hz])
        self.reset()

    def reset(self) -> None:
        """Restart the noise sequence and the filters (before a new run).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> sensors = Sensors(SensorModel(), 1e-3, reference)
        >>> theta_d, theta_dot_d, _ = reference.joint(0.0)
        >>> true = Measurement(0.0, theta_d, theta_dot_d, np.array([0.1, 0.0, -0.7]), np.zeros(3))
        >>> first = sensors.read(true).theta1_rad
        >>> sensors.reset()
        >>> bool(np.array_equal(sensors.read(true).theta1_rad, first))   # the same noise again
        True
        """
        self._rng = np.random.default_rng(self.model.seed)
        self._noise, self._next = np.empty(0), 0
        self._state = np.zeros(_STATE_SIZE)

    def read(self, true: Measurement) -> Measurement:
        """The measured sample of the true state ``true``, with the tracking error of the declared measurement.

        Parameters
        ----------
        true : Measurement
            The plant's true state (with the platform centre and its velocity).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> sensors = Sensors(SensorModel(platform_noise_m=0.0), 1e-3, reference, measurement="platform")
        >>> p_d, p_dot_d, _ = reference.task(0.0)
        >>> theta_d, theta_dot_d, _ = reference.joint(0.0)
        >>> meas = sensors.read(Measurement(0.0, theta_d, theta_dot_d, p_d + [0.0, 0.0, 1e-3], p_dot_d))
        >>> bool(np.allclose(meas.error_rad, reference.drive_jacobian(0.0) @ [0.0, 0.0, 1e-3]))
        True
        """
        strain = None if true.strain is None else _vector(true.strain)
        n_strain = 0 if strain is None else len(strain)
        if n_strain > _MAX_GAUGES:
            raise FlexrobotError(f"sensors: {n_strain} strain gauges, at most {_MAX_GAUGES}")
        noise = self._draw(6 + n_strain)
        ref = self._reference_at(true.t_s)
        out = sensors_kernel(_MODES[self.measurement], float(true.t_s), _vector(true.theta1_rad),
                             _vector(true.theta1_dot_rad_s), _vector(true.platform_m), _vector(true.platform_dot_m_s),
                             _NO_STRAIN if strain is None else strain, noise, *ref, self._parameters, self._state)
        has_platform = self.measurement != "encoders"
        return Measurement(true.t_s, out[0:3], out[3:6], out[6:9] if has_platform else None,
                           out[9:12] if has_platform else None, out[12:15], out[15:18],
                           None if strain is None else out[18:18 + n_strain],
                           None if strain is None else out[18 + n_strain:])

    def compiled(self, times_s, n_strain: int):
        """The sensors for the compiled closed loop: the reads at the plant's times ``times_s`` (s) with
        ``n_strain`` gauges, as :func:`sensors_kernel`'s arguments.

        Returns a tuple ``(arguments, finish)``: ``arguments`` = (mode, parameters, filter state, noise (n,
        6 + n_strain): the generator's next draws in the order the reads take them, theta_d, theta_dot_d (n, 3),
        P_d, P_dot_d (n, 3) (the encoders' error: theta_d, theta_dot_d again), J(P_d) (n, 3, 3)); the filter
        state advances in place. ``finish(reads)`` after ``reads`` reads gives the unread draws back.

        Parameters
        ----------
        times_s : ndarray (n,)
            The reads' times (s).
        n_strain : int
            Strain gauges the plant tells.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> arguments, finish = Sensors(SensorModel(), 1e-3, reference).compiled(np.array([0.0, 1e-3]), 6)
        >>> arguments[3].shape   # 3 + 3 + 6 draws per read
        (2, 12)
        """
        if n_strain > _MAX_GAUGES:
            raise FlexrobotError(f"sensors: {n_strain} strain gauges, at most {_MAX_GAUGES}")
        times = np.asarray(times_s, dtype=float)
        per_read = 6 + int(n_strain)
        noise = self._draw(len(times) * per_read).reshape(len(times), per_read)
        table = getattr(self.reference, "table", None)
        if table is not None:
            theta_d, theta_dot_d, _, p_d, p_dot_d, _, jac = table(times)
            tables = ((theta_d, theta_dot_d, theta_d, theta_dot_d, np.zeros((len(times), 3, 3)))
                      if self.measurement == "encoders" else (theta_d, theta_dot_d, p_d, p_dot_d, jac))
        else:
            refs = [self._reference_at(t) for t in times]
            tables = tuple(np.array([r[j] for r in refs]).reshape((len(times),) + shape)
                           for j, shape in enumerate(((3,), (3,), (3,), (3,), (3, 3))))
        tables = tuple(np.ascontiguousarray(a, dtype=float) for a in tables)

        def finish(reads):
            self._next -= (len(times) - reads) * per_read

        return (_MODES[self.measurement], self._parameters, self._state, noise) + tables, finish

    @property
    def _fusion(self):
        """The fused measurement's filter: (time of its last sample (s), delta_f (3,)), None before its first."""
        if self._state[_FUSION_STARTED] == 0.0:
            return None
        return float(self._state[_T_FUSION]), self._state[_DELTA_F:_DELTA_F + 3].copy()

    def _draw(self, n: int) -> np.ndarray:
        """The next ``n`` standard normal draws of the noise generator: drawn in blocks of
        :data:`NOISE_BLOCK`, the same numbers in the same order as ``n`` draws at a time."""
        if self._next + n > len(self._noise):
            self._noise = np.concatenate((self._noise[self._next:], self._rng.standard_normal(max(n, NOISE_BLOCK))))
            self._next = 0
        draws = self._noise[self._next:self._next + n]
        self._next += n
        return draws

    def _reference_at(self, t_s: float) -> tuple:
        """theta_d, theta_dot_d, P_d, P_dot_d, J(P_d) at ``t_s``, as far as the measurement needs them (the
        encoders' error reads neither the task reference nor the Jacobian)."""
        theta_d, theta_dot_d = (_vector(x) for x in self.reference.joint(t_s)[:2])
        if self.measurement == "encoders":
            return theta_d, theta_dot_d, theta_d, theta_dot_d, _NO_JACOBIAN
        p_d, p_dot_d = (_vector(x) for x in self.reference.task(t_s)[:2])
        return theta_d, theta_dot_d, p_d, p_dot_d, _vector(self.reference.drive_jacobian(t_s))

    def with_error(self, meas: Measurement) -> Measurement:
        """``meas`` with its tracking error (e, e_dot) in drive coordinates (module docstring).

        Parameters
        ----------
        meas : Measurement
            A measured sample (noise already added).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> theta_d, theta_dot_d, _ = reference.joint(0.0)
        >>> meas = Sensors(SensorModel(), 1e-3, reference).with_error(Measurement(0.0, theta_d, theta_dot_d))
        >>> meas.error_rad
        array([0., 0., 0.])
        """
        if self.measurement != "encoders" and (meas.platform_m is None or meas.platform_dot_m_s is None):
            raise FlexrobotError(f"measurement '{self.measurement}' needs the platform position and velocity, "
                                 "and this measurement has none")
        no_platform = meas.platform_m is None
        p = _vector(meas.theta1_rad if no_platform else meas.platform_m)
        p_dot = _vector(meas.theta1_dot_rad_s if no_platform else meas.platform_dot_m_s)
        out = error_kernel(_MODES[self.measurement], float(meas.t_s), _vector(meas.theta1_rad),
                           _vector(meas.theta1_dot_rad_s), p, p_dot, *self._reference_at(meas.t_s),
                           self._parameters, self._state)
        return replace(meas, error_rad=out[:3], error_dot_rad_s=out[3:])


#: Noise draws taken from the generator at once (:meth:`Sensors._draw`).
NOISE_BLOCK = 4096

_MODES = {name: i for i, name in enumerate(MEASUREMENTS)}  # the kernels' measurement codes
_NO_STRAIN = np.zeros(0)
_NO_JACOBIAN = np.zeros((3, 3))
# the filters' state (Sensors._state): last noisy theta, P, their rates; the fusion filter's delta_f and its time;
# the gauges' filtered strain (up to 12) and rate; whether the rate, fusion and gauge filters have started
_THETA, _P, _THETA_DOT, _P_DOT, _DELTA_F, _T_FUSION = 0, 3, 6, 9, 12, 15
_MAX_GAUGES = 12
_STRAIN, _STRAIN_RATE = 16, 16 + _MAX_GAUGES
_STARTED, _FUSION_STARTED, _GAUGES_STARTED = 16 + 2 * _MAX_GAUGES, 17 + 2 * _MAX_GAUGES, 18 + 2 * _MAX_GAUGES
_STATE_SIZE = 19 + 2 * _MAX_GAUGES
# Sensors._parameters: noise levels, the rate filter's smoothing, the period, the gauges' smoothing, the fusion's w
_SIGMA_THETA, _SIGMA_P, _SIGMA_STRAIN, _SMOOTHING, _PERIOD, _STRAIN_SMOOTHING, _FUSION_W = range(7)


def _vector(x) -> np.ndarray:
    """``x`` as a new writable C-contiguous float array: numba compiles a kernel once per array type, and a
    read-only array (the reference's cache) or a strided view would be another type (another compilation)."""
    return np.array(x, dtype=float)


@njit(cache=True)
def error_kernel(mode, t_s, theta, theta_dot, p, p_dot, theta_d, theta_dot_d, p_d, p_dot_d, jac, parameters, state):
    """The tracking error (e, e_dot) (6,) of measurement ``mode`` (index in :data:`MEASUREMENTS`) from the
    measured drive angles, rates and platform centre, velocity; the fused measurement's filter advances in
    ``state`` (the module docstring's formulas)."""
    out = np.empty(6)
    if mode == 1:  # platform: e = J (P - P_d), e_dot = J (P_dot - P_dot_d)
        for i in range(3):
            s, s_dot = 0.0, 0.0
            for j in range(3):
                s += jac[i, j] * (p[j] - p_d[j])
                s_dot += jac[i, j] * (p_dot[j] - p_dot_d[j])
            out[i], out[3 + i] = s, s_dot
        return out
    for i in range(3):
        out[i], out[3 + i] = theta[i] - theta_d[i], theta_dot[i] - theta_dot_d[i]
    if mode == 2:  # fused: the platform's error below fusion_hz
        delta = np.empty(3)
        for i in range(3):
            s = 0.0
            for j in range(3):
                s += jac[i, j] * (p[j] - p_d[j])
            delta[i] = s - out[i]
        if state[_FUSION_STARTED] == 0.0:  # the filter starts in its steady state (at rest before t = 0)
            state[_FUSION_STARTED], state[_T_FUSION] = 1.0, t_s
            state[_DELTA_F:_DELTA_F + 3] = delta
        w = parameters[_FUSION_W]
        gain = 1.0 - np.exp(-w * max(t_s - state[_T_FUSION], 0.0))
        state[_T_FUSION] = t_s
        for i in range(3):
            delta_f = state[_DELTA_F + i] + gain * (delta[i] - state[_DELTA_F + i])
            state[_DELTA_F + i] = delta_f
            out[i], out[3 + i] = out[i] + delta_f, out[3 + i] + w * (delta[i] - delta_f)
    return out


@njit(cache=True)
def sensors_kernel(mode, t_s, theta_true, theta_dot_true, p_true, p_dot_true, strain_true, noise,
                   theta_d, theta_dot_d, p_d, p_dot_d, jac, parameters, state):
    """One read of the sensors (:meth:`Sensors.read`): noise, rates, gauges, tracking error; the filters advance
    in ``state``. Returns theta, theta_dot, P, P_dot, e, e_dot (3 each), the gauges' strain and rate
    (``len(strain_true)`` each), in this order. ``noise``: standard normal draws, 3 for theta, 3 for P, then
    one per gauge."""
    n_strain = len(strain_true)
    out = np.empty(18 + 2 * n_strain)
    a, period = parameters[_SMOOTHING], parameters[_PERIOD]
    started = state[_STARTED] != 0.0
    for i in range(3):
        theta = theta_true[i] + parameters[_SIGMA_THETA] * noise[i]
        p = p_true[i] + parameters[_SIGMA_P] * noise[3 + i]
        if started:  # backward differences through the first-order rate filter
            theta_dot = (1 - a) * state[_THETA_DOT + i] + a * (theta - state[_THETA + i]) / period
            p_dot = (1 - a) * state[_P_DOT + i] + a * (p - state[_P + i]) / period
        else:  # first sample: the rates of the true state (at rest at the start)
            theta_dot, p_dot = theta_dot_true[i], p_dot_true[i]
        state[_THETA + i], state[_P + i], state[_THETA_DOT + i], state[_P_DOT + i] = theta, p, theta_dot, p_dot
        out[i], out[3 + i], out[6 + i], out[9 + i] = theta, theta_dot, p, p_dot
    state[_STARTED] = 1.0
    gauges_started = state[_GAUGES_STARTED] != 0.0
    a_s = parameters[_STRAIN_SMOOTHING]
    for i in range(n_strain):  # the gauges: noise, the amplifier's low-pass, the rate through the rate filter
        noisy = strain_true[i] + parameters[_SIGMA_STRAIN] * noise[6 + i]
        if gauges_started:
            last = state[_STRAIN + i]
            filtered = last + a_s * (noisy - last)
            rate = (1 - a) * state[_STRAIN_RATE + i] + a * (filtered - last) / period
        else:  # at rest at the start: filters in their steady state
            filtered, rate = noisy, 0.0
        state[_STRAIN + i], state[_STRAIN_RATE + i] = filtered, rate
        out[18 + i], out[18 + n_strain + i] = filtered, rate
    if n_strain:
        state[_GAUGES_STARTED] = 1.0
    out[12:18] = error_kernel(mode, t_s, out[0:3], out[3:6], out[6:9], out[9:12], theta_d, theta_dot_d, p_d, p_dot_d,
                              jac, parameters, state)
    return out


#: Gauge position along the driven link (fraction of its length from the clamped end).
GAUGE_FRACTION = 0.1


def root_strain_matrix(link, fraction: float = GAUGE_FRACTION) -> np.ndarray:
    """Bending strain (eps_y, eps_z) per elastic coordinate (2, n) at ``fraction`` of the link's length.

    Parameters
    ----------
    link : flexrobot.bodies.flexible_link.FlexibleLinkModel
        The driven link (its mesh).
    fraction : float
        In (0, 1): inside the element that holds the point.

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> from flexrobot.system import RobotModel
    >>> root_strain_matrix(RobotModel.from_config(default_config()).link).shape   # 4 elements x 6 DOFs
    (2, 24)
    """
    mesh = link.mesh
    if link.n_coordinates == 0:
        raise FlexrobotError("strain gauges need flexible driven links (fem.elements >= 1)")
    le = mesh.element_length_m
    x = fraction * mesh.length_m
    e = min(int(x / le), mesh.n_elements - 1)
    xi = x / le - e
    # second derivatives of the cubic Hermite functions (d^2/dx^2, 1/m and 1/m per rad)
    d2 = np.array([(-6 + 12 * xi) / le**2, (-4 + 6 * xi) / le, (6 - 12 * xi) / le**2, (-2 + 6 * xi) / le])
    radius = 0.5 * np.sqrt(4.0 * mesh.section.area_m2 / np.pi)
    rows = np.zeros((2, mesh.n_free_dofs))
    dofs = np.arange(6 * e, 6 * (e + 2)) - 6  # the element's 12 DOFs among the free ones (-6..: clamped node)
    for row, local, signs in ((0, [1, 5, 7, 11], (1, 1, 1, 1)), (1, [2, 4, 8, 10], (1, -1, 1, -1))):
        for j, sgn, val in zip(local, signs, d2):
            if dofs[j] >= 0:
                rows[row, dofs[j]] += radius * sgn * val
    return rows @ link.basis


def strain_output(model) -> np.ndarray:
    """Strains (6,) = C q: the root strains (eps_y, eps_z) of links 1, 2, 3 per coordinate of ``model`` (6, n).

    Parameters
    ----------
    model : flexrobot.system.RobotModel
        The robot (its elastic coordinates).

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> from flexrobot.system import RobotModel
    >>> model = RobotModel.from_config(default_config())
    >>> strain_output(model).shape == (6, model.n_coordinates)
    True
    """
    s = root_strain_matrix(model.link)
    out = np.zeros((6, model.n_coordinates))
    for i, sl in enumerate(model.elastic_slices()):
        out[2 * i:2 * i + 2, sl] = s
    return out
