"""A discrete second-order low-pass, per drive (the error-rate split of ``asmnn-plus-split``, :mod:`.asmnn_plus`).

The continuous prototype H(s) = w_c^2 / (s^2 + 2 zeta w_c s + w_c^2) (zeta = 1/sqrt(2): Butterworth) is
discretised by the bilinear transform s = (2/T) (z - 1)/(z + 1) with the cut-off prewarped,
w_c -> (2/T) tan(w_c T / 2), so the discrete filter's gain at f_c is the prototype's (Franklin, Powell and
Workman, *Digital Control of Dynamic Systems*, Sec. 6.3). It has unit gain at 0 Hz and a zero at the Nyquist
frequency (z = -1). One filter per drive, run once per control period (direct form II transposed).

Examples
--------
>>> f = SecondOrderLowPass(150.0, 1e-3)
>>> f.reset(np.ones(3))
>>> f.update(np.ones(3))   # in its steady state: unit gain at 0 Hz
array([1., 1., 1.])
"""

from __future__ import annotations

import numpy as np

from ..errors import FlexrobotError

#: The Butterworth prototype's damping ratio.
BUTTERWORTH_DAMPING = 1.0 / np.sqrt(2.0)


def low_pass_coefficients(cutoff_hz: float, period_s: float, damping: float = BUTTERWORTH_DAMPING):
    """(b, a): numerator and denominator (3,) in z^-1 of the module docstring's filter, a[0] = 1.

    Parameters
    ----------
    cutoff_hz : float
        f_c (Hz), in (0, 1/(2T)).
    period_s : float
        The sampling period T (s).
    damping : float
        The prototype's damping ratio zeta (> 0).

    Examples
    --------
    >>> b, a = low_pass_coefficients(100.0, 1e-3)
    >>> round(float(b.sum() / a.sum()), 12)   # unit gain at 0 Hz
    1.0
    """
    t = float(period_s)
    if not (np.isfinite(cutoff_hz) and 0.0 < cutoff_hz < 0.5 / t):
        raise FlexrobotError(f"low-pass filter: cut-off {cutoff_hz!r} Hz: must be in (0, {0.5 / t:g}) Hz")
    if not (np.isfinite(damping) and damping > 0.0):
        raise FlexrobotError(f"low-pass filter: damping {damping!r}: must be > 0")
    k = np.tan(np.pi * cutoff_hz * t)  # w_c T / 2, prewarped
    norm = 1.0 + 2.0 * damping * k + k * k
    b = np.array([k * k, 2.0 * k * k, k * k]) / norm
    a = np.array([1.0, 2.0 * (k * k - 1.0) / norm, (1.0 - 2.0 * damping * k + k * k) / norm])
    return b, a


def frequency_response(cutoff_hz: float, period_s: float, f_hz, damping: float = BUTTERWORTH_DAMPING):
    """The discrete filter's complex gain at the frequencies ``f_hz`` (z = exp(i 2 pi f T)).

    Parameters
    ----------
    cutoff_hz, period_s, damping
        As :func:`low_pass_coefficients`.
    f_hz : array_like
        Frequencies (Hz).

    Examples
    --------
    >>> round(float(abs(frequency_response(100.0, 1e-3, 100.0))), 6)   # Butterworth: -3 dB at f_c
    0.707107
    """
    b, a = low_pass_coefficients(cutoff_hz, period_s, damping)
    zi = np.exp(-2j * np.pi * np.asarray(f_hz, dtype=float) * float(period_s))  # z^-1
    return (b[0] + b[1] * zi + b[2] * zi * zi) / (a[0] + a[1] * zi + a[2] * zi * zi)


class SecondOrderLowPass:
    """The module docstring's filter on three channels.

    Parameters
    ----------
    cutoff_hz : float
        f_c (Hz).
    period_s : float
        The control period T (s).
    damping : float
        The prototype's damping ratio.

    Examples
    --------
    A 400 Hz sine is cut to its gain there (|H| = 0.03 at f_c = 150 Hz; the continuous prototype's is 0.14, the
    bilinear transform's zero at 500 Hz cuts more):

    >>> f = SecondOrderLowPass(150.0, 1e-3)
    >>> f.reset(np.zeros(3))
    >>> y = [f.update(np.full(3, np.sin(2 * np.pi * 400.0 * k * 1e-3)))[0] for k in range(2000)]
    >>> round(float(np.max(np.abs(y[1000:]))), 2), round(float(abs(frequency_response(150.0, 1e-3, 400.0))), 2)
    (0.03, 0.03)
    """

    def __init__(self, cutoff_hz: float, period_s: float, damping: float = BUTTERWORTH_DAMPING):
        self.cutoff_hz, self.period_s, self.damping = float(cutoff_hz), float(period_s), float(damping)
        self.b, self.a = low_pass_coefficients(self.cutoff_hz, self.period_s, self.damping)
        self.state = None

    def reset(self, u) -> None:
        """Start in the steady state of a constant input ``u`` (3,).

        Parameters
        ----------
        u : array_like (3,)
            The input (and output) before the first sample.

        Examples
        --------
        >>> f = SecondOrderLowPass(150.0, 1e-3)
        >>> f.reset(np.zeros(3))
        >>> f.state.shape
        (2, 3)
        """
        u = np.asarray(u, dtype=float)
        b, a = self.b, self.a
        # direct form II transposed at rest: y = u, s1 = y - b0 u, s2 = b2 u - a2 y
        self.state = np.vstack([u - b[0] * u, b[2] * u - a[2] * u])

    def update(self, u) -> np.ndarray:
        """One sample: the filtered value (3,).

        Parameters
        ----------
        u : array_like (3,)
            The input now.

        Examples
        --------
        >>> f = SecondOrderLowPass(150.0, 1e-3)
        >>> f.reset(np.zeros(3))
        >>> bool(np.allclose(f.update(np.ones(3)), f.b[0]))   # the impulse response's first value
        True
        """
        u = np.asarray(u, dtype=float)
        b, a, s = self.b, self.a, self.state
        y = b[0] * u + s[0]
        self.state = np.vstack([b[1] * u - a[1] * y + s[1], b[2] * u - a[2] * y])
        return y
