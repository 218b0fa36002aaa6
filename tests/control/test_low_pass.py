"""The second-order low-pass of the rate split: its coefficients are scipy's bilinear Butterworth design, its
recursion is scipy's lfilter, its frequency response is scipy's freqz (independent implementations)."""

import numpy as np
import pytest
from scipy import signal

from flexrobot.control.low_pass import (BUTTERWORTH_DAMPING, SecondOrderLowPass, frequency_response,
                                             low_pass_coefficients)
from flexrobot.errors import FlexrobotError

T = 1e-3


@pytest.mark.parametrize("cutoff_hz", [5.0, 30.0, 150.0, 400.0])
def test_coefficients_are_the_prewarped_bilinear_butterworth(cutoff_hz):
    b, a = low_pass_coefficients(cutoff_hz, T)
    b_ref, a_ref = signal.butter(2, cutoff_hz, fs=1.0 / T)
    np.testing.assert_allclose(b, b_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a, a_ref, rtol=1e-12, atol=1e-15)


def test_other_damping_is_the_bilinear_transform_of_the_prototype():
    """zeta != 1/sqrt(2): scipy's bilinear transform of w^2 / (s^2 + 2 zeta w s + w^2) with the prewarped w."""
    cutoff, zeta = 60.0, 0.4
    w = 2.0 / T * np.tan(np.pi * cutoff * T)
    b_ref, a_ref = signal.bilinear([w * w], [1.0, 2.0 * zeta * w, w * w], fs=1.0 / T)
    b, a = low_pass_coefficients(cutoff, T, zeta)
    np.testing.assert_allclose(b, b_ref, rtol=1e-12)
    np.testing.assert_allclose(a, a_ref, rtol=1e-12)


def test_frequency_response_is_scipys_freqz():
    f = np.array([0.0, 10.0, 30.0, 77.0, 150.0, 300.0, 499.0])
    _, h_ref = signal.freqz(*signal.butter(2, 30.0, fs=1.0 / T), worN=f, fs=1.0 / T)
    np.testing.assert_allclose(frequency_response(30.0, T, f), h_ref, rtol=1e-10, atol=1e-14)
    assert abs(frequency_response(30.0, T, 30.0)) == pytest.approx(np.sqrt(0.5), rel=1e-12)  # -3 dB at f_c


def test_recursion_is_lfilter_and_starts_in_steady_state():
    rng = np.random.default_rng(0)
    u = rng.standard_normal((500, 3)) + 2.0
    filt = SecondOrderLowPass(30.0, T)
    filt.reset(u[0])
    y = np.array([filt.update(x) for x in u])
    b, a = signal.butter(2, 30.0, fs=1.0 / T)
    zi = signal.lfilter_zi(b, a)
    ref = np.column_stack([signal.lfilter(b, a, u[:, j], zi=zi * u[0, j])[0] for j in range(3)])
    np.testing.assert_allclose(y, ref, rtol=1e-12, atol=1e-12)
    filt.reset(np.full(3, 0.7))
    np.testing.assert_allclose(filt.update(np.full(3, 0.7)), 0.7, rtol=1e-14)
    assert BUTTERWORTH_DAMPING == pytest.approx(2 ** -0.5)


@pytest.mark.parametrize("cutoff_hz, damping", [(0.0, 0.7), (500.0, 0.7), (float("nan"), 0.7), (30.0, 0.0)])
def test_bad_parameters_are_one_clear_error(cutoff_hz, damping):
    with pytest.raises(FlexrobotError, match="low-pass filter") as err:
        low_pass_coefficients(cutoff_hz, T, damping)
    if damping > 0.0:  # a bad cut-off: the message gives the allowed range, up to the Nyquist frequency
        assert f"(0, {0.5 / T:g}) Hz" in str(err.value)
