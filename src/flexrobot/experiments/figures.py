"""Figures of the report's control sections (paper Figs. 10-24 and beyond), drawn with
:func:`flexrobot.plots.subplots` (no pyplot) and written as PNG by :func:`flexrobot.plots.save_figure`.

Each function takes what it draws (results, arrays) and the file to write; none runs a simulation. The
curves are ``(label, results, line style)`` with :class:`~flexrobot.results.Results` (or any object with
``t_s`` (s), ``deviation_mm`` (K, 3) mm, ``tau_Nm`` (K, 3) N m and ``extra`` (name -> array)).
"""

from __future__ import annotations

import numpy as np

from ..plots import save_figure, subplots

AXES = ("X", "Y", "Z")


def _example_results(k: int = 50):
    """A stand-in for Results in the examples: 50 ms of made-up curves."""
    from types import SimpleNamespace

    t = np.arange(k) * 1e-3
    wave = np.sin(40.0 * t)[:, None] * np.array([1.0, 0.5, 0.2])
    return SimpleNamespace(t_s=t, deviation_mm=wave, tau_Nm=10.0 * wave,
                           extra={f"tip_deflection{i}_m": 1e-4 * wave[:, 0] for i in (1, 2, 3)})


def image(name: str, alt: str) -> str:
    """The Markdown of a figure in the report's ``figures/`` directory.

    Parameters
    ----------
    name : str
        The PNG's file name.
    alt : str
        Alternative text.

    Examples
    --------
    >>> image("control_robustness.png", "robustness")
    '![robustness](figures/control_robustness.png)'
    """
    return f"![{alt}](figures/{name})"


def axis_figure(curves, title: str, path, t_max: float | None = None, ylim=None) -> None:
    """Per-axis platform error (mm) against time (s), paper style: one panel per axis X / Y / Z.

    Parameters
    ----------
    curves : list of (str, Results, str)
        Label, results and line style of each curve.
    title : str
        Title over the first panel.
    path : str or Path
        The PNG to write.
    t_max : float, optional
        Draw up to this time (s); default the whole run.
    ylim : list of (float, float), optional
        Limits (mm) of each panel.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "axes.png"
    >>> axis_figure([("made up", _example_results(), "-")], "error", path, ylim=[(-1, 1)] * 3)
    >>> path.is_file()
    True
    """
    fig, axes = subplots(3, 1, figsize=(7.5, 7), sharex=True)
    for label, res, style in curves:
        sel = slice(None) if t_max is None else res.t_s <= t_max
        for i in range(3):
            axes[i].plot(res.t_s[sel], res.deviation_mm[sel, i], style, lw=1.0, label=label)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"{AXES[i]} error (mm)")
        ax.grid(True, alpha=0.3)
        if ylim is not None:
            ax.set_ylim(*ylim[i])
    axes[0].legend(fontsize=8, loc="best")
    axes[0].set_title(title)
    axes[-1].set_xlabel("time t (s)")
    save_figure(fig, path)


def torque_figure(curves, title: str, path) -> None:
    """Drive torques (N m) against time (s), one panel per drive.

    Parameters
    ----------
    curves : list of (str, Results, str)
        Label, results and line style of each curve.
    title : str
        Title over the first panel.
    path : str or Path
        The PNG to write.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "torques.png"
    >>> torque_figure([("made up", _example_results(), "-")], "torques", path)
    >>> path.is_file()
    True
    """
    fig, axes = subplots(3, 1, figsize=(7.5, 6.5), sharex=True)
    for label, res, style in curves:
        for i in range(3):
            axes[i].plot(res.t_s, res.tau_Nm[:, i], style, lw=0.8, label=label)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f"τ{i + 1} (N·m)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title(title)
    axes[-1].set_xlabel("time t (s)")
    save_figure(fig, path)


def error_index_figure(curves, target: float, load: float, path) -> None:
    """Paper Fig. 10: the error index E (N^2 m^2, Eq. 24) of the offline training against the step.

    Parameters
    ----------
    curves : list of (int, array)
        Hidden units n and the error index per training step (mean of the drives).
    target : float
        The common target of the steps-to-target column (N^2 m^2).
    load : float
        Payload k of the recording (for the title).
    path : str or Path
        The PNG to write.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "fig10.png"
    >>> error_index_figure([(5, np.geomspace(10.0, 1.0, 20))], 2.0, 0, path)
    >>> path.is_file()
    True
    """
    fig, ax = subplots(figsize=(7, 4))
    for n, e in curves:
        ax.semilogy(np.arange(len(e)), e, label=f"n = {n}")
    ax.axhline(target, color="k", ls=":", lw=0.8, label="target")
    ax.set_xlabel("training step")
    ax.set_ylabel("error index E (N²·m²), mean of the drives")
    ax.set_title(f"Offline training, k = {load} (paper Fig. 10)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    save_figure(fig, path)


def convergence_figure(curves, path, t_max: float = 0.5) -> None:
    """Paper Figs. 11-13: the tracking error per axis (mm) over the first ``t_max`` seconds on several plants,
    and the largest driven-link tip elastic deflection (mm) of the flexible ones.

    Parameters
    ----------
    curves : list of (str, Results, str, bool)
        Label, results, line style, and whether the plant is flexible (its tip deflection drawn).
    path : str or Path
        The PNG to write.
    t_max : float
        Time drawn (s).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "fig11.png"
    >>> convergence_figure([("made up", _example_results(), "-", True)], path)
    >>> path.is_file()
    True
    """
    fig, axes = subplots(4, 1, figsize=(7.5, 9), sharex=True)
    for label, r, style, flexible in curves:
        sel = r.t_s <= t_max
        for i in range(3):
            axes[i].plot(r.t_s[sel], r.deviation_mm[sel, i], style, lw=1.0, label=label)
        tips = [r.extra[k] for k in ("tip_deflection1_m", "tip_deflection2_m", "tip_deflection3_m") if k in r.extra]
        if tips and flexible:
            axes[3].plot(r.t_s[sel], 1e3 * np.max(tips, axis=0)[sel], style, lw=1.0, label=label)
    for i in range(3):
        axes[i].set_ylabel(f"{AXES[i]} error (mm)")
        axes[i].grid(True, alpha=0.3)
    axes[3].set_ylabel("largest driven-link tip\nelastic deflection (mm)")
    axes[3].grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[0].set_title(f"Tracking error, ASMNN, k = 0, first {t_max:g} s, three plants (paper Figs. 11-13)")
    axes[-1].set_xlabel("time t (s)")
    save_figure(fig, path)


def deflection_figure(curves, path) -> None:
    """Paper Figs. 17-19: each driven link's tip elastic deflection (mm) and the platform error norm (mm, log)
    against time (s).

    Parameters
    ----------
    curves : list of (str, Results, str)
        Label, results (with ``extra["tip_deflection<i>_m"]``) and line style of each curve.
    path : str or Path
        The PNG to write.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "fig17.png"
    >>> deflection_figure([("made up", _example_results(), "-")], path)
    >>> path.is_file()
    True
    """
    fig, axes = subplots(4, 1, figsize=(7.5, 9), sharex=True)
    for label, r, style in curves:
        for i in range(3):
            axes[i].plot(r.t_s, 1e3 * r.extra[f"tip_deflection{i + 1}_m"], style, lw=0.9, label=label)
        axes[3].plot(r.t_s, np.linalg.norm(r.deviation_mm, axis=1), style, lw=0.9, label=label)
    for i in range(3):
        axes[i].set_ylabel(f"chain {i + 1} tip defl. (mm)")
        axes[i].grid(True, alpha=0.3)
    axes[3].set_ylabel("platform error norm (mm)")
    axes[3].set_yscale("log")
    axes[3].grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title("Driven-link tip elastic deflection, k = 0 (paper Figs. 17-19)")
    axes[-1].set_xlabel("time t (s)")
    save_figure(fig, path)


def feedforward_figure(t_s, rigid_Nm, flexible_Nm, path) -> None:
    """tau_0 of Eq. 12 from the rigid and from the flexible nominal model (N m) and their difference, against
    time (s).

    Parameters
    ----------
    t_s : array (K,)
        Time (s).
    rigid_Nm, flexible_Nm : array (K, 3)
        tau_0 of the two nominal models per drive (N m).
    path : str or Path
        The PNG to write.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "tau0.png"
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> feedforward_figure(t, np.ones((11, 3)), np.ones((11, 3)) * 1.01, path)
    >>> path.is_file()
    True
    """
    fig, axes = subplots(2, 1, figsize=(7.5, 6), sharex=True)
    for i in range(3):
        axes[0].plot(t_s, rigid_Nm[:, i], "--", lw=0.9, label=f"τ0,{i + 1} rigid")
        axes[0].plot(t_s, flexible_Nm[:, i], "-", lw=0.9, label=f"τ0,{i + 1} flexible")
        axes[1].plot(t_s, flexible_Nm[:, i] - rigid_Nm[:, i], lw=0.9, label=f"drive {i + 1}")
    axes[0].set_ylabel("τ0 (N·m)")
    axes[1].set_ylabel("flexible − rigid (N·m)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    axes[0].set_title("Feedforward τ0 (Eq. 12) on the paper circle: rigid and flexible nominal model")
    axes[1].set_xlabel("time t (s)")
    save_figure(fig, path)


def robustness_figure(curves, mass_errors, load: float, path) -> None:
    """The RMS error for t >= 1 s (norm of X, Y, Z, mm, log) against the nominal mass error (%).

    Parameters
    ----------
    curves : list of (str, str, list of float)
        Controller, marker/line style, and its RMS error (mm) at each mass error.
    mass_errors : sequence of float
        The nominal mass errors e (-).
    load : float
        Payload k (for the title).
    path : str or Path
        The PNG to write.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "robust.png"
    >>> robustness_figure([("ctc", "o-", [0.01, 0.02])], [0.0, 0.1], 0, path)
    >>> path.is_file()
    True
    """
    fig, ax = subplots(figsize=(7, 4))
    for name, style, values in curves:
        ax.semilogy([100 * e for e in mass_errors], values, style, label=name)
    ax.set_xlabel("nominal mass error e (%)")
    ax.set_ylabel("RMS error for t ≥ 1 s, norm of X, Y, Z (mm)")
    ax.set_title(f"Robustness to the nominal mass error, k = {load}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    save_figure(fig, path)


__all__ = ["axis_figure", "convergence_figure", "deflection_figure", "error_index_figure", "feedforward_figure",
           "image", "robustness_figure", "torque_figure"]
