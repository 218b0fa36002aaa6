"""Figures of merit of a run: tracking error, settling, chattering, vibration, the tuning cost.

Examples
--------
>>> import numpy as np
>>> settling_time(np.array([0.0, 0.1, 0.2]), np.array([2.0, 0.3, 0.1]))
0.1
"""

from __future__ import annotations

import numpy as np

#: Settling band of the platform-centre error norm (mm): the project's precision scale.
SETTLING_BAND_MM = 0.5

#: "After the initial transient": RMS errors are also given over t >= this (s).
TAIL_FROM_S = 1.0


def settling_time(t_s, error_norm_mm, band_mm: float = SETTLING_BAND_MM):
    """Time (s) after which the error norm stays below ``band_mm`` (mm); None if it is outside at the end.

    Parameters
    ----------
    t_s : ndarray (n,)
        Sample times (s).
    error_norm_mm : ndarray (n,)
        Norm of the platform-centre error at those times (mm).
    band_mm : float
        Settling band (mm).

    Examples
    --------
    >>> settling_time(np.array([0.0, 0.1, 0.2]), np.array([2.0, 0.3, 0.6])) is None   # outside at the end
    True
    """
    above = np.nonzero(np.asarray(error_norm_mm) > band_mm)[0]
    if not len(above):
        return float(t_s[0])
    if above[-1] == len(error_norm_mm) - 1:
        return None
    return float(t_s[above[-1] + 1])


def torque_variation_Nm_per_s(results) -> list:
    """Chattering: total variation of each drive torque per second, sum |delta tau| / T (N m/s).

    Parameters
    ----------
    results : Results
        A run.

    Examples
    --------
    >>> from flexrobot.results import Results
    >>> t = np.array([0.0, 0.5, 1.0])
    >>> tau = np.array([[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    >>> torque_variation_Nm_per_s(Results(t, tau, np.zeros((3, 3)), np.zeros((3, 3))))
    [2.0, 0.0, 0.0]
    """
    if len(results.t_s) < 2:
        return [float("nan")] * 3
    span = results.t_s[-1] - results.t_s[0]
    return [float(x) for x in np.abs(np.diff(results.tau_Nm, axis=0)).sum(axis=0) / span]


def closed_loop_figures(results) -> dict:
    """The closed-loop figures kept in a run's info: settling time (s) and chattering (N m/s).

    Parameters
    ----------
    results : Results
        A closed-loop run.

    Examples
    --------
    >>> from flexrobot.results import Results
    >>> t = np.array([0.0, 0.5, 1.0])
    >>> p = np.array([[0.002, 0.0, 0.0], [0.0001, 0.0, 0.0], [0.0, 0.0, 0.0]])
    >>> closed_loop_figures(Results(t, np.zeros((3, 3)), p, np.zeros((3, 3))))
    {'settling_time_s': 0.5, 'torque_variation_Nm_per_s': [0.0, 0.0, 0.0]}
    """
    if len(results.t_s) < 2:
        return {}
    err = np.linalg.norm(results.deviation_mm, axis=1)
    return {"settling_time_s": settling_time(results.t_s, err),
            "torque_variation_Nm_per_s": torque_variation_Nm_per_s(results)}


def tail_rms_mm(results, t0_s: float = TAIL_FROM_S) -> np.ndarray:
    """RMS platform error per axis (mm) over t >= ``t0_s``.

    Parameters
    ----------
    results : Results
        A run.
    t0_s : float
        Start of the tail (s).

    Examples
    --------
    >>> from flexrobot.results import Results
    >>> t = np.array([0.0, 1.0, 2.0])
    >>> p = np.array([[0.01, 0.0, 0.0], [0.001, 0.0, 0.0], [-0.001, 0.0, 0.0]])
    >>> tail_rms_mm(Results(t, np.zeros((3, 3)), p, np.zeros((3, 3))))
    array([1., 0., 0.])
    """
    dev = results.deviation_mm[results.t_s >= t0_s]
    return np.sqrt(np.mean(dev**2, axis=0)) if len(dev) else np.full(3, np.nan)


def max_mm(results) -> np.ndarray:
    """Max |p - p_d| per axis (mm).

    Parameters
    ----------
    results : Results
        A run.

    Examples
    --------
    >>> from flexrobot.results import Results
    >>> p = np.array([[0.0, -0.002, 0.0], [0.001, 0.0, 0.0]])
    >>> max_mm(Results(np.array([0.0, 1.0]), np.zeros((2, 3)), p, np.zeros((2, 3))))
    array([1., 2., 0.])
    """
    return np.abs(results.deviation_mm).max(axis=0)


def residual_mean_square(t_s, y, window_s: float = 0.1, t0_s: float = 0.0) -> np.ndarray:
    """Mean square of each column of ``y`` minus its centred moving average over ``window_s`` (the part above
    about 1 / ``window_s``: the vibration), over t >= ``t0_s``; NaN for each column if no sample is that late.

    Parameters
    ----------
    t_s : ndarray (N,)
        Sample times (s), evenly spaced.
    y : ndarray (N,) or (N, k)
        The signals (any unit; the result is in its square).
    window_s : float
        Width of the moving average (s).
    t0_s : float
        Start of the interval (s).

    Examples
    --------
    >>> t = np.arange(1000) * 1e-3
    >>> residual_mean_square(t, np.column_stack([np.sin(2 * np.pi * 50.0 * t), np.ones(1000)])).round(2)   # 1/2, 0
    array([0.5, 0. ])
    """
    y = np.asarray(y, dtype=float).reshape(len(t_s), -1)
    late = np.asarray(t_s) >= t0_s
    if not late.any():
        return np.full(y.shape[1], np.nan)
    dt = float(np.median(np.diff(t_s)))
    w = max(int(round(window_s / dt)), 1)
    kernel = np.ones(w) / w
    out = np.empty(y.shape[1])
    for j in range(y.shape[1]):
        smooth = np.convolve(np.pad(y[:, j], (w // 2, w - 1 - w // 2), mode="edge"), kernel, mode="valid")
        out[j] = np.mean((y[late, j] - smooth[late]) ** 2)
    return out


def vibration_um(results, window_s: float = 0.1, t0_s: float = 0.0) -> float:
    """RMS over the chains of the tip deflection minus its centred moving average over ``window_s`` (the part
    above about 5 Hz: the elastic vibration), in micrometres, over t >= ``t0_s``; NaN without tip deflections.

    Parameters
    ----------
    results : Results
        A run with ``tip_deflection{1,2,3}_m`` in its ``extra`` columns.
    window_s : float
        Width of the moving average (s).
    t0_s : float
        Start of the interval (s).

    Examples
    --------
    >>> from flexrobot.results import Results
    >>> t = np.arange(1000) * 1e-3
    >>> tip = {f"tip_deflection{i}_m": 1e-6 * np.sin(2 * np.pi * 50.0 * t) for i in (1, 2, 3)}
    >>> res = Results(t, np.zeros((1000, 3)), np.zeros((1000, 3)), np.zeros((1000, 3)), extra=tip)
    >>> round(vibration_um(res), 2)   # a 50 Hz, 1 um sine: its RMS, 1/sqrt(2)
    0.71
    """
    keys = [k for k in ("tip_deflection1_m", "tip_deflection2_m", "tip_deflection3_m") if k in results.extra]
    if not keys:
        return float("nan")
    tips = np.column_stack([results.extra[k] for k in keys])
    return 1e6 * float(np.sqrt(np.mean(residual_mean_square(results.t_s, tips, window_s, t0_s))))


def vibration_per_axis_um(results, window_s: float = 0.1, t0_s: float = 0.0) -> np.ndarray:
    """:func:`vibration_um` per global axis (3,), um: RMS over the chains of ``tip_deflection{i}_{x,y,z}_m``
    minus its centred moving average over ``window_s``, over t >= ``t0_s``; NaN without those columns.

    Parameters
    ----------
    results : Results
        A run with ``tip_deflection{1,2,3}_{x,y,z}_m`` in its ``extra`` columns.
    window_s : float
        Width of the moving average (s).
    t0_s : float
        Start of the interval (s).

    Examples
    --------
    >>> from flexrobot.results import Results
    >>> t = np.arange(1000) * 1e-3
    >>> wave = 1e-6 * np.sin(2 * np.pi * 50.0 * t)   # 1 um at 50 Hz along Z only
    >>> tips = {f"tip_deflection{i}_{a}_m": wave if a == "z" else 0.0 * t for i in (1, 2, 3) for a in "xyz"}
    >>> res = Results(t, np.zeros((1000, 3)), np.zeros((1000, 3)), np.zeros((1000, 3)), extra=tips)
    >>> vibration_per_axis_um(res).round(2)
    array([0.  , 0.  , 0.71])
    """
    out = []
    for axis in "xyz":
        keys = [f"tip_deflection{i}_{axis}_m" for i in (1, 2, 3)]
        if any(k not in results.extra for k in keys):
            return np.full(3, np.nan)
        tips = np.column_stack([results.extra[k] for k in keys])
        out.append(1e6 * float(np.sqrt(np.mean(residual_mean_square(results.t_s, tips, window_s, t0_s)))))
    return np.array(out)


def tuning_cost(results, tail_from_s: float = TAIL_FROM_S, tail_weight: float = 10.0) -> float:
    """The cost by which gains are selected on the tuning trajectory (mm): the largest per-axis max deviation
    plus ``tail_weight`` times the largest per-axis RMS deviation after ``tail_from_s`` (the transient's peak
    and the steady tracking, both of the platform centre). A run that diverged (status not "ok") costs inf.

    Parameters
    ----------
    results : Results
        The tuning run.
    tail_from_s : float
        Start of the steady part (s).
    tail_weight : float
        Weight of the RMS tail deviation (-).

    Examples
    --------
    >>> from flexrobot.results import Results
    >>> t = np.array([0.0, 1.0, 2.0])
    >>> p = np.array([[0.003, 0.0, 0.0], [0.001, 0.0, 0.0], [-0.001, 0.0, 0.0]])
    >>> tuning_cost(Results(t, np.zeros((3, 3)), p, np.zeros((3, 3)), info={"status": "ok"}))   # 3 + 10 x 1
    13.0
    >>> tuning_cost(Results(t, np.zeros((3, 3)), p, np.zeros((3, 3)), info={"status": "diverged"}))
    inf
    """
    if not str(results.info.get("status", "ok")).startswith("ok") or len(results.t_s) == 0:
        return float("inf")
    dev = results.deviation_mm
    if not np.all(np.isfinite(dev)):
        return float("inf")
    tail = dev[results.t_s >= tail_from_s]
    rms = float(np.sqrt(np.mean(tail**2, axis=0)).max()) if len(tail) else 0.0
    return float(np.abs(dev).max()) + tail_weight * rms
