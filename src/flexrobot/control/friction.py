"""Drive friction identified offline and fed forward at the reference's rate (``asmnn-plus-soft``).

The nominal model has no friction (:class:`flexrobot.runs.Scenario`); the plant's drives have a viscous and a
smoothed Coulomb term. The Coulomb torque flips by 2 F_c each time a drive's rate changes sign (each drive twice
per revolution of the paper circle), and that step rings the payload's low mode on the servo: the platform's
residual vibration at t >= 1 s (docs/control.md, "Fourth round"). A feedback cannot cancel a step it only sees
after it happened; a feedforward at the *reference's* rate knows the sign in advance:

    tau_fr(t) = F_c tanh(theta_d_dot(t) / v_s) + b theta_d_dot(t)      (per drive)

F_c, b and v_s are identified on the network's pretraining recording (the unloaded robot along the training
trajectory, never the test trajectory), whose targets are the torque the nominal model misses,
d_hat = tau - tau_model (:func:`~flexrobot.control.asmnn.pretraining_samples`). Per drive, a linear least
squares on the regressors (tanh(theta_d_dot / v_s), theta_d_dot, 1, theta_d_ddot) — the constant and the
acceleration take the smooth rest of d_hat (the mass errors' gravity offset and inertia) — for each v_s of a
grid, keeping the v_s with the smallest residual over the three drives (:func:`identify_drive_friction`).

Sign: the feedforward's power tau_fr theta_d_dot = F_c |theta_d_dot| tanh(|theta_d_dot| / v_s) + b
theta_d_dot^2 is >= 0 for F_c, b >= 0: it supplies what the friction dissipates along the reference, and it is
a known function of time, so it adds nothing to the closed loop's dynamics (the error dynamics of
docs/control.md, "Error dynamics", see it as a change of the disturbance: the friction minus its estimate).

Examples
--------
>>> friction = DriveFriction(coulomb_Nm=(0.3, 0.3, 0.3), viscous_Nm_s_rad=(0.5, 0.5, 0.5), smoothing_rad_s=0.01)
>>> friction.torque(np.array([1.0, 0.0, -1.0])).round(3) + 0.0   # N m at +-1 rad/s and at rest
array([ 0.8,  0. , -0.8])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import FlexrobotError

#: The velocity scales v_s (rad/s) among which :func:`identify_drive_friction` picks the best fit.
SMOOTHING_GRID_RAD_S = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1)


@dataclass(frozen=True)
class DriveFriction:
    """The drives' friction law F_c tanh(omega / v_s) + b omega (module docstring).

    Attributes
    ----------
    coulomb_Nm : tuple of float (3,)
        F_c per drive (N m), >= 0.
    viscous_Nm_s_rad : tuple of float (3,)
        b per drive (N m s/rad), >= 0.
    smoothing_rad_s : float
        v_s (rad/s), > 0.

    Examples
    --------
    >>> DriveFriction((0.3, 0.3, 0.3), (0.5, 0.5, 0.5), 0.0)
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: drive friction: smoothing_rad_s = 0.0: must be finite and > 0
    """

    coulomb_Nm: tuple
    viscous_Nm_s_rad: tuple
    smoothing_rad_s: float

    def __post_init__(self):
        for key in ("coulomb_Nm", "viscous_Nm_s_rad"):
            value = np.asarray(getattr(self, key), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)) or np.any(value < 0.0):
                raise FlexrobotError(f"drive friction: {key} = {getattr(self, key)!r}: must be 3 finite values >= 0")
            object.__setattr__(self, key, tuple(float(v) for v in value))
        if not (np.isfinite(self.smoothing_rad_s) and self.smoothing_rad_s > 0.0):
            raise FlexrobotError(f"drive friction: smoothing_rad_s = {self.smoothing_rad_s!r}: must be finite and > 0")

    def torque(self, rate_rad_s) -> np.ndarray:
        """The friction torques (..., 3), N m, at the drive rates ``rate_rad_s`` (rad/s).

        Parameters
        ----------
        rate_rad_s : array_like (..., 3)
            Drive rates (rad/s), the drives along the last axis.

        Examples
        --------
        >>> DriveFriction((0.3, 0.2, 0.1), (0.0, 0.0, 0.0), 0.01).torque(np.full(3, 10.0)).round(6)
        array([0.3, 0.2, 0.1])
        """
        rate = np.asarray(rate_rad_s, dtype=float)
        return np.asarray(self.coulomb_Nm) * np.tanh(rate / self.smoothing_rad_s) + np.asarray(self.viscous_Nm_s_rad) * rate


def identify_drive_friction(rate_rad_s, acceleration_rad_s2, residual_Nm,
                            smoothing_grid_rad_s=SMOOTHING_GRID_RAD_S) -> DriveFriction:
    """The friction law that best explains ``residual_Nm`` (module docstring): per drive, least squares on
    (tanh(rate / v_s), rate, 1, acceleration) for each v_s of the grid; the v_s with the smallest residual sum of
    squares over the drives, its F_c and b (clipped at 0).

    Parameters
    ----------
    rate_rad_s, acceleration_rad_s2 : array_like (N, 3)
        The drives' (reference) rates and accelerations at the samples.
    residual_Nm : array_like (N, 3)
        The torque the nominal model misses at the samples (N m).
    smoothing_grid_rad_s : sequence of float
        Candidate v_s (rad/s).

    Returns
    -------
    DriveFriction

    A drive whose rate never changes sign on the samples (a recording shorter than its first reversal) gets no
    friction (F_c = b = 0): its Coulomb term is then a constant, not separable from the rest. With no drive that
    reverses nothing chooses v_s: it is the grid's first.

    Raises
    ------
    FlexrobotError
        Shapes that differ.

    Examples
    --------
    >>> t = np.linspace(0.0, 6.0, 3001)
    >>> rate = np.column_stack([np.sin(t), np.cos(1.3 * t), np.sin(0.7 * t + 1.0)])
    >>> true = DriveFriction((0.3, 0.2, 0.4), (0.5, 0.1, 0.0), 0.01)
    >>> fit = identify_drive_friction(rate, np.gradient(rate, t, axis=0), true.torque(rate) + 2.0)
    >>> np.round(fit.coulomb_Nm, 6), fit.smoothing_rad_s
    (array([0.3, 0.2, 0.4]), 0.01)
    """
    rate = np.asarray(rate_rad_s, dtype=float)
    acc = np.asarray(acceleration_rad_s2, dtype=float)
    res = np.asarray(residual_Nm, dtype=float)
    if rate.ndim != 2 or rate.shape[1] != 3 or acc.shape != rate.shape or res.shape != rate.shape:
        raise FlexrobotError(f"friction identification: rates {rate.shape}, accelerations {acc.shape} and "
                             f"residuals {res.shape} must all be (N, 3)")
    reverses = [bool(np.any(rate[:, i] > 0.0) and np.any(rate[:, i] < 0.0)) for i in range(3)]
    best = None
    for v_s in smoothing_grid_rad_s:
        cost, coulomb, viscous = 0.0, [], []
        for i in range(3):
            if not reverses[i]:  # F_c is then a constant of the fit: not identifiable, left out
                coulomb.append(0.0)
                viscous.append(0.0)
                continue
            a = np.column_stack([np.tanh(rate[:, i] / v_s), rate[:, i], np.ones(len(rate)), acc[:, i]])
            x = np.linalg.lstsq(a, res[:, i], rcond=None)[0]
            cost += float(np.sum((a @ x - res[:, i]) ** 2))
            coulomb.append(max(float(x[0]), 0.0))
            viscous.append(max(float(x[1]), 0.0))
        if best is None or cost < best[0]:
            best = (cost, coulomb, viscous, float(v_s))
    return DriveFriction(tuple(best[1]), tuple(best[2]), best[3])
