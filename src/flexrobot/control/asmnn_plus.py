"""ASMNN plus the vibration and payload blocks: payload identification, deflection compensation, active damping.

    tau = tau_0(t) + m_hat Y_d(t) + tau_f + tau_d + tau_damp (+ tau_fr)

* tau_0 + m_hat Y_d: the nominal feedforward (Eq. 12) of the model without the payload plus the identified
  payload's torques along the reference (:mod:`~flexrobot.control.payload_id`; Y_d from a table of the
  regressor on the reference). The sliding term tau_f (Eqs. 16-17) keeps the unloaded M0: its collocated
  damping M0 (c + k2) is limited by the sampled loop and the drives' local inertia, not by the payload (with
  M0 + m_hat M_p it is 8x larger at k = 3 and the loop diverged in 65 ms, measured);
* tau_d: the ASMNN's network (Eq. 26), pretrained on the unloaded robot, so that it learns what the payload
  does not explain (mass errors, friction, elasticity) and the payload is left to the identification;
* the reference's drive angles carry the quasi-static deflection compensation at the identified payload
  (:class:`~flexrobot.control.deflection.CompensatedReference`): the sensors form the encoder error against it;
* tau_damp = -K eps_dot: strain-rate feedback from the root strain gauges
  (:mod:`~flexrobot.control.active_damping`).

Optionally (``asmnn-plus-split``) the error rate that tau_f and tau_d read is split in frequency (:meth:`ASMNNPlus.split_rate`):
the full rate below f_s, boosted with the identified payload's inertia, a share beta above, so that the encoders' noise
reaches the links' higher modes through half the rate gain; and (``asmnn-plus-soft``) the drives' friction,
identified on the pretraining recording, is fed forward at the reference's rate (tau_fr, :mod:`.friction`).

The estimator's tracking term uses the controller's own s (the Slotine-Li composite law); its prediction
model is the nominal model plus the network (the torque held minus tau_d: the network stands for what the
nominal model misses at no load). Each block can be
switched off (the registry's ablations), and without the network the controller is the sliding-mode law with
the blocks (``smc-plus``).
"""

from __future__ import annotations

import numpy as np

from ..errors import FlexrobotError
from .asmnn import ASMNN
from .deflection import CompensatedReference, sag_payload_kernel
from .payload_id import (DEFAULT_GAMMA_PREDICTION_1_S, DEFAULT_GAMMA_TRACKING, DEFAULT_MASS_RANGE_KG,
                         PayloadEstimator, ReferencePrediction)
from .active_damping import StrainRateDamping
from .rate_observer import DriveRateObserver
from .low_pass import SecondOrderLowPass

#: The boundary layer of the switching term (rad/s), three times the ASMNN's: inside the layer k1 s / phi is a linear
#: gain k1 / phi on s (60 1/s with the ASMNN's 0.05 rad/s, on top of k2 = 95 1/s) that feeds the encoders' rate
#: noise into the torque; the identification makes the tracking accurate enough to stay inside the layer, and the
#: noise torque (1.1 against 0.6 N m RMS above 5 Hz, smc-id against smc-bl at k = 3) doubled the links' tip
#: vibration above 150 Hz (16 against 7 um; 1.3 um for both without sensor noise, measured). The layer's gain also
#: damps the payload's low-frequency ripple of the platform, so it is not removed: measured on the paper circle
#: (asmnn-plus, k = 3 / 5, tips and platform in um): phi = 0.05: 16.4 / 20.5 and 1.20 / 1.75; 0.15: 6.7 / 6.9 and
#: 1.47 / 2.43; 0.5: 6.2 / 6.4 and 1.60 / 3.16 (docs/control.md).
PLUS_BOUNDARY_LAYER_RAD_S = 0.15
#: The compensation's offsets enter over this time from t = 0 (s): the robot starts at rest in its sag, and the
#: offsets switched on at once ring the payload mode (0-10 Hz) into the start transient (asmnn-plus, max X / Z at
#: k = 3: 0.188 / 0.397 mm at 0.10 / 0.08 s at once; 0.146 / 0.276 with 0.2 s, 0.143 / 0.241 with 0.3 s, 0.143 / 0.227
#: with 0.5 s, the platform's initial sag at t = 0; with 1 s the offsets' lag reaches the RMS for t >= 1 s; measured,
#: docs/control.md).
PLUS_COMPENSATION_RAMP_S = 0.5
#: The error-rate split of ``asmnn-plus-split`` (:meth:`ASMNNPlus.split_rate`): the crossover f_s (Hz) of the error
#: rate's second-order low-pass and beta, the share of the rate kept above it. At t >= 1 s the links' tip vibration is
#: the encoders' noise fed through the rate gain M0 (c + k2 + k1/phi) into the torque at 70-250 Hz; the split keeps
#: the full gain below f_s (the tracking, the payload's low mode, the start transient) and beta of it above.
#: Measured on the paper circle (pi s, k = 0 / 3 / 5, tips in um, no boost; docs/control.md): 30 Hz / 0.5: 3.28 / 4.10 /
#: 4.24 (asmnn-plus: 4.94 / 6.74 / 6.89) with the max Y error below the ASMNN's at every load; 20-25 Hz / 0.4 lower the
#: tips by 10 % but ring the unloaded robot's start transient (max Y 1.2-1.5 mm against 0.84); 40 Hz / 0.5: 3.77 /
#: 4.48 / 4.62.
PLUS_SPLIT_HZ = 30.0
PLUS_SPLIT_HIGH = 0.5
#: The payload-scheduled boost of the rate below f_s (:meth:`ASMNNPlus.low_share`): at most 1.5 (the unloaded robot
#: rings with a fixed 1.5: max Y 1.43 mm at k = 0; the loaded one gains: platform 1.19 / 1.13 um at k = 3 / 5
#: against 1.57 / 2.16 without, measured on the paper circle, pi s, docs/control.md).
PLUS_SPLIT_BOOST_MAX = 1.5

#: ``asmnn-plus-soft``: with the drives' friction fed forward (:mod:`.friction`) the feedback no longer has to absorb
#: the Coulomb steps at the reversals, and a softer sliding loop feeds less of the encoders' noise into the torque:
#: a boundary layer of 0.5 rad/s (in-layer gain k1/phi 6 1/s instead of 20) and k2 = 70 1/s instead of 95 (rate gain
#: M0 (c + k2 + k1/phi) about 0.82 of the split's). Measured on the paper circle (pi s, k = 0 / 3 / 5, tips / platform
#: in um; docs/control.md, "Fifth round"): with the split's gains 3.28 / 4.34 / 4.43 and 1.07 / 0.42 / 0.30; with these
#: 2.61 / 3.43 / 3.54 and 0.94 / 0.36 / 0.29; softer (k2 = 50, or c = 70) lowers both further but raises the circle's
#: start error in Y at k = 0 above the ASMNN's (0.885 / 0.884 against 0.840 mm).
PLUS_SOFT_BOUNDARY_LAYER_RAD_S = 0.5
PLUS_SOFT_K2_1_S = 70.0
#: The compensation's ramp of ``asmnn-plus-soft`` (s): with 0.5 s the softer loop lifts the unloaded platform 0.016 mm
#: above P_d in Z at 0.3 s, beyond its initial sag (0.0142 mm, the ASMNN's max); 0.75 s and 1 s keep it below, and
#: 0.75 s ends before the RMS interval t >= 1 s (measured, k = 0; at k = 3 / 5 the maxima are unchanged or lower).
PLUS_SOFT_RAMP_S = 0.75


def servo_rate_split(params: dict):
    """(f_s Hz, beta, alpha) of the rate split that an ASMNNPlus built with ``params`` runs, or None (for the design of
    the strain-rate damping on the same sampled loop, :class:`~flexrobot.control.active_damping.SampledServoLoop`).

    Parameters
    ----------
    params : dict
        The controller's parameters (a RunSpec's ``gains``).

    Examples
    --------
    >>> servo_rate_split({"rate_split_hz": 20.0, "rate_split_high": 0.3})
    (20.0, 0.3, 1.0)
    """
    hz = params.get("rate_split_hz")
    if hz is None:
        return None
    return float(hz), float(params.get("rate_split_high", 1.0)), float(params.get("rate_split_low", 1.0))


#: the methods that make ASMNNPlus's law (its compiled form reproduces them, :meth:`ASMNNPlus.compiled`)
_PLUS_METHODS = ("torque", "compensation", "payload_kg", "payload_from_sag", "friction_feedforward", "low_share",
                 "split_rate", "outputs")


class ASMNNPlus(ASMNN):
    """The ASMNN with the blocks of the module docstring.

    Parameters
    ----------
    reference : Reference
        The desired motion (the rigid IK's drive angles).
    model : NominalModel
        The nominal model without the payload.
    regressor : Tau0Table, optional
        The payload regressor Y and M_p along the reference (a Tau0Table of a
        :class:`~flexrobot.control.payload_id.PayloadRegressor`); None: no identification.
    compensation : DeflectionCompensation, optional
        None: the rigid IK's drive angles.
    damping_gain : array (3, 6), optional
        K of the strain-rate feedback (N m s); None: no active damping.
    payload_kg : float or None
        A known payload (no identification) for the feedforward and the compensation; None: identified
        (needs ``regressor``), or 0 without one.
    initial_from_sag : bool
        Start the identification from the payload that explains the platform's elastic sag at rest at the first
        call (:meth:`payload_from_sag`; needs a platform measurement and the compensation), else from 0.
    gamma_prediction_1_s, gamma_tracking, mass_range_kg
        The estimator's gains and projection range (:class:`~flexrobot.control.payload_id.PayloadEstimator`).
    boundary_layer_rad_s : float or None
        The switching term's boundary layer (:data:`PLUS_BOUNDARY_LAYER_RAD_S`).
    rate_observer_hz : float or None
        Bandwidth of the model-based drive-rate estimate (:class:`~flexrobot.control.rate_observer.DriveRateObserver`,
        Hz) that replaces the sensors' differenced encoder rate in the error rate and the network's inputs; None:
        the sensors' rate.
    rate_observer_order : {2, 3}
        The observer with (3) or without (2) its model-error state.
    compensation_ramp_s : float
        The compensation's offsets enter over this time from t = 0
        (:class:`~flexrobot.control.deflection.CompensatedReference`, :data:`PLUS_COMPENSATION_RAMP_S`; 0: at once).
    rate_split_hz : float or None
        The crossover f_s (Hz) of the error rate's split (:meth:`split_rate`; ``asmnn-plus-split``:
        :data:`PLUS_SPLIT_HZ`); None: the sensors' rate at every frequency.
    rate_split_high : float
        beta in (0, 1]: the share of the error rate above f_s (``asmnn-plus-split``: :data:`PLUS_SPLIT_HIGH`).
    rate_split_low : float
        alpha > 0: the share below f_s (1: the sensors' rate; > 1 boosts the damping of the payload's low mode).
    friction : DriveFriction, optional
        The drives' friction identified on the pretraining recording, fed forward at the reference's drive rate
        (:meth:`friction_feedforward`, :mod:`~flexrobot.control.friction`; ``asmnn-plus-soft``); None: none.
    payload_boost_max : float
        >= 1: alpha is further multiplied by min(this, sqrt(tr(M0 + m_hat M_p) / tr M0)) (:meth:`low_share`): the
        boost grows with the identified payload's inertia (the payload mode's damping ratio falls as
        1/sqrt(inertia) under a fixed rate gain) and is 1 without payload; 1: off (``asmnn-plus-split``:
        :data:`PLUS_SPLIT_BOOST_MAX`).
    **asmnn_kwargs
        The ASMNN's parameters (gains, weights, network, measurement, rate).

    Attributes
    ----------
    estimator : PayloadEstimator or None
    payload_log : list of float
        The payload estimate (kg) at every call (in the results' time series as ``payload_estimate_kg``).

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> nominal = RigidModel(default_config())
    >>> from flexrobot.sensors import Measurement
    >>> theta, theta_dot, _ = reference.joint(0.0)
    >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
    >>> from flexrobot.control import Tau0Table
    >>> from flexrobot.control.payload_id import PayloadRegressor
    >>> regressor = Tau0Table(reference, PayloadRegressor(default_config()))
    >>> plus = ASMNNPlus(reference, nominal, regressor=regressor)   # identification, no compensation
    >>> plus.payload_kg(), plus.estimator.mass_range_kg   # kg
    (0.0, (0.0, 108.0))
    """

    name = "asmnn-plus"

    def __init__(self, reference, model, regressor=None, compensation=None, damping_gain=None, payload_kg=None,
                 initial_from_sag: bool = True,
                 gamma_prediction_1_s: float = DEFAULT_GAMMA_PREDICTION_1_S,
                 gamma_tracking: float = DEFAULT_GAMMA_TRACKING, mass_range_kg=DEFAULT_MASS_RANGE_KG,
                 boundary_layer_rad_s=PLUS_BOUNDARY_LAYER_RAD_S, rate_observer_hz=None,
                 rate_observer_order: int = 3, compensation_ramp_s: float = PLUS_COMPENSATION_RAMP_S,
                 rate_split_hz=None, rate_split_high: float = 1.0,
                 rate_split_low: float = 1.0, payload_boost_max: float = 1.0,
                 friction=None, **asmnn_kwargs):
        super().__init__(reference, model, boundary_layer_rad_s=boundary_layer_rad_s, **asmnn_kwargs)
        self.observer = None if rate_observer_hz is None else DriveRateObserver(
            rate_observer_hz, 1.0 / self.control_rate_hz, int(rate_observer_order))
        self.regressor = regressor
        if payload_kg is not None and not (np.isfinite(payload_kg) and payload_kg >= 0.0):
            raise FlexrobotError(f"asmnn-plus: payload_kg = {payload_kg!r}: must be a mass >= 0 kg")
        self.known_payload_kg = payload_kg
        self.initial_from_sag = bool(initial_from_sag)
        self.estimator = None
        if regressor is not None and payload_kg is None:
            self.estimator = PayloadEstimator(ReferencePrediction(reference, self.tau0, regressor),
                                              gamma_prediction_1_s, gamma_tracking, mass_range_kg=mass_range_kg)
        self.base_reference = reference
        if compensation is not None:
            self.reference = CompensatedReference(reference, compensation, self.payload_kg, compensation_ramp_s)
        self.damping = None if damping_gain is None else StrainRateDamping(damping_gain)
        if not (np.isfinite(rate_split_high) and 0.0 < rate_split_high <= 1.0):
            raise FlexrobotError(f"asmnn-plus: rate_split_high = {rate_split_high!r}: must be in (0, 1]")
        if not (np.isfinite(rate_split_low) and rate_split_low > 0.0):
            raise FlexrobotError(f"asmnn-plus: rate_split_low = {rate_split_low!r}: must be > 0")
        self.rate_split = None if rate_split_hz is None else SecondOrderLowPass(rate_split_hz, 1.0 / self.control_rate_hz)
        self.rate_split_high = float(rate_split_high)
        self.rate_split_low = float(rate_split_low)
        if not (np.isfinite(payload_boost_max) and payload_boost_max >= 1.0):
            raise FlexrobotError(f"asmnn-plus: payload_boost_max = {payload_boost_max!r}: must be >= 1")
        self.payload_boost_max = float(payload_boost_max)
        self.friction = friction
        self.reset()

    def payload_kg(self) -> float:
        """The payload the controller uses now (kg): identified, known, or 0.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> from flexrobot.control import Tau0Table
        >>> from flexrobot.control.payload_id import PayloadRegressor
        >>> regressor = Tau0Table(reference, PayloadRegressor(default_config()))
        >>> plus = ASMNNPlus(reference, nominal, regressor=regressor)   # identification, no compensation
        >>> ASMNNPlus(reference, nominal, payload_kg=5.4).payload_kg()   # a known payload (kg)
        5.4
        """
        if self.estimator is not None:
            return self.estimator.mass_kg
        return 0.0 if self.known_payload_kg is None else float(self.known_payload_kg)

    def reset(self) -> None:
        """Back to the initial weights and payload estimate; clear the logs.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> from flexrobot.control import Tau0Table
        >>> from flexrobot.control.payload_id import PayloadRegressor
        >>> regressor = Tau0Table(reference, PayloadRegressor(default_config()))
        >>> plus = ASMNNPlus(reference, nominal, regressor=regressor)   # identification, no compensation
        >>> _ = plus.torque(0.0, on_track)
        >>> plus.reset()
        >>> plus.payload_log
        []
        """
        super().reset()
        if getattr(self, "observer", None) is not None:
            self.observer.state = None
        if getattr(self, "rate_split", None) is not None:
            self.rate_split.state = None
        if getattr(self, "estimator", None) is not None:
            self.estimator.reset()
        self._tau_held = None
        self._tau_d = np.zeros(3)
        self._acceleration = None
        self.payload_log = []

    def compensation(self, t_s, dt_s, e, e_dot, s) -> np.ndarray:
        """The network's tau_d (kept: the estimator's prediction is the nominal model plus the network).

        Parameters
        ----------
        t_s : float
            Time (s).
        dt_s : float
            Time since the previous call (s).
        e, e_dot : ndarray (3,)
            Tracking error (rad) and its rate (rad/s).
        s : ndarray (3,)
            Sliding variable (rad/s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> from flexrobot.control import Tau0Table
        >>> from flexrobot.control.payload_id import PayloadRegressor
        >>> regressor = Tau0Table(reference, PayloadRegressor(default_config()))
        >>> plus = ASMNNPlus(reference, nominal, regressor=regressor)   # identification, no compensation
        >>> plus.compensation(0.0, 0.0, np.zeros(3), np.zeros(3), np.zeros(3))   # zero weights (N m)
        array([0., 0., 0.])
        """
        self._tau_d = super().compensation(t_s, dt_s, e, e_dot, s)
        return self._tau_d

    def payload_from_sag(self, t_s: float, measurement) -> float | None:
        """The payload (kg) from the platform's elastic sag at rest (least squares on the drive-space sag):
        with the drives at the rigid IK plus delta, J (P - P_d) - delta = -(offset_0 + m d), d the compensation's
        offset per kg (linear in the mass); None without a platform measurement or a compensation.

        Parameters
        ----------
        t_s : float
            Time of the measurement (s).
        measurement : Measurement
            Its drive angles (rad) and platform centre (m).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> from flexrobot.control import Tau0Table
        >>> from flexrobot.control.payload_id import PayloadRegressor
        >>> regressor = Tau0Table(reference, PayloadRegressor(default_config()))
        >>> plus = ASMNNPlus(reference, nominal, regressor=regressor)   # identification, no compensation
        >>> from dataclasses import replace
        >>> from flexrobot.control.deflection import DeflectionCompensation
        >>> coarse = replace(default_config(), fem=replace(default_config().fem, elements=1))
        >>> compensation = DeflectionCompensation(coarse, paper_circle(), 0.05)
        >>> plus = ASMNNPlus(reference, nominal, regressor=regressor, compensation=compensation)
        >>> sag = np.linalg.solve(reference.drive_jacobian(0.0), compensation.offset(0.0, 10.8)[0])   # m
        >>> at_rest = Measurement(0.0, theta, theta_dot, platform_m=reference.task(0.0)[0] - sag)
        >>> round(plus.payload_from_sag(0.0, at_rest), 6)   # kg: the payload that sags the platform so
        10.8
        >>> compensated = Measurement(0.0, theta + compensation.offset(0.0, 10.8)[0], theta_dot,
        ...                           platform_m=reference.task(0.0)[0])   # drives compensated, platform on P_d
        >>> round(plus.payload_from_sag(0.0, compensated), 6)
        10.8
        """
        comp = getattr(self.reference, "compensation", None)
        if comp is None or measurement.platform_m is None:
            return None
        base = self.base_reference
        off0 = comp.offset(t_s, 0.0)[0]
        per_kg = (comp.offset(t_s, comp.reference_mass_kg)[0] - off0) / comp.reference_mass_kg
        # the drives' own rigid motion (theta - theta_d = J^-1 delta) is not sag
        return float(sag_payload_kernel(*(np.array(a, dtype=float) for a in (
            base.drive_jacobian(t_s), measurement.platform_m, base.task(t_s)[0], measurement.theta1_rad,
            base.joint(t_s)[0], off0, per_kg))))

    def torque(self, t_s: float, measurement) -> np.ndarray:
        """Drive torques (3,), N m: the ASMNN's, plus m_hat Y_d and the strain-rate damping.

        Parameters
        ----------
        t_s : float
            Time of the sample (s).
        measurement : Measurement
            The tracking error, drive angles and rates (and the platform and strain rates if measured).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> from flexrobot.control import Tau0Table
        >>> from flexrobot.control.payload_id import PayloadRegressor
        >>> regressor = Tau0Table(reference, PayloadRegressor(default_config()))
        >>> plus = ASMNNPlus(reference, nominal, regressor=regressor)   # identification, no compensation
        >>> bool(np.allclose(plus.torque(0.0, on_track), plus.tau0(0.0)))   # on track, no payload yet: tau_0
        True
        """
        if self.estimator is not None and self._tau_held is None and self.initial_from_sag:
            m0 = self.payload_from_sag(t_s, measurement)
            if m0 is not None:
                self.estimator.mass_kg = float(np.clip(m0, *self.estimator.mass_range_kg))
        if self.estimator is not None:
            tau_explained = None if self._tau_held is None else self._tau_held - self._tau_d_held
            self.estimator.update(t_s, measurement.theta1_rad, measurement.theta1_dot_rad_s, tau_explained,
                                  self.regressor(t_s), self.last_s)
        if self.observer is not None:  # the sliding law and the network; the estimator keeps the sensors' rate
            measurement = self.observed(measurement)  # (the observer's holds the model's own m_hat)
        if self.rate_split is not None:
            measurement = self.split_rate(measurement, self.low_share(t_s))
        tau = super().torque(t_s, measurement)
        m = self.payload_kg()
        if self.regressor is not None and m:
            tau = tau + m * self.regressor(t_s)
        if self.damping is not None:
            tau = tau + self.damping.torque(measurement)
        tau_fr = self.friction_feedforward(t_s)
        tau = tau + tau_fr
        # the friction feedforward is model (the estimator's prediction explains it), as the network's tau_d
        self._tau_held, self._tau_d_held = tau.copy(), self._tau_d + tau_fr
        if self.observer is not None:
            self._acceleration = self.model_acceleration(t_s, tau, m)
        self.payload_log.append(m)
        return tau

    def compiled(self, times_s):
        """The compiled law (:mod:`flexrobot.control.compiled`, ``LAW_PLUS``) at the control instants ``times_s`` (s):
        the ASMNN's slots and the blocks' tables (the payload regressor, the estimator's prediction at the middle of
        each hold interval, the friction feedforward, the compensation's cubics, the sag at t = 0); the state is
        written back after the run. None (the Python loop) with the rate observer, with the network's drive-angle
        input under the compensation (it moves with the estimate), with ``inertia="measured"``, or for a subclass or
        a block of another class.

        Parameters
        ----------
        times_s : ndarray (n,)
            The control instants (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference, Tau0Table
        >>> from flexrobot.control.payload_id import PayloadRegressor
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> regressor = Tau0Table(reference, PayloadRegressor(default_config()))
        >>> law = ASMNNPlus(reference, RigidModel(default_config()), regressor=regressor).compiled(np.array([0.0, 1e-3]))
        >>> from flexrobot.control.compiled import LAW_PLUS, P_ESTIMATOR
        >>> law.code == LAW_PLUS, int(law.plus[1][P_ESTIMATOR])
        (True, 1)
        >>> ASMNNPlus(reference, RigidModel(default_config()), rate_observer_hz=50.0).compiled(np.zeros(2)) is None
        True
        """
        from .compiled import (LAW_PLUS, S_FILTERS, S_HAVE_LAST, S_HELD, S_LAST_T, S_MASS, S_SPLIT_STARTED,
                               V_EXPLAINED, V_HELD, V_LAST_THETA, V_LAST_THETA_DOT, V_R_F, V_SPLIT0, V_SPLIT1,
                               V_TAU_D, V_Y_F, own_law)
        from .sliding_mode import SlidingModeController

        compensating = isinstance(self.reference, CompensatedReference)
        if (self.observer is not None or (compensating and self.trajectory_input == "drive")
                or not own_law(self, ASMNNPlus, _PLUS_METHODS) or not own_law(self, ASMNN, ("_network",))
                or not own_law(self, SlidingModeController, ("sliding_torque", "nominal_inertia"))
                or (self.estimator is not None and (type(self.estimator) is not PayloadEstimator
                                                    or type(self.estimator.prediction) is not ReferencePrediction))
                or (self.damping is not None and type(self.damping) is not StrainRateDamping)
                or (self.rate_split is not None and type(self.rate_split) is not SecondOrderLowPass)
                or (compensating and type(self.reference) is not CompensatedReference)):
            return None
        times = np.asarray(times_s, dtype=float)
        plus = self._plus_slots(times, compensating)

        def finish(calls, times_run, law):
            sc, vec = law.plus[10], law.plus[11]
            self.payload_log.extend(float(m) for m in law.plus[12][:calls])
            if self.estimator is not None:
                est = self.estimator
                est.mass_kg = float(sc[S_MASS])
                if sc[S_HAVE_LAST]:
                    est._last = (float(sc[S_LAST_T]), vec[V_LAST_THETA].copy(), vec[V_LAST_THETA_DOT].copy())
                if sc[S_FILTERS]:
                    est._r_f, est._y_f = vec[V_R_F].copy(), vec[V_Y_F].copy()
            if self.rate_split is not None and sc[S_SPLIT_STARTED]:
                self.rate_split.state = vec[[V_SPLIT0, V_SPLIT1]].copy()
            if sc[S_HELD]:
                self._tau_held, self._tau_d_held = vec[V_HELD].copy(), vec[V_EXPLAINED].copy()
                self._tau_d = vec[V_TAU_D].copy()

        def outputs(calls):
            return {} if self.estimator is None else {"payload_estimate_kg": plus[12][:calls].copy()}

        return self._compiled_network(times, extra_finish=finish, code=LAW_PLUS, plus=plus, outputs=outputs,
                                      reference=self.reference if compensating else None)

    def _plus_slots(self, times, compensating: bool) -> tuple:
        """The plus slots of :meth:`compiled` (:func:`~flexrobot.control.compiled.plus_slots`) at ``times`` (s)."""
        from .compiled import P_COMPENSATION, P_DAMPING, P_ESTIMATOR, P_REGRESSOR, P_SAG, P_SPLIT, S_MASS, plus_slots

        n = len(times)
        base = self.base_reference
        joint = [base.joint(t) for t in times]
        rows = {"theta_d": [j[0] for j in joint], "theta_dot_d": [j[1] for j in joint],
                "friction": [self.friction_feedforward(t) for t in times]}
        matrices = {}
        floats = {"payload": self.payload_kg(), "split_high": self.rate_split_high, "split_low": self.rate_split_low,
                  "boost_max": self.payload_boost_max}
        flags = []
        if self.regressor is not None:
            flags.append(P_REGRESSOR)
            rows["regressor"], matrices["regressor_inertia"] = self.regressor.at(times)
        if self.estimator is not None:
            est = self.estimator
            flags.append(P_ESTIMATOR)
            floats.update(gamma_p=est.gamma_p, gamma_t=est.gamma_t, y0=est.y0, filter_hz=est.filter_hz,
                          mass_min=est.mass_range_kg[0], mass_max=est.mass_range_kg[1], payload=est.mass_kg)
            # the prediction at the middle of the hold interval that ends at each instant (as ReferencePrediction)
            prediction = est.prediction
            mids = np.array([float(times[k]) - 0.5 * (float(times[k]) - float(times[k - 1])) if k else 0.0
                             for k in range(n)])
            rows["tau0_mid"], matrices["inertia_mid"] = prediction.tau0.at(mids)
            rows["regressor_mid"], matrices["regressor_inertia_mid"] = prediction.regressor_table.at(mids)
            dt = prediction.tau0.dt_s
            rows["acc_mid"] = [prediction.reference.joint(round(t / dt) * dt)[2] for t in mids]
        if self.damping is not None:
            flags.append(P_DAMPING)
        if self.rate_split is not None:
            flags.append(P_SPLIT)
            (b0, b1, b2), (_, a1, a2) = self.rate_split.b, self.rate_split.a
            floats.update(b0=b0, b1=b1, b2=b2, a1=a1, a2=a2)
        compensation = sag = None
        if compensating:
            flags.append(P_COMPENSATION)
            comp = self.reference.compensation
            lo, hi = comp._splines
            compensation = (lo.x, lo.c, hi.c)
            floats.update(ramp_s=self.reference.ramp_s, reference_mass=comp.reference_mass_kg)
            if self.estimator is not None and self.initial_from_sag and self.measurement != "encoders":
                flags.append(P_SAG)
                t0 = float(times[0]) if n else 0.0
                off0 = comp.offset(t0, 0.0)[0]
                per_kg = (comp.offset(t0, comp.reference_mass_kg)[0] - off0) / comp.reference_mass_kg
                sag = (base.drive_jacobian(t0), np.array([base.task(t0)[0], base.joint(t0)[0], off0, per_kg]))
        slots = plus_slots(n, floats, flags, {k: np.asarray(v, float).reshape(n, 3) for k, v in rows.items()},
                           {k: np.asarray(v, float).reshape(n, 3, 3) for k, v in matrices.items()},
                           None if self.damping is None else self.damping.K, compensation, sag)
        slots[10][S_MASS] = self.payload_kg()  # the estimate's start (the state after reset)
        return slots

    def friction_feedforward(self, t_s: float) -> np.ndarray:
        """tau_fr (3,), N m: the identified drive friction at the reference's drive rate
        (:class:`~flexrobot.control.friction.DriveFriction`; zero without one).

        Parameters
        ----------
        t_s : float
            Time (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> from flexrobot.control.friction import DriveFriction
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> plus = ASMNNPlus(reference, RigidModel(default_config()), friction=DriveFriction((0.3,) * 3, (0.0,) * 3, 0.01))
        >>> rate = reference.joint(1.0)[1]
        >>> bool(np.allclose(plus.friction_feedforward(1.0), 0.3 * np.tanh(rate / 0.01)))   # N m
        True
        """
        if self.friction is None:
            return np.zeros(3)
        return self.friction.torque(self.base_reference.joint(t_s)[1])

    def low_share(self, t_s: float) -> float:
        """alpha now: ``rate_split_low`` times min(``payload_boost_max``, sqrt(tr(M0 + m_hat M_p) / tr M0)) (M0, M_p at
        the reference; 1 without identification or with ``payload_boost_max`` = 1).

        Parameters
        ----------
        t_s : float
            Time (s).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> ASMNNPlus(reference, RigidModel(default_config()), rate_split_hz=30.0, payload_boost_max=1.5).low_share(0.0)
        1.0
        """
        boost = 1.0
        m = self.payload_kg()
        if self.payload_boost_max > 1.0 and self.regressor is not None and m > 0.0:
            inertia = self.tau0.inertia(t_s)
            ratio = np.trace(inertia + m * self.regressor.inertia(t_s)) / np.trace(inertia)
            boost = min(self.payload_boost_max, float(np.sqrt(ratio)))
        return self.rate_split_low * boost

    def split_rate(self, measurement, low_share: float | None = None):
        """``measurement`` with the error rate e_dot replaced by beta e_dot + (alpha - beta) L(e_dot), L the second-order
        Butterworth low-pass at f_s (:class:`~flexrobot.control.low_pass.SecondOrderLowPass`, started at rest on
        the first sample), and the drive rate moved by as much: the sliding law and the network see alpha times the
        rate below f_s (alpha = 1 by default: the full rate) and beta of it above. The error rate, not the drive rate, is filtered: the reference's rate then
        passes without the filter's lag (filtering theta_dot lagged the circle's rate and left 0.05 mm in X).

        Parameters
        ----------
        measurement : Measurement
            As the sensors (or the rate observer) formed it.
        low_share : float, optional
            alpha (default ``rate_split_low``; the controller passes :meth:`low_share`).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> from flexrobot.sensors import Measurement
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> plus = ASMNNPlus(reference, RigidModel(default_config()), rate_split_hz=30.0, rate_split_high=0.5)
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> steady = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.full(3, 0.01))
        >>> plus.split_rate(steady).error_dot_rad_s   # a constant rate passes (rad/s)
        array([0.01, 0.01, 0.01])
        >>> flip = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.full(3, -0.01))
        >>> bool(np.all(plus.split_rate(flip).error_dot_rad_s > -0.01))   # a jump: beta of it at once
        True
        """
        from dataclasses import replace

        rate = np.asarray(measurement.error_dot_rad_s, dtype=float)
        if self.rate_split.state is None:
            self.rate_split.reset(rate)
        low = self.rate_split.update(rate)
        alpha = self.rate_split_low if low_share is None else float(low_share)
        new = self.rate_split_high * rate + (alpha - self.rate_split_high) * low
        return replace(measurement, error_dot_rad_s=new, theta1_dot_rad_s=measurement.theta1_dot_rad_s + new - rate)

    def model_acceleration(self, t_s: float, tau, payload_kg: float) -> np.ndarray:
        """The drive accelerations (3,), rad/s^2, that the model (nominal + m_hat, the network's tau_d, the friction)
        predicts under the torque ``tau``: theta_d_ddot + M^-1 (tau - tau_0 - m_hat Y_d - tau_d - tau_fr), M = M0 + m_hat M_p, about
        the reference (:class:`~flexrobot.control.payload_id.ReferencePrediction`'s linearisation).

        Parameters
        ----------
        t_s : float
            Time (s).
        tau : ndarray (3,)
            The torque held from ``t_s`` on (N m).
        payload_kg : float
            The payload the controller uses (kg).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> plus = ASMNNPlus(reference, RigidModel(default_config()))
        >>> bool(np.allclose(plus.model_acceleration(0.5, plus.tau0(0.5), 0.0), reference.joint(0.5)[2]))   # tau_0
        True
        """
        inertia = self.tau0.inertia(t_s)
        residual = tau - self.tau0(t_s) - self._tau_d - self.friction_feedforward(t_s)  # tau_fr spent on the friction
        if self.regressor is not None and payload_kg:
            inertia = inertia + payload_kg * self.regressor.inertia(t_s)
            residual = residual - payload_kg * self.regressor(t_s)
        return self.reference.joint(t_s)[2] + np.linalg.solve(inertia, residual)

    def observed(self, measurement):
        """``measurement`` with the observer's drive rate in place of the sensors' (and in the error rate).

        Parameters
        ----------
        measurement : Measurement
            As the sensors read it.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> from flexrobot.sensors import Measurement
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> plus = ASMNNPlus(reference, RigidModel(default_config()), rate_observer_hz=50.0)
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> meas = Measurement(0.0, theta, theta_dot + 0.01, error_rad=np.zeros(3), error_dot_rad_s=np.full(3, 0.01))
        >>> plus.observed(meas).error_dot_rad_s   # the first call starts the observer on the sensors' rate
        array([0.01, 0.01, 0.01])
        """
        from dataclasses import replace

        if self.observer.state is None or self._acceleration is None:
            self.observer.reset(measurement.theta1_rad, measurement.theta1_dot_rad_s)
            return measurement
        omega = self.observer.update(measurement.theta1_rad, self._acceleration)
        return replace(measurement, theta1_dot_rad_s=omega,
                       error_dot_rad_s=measurement.error_dot_rad_s + omega - measurement.theta1_dot_rad_s)

    def outputs(self) -> dict:
        """What the controller adds to the time series at the last call: the payload estimate (kg), if it identifies.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> from flexrobot.control import Tau0Table
        >>> from flexrobot.control.payload_id import PayloadRegressor
        >>> regressor = Tau0Table(reference, PayloadRegressor(default_config()))
        >>> plus = ASMNNPlus(reference, nominal, regressor=regressor)   # identification, no compensation
        >>> _ = plus.torque(0.0, on_track)
        >>> plus.outputs()
        {'payload_estimate_kg': 0.0}
        """
        if self.estimator is None:  # a known payload (or none): nothing identified to report
            return {}
        return {"payload_estimate_kg": self.payload_log[-1] if self.payload_log else float("nan")}
