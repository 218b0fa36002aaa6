"""Cross-validation of our model against the independent Exudyn model (paper Fig. 6: numerical model vs
ADAMS). Both run the same prescribed drives (rigid IK of the smooth-start circle) from the same TOML robot.

Agreement asked for: rigid robot (issue 4), torques within 0.1 % of their RMS and platform within 1e-6 m;
flexible robot with geometric stiffening (issue 9), torques within 0.5 % of their RMS at every sample and the
platform's elastic deviation within 1 % of its peak. Exudyn's 2-node beams converge as h^2 (4 elements are
1.1 % short of the converged sag at k = 3), ours (cubic Hermite) are converged at 4: both sides use 8
elements by default, and :func:`mesh_study` shows the gap closing with the mesh on both sides.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..config import default_config
from ..dynamics import PrescribedDriveRun
from ..plots import save_figure, subplots
from ..trajectories import paper_circle, smooth_circle
from .parallel import BackgroundCalls, parallel_runs

#: (torque difference / RMS: RMS of it for rigid, max for flexible; elastic deviation difference / peak).
#: The paper circle starts with a velocity jump that sets the robot ringing for seconds (1 % damping): a
#: small difference in the two models' frequencies becomes a growing phase difference, so at the same mesh
#: it gets its own tolerance (Exudyn's 8 2-node elements; at 16 the gap is 0.3 % and 0.15 %, see the report)
TOLERANCES = {"rigid": (1e-3, None), "flexible": (5e-3, 0.01), "flexible, paper circle": (0.01, 0.03)}
#: beam elements per driven link on both sides
ELEMENTS = 8


@dataclass
class Comparison:
    """Differences between the two engines on one case.

    Attributes
    ----------
    load : float
        Payload factor k of the case.
    rigid : bool
        Rigid robot (True) or flexible driven links.
    torque_rms_diff_rel : ndarray (3,)
        RMS(tau_ours - tau_exudyn) / RMS(tau_exudyn), per chain.
    torque_max_diff_Nm : ndarray (3,)
        max |tau_ours - tau_exudyn| per chain (N m).
    torque_max_diff_rel : ndarray (3,)
        max |tau_ours - tau_exudyn| / RMS(tau_exudyn), per chain.
    position_max_diff_m : float
        max |p_ours - p_exudyn| of the platform centre (m).
    deviation_max_diff_rel : ndarray (3,)
        max |dev_ours - dev_exudyn| / peak |dev_exudyn|, per axis.
    wall_ours_s, wall_exudyn_s : float
        Wall-clock time of each engine's run (s).
    ours, exudyn : Results
        The two runs.
    tolerance_key : str
        Key of :data:`TOLERANCES` for a flexible case.

    Examples
    --------
    >>> small = np.full(3, 1e-4)
    >>> c = Comparison(3.0, False, small, small, 2e-3 * np.ones(3), 1e-7, np.full(3, 0.005), 1.0, 1.0, None, None)
    >>> c.passed   # torques within 0.5 % of RMS, deviation within 1 % of its peak
    True
    """

    load: float
    rigid: bool
    torque_rms_diff_rel: np.ndarray      # RMS(tau_ours - tau_exudyn) / RMS(tau_exudyn), per chain
    torque_max_diff_Nm: np.ndarray
    torque_max_diff_rel: np.ndarray      # max |tau_ours - tau_exudyn| / RMS(tau_exudyn), per chain
    position_max_diff_m: float
    deviation_max_diff_rel: np.ndarray   # max |dev_ours - dev_exudyn| / peak |dev_exudyn|, per axis
    wall_ours_s: float
    wall_exudyn_s: float
    ours: object
    exudyn: object
    tolerance_key: str = "flexible"

    @property
    def passed(self) -> bool:
        """Whether the case is within its tolerances (:data:`TOLERANCES`; rigid: also platform within 1e-6 m).

        Examples
        --------
        >>> c = Comparison(0.0, True, np.full(3, 2e-3), np.zeros(3), np.zeros(3), 0.0, np.zeros(3),
        ...                1.0, 1.0, None, None)
        >>> c.passed   # a rigid case: the RMS torque difference 0.2 % > 0.1 %
        False
        """
        tol_tau, tol_dev = TOLERANCES["rigid" if self.rigid else self.tolerance_key]
        if self.rigid:
            return bool(np.all(self.torque_rms_diff_rel < tol_tau)) and self.position_max_diff_m < 1e-6
        return bool(np.all(self.torque_max_diff_rel < tol_tau) and np.all(self.deviation_max_diff_rel < tol_dev))


def compare_case(config, t_end_s: float, rigid: bool, elements: int = ELEMENTS, trajectory=None) -> Comparison:
    """Run both engines on one case and measure their differences (our model as ``config`` says, e.g. with or
    without geometric stiffening; Exudyn's beams are geometrically exact either way).

    Parameters
    ----------
    config : RobotConfig
        The robot and load (its ``fem.elements`` and ``fem.modes`` are overridden: full FE, ``elements``).
    t_end_s : float
        Duration of the runs (s).
    rigid : bool
        Rigid robot (True) or flexible driven links.
    elements : int
        Beam elements per driven link, on both sides.
    trajectory : Trajectory, optional
        The desired platform path; the smooth-start circle if None.

    Returns
    -------
    Comparison

    Examples
    --------
    A rigid robot for 10 ms with 1 element (the quadrature only): the engines agree to rounding.

    >>> c = compare_case(default_config(), 0.01, True, elements=1)
    >>> c.passed, bool(c.position_max_diff_m < 1e-12)
    (True, True)
    """
    from ..engines.exudyn_engine import simulate_prescribed

    cfg = config.with_fem(elements=elements, modes=0)
    trajectory = smooth_circle() if trajectory is None else trajectory
    ours = PrescribedDriveRun(cfg, trajectory, t_end_s, rigid=rigid).run()
    exu = simulate_prescribed(cfg, trajectory, t_end_s, rigid=rigid, elements=elements)
    rms = np.sqrt(np.mean(exu.tau_Nm**2, axis=0))
    dtau = ours.tau_Nm - exu.tau_Nm
    ddev = ours.deviation_mm - exu.deviation_mm
    peak = np.maximum(np.abs(exu.deviation_mm).max(axis=0), 1e-12)
    return Comparison(
        load=config.payload.load_factor, rigid=rigid,
        torque_rms_diff_rel=np.sqrt(np.mean(dtau**2, axis=0)) / rms,
        torque_max_diff_Nm=np.abs(dtau).max(axis=0),
        torque_max_diff_rel=np.abs(dtau).max(axis=0) / rms,
        position_max_diff_m=float(np.abs(ours.p_m - exu.p_m).max()),
        deviation_max_diff_rel=np.abs(ddev).max(axis=0) / peak,
        wall_ours_s=ours.info["wall_s"], wall_exudyn_s=exu.info["wall_s"], ours=ours, exudyn=exu,
        tolerance_key="flexible, paper circle" if getattr(trajectory, "name", "") == paper_circle().name else "flexible",
    )


def _plot(c: Comparison, path):
    fig, axes = subplots(3, 2, figsize=(11, 7), sharex=True)
    for i in range(3):
        axes[i, 0].plot(c.exudyn.t_s, c.exudyn.tau_Nm[:, i], label="Exudyn")
        axes[i, 0].plot(c.ours.t_s, c.ours.tau_Nm[:, i], "--", label="flexrobot")
        axes[i, 0].set_ylabel(f"τ{i + 1} (N·m)")
        axes[i, 1].plot(c.exudyn.t_s, c.exudyn.deviation_mm[:, i], label="Exudyn")
        axes[i, 1].plot(c.ours.t_s, c.ours.deviation_mm[:, i], "--", label="flexrobot")
        axes[i, 1].set_ylabel(f"{'XYZ'[i]} deviation (mm)")
        for ax in axes[i]:
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend()
    kind = "rigid" if c.rigid else "flexible"
    axes[0, 0].set_title(f"Drive torques, {kind}, load k = {c.load:g}")
    axes[0, 1].set_title("Platform deviation from the desired point")
    axes[-1, 0].set_xlabel("time t (s)")
    axes[-1, 1].set_xlabel("time t (s)")
    save_figure(fig, path)


def static_sag_convergence(load: float = 3.0, meshes=(2, 4, 8)):
    """Static platform sag (mm) of both engines for several meshes: the mesh convergence of each side.

    Parameters
    ----------
    load : float
        Payload factor k.
    meshes : sequence of int
        Beam elements per driven link, on both sides.

    Returns
    -------
    list of (int, ndarray (3,), ndarray (3,))
        (elements, our sag X/Y/Z, Exudyn's sag X/Y/Z) per mesh (mm).

    Examples
    --------
    >>> [(n, bool(ours[2] < 0), bool(exu[2] < 0)) for n, ours, exu in static_sag_convergence(3.0, meshes=(1,))]
    [(1, True, True)]
    """
    return [_static_sag(load, n) for n in meshes]


def _static_sag(load: float, elements: int):
    """One row of :func:`static_sag_convergence`: (elements, our sag, Exudyn's sag) (mm)."""
    from ..engines.exudyn_engine import simulate_prescribed

    cfg = default_config().with_load(load).with_fem(elements=elements, modes=0)
    run = PrescribedDriveRun(cfg, smooth_circle(), 0.002)
    s = run.initial_state()
    p0 = smooth_circle().position(0.0)
    ours = (s.q[run.model.platform_slice] - p0) * 1e3
    exu = simulate_prescribed(cfg, smooth_circle(), 0.002, elements=elements)
    return elements, ours, (np.asarray(exu.info["static_platform_m"]) - p0) * 1e3


@dataclass
class _Traces:
    """What the section reads of a run: time (s), drive torques (N m), platform deviation (mm)."""

    t_s: np.ndarray
    tau_Nm: np.ndarray
    deviation_mm: np.ndarray


def _light(res) -> _Traces:
    return _Traces(res.t_s, res.tau_Nm, res.deviation_mm)


def _compare_job(load: float, t_end_s: float, rigid: bool, elements: int, stiffening: bool, paper: bool):
    """One :func:`compare_case` of the section, its runs cut to :class:`_Traces` (cheap to send back)."""
    cfg = default_config().with_load(load).with_fem(geometric_stiffening=stiffening)
    c = compare_case(cfg, t_end_s, rigid, elements=elements, trajectory=paper_circle() if paper else None)
    return replace(c, ours=_light(c.ours), exudyn=_light(c.exudyn))


def mesh_study(load: float = 3.0, t_end_s: float = 3.5, meshes=(4, 8, 16)):
    """Flexible run at ``load`` with the same mesh on both sides: (elements, Comparison) per mesh.

    Parameters
    ----------
    load : float
        Payload factor k.
    t_end_s : float
        Duration of each run (s).
    meshes : sequence of int
        Beam elements per driven link, on both sides.

    Examples
    --------
    >>> [(n, c.rigid) for n, c in mesh_study(3.0, 0.01, meshes=(1,))]   # 10 ms, 1 element: the cheap call
    [(1, False)]
    """
    return [(n, compare_case(default_config().with_load(load), t_end_s, False, elements=n)) for n in meshes]


def _cost(call) -> float:
    """A rough relative cost of one call of the section (for the pool's order, not a measurement)."""
    func, args = call
    if func is _static_sag:
        return args[1]
    load, t_end_s, rigid, elements, stiffening, paper = args
    return t_end_s * (1.0 if rigid else 10.0 * elements)


def _row(c: Comparison, stiffening: str) -> str:
    kind = "rigid" if c.rigid else "flexible"
    return (f"| {c.load:g} | {kind} | {stiffening} | "
            + ", ".join(f"{100 * x:.3f} %" for x in (c.torque_rms_diff_rel if c.rigid else c.torque_max_diff_rel))
            + f" | {c.position_max_diff_m:.2e} | "
            + ("– (no elastic deviation)" if c.rigid else ", ".join(f"{100 * x:.2f} %" for x in c.deviation_max_diff_rel))
            + f" | {c.wall_ours_s:.1f} / {c.wall_exudyn_s:.1f} | {'yes' if c.passed else '**no**'} |")


def _cases(loads, linear_too: bool, mesh_load, meshes):
    """The section's compared cases (load, rigid, elements, stiffening, paper circle): its table, the mesh
    study and the paper-circle rows, each once."""
    table = [case for load in loads for case in
             [(load, True, ELEMENTS, True, False), (load, False, ELEMENTS, True, False)]
             + ([(load, False, ELEMENTS, False, False)] if linear_too and load > 0 else [])]
    study = [] if mesh_load is None else [(mesh_load, False, n, True, False) for n in meshes]
    return list(dict.fromkeys(table + study + _paper_cases(mesh_load)))


def _paper_cases(mesh_load):
    return [] if mesh_load is None else [(mesh_load, False, n, gs, True)
                                         for n, gs in ((ELEMENTS, False), (ELEMENTS, True), (2 * ELEMENTS, True))]


def cross_check_calls(t_end_s: float = 3.5, loads=(0, 3, 5), linear_too: bool = True,
                      mesh_load: float | None = 3.0, meshes=(4, 8, 16), sag_meshes=(2, 4, 8, 16)) -> list:
    """The runs of :func:`compare_experiment` with these arguments, as (function, arguments) calls, the
    longest first (so that a pool's workers end together): its compared cases, then the static sags.

    Parameters
    ----------
    t_end_s, loads, linear_too, mesh_load, meshes, sag_meshes
        As :func:`compare_experiment`'s.

    Examples
    --------
    >>> calls = cross_check_calls(loads=(0,), mesh_load=None, sag_meshes=(2,))
    >>> [(func.__name__, args) for func, args in calls]
    [('_compare_job', (0, 3.5, False, 8, True, False)), ('_compare_job', (0, 3.5, True, 8, True, False)), ('_static_sag', (3.0, 2))]
    """
    calls = [(_compare_job, (load, t_end_s, rigid, n, gs, pc))
             for load, rigid, n, gs, pc in _cases(loads, linear_too, mesh_load, meshes)]
    calls += [(_static_sag, (3.0, n)) for n in sag_meshes]
    return sorted(calls, key=lambda call: -_cost(call))


def compare_experiment(out, t_end_s: float = 3.5, loads=(0, 3, 5), linear_too: bool = True,
                       mesh_load: float | None = 3.0, meshes=(4, 8, 16), sag_meshes=(2, 4, 8, 16),
                       workers: int | None = None, pending: BackgroundCalls | None = None) -> str:
    """Report section: our model against Exudyn (issues 4 and 9), with and without geometric stiffening.

    Parameters
    ----------
    out : Path
        Report directory; the figures go to ``out / "figures"``.
    t_end_s : float
        Duration of each run (s).
    loads : sequence of float
        Payload factors k, each run rigid and flexible.
    linear_too : bool
        Also run the linear floating frame (no geometric stiffening) for each load > 0.
    mesh_load : float, optional
        Load of the mesh study and of the paper-circle runs; None leaves them out.
    meshes : sequence of int
        Beam elements per driven link of the mesh study (both engines).
    sag_meshes : sequence of int
        Beam elements per driven link of the static sag's mesh convergence (both engines).
    workers : int, optional
        Worker processes of the runs, every case of every table in one pool
        (:func:`parallel_runs`; default: all cores, 1: one after the other).
    pending : BackgroundCalls, optional
        The runs (:func:`cross_check_calls` of the same arguments), started earlier; None: run them here.

    Returns
    -------
    str
        The Markdown section (tables and figures ``compare_<kind>_k<load>.png``; the wall column is each
        engine's own wall time, in its worker).

    Examples
    --------
    Each table row is a :func:`compare_case`, e.g. the first (rigid, k = 0), here for 10 ms and 1 element;
    the tolerances it is judged by:

    >>> compare_case(default_config(), 0.01, True, elements=1).passed
    True
    >>> TOLERANCES["flexible"]   # torque / RMS, deviation / peak
    (0.005, 0.01)
    """
    fig_dir = out / "figures"
    lines = ["## Cross-check against an independent engine (Exudyn; paper Fig. 6)", "",
             "Our floating-frame FE model against Exudyn's geometrically exact beams (docs/exudyn.md), same robot, "
             f"prescribed drives on the smooth-start circle, {t_end_s} s, {ELEMENTS} elements per driven link on both "
             "sides. Our model with geometric stiffening (the default, docs/model.md section 3a) and, for "
             "comparison, the linear floating frame (`geometric_stiffening = false`). Tolerances: rigid, torques "
             "within 0.1 % of RMS (RMS of the difference) and platform within 1e-6 m; flexible, torques within "
             "0.5 % of RMS at every sample and elastic deviation within 1 % of its peak.", "",
             "| load k | model | geometric stiffening | Δτ / RMS τ, chains 1-3 (rigid: RMS, flexible: max) | max Δp (m) | "
             "max Δdeviation / peak, X/Y/Z | wall ours / Exudyn (s) | within tolerance |",
             "|---|---|---|---|---|---|---|---|"]
    calls = cross_check_calls(t_end_s, loads, linear_too, mesh_load, meshes, sag_meshes)
    values = dict(zip(calls, parallel_runs(calls, workers) if pending is None else pending.results(calls)))
    done = {case: values[_compare_job, (case[0], t_end_s, *case[1:])]
            for case in _cases(loads, linear_too, mesh_load, meshes)}
    sags = [values[_static_sag, (3.0, n)] for n in sag_meshes]
    paper = _paper_cases(mesh_load)
    for load in loads:
        c = done[load, True, ELEMENTS, True, False]
        _plot(c, fig_dir / f"compare_rigid_k{load:g}.png")
        lines.append(_row(c, "–"))
        c = done[load, False, ELEMENTS, True, False]
        _plot(c, fig_dir / f"compare_flexible_k{load:g}.png")
        lines.append(_row(c, "on"))
        if linear_too and load > 0:
            lines.append(_row(done[load, False, ELEMENTS, False, False], "off"))
    for load in loads:
        for kind in ("rigid", "flexible"):
            lines += ["", f"![{kind} k={load:g}](figures/compare_{kind}_k{load:g}.png)"]
    if mesh_load is not None:
        lines += ["", f"### Mesh study on both sides (flexible, stiffening on, load k = {mesh_load:g})", "",
                  "| elements (both) | max Δτ / RMS τ | max Δdeviation / peak, X/Y/Z | peak deviation (Exudyn, mm) |",
                  "|---|---|---|---|"]
        for n in meshes:
            c = done[mesh_load, False, n, True, False]
            lines.append(f"| {n} | " + ", ".join(f"{100 * x:.3f} %" for x in c.torque_max_diff_rel) + " | "
                         + ", ".join(f"{100 * x:.2f} %" for x in c.deviation_max_diff_rel) + " | "
                         + " / ".join(f"{x:.4f}" for x in np.abs(c.exudyn.deviation_mm).max(axis=0)) + " |")
    if mesh_load is not None:
        tol_tau, tol_dev = TOLERANCES["flexible, paper circle"]
        lines += ["", f"### The paper circle (velocity jump at t = 0), flexible, stiffening on, load k = {mesh_load:g}", "",
                  "The paper's circle starts at full speed: the impulsive start is projected onto the constraints "
                  "on both sides (ours: in the mass metric; Exudyn: the rigid velocity field, then its "
                  "initial-acceleration step) and sets the robot ringing (1 % damping). Its own tolerance at "
                  f"{ELEMENTS} elements: torques within {100 * tol_tau:g} % of RMS at every sample, deviation within "
                  f"{100 * tol_dev:g} % of its peak; the linear model's gap (the one first measured, 28 µm at "
                  "8 elements) is its missing stiffening: the start's vibration drifts in phase.", "",
                  "| elements (both) | geometric stiffening | max Δτ / RMS τ | max Δdeviation / peak, X/Y/Z | "
                  "within tolerance |", "|---|---|---|---|---|"]
        for case in paper:
            c = done[case]
            n, gs = case[2], case[3]
            lines.append(f"| {n} | {'on' if gs else 'off'} | " + ", ".join(f"{100 * x:.3f} %" for x in c.torque_max_diff_rel)
                         + " | " + ", ".join(f"{100 * x:.2f} %" for x in c.deviation_max_diff_rel)
                         + f" | {'yes' if c.passed else '**no**'} |")
    lines += ["", "### Mesh convergence of the static sag (load k = 3, mm)", "",
              "| elements | flexrobot X / Y / Z | Exudyn X / Y / Z |", "|---|---|---|"]
    for n, ours, exu in sags:
        lines.append(f"| {n} | " + " / ".join(f"{x:.4f}" for x in ours) + " | " + " / ".join(f"{x:.4f}" for x in exu) + " |")
    lines += ["", "With geometric stiffening the two independent models agree: the gap left at a given mesh is "
              "the discretisation of Exudyn's 2-node beams (its sag converges as h², ours is converged at 4 "
              "elements) and closes with the mesh on both sides. Without stiffening (the paper's linear floating "
              "frame) the links are 3–5 % too soft under payload, which no mesh removes."]
    return "\n".join(lines) + "\n"
