"""The vibration study (paper Figs. 17-19, beyond their norms): per-axis tip deflection, spectra, modes.

For the drives prescribed on the rigid inverse kinematics (no feedback), the paper's PID gains with tau_0,
the computed torque and the ASMNN, at k = 0, 3, 5 on the paper circle: each driven link's tip elastic
deflection along X / Y / Z (the global axes), the amplitude spectra of the tip deflections and of the
platform error with the robot's first natural frequencies marked (drives locked, linearised about the
static equilibrium at the circle's start, :func:`flexrobot.dynamics.linearized_modes`), the platform's small
rotations (its Cardan angles, Eq. 8's Delta P), and a drawing of the robot's geometry at the circle's start.

Every section is ``(out, runs) -> markdown`` like :mod:`flexrobot.experiments.control` and reads its cases
from the same :class:`~flexrobot.experiments.control_runs.ControlRuns`.
"""

from __future__ import annotations

import numpy as np

from ..dynamics import PrescribedDriveRun, linearized_modes
from ..metrics import TAIL_FROM_S, max_mm, vibration_per_axis_um
from ..plots import save_figure, subplots
from ..trajectories import paper_circle
from .control_runs import FAST, ControlRuns

#: The runs of the study: (label, registry name or "prescribed", line style).
RUNS = (("prescribed drives (no feedback)", "prescribed", "k:"), ("PID, paper gains + τ0", "pid-ff", "--"),
        ("CTC", "ctc", "-."), ("ASMNN", "asmnn", "-"))
#: Natural frequencies marked on the spectra.
N_MODES = 6
#: The spectra are taken over t >= SPECTRUM_FROM_S (after the start transient's first swing).
SPECTRUM_FROM_S = 0.2
AXES = "xyz"


def first_modes(config, load: float, n: int = N_MODES) -> np.ndarray:
    """The first ``n`` natural frequencies (Hz) of the robot with payload ``load``, drives locked, about the
    static equilibrium at the paper circle's first point (:func:`flexrobot.dynamics.linearized_modes`).

    Parameters
    ----------
    config : RobotConfig
        The robot.
    load : float
        Payload k (x the links' total mass).
    n : int
        How many frequencies.

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> f = first_modes(default_config().with_fem(elements=1), 0.0, 2)
    >>> len(f), bool(f[0] <= f[1])
    (2, True)
    """
    run = PrescribedDriveRun(config.with_load(load), paper_circle(), 0.01)
    state = run.initial_state(0.0)
    freq = linearized_modes(run.system, state.q, state.lam)
    return freq[freq > 0.5][:n]


def spectrum(t_s, y):
    """One-sided amplitude spectrum (units of y) of ``y`` over t >= SPECTRUM_FROM_S, mean removed, Hann window.

    Parameters
    ----------
    t_s : array (K,)
        Uniform sample times (s).
    y : array (K,)
        The signal.

    Returns
    -------
    (array, array)
        Frequencies (Hz) and amplitudes (units of y); a single zero bin if fewer than 16 samples remain.

    Examples
    --------
    >>> t = np.arange(0.0, 2.0, 1e-3)
    >>> f, a = spectrum(t, 3e-5 * np.sin(2 * np.pi * 40.0 * t))
    >>> round(float(f[np.argmax(a)])), round(float(a.max()) * 1e5, 1)
    (40, 3.0)
    """
    sel = t_s >= SPECTRUM_FROM_S
    y = np.asarray(y, dtype=float)[sel]
    if len(y) < 16:
        return np.array([0.0]), np.array([0.0])
    dt = float(np.median(np.diff(t_s)))
    w = np.hanning(len(y))
    amp = 2.0 * np.abs(np.fft.rfft((y - y.mean()) * w)) / w.sum()
    return np.fft.rfftfreq(len(y), dt), amp


def _tip(res, i, axis):
    key = f"tip_deflection{i + 1}_{axis}_m"
    return res.extra[key] if key in res.extra else None


def _peak(freq, amp, lo: float = 5.0):
    sel = freq >= lo
    if not np.any(sel):
        return float("nan"), float("nan")
    j = int(np.argmax(amp[sel]))
    return float(freq[sel][j]), float(amp[sel][j])


def vibration_section(out, runs: ControlRuns) -> str:
    """Per-axis tip deflection (Figs. 17-19 layout), spectra with the modes marked, the platform's
    rotations, for the runs of :data:`RUNS` at every load.

    Parameters
    ----------
    out : Path
        The report's directory; the figures go to ``out / "figures"``.
    runs : ControlRuns
        The report's closed-loop cases (computed on first use, as sweeps).

    Returns
    -------
    str
        The section's Markdown.

    Examples
    --------
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the runs it reads per load:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> [name for _, name, _ in RUNS]
    ['prescribed', 'pid-ff', 'ctc', 'asmnn']
    """
    fig_dir = out / "figures"
    lines = ["## Vibration study: tip deflection per axis, spectra, modes, platform rotation (Figs. 17-19)", "",
             "Each driven link's tip elastic deflection along the global X / Y / Z axes (the floating-frame "
             "displacement rotated by the link's frame), for the drives prescribed on the rigid IK (no feedback, an "
             "ideal servo), the paper's PID gains with τ0, CTC and the ASMNN, at k = 0, 3, 5 on the paper circle. "
             "Spectra: amplitude (Hann window) over t ≥ "
             f"{SPECTRUM_FROM_S:g} s of the tip deflections (summed over the chains) and of the platform error norm, "
             f"with the robot's first {N_MODES} natural frequencies marked (drives locked, linearised about the static "
             "equilibrium at the circle's start). Vibration per axis: RMS over the chains of the deflection minus its "
             f"0.1 s moving average (the part above ≈ 5 Hz), t ≥ {TAIL_FROM_S:g} s. Platform rotation: the largest "
             "|Cardan angle| of the platform (Eq. 8's ΔP rotations; the rigid IK has none). Spectrum peaks: the "
             "largest amplitude above 5 Hz.", ""]
    table = ["| k | run | vibration t ≥ 1 s X / Y / Z (µm) | largest tip deflection X / Y / Z (µm) | "
             "tip spectrum peak (Hz, µm) | platform error spectrum peak (Hz, mm) | max platform rotation (µrad) | "
             "max platform error X / Y / Z (mm) |", "|---|---|---|---|---|---|---|---|"]
    mode_lines, verdict = [], []
    for k in runs.settings.loads:
        modes = first_modes(runs.config, k)
        mode_lines.append(f"k = {k}: " + ", ".join(f"{f:.1f}" for f in modes) + " Hz")
        results = [(label, runs.run(name, k), style) for label, name, style in RUNS]
        fig, axes = subplots(3, 3, figsize=(11, 8), sharex=True)
        for label, r, style in results:
            for i in range(3):
                for j, axis in enumerate(AXES):
                    y = _tip(r, i, axis)
                    if y is not None:
                        axes[i, j].plot(r.t_s, 1e6 * y, style, lw=0.8, label=label)
        for i in range(3):
            for j, axis in enumerate(AXES):
                axes[i, j].set_ylabel(f"chain {i + 1} tip {axis.upper()} (µm)")
                axes[i, j].grid(True, alpha=0.3)
        for j in range(3):
            axes[-1, j].set_xlabel("time t (s)")
        axes[0, 0].legend(fontsize=6)
        fig.suptitle(f"Driven-link tip elastic deflection per axis, k = {k} (paper Figs. 17-19 layout)")
        save_figure(fig, fig_dir / f"vibration_tip_xyz_k{k}.png")
        fig, axes = subplots(2, 1, figsize=(8, 6.5), sharex=True)
        for label, r, style in results:
            total = None
            for i in range(3):
                for axis in AXES:
                    y = _tip(r, i, axis)
                    if y is not None:
                        f, a = spectrum(r.t_s, y)
                        total = a if total is None else total + a
            if total is not None:
                axes[0].semilogy(f, 1e6 * total + 1e-9, style, lw=0.8, label=label)
            f, a = spectrum(r.t_s, np.linalg.norm(r.deviation_mm, axis=1))
            axes[1].semilogy(f, a + 1e-12, style, lw=0.8, label=label)
        for ax in axes:
            for m in modes:
                ax.axvline(m, color="tab:red", lw=0.6, alpha=0.6)
            ax.set_xlim(0, 100)
            ax.grid(True, which="both", alpha=0.3)
        axes[0].set_ylabel("tip deflection amplitude (µm)")
        axes[1].set_ylabel("platform error amplitude (mm)")
        axes[1].set_xlabel("frequency (Hz); red lines: natural frequencies, drives locked")
        axes[0].legend(fontsize=7)
        axes[0].set_title(f"Spectra, k = {k}, t ≥ {SPECTRUM_FROM_S:g} s")
        save_figure(fig, fig_dir / f"vibration_spectra_k{k}.png")
        for label, r, _ in results:
            tips = [max(1e6 * np.max(np.abs(_tip(r, i, a))) for i in range(3)) if _tip(r, 0, a) is not None
                    else float("nan") for a in AXES]
            total = None
            for i in range(3):
                for axis in AXES:
                    y = _tip(r, i, axis)
                    if y is not None:
                        f, a = spectrum(r.t_s, y)
                        total = a if total is None else total + a
            tf, ta = _peak(f, total) if total is not None else (float("nan"), float("nan"))
            pf, pa = _peak(*spectrum(r.t_s, np.linalg.norm(r.deviation_mm, axis=1)))
            keys = [f"platform_alpha{j}_rad" for j in (1, 2, 3)]
            rot = (1e6 * max(float(np.max(np.abs(r.extra[key]))) for key in keys)) if all(
                key in r.extra for key in keys) else float("nan")
            vib = vibration_per_axis_um(r, t0_s=TAIL_FROM_S)
            verdict.append((k, label, float(np.linalg.norm(vib))))
            table.append(f"| {k} | {label} | {' / '.join(f'{v:.2f}' for v in vib)} | "
                         f"{' / '.join(f'{v:.1f}' for v in tips)} | {tf:.1f}, {1e6 * ta:.2f} | {pf:.1f}, {pa:.4f} | "
                         f"{rot:.1f} | {' / '.join(f'{v:.3f}' for v in max_mm(r))} |")
    lines += ["Natural frequencies (drives locked) at the circle's start: " + "; ".join(mode_lines) + ".", ""]
    lines += table
    for k in runs.settings.loads:
        lines += ["", f"![tip deflection per axis, k = {k}](figures/vibration_tip_xyz_k{k}.png)", "",
                  f"![spectra, k = {k}](figures/vibration_spectra_k{k}.png)"]
    lines += ["", "Vibration for t ≥ 1 s (norm of the X / Y / Z columns, µm), per load: "]
    for k in runs.settings.loads:
        row = {label: v for kk, label, v in verdict if kk == k}
        pres = row[RUNS[0][0]]
        quieter = [label for label, v in row.items() if label != RUNS[0][0] and v < pres]
        lines.append(f"- k = {k}: " + ", ".join(f"{label} {v:.2f}" for label, v in row.items()) + "; "
                     + (f"quieter than the prescribed drives: {', '.join(quieter)}." if quieter else
                        "every feedback loop rings more than the prescribed drives."))
    lines += ["", "The k = 0 comparison alone does not decide whether feedback adds or removes vibration: read "
              "every load.", ""]
    return "\n".join(lines) + "\n"


def geometry_section(out, runs: ControlRuns) -> str:
    """A drawing of the robot (base, chains, platform) at the paper circle's first point, in its static
    equilibrium.

    Parameters
    ----------
    out : Path
        The report's directory; the figures go to ``out / "figures"``.
    runs : ControlRuns
        The report's closed-loop cases (computed on first use, as sweeps).

    Returns
    -------
    str
        The section's Markdown.

    Examples
    --------
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the robot it draws:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> runs.config.name
    'paper-robot'
    """
    from ..animation import RobotDrawing, _figure
    from ..system import RobotModel

    run = PrescribedDriveRun(runs.config, paper_circle(), 0.01)
    q = run.initial_state(0.0).q
    model = RobotModel.from_config(runs.config)
    path = np.array([paper_circle().position(t) for t in np.linspace(0, 2 * np.pi / 2.0, 200)])
    fig, ax = _figure()
    RobotDrawing(ax, model, 1.0, desired_path=path).update(q, time_s=0.0)
    ax.set_title("The SPEC robot at the paper circle's start (static equilibrium, k = 0)")
    fig.savefig(out / "figures" / "robot_geometry.png", dpi=110)
    p0 = paper_circle().position(0.0)
    return "\n".join([
        "## The robot's geometry", "",
        "The robot that `shared/SPEC.md` fixes (the paper gives no geometry): the base triangle, the three chains "
        "(driving link, intermediate link, flexible driven link) and the platform through the links' tips, at the "
        f"first point of the paper circle P = ({p0[0]:.3f}, {p0[1]:.3f}, {p0[2]:.3f}) m in its static equilibrium "
        "(elastic deflection drawn to scale, i.e. invisible); dashed: the circle.", "",
        "![robot geometry](figures/robot_geometry.png)", ""]) + "\n"


#: (title, function(out, runs) -> markdown) of the vibration sections, in report order.
SECTIONS = [
    ("vibration: the robot's geometry", geometry_section),
    ("vibration: tip deflection per axis, spectra, modes, platform rotation", vibration_section),
]
