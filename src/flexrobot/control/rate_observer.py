"""A model-based estimate of the drive rates: a discrete extended-state observer on the rigid drive dynamics.

The sensors form the drive rate as the backward difference of the encoder samples through a first-order
low-pass (:class:`flexrobot.sensors.Sensors`): the encoders' white noise n (rad) reaches the rate with the gain
|2 sin(w T/2)|/T, about 1000 1/s at 150-500 Hz with the 200 Hz filter, where the links' higher modes are
(docs/control.md, "Active damping"). The observer instead integrates the nominal model's acceleration and
corrects it with the encoder angle, per drive i, over a control period T (state x = (theta, omega, d): angle,
rate and the acceleration the model misses, taken constant over a period):

    predict:  theta- = theta + T omega + T^2/2 (a + d),  omega- = omega + T (a + d),  d- = d
    correct:  x = x- + L (theta_measured - theta-)

a = theta_d_ddot + M^-1 (tau - tau_model) the model's acceleration under the torque held over the period
(the controller knows it). L places the three eigenvalues of the error dynamics (I - L C) A at
exp(-2 pi f_o T) (Ackermann's formula on the pair (A, C A)). With d in the state, a constant error of the
model's acceleration leaves no bias in omega (the extended-state observer of active disturbance rejection
control, Han 2009); the noise reaches omega through a low-pass of order two above f_o instead of the
differencer's flat gain.

Examples
--------
>>> obs = DriveRateObserver(bandwidth_hz=50.0, period_s=1e-3)
>>> obs.reset(np.zeros(3), np.zeros(3))
>>> obs.update(np.zeros(3), np.zeros(3))   # at rest, on the model: rate 0 (rad/s)
array([0., 0., 0.])
"""

from __future__ import annotations

import numpy as np

from ..errors import FlexrobotError


def observer_gain(bandwidth_hz: float, period_s: float, order: int = 3) -> np.ndarray:
    """L (3,) of the module docstring: the error dynamics' eigenvalues all at exp(-2 pi f_o T); with ``order`` 2
    the model error d is not estimated (L[2] = 0, a double eigenvalue there and d stays 0).

    Parameters
    ----------
    bandwidth_hz : float
        f_o (Hz), > 0 and below the Nyquist frequency 1/(2T).
    period_s : float
        The control period T (s).
    order : {2, 3}
        With (3) or without (2) the model-error state.

    Examples
    --------
    >>> gain = observer_gain(50.0, 1e-3)
    >>> a = np.array([[1.0, 1e-3, 0.5e-6], [0.0, 1.0, 1e-3], [0.0, 0.0, 1.0]])
    >>> err = (np.eye(3) - np.outer(gain, [1.0, 0.0, 0.0])) @ a
    >>> bool(np.allclose(np.linalg.eigvals(err), np.exp(-2 * np.pi * 50.0 * 1e-3), atol=1e-4))
    True
    """
    t = float(period_s)
    if not (np.isfinite(bandwidth_hz) and 0.0 < bandwidth_hz < 0.5 / t):
        raise FlexrobotError(f"rate observer: bandwidth {bandwidth_hz!r} Hz: must be in (0, {0.5 / t:g}) Hz")
    if order not in (2, 3):
        raise FlexrobotError(f"rate observer: order {order!r}: expected 2 or 3")
    a, c = transition(t)[:order, :order], np.eye(order)[0]
    p = np.exp(-2.0 * np.pi * bandwidth_hz * t)
    ca = c @ a
    obs = np.vstack([ca @ np.linalg.matrix_power(a, j) for j in range(order)])  # observability of (A, C A)
    phi = np.linalg.matrix_power(a - p * np.eye(order), order)  # (A - p I)^n: Ackermann's formula
    return np.append(phi @ np.linalg.solve(obs, np.eye(order)[-1]), np.zeros(3 - order))


def transition(period_s: float) -> np.ndarray:
    """A (3, 3): one period of (theta, omega, d) with the acceleration d held.

    Parameters
    ----------
    period_s : float
        The control period T (s).

    Examples
    --------
    >>> transition(1e-3)[0]
    array([1.e+00, 1.e-03, 5.e-07])
    """
    t = float(period_s)
    return np.array([[1.0, t, 0.5 * t * t], [0.0, 1.0, t], [0.0, 0.0, 1.0]])


class DriveRateObserver:
    """The extended-state observer of the module docstring, for the three drives.

    Parameters
    ----------
    bandwidth_hz : float
        f_o (Hz).
    period_s : float
        The control period T (s).
    order : {2, 3}
        With (3) or without (2) the model-error state d (:func:`observer_gain`).

    Examples
    --------
    A drive at constant acceleration 2 rad/s^2 that the model does not know (a = 0): the rate converges.

    >>> obs = DriveRateObserver(50.0, 1e-3)
    >>> obs.reset(np.zeros(3), np.zeros(3))
    >>> for k in range(1, 301):
    ...     omega = obs.update(np.full(3, (k * 1e-3) ** 2), np.zeros(3))   # theta = t^2 (rad)
    >>> bool(np.allclose(omega, 2 * 0.3, rtol=1e-6))   # rad/s
    True
    """

    def __init__(self, bandwidth_hz: float, period_s: float, order: int = 3):
        self.bandwidth_hz, self.period_s = float(bandwidth_hz), float(period_s)
        self.gain = observer_gain(self.bandwidth_hz, self.period_s, int(order))
        self._a = transition(self.period_s)
        self._b = np.array([0.5 * self.period_s ** 2, self.period_s, 0.0])
        self.state = None

    def reset(self, theta_rad, theta_dot_rad_s) -> None:
        """Start at a measured angle and rate, no model error.

        Parameters
        ----------
        theta_rad, theta_dot_rad_s : array_like (3,)
            The drive angles (rad) and rates (rad/s).

        Examples
        --------
        >>> obs = DriveRateObserver(50.0, 1e-3)
        >>> obs.reset(np.ones(3), np.zeros(3))
        >>> obs.state.shape
        (3, 3)
        """
        self.state = np.vstack([np.asarray(theta_rad, dtype=float), np.asarray(theta_dot_rad_s, dtype=float),
                                np.zeros(3)])

    def update(self, theta_rad, acceleration_rad_s2) -> np.ndarray:
        """One period: predict with the model's acceleration over the last period, correct with the encoders.

        Parameters
        ----------
        theta_rad : ndarray (3,)
            The measured drive angles now (rad).
        acceleration_rad_s2 : ndarray (3,)
            The model's drive accelerations under the torque held over the period that just ended (rad/s^2).

        Returns
        -------
        ndarray (3,)
            The rate estimate (rad/s).

        Examples
        --------
        >>> obs = DriveRateObserver(50.0, 1e-3)
        >>> obs.reset(np.zeros(3), np.zeros(3))
        >>> obs.update(np.full(3, 0.5e-6), np.ones(3))   # the model's 1 rad/s^2 exactly: rate 1e-3 rad/s
        array([0.001, 0.001, 0.001])
        """
        x = self._a @ self.state + np.outer(self._b, acceleration_rad_s2)
        x += np.outer(self.gain, np.asarray(theta_rad, dtype=float) - x[0])
        self.state = x
        return x[1].copy()
