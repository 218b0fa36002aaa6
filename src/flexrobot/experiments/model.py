"""Experiments of the dynamic model (paper Sections 3 and 5.1-5.2, Figs. 6-8): drive torques of the flexible
and the rigid model, the platform's elastic deviation under payload, the natural frequencies, and the
benchmarks of the geometric stiffening (axially loaded and rotating cantilever, spin-up beam, robot under
payload against Exudyn).

Each function writes its figures into ``out/figures`` and returns a Markdown section for the report.
"""

from __future__ import annotations

import time

import numpy as np

from ..config import default_config
from ..dynamics import PrescribedDriveRun, linearized_modes
from ..fem.modes import link_modes
from ..plots import save_figure, subplots
from ..trajectories import paper_circle, smooth_circle

VARIANTS = ("paper-robot", "table2-as-printed")
LOADS = (0, 3, 5)


def _fmt(x, digits=3):
    return f"{x:.{digits}f}"


def torques_experiment(out, t_end_s: float = 3.5, progress: bool = False) -> str:
    """Figs. 7-8: drive torques along the paper circle, flexible vs rigid model, for both variants.

    Parameters
    ----------
    out : Path
        Report directory; the figures go to ``out / "figures"``.
    t_end_s : float
        Duration of each run (s).
    progress : bool
        Accepted for the report's section interface; this section prints no progress.

    Returns
    -------
    str
        The Markdown section (a table of RMS torques, figures ``torques_<variant>.png``).

    Examples
    --------
    Each row is a prescribed-drive run (:class:`~flexrobot.dynamics.PrescribedDriveRun`); the cheap call the
    section is built from, rigid model, 10 ms, drive torques (N m) sampled per millisecond:

    >>> cfg = default_config("paper-robot").with_fem(elements=1)
    >>> PrescribedDriveRun(cfg, paper_circle(), 0.01, rigid=True).run().tau_Nm.shape
    (11, 3)
    """
    fig_dir = out / "figures"
    lines = ["## Drive torques along the paper's circle (Figs. 6-8)", "",
             f"Prescribed drives follow the rigid IK of the paper circle (Eq. 35), {t_end_s} s, no payload. "
             "The flexible model (4 beam elements per driven link, full FE, geometric stiffening on) plays the paper's ADAMS "
             "'simulation model', the rigid model its MATLAB 'numerical model'. The paper's circle starts with "
             "a velocity jump, so both start with an impulsive velocity (projected onto the constraints).", "",
             "| robot | model | RMS torque chain 1 / 2 / 3 (N·m) | min / max torque (N·m) | wall (s) |",
             "|---|---|---|---|---|"]
    after = []
    for variant in VARIANTS:
        cfg = default_config(variant)
        runs = {}
        for rigid in (False, True):
            t0 = time.perf_counter()
            runs[rigid] = PrescribedDriveRun(cfg, paper_circle(), t_end_s, rigid=rigid).run()
            res = runs[rigid]
            rms = np.sqrt(np.mean(res.tau_Nm**2, axis=0))
            lines.append(f"| {variant} | {'rigid' if rigid else 'flexible'} | "
                         + " / ".join(_fmt(x) for x in rms)
                         + f" | {res.tau_Nm.min():.2f} / {res.tau_Nm.max():.2f} | {time.perf_counter() - t0:.1f} |")
        fig, axes = subplots(3, 1, figsize=(7, 7), sharex=True)
        for i in range(3):
            axes[i].plot(runs[False].t_s, runs[False].tau_Nm[:, i], label="flexible model")
            axes[i].plot(runs[True].t_s, runs[True].tau_Nm[:, i], "--", label="rigid model")
            axes[i].set_ylabel(f"τ{i + 1} (N·m)")
            axes[i].grid(True, alpha=0.3)
        axes[0].legend()
        axes[0].set_title(f"Drive torques, paper circle ({variant})")
        axes[-1].set_xlabel("time t (s)")
        name = f"torques_{variant}.png"
        save_figure(fig, fig_dir / name)
        diff = runs[False].tau_Nm - runs[True].tau_Nm
        after += ["", f"![torques {variant}](figures/{name})", "",
                  f"{variant}: flexible minus rigid torque, max |Δτ| per chain = "
                  + ", ".join(f"{x:.3f}" for x in np.abs(diff).max(axis=0)) + " N·m (elastic coupling, "
                  "mostly the vibration excited by the start).", ""]
    lines += after
    lines.append("Paper: the two models show the same trend, the ADAMS model's torques somewhat larger. "
                 "Our robot is the SPEC's (the paper gives no geometry), so the values are not the paper's.")
    return "\n".join(lines) + "\n"


def deviation_experiment(out, t_end_s: float = 3.5) -> str:
    """The platform's elastic deviation per axis along the smooth-start circle for loads 0, 3, 5.

    Parameters
    ----------
    out : Path
        Report directory; the figures go to ``out / "figures"``.
    t_end_s : float
        Duration of each run (s).

    Returns
    -------
    str
        The Markdown section (static sag and peak deviation per load, figures ``deviation_<variant>.png``).

    Examples
    --------
    The cheap call a row is built from: 10 ms under a 5x payload, 1 element; the first sample is the static
    sag (mm), downwards:

    >>> cfg = default_config().with_load(5).with_fem(elements=1)
    >>> sag_mm = PrescribedDriveRun(cfg, smooth_circle(), 0.01).run().deviation_mm[0]
    >>> bool(sag_mm[2] < 0.0)
    True
    """
    fig_dir = out / "figures"
    lines = ["## Elastic deviation of the platform (prescribed drives)", "",
             f"Smooth-start circle, {t_end_s} s, drives on the rigid IK: every deviation of the platform centre "
             "from the desired point is elastic (static sag plus vibration). Payload k × 10.8 kg. Flexible model "
             "with geometric stiffening (the default).", "",
             "| robot | load k | static sag X / Y / Z (mm) | max abs deviation X / Y / Z (mm) |",
             "|---|---|---|---|"]
    after = []
    for variant in VARIANTS:
        fig, axes = subplots(3, 1, figsize=(7, 7), sharex=True)
        for k in LOADS:
            cfg = default_config(variant).with_load(k)
            res = PrescribedDriveRun(cfg, smooth_circle(), t_end_s).run()
            dev = res.deviation_mm
            lines.append(f"| {variant} | {k} | " + " / ".join(_fmt(x, 4) for x in dev[0]) + " | "
                         + " / ".join(_fmt(x, 4) for x in np.abs(dev).max(axis=0)) + " |")
            for i in range(3):
                axes[i].plot(res.t_s, dev[:, i], lw=1.0, label=f"k = {k}")
        for i, ax in enumerate(axes):
            ax.set_ylabel(f"{'XYZ'[i]} deviation (mm)")
            ax.grid(True, alpha=0.3)
        axes[0].legend()
        axes[0].set_title(f"Platform elastic deviation, smooth circle ({variant})")
        axes[-1].set_xlabel("time t (s)")
        name = f"deviation_{variant}.png"
        save_figure(fig, fig_dir / name)
        after += ["", f"![deviation {variant}](figures/{name})", ""]
    lines += after
    lines.append("SPEC check: with 70 GPa the sag under a 5× payload is a few tenths of a millimetre, about three "
                 "times smaller with the printed 2.07e11 Pa.")
    return "\n".join(lines) + "\n"


def modes_experiment(out) -> str:
    """Natural frequencies: one driven link clamped-free, and the whole robot linearised at the circle's start.

    Parameters
    ----------
    out : Path
        Report directory (this section writes no figure).

    Returns
    -------
    str
        The Markdown section (a table per variant).

    Examples
    --------
    The calls a row is built from (SPEC: link about 33 Hz, robot about 43 Hz unloaded):

    >>> round(link_modes(default_config(), 8)["bending_hz"][0], 1)
    32.6
    >>> run = PrescribedDriveRun(default_config().with_fem(elements=1), smooth_circle(), 0.01)
    >>> state = run.initial_state()
    >>> round(float(linearized_modes(run.system, state.q, state.lam)[0]))   # Hz
    43
    """
    lines = ["## Natural frequencies", "",
             "Driven link clamped at D and free at the tip (8 elements), and the whole robot with the drives "
             "locked, linearised about its static equilibrium at the circle's first point (4 elements).", "",
             "| robot | link bending (Hz) | link axial (Hz) | link torsion (Hz) | robot, k = 0 / 3 / 5 (Hz, first two) |",
             "|---|---|---|---|---|"]
    for variant in VARIANTS:
        cfg = default_config(variant)
        lm = link_modes(cfg, 8)
        robot = []
        for k in LOADS:
            run = PrescribedDriveRun(cfg.with_load(k), smooth_circle(), 0.01)
            s = run.initial_state()
            f = linearized_modes(run.system, s.q, s.lam)
            robot.append(f"{f[0]:.1f}, {f[1]:.1f}")
        lines.append(f"| {variant} | " + ", ".join(f"{x:.1f}" for x in lm["bending_hz"][:4:2]) + " | "
                     f"{lm['axial_hz'][0]:.0f} | {lm['torsion_hz'][0]:.0f} | " + " / ".join(robot) + " |")
    lines += ["", "SPEC check: aluminium link ≈ 33 Hz bending, 1.6 kHz axial, 1.0 kHz torsion; robot ≈ 43 Hz "
              "unloaded and ≈ 12 Hz at 5× payload (≈ 56 Hz, 2.7 kHz, 1.7 kHz and ≈ 20 Hz with 2.07e11 Pa)."]
    return "\n".join(lines) + "\n"


def _beam_column_first_hz(section, length_m, force_N):
    """First bending frequency (Hz) of the clamped-free Euler-Bernoulli beam-column under a dead axial tip
    force (tension positive), from its exact frequency equation (e.g. Bokaian, J. Sound Vib. 126(1), 1988)."""
    import scipy.optimize

    ei, m, L = section.elastic_modulus_Pa * section.second_moment_z_m4, section.mass_per_length_kg_m, length_m

    def det(omega):
        """The frequency determinant at omega (rad/s; an array: one determinant each)."""
        omega = np.asarray(omega, dtype=float)
        p, k4 = force_N / ei, m * omega**2 / ei
        root = np.sqrt(p * p + 4 * k4)
        a, b = np.sqrt((p + root) / 2), np.sqrt((-p + root) / 2)
        ch, sh, c, s = np.cosh(a * L), np.sinh(a * L), np.cos(b * L), np.sin(b * L)
        one, zero = np.ones_like(a), np.zeros_like(a)
        rows = [[one, zero, one, zero], [zero, a, zero, b],
                [a * a * ch, a * a * sh, -b * b * c, -b * b * s],
                [(a**3 - p * a) * sh, (a**3 - p * a) * ch, (b**3 + p * b) * s, -(b**3 + p * b) * c]]
        return np.linalg.det(np.moveaxis(np.array(rows), (0, 1), (-2, -1)))

    grid = 2 * np.pi * np.linspace(1e-3, 300.0, 6000)
    d = det(grid)
    k = int(np.flatnonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0])
    return scipy.optimize.brentq(det, grid[k], grid[k + 1]) / (2 * np.pi)


def stiffening_experiment(out, spinup_t_end_s: float = 20.0) -> str:
    """Geometric stiffening (docs/model.md section 3a) on the field's benchmarks, linear model beside it.

    Parameters
    ----------
    out : Path
        Report directory; the figures go to ``out / "figures"``.
    spinup_t_end_s : float
        Duration of the spin-up runs (s).

    Returns
    -------
    str
        The Markdown section (axially loaded and rotating cantilever, spin-up beam, robot sag vs Exudyn).

    Examples
    --------
    The first benchmark's cheap call: the driven link (2 elements here) under half its Euler load in
    tension, against the exact beam-column frequency equation:

    >>> from flexrobot.fem.modes import link_mesh, prestressed_modes
    >>> mesh = link_mesh(default_config(), 2)
    >>> sec = mesh.section
    >>> euler_N = np.pi**2 * sec.elastic_modulus_Pa * sec.second_moment_z_m4 / (4 * mesh.length_m**2)
    >>> f_hz = prestressed_modes(mesh, tip_axial_force_N=0.5 * euler_N)["bending_hz"][0]
    >>> bool(abs(f_hz / _beam_column_first_hz(sec, mesh.length_m, 0.5 * euler_N) - 1) < 1e-3)
    True
    """
    from ..engines.exudyn_engine import simulate_prescribed, spinup_exudyn
    from ..fem.modes import link_mesh, prestressed_modes
    from ..spinup import KRB_FINAL_RATE_RAD_S, KRB_RAMP_S, plot_spinup, simulate_spinup

    fig_dir = out / "figures"
    cfg = default_config()
    mesh = link_mesh(cfg, 8)
    sec, L = mesh.section, mesh.length_m
    euler = np.pi**2 * sec.elastic_modulus_Pa * sec.second_moment_z_m4 / (4 * L * L)
    lines = ["## Geometric stiffening (docs/model.md section 3a)", "",
             "The model's default has the axial-force stiffening of the driven links (`[fem] geometric_stiffening "
             "= true`); `false` is the paper's linear floating frame. Benchmarks, with the independent values "
             "beside ours:", ""]
    # axially loaded cantilever
    ratios = np.linspace(-0.98, 2.0, 26)
    f0 = prestressed_modes(mesh)["bending_hz"][0]
    fe = [prestressed_modes(mesh, tip_axial_force_N=r * euler)["bending_hz"][0] / f0 for r in ratios]
    exact = [_beam_column_first_hz(sec, L, r * euler) / f0 for r in ratios]
    fig, ax = subplots(figsize=(6.5, 4))
    ax.plot(ratios, exact, "k-", lw=2, label="exact beam-column equation")
    ax.plot(ratios, fe, "o", ms=4, label="flexrobot, stiffening on (8 el.)")
    ax.plot(ratios, np.ones_like(ratios), "--", label="linear floating frame")
    ax.set_xlabel("tip axial force P / P_Euler (tension > 0; P_Euler = π²EI/4L²)")
    ax.set_ylabel("first bending frequency f / f₀")
    ax.grid(True, alpha=0.3)
    ax.legend()
    save_figure(fig, fig_dir / "stiffening_axial_load.png")
    worst = max(abs(a / b - 1) for a, b in zip(fe, exact))
    lines += [f"**Axially loaded cantilever** (driven link, 8 elements, P_Euler = {euler:.0f} N): first bending "
              f"frequency against the exact beam-column frequency equation, largest difference {100 * worst:.4f} % "
              "from 0.98 P_Euler compression to 2 P_Euler tension; it vanishes at the Euler load. The linear model "
              "does not see the force.", "", "![axial load](figures/stiffening_axial_load.png)", ""]
    # rotating cantilever
    w0 = 2 * np.pi * f0
    spins = np.linspace(0.0, 2.0, 21)
    fig, ax = subplots(figsize=(6.5, 4))
    rows = ["| Ω / ω₀ | hub radius / L | out of plane ω²/ω₀²: ours / Southwell | in plane: ours / Southwell | "
            "in plane, linear model |", "|---|---|---|---|---|"]
    for hub, style in ((0.0, "-"), (0.5 * L, ":")):
        s_coef = 1.1933 + 1.5709 * hub / L  # Wright et al. 1982 (R = 0); hub term: Rayleigh integral of the mode
        res = [prestressed_modes(mesh, spin_rad_s=x * w0, hub_radius_m=hub) for x in spins]
        lin = [prestressed_modes(mesh, spin_rad_s=x * w0, hub_radius_m=hub, stiffening=False) for x in spins]
        out_p = np.array([(2 * np.pi * r["bending_out_of_plane_hz"][0] / w0) ** 2 for r in res])
        in_p = np.array([(2 * np.pi * r["bending_in_plane_hz"][0] / w0) ** 2 for r in res])
        in_lin = np.array([(2 * np.pi * r["bending_in_plane_hz"][0] / w0) ** 2 for r in lin])
        ax.plot(spins, out_p, "C0" + style, label=f"out of plane, R/L = {hub / L:g}")
        ax.plot(spins, in_p, "C1" + style, label=f"in plane, R/L = {hub / L:g}")
        ax.plot(spins, 1 + s_coef * spins**2, "k" + style, lw=0.8)
        ax.plot(spins, 1 + (s_coef - 1) * spins**2, "k" + style, lw=0.8)
        if hub == 0.0:
            ax.plot(spins, in_lin, "C3--", label="in plane, linear model")
        for k in (5, 10, 20):
            rows.append(f"| {spins[k]:.1f} | {hub / L:g} | {out_p[k]:.4f} / {1 + s_coef * spins[k] ** 2:.4f} | "
                        f"{in_p[k]:.4f} / {1 + (s_coef - 1) * spins[k] ** 2:.4f} | {in_lin[k]:.4f} |")
    ax.set_xlabel("hub spin Ω / ω₀")
    ax.set_ylabel("(first bending frequency / ω₀)²")
    ax.set_title("Rotating cantilever (black: Southwell ω² = ω₀² + S Ω²)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, fig_dir / "stiffening_rotating.png")
    lines += ["**Rotating cantilever** (clamped to a hub spinning about an axis perpendicular to the link): "
              "Southwell coefficients S = 1.1933 out of plane and S − 1 in the plane of rotation at zero hub "
              "radius (Wright, Smith, Thresher & Wang, J. Appl. Mech. 49, 1982), plus 1.5709 R/L for a hub "
              "radius R (Rayleigh integral of the analytic mode; exact as Ω → 0, which the tests check). The "
              "Southwell form is the small-spin limit: the difference grows slowly with Ω. The linear model "
              "softens in plane as ω₀² − Ω² and diverges at Ω = ω₀.", "", *rows, "",
              "![rotating](figures/stiffening_rotating.png)", ""]
    # spin-up beam
    stiff = simulate_spinup(t_end_s=spinup_t_end_s, n_elements=10, step_s=5e-3)
    linear = simulate_spinup(t_end_s=spinup_t_end_s, n_elements=10, step_s=5e-3, stiffening=False)
    t_e, _, tr_e = spinup_exudyn(KRB_FINAL_RATE_RAD_S, KRB_RAMP_S, spinup_t_end_s, n_elements=10, step_s=5e-3)
    plot_spinup([stiff, linear], fig_dir / "spinup.png")
    k, ke = int(np.argmin(stiff.tip_transverse_m)), int(np.argmin(tr_e))
    lines += ["**Spin-up beam** (Kane, Ryan & Banerjee, J. Guidance 10(2), 1987: 8 m, A = 7.2968e-5 m², "
              "I = 8.2189e-9 m⁴, E = 68.952 GPa, ρ = 2766.67 kg/m³, rate rising to 4 rad/s in 15 s, above the "
              "first bending frequency 2.9 rad/s; hub angle prescribed; 10 elements, 5 ms):", "",
              "| model | peak tip deflection (m, at s) | final (m, t = %g s) | status |" % spinup_t_end_s,
              "|---|---|---|---|",
              f"| flexrobot, stiffening | {stiff.tip_transverse_m[k]:.4f} at {stiff.t_s[k]:.2f} | "
              f"{stiff.tip_transverse_m[-1]:.4f} | {stiff.status} |",
              f"| Exudyn geometrically exact 2D beam | {tr_e[ke]:.4f} at {t_e[ke]:.2f} | {tr_e[-1]:.4f} | ok |",
              f"| flexrobot, linear | – | – | {linear.status} |", "",
              "The published curve's values could not be retrieved here; the cross-check is Exudyn's exact beam "
              "(an independent formulation).", "", "![spin-up](figures/spinup.png)", ""]
    # robot under payload: static sag against Exudyn's converged exact beams
    lines += ["**Robot under payload**: static platform sag at the circle's first point (mm, x / z); Exudyn's "
              "2-node beams with 16 elements (converged, docs/exudyn.md), ours with 4.", "",
              "| load k | Exudyn (16 el.) | stiffening on | linear | on vs Exudyn | linear vs Exudyn |",
              "|---|---|---|---|---|---|"]
    p0 = smooth_circle().position(0.0)
    for load in LOADS:
        c = cfg.with_load(load)
        exu = (np.asarray(simulate_prescribed(c, smooth_circle(), 0.002, elements=16).info["static_platform_m"]) - p0)
        ours = {}
        for gs in (True, False):
            run = PrescribedDriveRun(c.with_fem(geometric_stiffening=gs), smooth_circle(), 0.002)
            ours[gs] = run.initial_state().q[run.model.platform_slice] - p0
        lines.append(f"| {load} | {1e3 * exu[0]:.4f} / {1e3 * exu[2]:.4f} | {1e3 * ours[True][0]:.4f} / "
                     f"{1e3 * ours[True][2]:.4f} | {1e3 * ours[False][0]:.4f} / {1e3 * ours[False][2]:.4f} | "
                     + " / ".join(f"{100 * (ours[True][i] / exu[i] - 1):+.2f} %" for i in (0, 2)) + " | "
                     + " / ".join(f"{100 * (ours[False][i] / exu[i] - 1):+.2f} %" for i in (0, 2)) + " |")
    lines += ["", "The dynamic comparison (torques and deviation along the circle, linear and stiffened, with a mesh "
              "study on both sides) is in the Exudyn cross-check section."]
    return "\n".join(lines) + "\n"
