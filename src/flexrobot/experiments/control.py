"""Control experiments (paper Section 5.3: Tables 3-5, Figs. 10-24) and the comparison beyond the paper.

Every section is a function ``(out, runs) -> markdown`` that writes its figures into ``out/"figures"`` and
reads its closed-loop cases from ``runs`` (a :class:`~flexrobot.experiments.control_runs.ControlRuns`, which
computes them as sweeps); :data:`SECTIONS` lists them for the report (``flexrobot paper --only control``).
"""

from __future__ import annotations

import numpy as np

from ..control.pid import candidate_label, default_pid_candidates
from ..metrics import TAIL_FROM_S, max_mm, tail_rms_mm, vibration_per_axis_um, vibration_um
from ..runs import TRAINING, Scenario, fit_recording, network, training_split
from ..control.excitation import validation_trajectory
from .figures import (
    axis_figure,
    convergence_figure,
    deflection_figure,
    error_index_figure,
    feedforward_figure,
    image,
    robustness_figure,
    torque_figure,
)
from .control_runs import (
    FAST,
    FULL,
    TABLE5_CONTROLLERS,
    DISTURBANCE_CONTROLLERS,
    DISTURBANCE_HZ,
    DISTURBANCE_NM,
    FEEDFORWARD_CONTROLLERS,
    HIDDEN_LOAD,
    TASK_PID,
    MASS_ERROR,
    ROBUST_CONTROLLERS,
    ROBUST_LOAD,
    ControlRuns,
)

#: The paper's values (Section 5.3).
PAPER_TABLE3 = {3: (4376, 5.215), 5: (2947, 2.016), 7: (3542, 3.962), 9: (4608, 4.372)}
PAPER_TABLE5 = {"asmnn": (2.936, 1.268, 2.96), "pid": (3.372, 2.072, 5.961), "reduction": (12.1, 38.8, 50.34)}
PAPER_FIG11_13 = {"X": (5.2, 0.07, 0.11), "Y": (0.8, 0.03, 0.12), "Z": (2.3, 0.04, 0.09)}

AXES = ("X", "Y", "Z")


# --------------------------------------------------------------------------------------------------------
# Measures

def _f(x, d=3):
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "—"
    return f"{x:.{d}f}"


def _settling(res) -> str:
    """Settling time (s) into the SETTLING_BAND_MM band, or a dash if the run ends outside it."""
    t = res.info.get("settling_time_s")
    return "—" if t is None else f"{t:.3f}"


def _peak_abs(a):
    """Largest |a| per column (NaN for no rows: a run shorter than the tail)."""
    return np.abs(a).max(axis=0) if len(a) else np.full(a.shape[1:], np.nan)


def _axes3(v, d=3):
    return " / ".join(_f(float(x), d) for x in v)


def _status(res):
    st = str(res.info.get("status", "ok"))
    return "" if st == "ok" else " (diverged)"


def _describe(runs, load="k"):
    cfg = runs.config
    text = Scenario(mass_error=MASS_ERROR).describe(cfg)
    return text.replace(f"payload 0 x {cfg.total_link_mass_kg:g} kg", f"payload {load} x {cfg.total_link_mass_kg:g} kg")


def _measurement_note():
    return ("Measurements: `pid` and `pid-ff` (the paper's gains) read the drive encoders only; `pid-tuned`, `ctc`, "
            "`smc`, `smc-bl` and every ASMNN read the encoders and the platform position (laser tracker, "
            "`measurement=\"fused\"`: encoder error above 1 Hz, platform error below, docs/control.md). "
            "The errors reported are those of the platform centre (the paper's).")


# --------------------------------------------------------------------------------------------------------
# Sections

def training_section(out, runs: ControlRuns) -> str:
    """Table 3 (hidden units), Fig. 10 (error index), Table 4 (test samples): the offline training on the
    unloaded robot's recording, the networks of n hidden units in closed loop on the validation trajectory and on
    the test circle, and Table 4 on a separate validation recording.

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the closed-loop networks it reads:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> [n for n, _ in runs.hidden_units("paper-circle")]
    [3, 5]
    """
    fig_dir = out / "figures"
    units = runs.settings.hidden_units
    load = 0
    rec = runs.recording(load)
    n_all = len(rec["targets"])
    train_idx, held_idx = training_split(n_all)
    y = rec["targets"][train_idx]
    lines = ["## Offline training of the RBF network (Table 3, Fig. 10, Table 4)", "",
             f"Samples: the torque that the nominal model misses, d = τ − τ_nominal(θ, θ̇, θ̈) per drive (N·m), from a "
             f"{runs.settings.t_record_s:g} s recorded run of the untrained ASMNN along the training trajectory (a Lissajous "
             "figure over the working region, ±0.11 m in X and Y, ±0.03 m in Z about (0, 0, −0.7) m, "
             f"`control.excitation.training_trajectory`; not the test circle) on the unloaded robot (k = {load}): "
             "the network is trained once, without knowledge of the test load, and used under every load "
             "(the paper's experiment; `RunSpec.pretraining_load` = 0); "
             f"NS = {len(train_idx)} samples drawn with seed 0, {len(held_idx)} held out. Network 5-n-1 per drive, "
             "base width b = 2 on normalised inputs x_i = [e_i, ė_i, P_d,x, P_d,y, P_d,z] (docs/control.md), "
             "trained from zero weights by gradient descent with momentum "
             f"(Eq. 25, η = {TRAINING['eta']}, α = {TRAINING['alpha']}, {TRAINING['max_steps']} steps).",
             "", _describe(runs, load), ""]
    # reference: the least-squares optimum of each network
    fits, ls_err = {}, {}
    for n in units:
        net = network(n)
        errs = []
        for i in range(3):
            h = net.hidden(rec["x"][train_idx, i, :])
            w, *_ = np.linalg.lstsq(h, y[:, i], rcond=None)
            errs.append(0.5 * float(np.mean((h @ w - y[:, i]) ** 2)))
        ls_err[n] = np.array(errs)
    target = 1.05 * ls_err[units[0]]  # reachable by every (nested) network
    for n in units:
        fits[n] = fit_recording(rec, n, target_error=None)
        # steps to the common target, per drive
    closed = {}
    for traj_name, trajectory in (("paper-circle", "paper-circle"), ("validation", validation_trajectory())):
        for n, spec in runs.hidden_units(trajectory):
            r = runs.results(spec)
            norm = np.linalg.norm(r.deviation_mm, axis=1)
            closed[(traj_name, n)] = (float(norm.max()), float(np.sqrt(np.mean(norm**2))), _status(r))
    lines += ["Steps to target: the first step at which the error index E (Eq. 24) of every drive is within 5 % of "
              f"the least-squares optimum of the n = {units[0]} network (the centres are nested, so every "
              "larger network can reach it). Error: RMS of the fit, √(2E), over the three drives, in N·m — ours are "
              "torques, the paper's are in mm (it does not say of what).", "",
              "Closed loop (what the paper's mm suggest): the ASMNN with the n-unit network, trained once "
              f"(k = {HIDDEN_LOAD:g} recording), at k = {HIDDEN_LOAD:g}, on the validation trajectory (another "
              "Lissajous figure, `control.excitation.validation_trajectory`: neither training nor test; it chooses n) "
              "and on the test circle: max and RMS of the platform error norm |p − p_d| (mm).", "",
              "| hidden units n | steps to target (paper) | ours | RMS error after training (paper, mm) | ours (N·m) | "
              "least-squares optimum (N·m) | closed loop, validation: max / RMS (mm) | closed loop, paper circle: "
              "max / RMS (mm) |", "|---|---|---|---|---|---|---|---|"]
    table = {}
    for n in units:
        res = fits[n]
        steps = []
        for i, tr in enumerate(res.training):
            hit = np.nonzero(tr.error_index <= target[i])[0]
            steps.append(int(hit[0]) if len(hit) else None)
        reached = None if any(s is None for s in steps) else max(steps)
        rms = float(np.sqrt(np.mean([2 * tr.final_error for tr in res.training])))
        opt = float(np.sqrt(np.mean(2 * ls_err[n])))
        table[n] = (reached, rms)
        ps, pe = PAPER_TABLE3[n]
        cv, ct = closed[("validation", n)], closed[("paper-circle", n)]
        lines.append(f"| {n} | {ps} | {reached if reached is not None else 'not reached'} | {pe} | {rms:.3f} | {opt:.3f} "
                     f"| {cv[0]:.3f} / {cv[1]:.4f}{cv[2]} | {ct[0]:.3f} / {ct[1]:.4f}{ct[2]} |")
    best_val = min(units, key=lambda n: closed[("validation", n)][1])
    best_test = min(units, key=lambda n: closed[("paper-circle", n)][1])
    best_fit = min(units, key=lambda n: table[n][1])
    spread_val = (max(closed[("validation", n)][1] for n in units)
                  / min(closed[("validation", n)][1] for n in units))
    lines += ["", f"Is n = 5 best here? Training residual: n = {best_fit} is lowest (it falls with n, as a nested "
              f"least-squares fit must). Closed loop, validation trajectory: n = {best_val} has the lowest RMS error "
              f"(the RMS errors of the four networks are within a factor {spread_val:.2f} of each other); on the test "
              f"circle: n = {best_test}. "
              + ("So n = 5 is best on the validation trajectory, as in the paper." if best_val == 5 else
                 "So the paper's n = 5 optimum is **not reproduced** on the validation trajectory."), "",
              f"Spread of the targets: RMS {float(np.sqrt(np.mean((y - y.mean(0)) ** 2))):.2f} N·m about their "
              f"means {_axes3(y.mean(0), 1)} N·m (drives 1 / 2 / 3): at k = {load} the network learns what the "
              "nominal model's mass error and the friction leave; much of the rest is vibration and sensor noise "
              "(θ̈ from differenced encoder rates), which no function of x can predict.", ""]
    # Fig. 10
    error_index_figure([(n, np.mean([tr.error_index for tr in fits[n].training], axis=0))
                        for n in units], float(np.mean(target)), load,
                       fig_dir / "control_fig10_error_index.png")
    lines += [image("control_fig10_error_index.png", "Fig. 10 error index"), ""]
    # Table 4: samples of a separate validation run (not interleaved with the training samples)
    net = network(5)
    w5 = fits[5].weights
    val = runs.recording(load, trajectory=validation_trajectory())
    n_val = len(val["targets"])
    pick = np.linspace(n_val // 6, n_val - 1, 3).astype(int)
    lines += ["Table 4: the trained n = 5 network on three samples of a separate recorded run along the validation "
              f"trajectory ({runs.settings.t_record_s:g} s, same robot and recorder; none of its samples is a training sample; "
              "normalised input x_i of drive i; target and output in N·m). Paper: outputs close to the targets.", "",
              "| sample (t, s) | drive | input x_i (e, ė, P_d,x, P_d,y, P_d,z) | target (N·m) | output (N·m) |",
              "|---|---|---|---|---|"]
    worst = (0.0, None)
    for j in pick:
        for i in range(3):
            xi = val["x"][j, i, :]
            outv = float(net.hidden(xi) @ w5[:, i])
            if abs(outv - val["targets"][j, i]) > worst[0]:
                worst = (abs(outv - val["targets"][j, i]), (val["t_s"][j], i + 1))
            lines.append(f"| {val['t_s'][j]:.3f} | {i + 1} | " + ", ".join(f"{v:.2f}" for v in xi)
                         + f" | {val['targets'][j, i]:.2f} | {outv:.2f} |")
    val_err, held_err, spread = [], [], []
    for i in range(3):
        h = net.hidden(val["x"][:, i, :])
        val_err.append(float(np.sqrt(np.mean((h @ w5[:, i] - val["targets"][:, i]) ** 2))))
        spread.append(float(np.std(val["targets"][:, i])))
        h = net.hidden(rec["x"][held_idx, i, :])
        held_err.append(float(np.sqrt(np.mean((h @ w5[:, i] - rec["targets"][held_idx, i]) ** 2)))
                        if len(held_idx) else float("nan"))  # none left out: a fast report's short recording
    lines += ["", f"RMS error on all {n_val} samples of the validation run: {_axes3(val_err, 2)} N·m (drives 1 / 2 / 3), "
              f"against a spread (standard deviation) of its targets of {_axes3(spread, 2)} N·m; on the "
              f"{len(held_idx)} samples of the training run left out of the NS (interleaved 1 ms apart with the "
              f"training samples, so not independent): {_axes3(held_err, 2)} N·m. The largest miss in the table is "
              f"{worst[0]:.1f} N·m (t = {worst[1][0]:.3f} s, drive {worst[1][1]}): single samples carry the "
              "vibration and the noise of θ̈ that no function of x predicts, so only the RMS over many samples "
              "says how well the network generalises. The pretrained weights of every test run (loads "
              f"{', '.join(map(str, runs.settings.loads))}) are these, from the unloaded robot's recording.", ""]
    return "\n".join(lines) + "\n"


PLANT_LABELS = {"flexrobot-rigid": "rigid model (the paper's numerical model)",
                "flexrobot": "flexible plant, ours (simulation model)",
                "exudyn": "flexible plant, Exudyn (simulation model)"}


def _convergence(res, i):
    """Peak |error| (mm) of axis i, its time, and the time after which |error| stays below 10 % of the peak."""
    a = np.abs(res.deviation_mm[:, i])
    j = int(np.argmax(a))
    band = max(0.1 * a[j], 0.05) if a[j] > 0.05 else 0.05
    above = np.nonzero(a > band)[0]
    return a[j], float(res.t_s[j]), float(res.t_s[above[-1]]) if len(above) else 0.0


def convergence_section(out, runs: ControlRuns) -> str:
    """Figs. 11-13 on three plants: convergence of the tracking error per axis (paper circle, velocity jump):
    the rigid model (the paper's numerical model), our flexible plant and Exudyn's (its simulation model).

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the plants it reads:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> [c["engine"] for c, _ in runs.groups()["plants"]]
    ['flexrobot-rigid', 'flexrobot', 'exudyn']
    """
    fig_dir = out / "figures"
    plants = [(e, runs.results(spec)) for (c, spec) in runs.groups()["plants"] for e in [c["engine"]]]
    styles = {"flexrobot-rigid": "k:", "flexrobot": "-", "exudyn": "--"}
    convergence_figure([(PLANT_LABELS[e], r, styles[e], e != "flexrobot-rigid") for e, r in plants],
                       fig_dir / "control_fig11_13_convergence.png")
    lines = ["## Convergence of the tracking error on three plants (Figs. 11-13)", "",
             "Paper circle (Eq. 35) from rest: the desired velocity jumps to 0.2 m/s along Y at t = 0. ASMNN, k = 0, "
             "each plant with its own pretraining recording. The paper compares its numerical model with its "
             "simulation model; here the numerical model is the rigid-link model (`engine=\"flexrobot-rigid\"`) and "
             "the simulation models are our flexible plant and the independent Exudyn plant. Peak: the largest "
             "|error| per axis; converged: the time after which |error| stays below 10 % of the peak (and below "
             "0.05 mm for the axes whose peak is smaller). The bottom panel is the links' elastic deflection the "
             "paper shows beside the error.", "", _describe(runs, 0), "",
             "| plant | axis | paper: peak (mm) at t (s) → 0 by t (s) | ours: peak (mm) at t (s) | ours: converged by t (s) |",
             "|---|---|---|---|---|"]
    for e, r in plants:
        for i, ax in enumerate(AXES):
            peak, tp, conv = _convergence(r, i)
            pp, pt0, pt1 = PAPER_FIG11_13[ax]
            lines.append(f"| {e}{_status(r)} | {ax} | {pp} at {pt0} → 0 by {pt1} | {peak:.3f} at {tp:.3f} | {conv:.3f} |")
    ours = dict(plants)
    diff = np.abs(ours["flexrobot"].deviation_mm - ours["exudyn"].deviation_mm).max() if (
        len(ours["flexrobot"].t_s) == len(ours["exudyn"].t_s)) else float("nan")
    rig = np.abs(ours["flexrobot"].deviation_mm - ours["flexrobot-rigid"].deviation_mm).max() if (
        len(ours["flexrobot"].t_s) == len(ours["flexrobot-rigid"].t_s)) else float("nan")
    lines += ["", image("control_fig11_13_convergence.png", "Figs. 11-13"), "",
              f"Largest difference of the platform error between our flexible plant and Exudyn's: {diff:.3f} mm; "
              f"between our flexible and rigid plants: {rig:.3f} mm. The jump is along Y, so Y carries the initial "
              "error; its size is set by the collocated damping (≈ 130 N·m·s/rad, limited by the 1 kHz loop and the "
              "rate filter, docs/control.md), not by the network. The paper's models show their largest initial "
              "error in X (5.2 mm); their geometry is unknown.", ""]
    return "\n".join(lines) + "\n"


def payload_section(out, runs: ControlRuns) -> str:
    """Figs. 14-16: the ASMNN's tracking under the payloads of ``runs.settings.loads``, trained once on
    the unloaded robot, and the variant pretrained per load.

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the loads it reads:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> runs.settings.loads, FULL.loads
    ((0,), (0, 3, 5))
    """
    fig_dir = out / "figures"
    styles = {0: "-", 3: "--", 5: ":"}
    curves = [(f"k = {k}", runs.run("asmnn", k), styles[k]) for k in runs.settings.loads]
    axis_figure(curves, "Tracking error under payload, ASMNN (paper Figs. 14-16)", fig_dir / "control_fig14_16_payload.png")
    axis_figure(curves, "Tracking error under payload, ASMNN, zoom", fig_dir / "control_fig14_16_payload_zoom.png",
                 ylim=[(-0.5, 0.5)] * 3)
    lines = ["## Tracking under payload (Figs. 14-16)", "",
             "ASMNN on the paper circle with the payload k × 10.8 kg on the plant, unknown to the nominal model "
             "and to the network: it is trained once, on the unloaded robot's recording (the paper's experiment); "
             "the variant pretrained on each load's own recording (it knows the load) is the second table.", "",
             _describe(runs), "",
             "| k | max error X / Y / Z (mm) | RMS error X / Y / Z (mm) | RMS for t ≥ 1 s (mm) | settling time (s) |",
             "|---|---|---|---|---|"]
    for k in runs.settings.loads:
        r = runs.run("asmnn", k)
        s = r.summary()
        lines.append(f"| {k} | {_axes3(max_mm(r))} | {_axes3(s['rms_dev_mm'].values())} | {_axes3(tail_rms_mm(r), 4)} "
                     f"| {_settling(r)} |")
    lines += ["", "Variant: the network pretrained on each load's own recording (`pretraining_load=None`; it knows the "
              "load through its training samples):", "",
              "| k | max error X / Y / Z (mm) | RMS for t ≥ 1 s (mm) | trained once (unloaded): max X / Y / Z (mm) |",
              "|---|---|---|---|"]
    for k in runs.settings.loads:
        v, r = runs.run("asmnn", k, pretraining_load=None), runs.run("asmnn", k)
        lines.append(f"| {k} | {_axes3(max_mm(v))}{_status(v)} | {_axes3(tail_rms_mm(v), 4)} | {_axes3(max_mm(r))} |")
    lines += ["", image("control_fig14_16_payload.png", "Figs. 14-16"), "",
              image("control_fig14_16_payload_zoom.png", "Figs. 14-16 zoom"), "",
              "Paper: the vibration grows with the load, is suppressed and settles. Ours: the same trend; the heavier "
              "the payload, the larger the initial error from the velocity jump (the true inertia is up to 12× the "
              "nominal one) and the slower the decay of the payload's oscillation on the servo stiffness.", ""]
    return "\n".join(lines) + "\n"


def deflection_section(out, runs: ControlRuns) -> str:
    """Figs. 17-19: tip elastic deflection of the driven links with and without feedback control (the
    paper's PID, the ASMNN, the drives prescribed on the rigid IK, and tau_0 alone), k = 0.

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the open-loop case it reads besides the controllers:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> [c["controller"] for c, _ in runs.groups()["feedforward"]]
    ['feedforward']
    """
    fig_dir = out / "figures"
    curves = [("PID, paper gains", runs.run("pid", 0), "--"), ("ASMNN", runs.run("asmnn", 0), "-"),
              ("no feedback: drives prescribed on the rigid IK", runs.run("prescribed", 0), "k:")]
    deflection_figure(curves, fig_dir / "control_fig17_19_deflection.png")
    lines = ["## Elastic deflection of the driven links with and without feedback (Figs. 17-19)", "",
             "Tip deflection of each driven link in its floating frame (norm, mm), k = 0, paper circle. 'No feedback': "
             "the drives are prescribed on the rigid inverse kinematics (the joint motion of an ideal, infinitely "
             "stiff servo; the model section's run), i.e. nothing acts on the elastic deviation. The feedforward τ0 "
             "alone (Eq. 12, open loop) is in the table too: with the model's 10 % mass error and the friction it does "
             "not follow the circle at all.", "", _describe(runs, 0), "",
             "| run | max tip deflection chain 1 / 2 / 3 (mm) | vibration (µm, > ≈5 Hz) | vibration for t ≥ 1 s (µm) | "
             "max strain energy (J) | max platform error X / Y / Z (mm) |", "|---|---|---|---|---|---|"]
    for label, r, _ in curves + [("feedforward τ0 only (open loop)", runs.run("feedforward", 0), "")]:
        tips = [1e3 * np.abs(r.extra[f"tip_deflection{i + 1}_m"]).max() for i in range(3)]
        se = r.extra.get("strain_energy_J")
        lines.append(f"| {label}{_status(r)} | {_axes3(tips)} | {vibration_um(r):.2f} | "
                     f"{vibration_um(r, t0_s=TAIL_FROM_S):.2f} | {'—' if se is None else f'{se.max():.4f}'} | "
                     f"{_axes3(max_mm(r), 2)} |")
    lines += ["", image("control_fig17_19_deflection.png", "Figs. 17-19"), "",
              "Vibration: RMS over the chains of the tip deflection minus its 0.1 s moving average. Paper: the "
              "vibration is smaller with the controller. Ours, honestly: against the ideal prescribed motion, "
              "feedback adds vibration — the stiff loop turns the velocity jump and the sensor noise (encoders "
              "5 µrad, rates through the 200 Hz filter) into torque that excites the links (tens of µm; every tuned "
              "controller does the same, see the next tables); the paper's soft PID excites less and tracks tens of "
              "mm worse. The bottom panel is the platform's total error: for the ASMNN it is its tracking error, far "
              "above the prescribed drives' purely elastic deviation (the sag, ≤ 0.02 mm at k = 0); feedback on the "
              "drives cannot reduce that elastic part, and nothing here shows the ASMNN suppressing it. Per axis, "
              "with spectra and at k = 3, 5: the vibration section.", ""]
    return "\n".join(lines) + "\n"


def table5_section(out, runs: ControlRuns) -> str:
    """Figs. 22-24 and Table 5: the paper's PID against the ASMNN, per load, and the fair Table 5 (the
    ASMNN against ``pid-ff``, ``pid-tuned``, ``ctc``; on the paper robot also the task-space reading of the
    paper's gains).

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the controllers it reads:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> TABLE5_CONTROLLERS
    ('pid', 'pid-ff', 'pid-tuned', 'ctc', 'asmnn')
    """
    fig_dir = out / "figures"
    suffix = "" if runs.variant == "paper-robot" else f"_{runs.variant}"
    robot = "" if not suffix else f", robot `{runs.variant}`"
    lines = [f"## PID with the paper's gains against the ASMNN (Figs. 22-24, Table 5{robot})", "",
             "PID: the paper's K_P = diag(100, 150, 100), K_I = diag(0.2, 0.1, 0.1), K_D = diag(50, 50, 48), read as "
             "drive-space gains in N·m/rad, N·m/(rad·s), N·m·s/rad on the encoders, without feedforward (Fig. 20). "
             "Paper circle, one revolution.", "", _describe(runs), "", _measurement_note(), "",
             "| k | controller | max deviation X (mm) | Y (mm) | Z (mm) |", "|---|---|---|---|---|"]
    pp, pa, pr = PAPER_TABLE5["pid"], PAPER_TABLE5["asmnn"], PAPER_TABLE5["reduction"]
    lines.append(f"| paper | PID | {pp[0]} | {pp[1]} | {pp[2]} |")
    lines.append(f"| paper | RBF (ASMNN) | {pa[0]} | {pa[1]} | {pa[2]} |")
    lines.append(f"| paper | reduction | {pr[0]} % | {pr[1]} % | {pr[2]} % |")
    checks = []
    for k in runs.settings.loads:
        p, a, c = runs.run("pid", k), runs.run("asmnn", k), runs.run("ctc", k)
        mp, ma, mc = max_mm(p), max_mm(a), max_mm(c)
        red = 100.0 * (1.0 - ma / mp)
        lines.append(f"| {k} | PID (paper gains){_status(p)} | " + " | ".join(_f(x) for x in mp) + " |")
        lines.append(f"| {k} | ASMNN{_status(a)} | " + " | ".join(_f(x) for x in ma) + " |")
        lines.append(f"| {k} | reduction | " + " | ".join(f"{x:.1f} %" for x in red) + " |")
        half = bool(np.all(ma <= 0.5 * mp))
        below = int(np.sum(ma < mc))
        tail = tail_rms_mm(a)
        checks.append((k, half, below, mc, tail))
        axis_figure([("PID, paper gains", p, "--"), ("ASMNN", a, "-")],
                     f"Platform tracking error, PID vs ASMNN, k = {k} (paper Figs. 22-24)",
                     fig_dir / f"control_fig22_24_k{k}{suffix}.png")
        torque_figure([("PID, paper gains", p, "--"), ("ASMNN", a, "-")],
                       f"Drive torques, PID vs ASMNN, k = {k}", fig_dir / f"control_torques_k{k}{suffix}.png")
    lines += ["", "Targets of the project (issue 3), measured:", "",
              "| k | ASMNN ≤ ½ PID on every axis | ASMNN below CTC on ≥ 2 axes (CTC max X / Y / Z, mm) | "
              "ASMNN RMS for t ≥ 1 s X / Y / Z (mm), target < 0.1 at k = 5 |", "|---|---|---|---|"]
    for k, half, below, mc, tail in checks:
        tail_ok = "" if k != 5 else (" ✓" if np.all(tail < 0.1) else " ✗")
        lines.append(f"| {k} | {'✓' if half else '✗'} | {'✓' if below >= 2 else '✗'} ({below} of 3; {_axes3(mc)}) | "
                     f"{_axes3(tail, 4)}{tail_ok} |")
    for k in runs.settings.loads:
        lines += ["", image(f"control_fig22_24_k{k}{suffix}.png", f"Figs. 22-24 k={k}"), "",
                  image(f"control_torques_k{k}{suffix}.png", f"torques k={k}")]
    lines += ["", "Read with care: our PID is the paper's numbers in one interpretation (SI, drive space, no "
              "feedforward); on this robot it is a weak controller (gravity alone leaves ≈ 0.1 rad at K_P = 100 "
              "N·m/rad), so the reductions above are far larger than the paper's 12-50 %: against this strawman "
              "they say little. The fair comparison follows.", ""]
    lines += _fair_table5(runs)
    return "\n".join(lines) + "\n"


def _reduction(a, b):
    return " / ".join(f"{x:.0f} %" for x in 100.0 * (1.0 - a / b))


def _fair_table5(runs: ControlRuns) -> list:
    """Table 5 against fair baselines (same sensors as the ASMNN or the paper's gains with tau_0), and the paper's
    PID gains in the drive-space and task-space readings against the paper's PID errors."""
    lines = ["### A fair Table 5: the ASMNN against baselines that have what it has", "",
             "Reduction of the max error per axis, 100 (1 − ASMNN / baseline), X / Y / Z. `pid-ff`: the paper's "
             "gains plus the same τ0 the ASMNN has (encoders only); `pid-tuned`: PID + τ0 with gains tuned on the "
             "tuning circle, fused encoder + platform measurement like the ASMNN; `ctc`: computed torque on the same "
             "nominal model and measurement. Negative: the ASMNN is worse.", "",
             "| k | ASMNN max X / Y / Z (mm) | vs pid (paper) | vs pid-ff | vs pid-tuned | vs ctc | paper's reduction |",
             "|---|---|---|---|---|---|---|"]
    pr = PAPER_TABLE5["reduction"]
    for k in runs.settings.loads:
        a = max_mm(runs.run("asmnn", k))
        cells = [_reduction(a, max_mm(runs.run(n, k))) for n in ("pid", "pid-ff", "pid-tuned", "ctc")]
        lines.append(f"| {k} | {_axes3(a)} | " + " | ".join(cells) + f" | {pr[0]} / {pr[1]} / {pr[2]} % |")
    if runs.variant != "paper-robot":
        return lines + [""]
    pp = np.array(PAPER_TABLE5["pid"])
    lines += ["", "The paper's PID gains in two readings, at k = 0, against the paper's PID errors "
              f"({_axes3(pp)} mm): drive space (N·m/rad per drive, the default) and task space (per-axis X / Y / Z "
              "gains in N/m, N/(m·s), N·s/m mapped through the drive Jacobian at the desired point, "
              "`gain_space=\"task\"`), each without and with τ0. Distance: RMS over the axes of log10(ours / paper).",
              "", "| reading | k | max X / Y / Z (mm) | RMS t ≥ 1 s X / Y / Z (mm) | distance to the paper's PID |",
              "|---|---|---|---|---|"]
    readings = {}
    for k in runs.settings.loads:
        for name in TASK_PID:
            for space in ("drive", "task"):
                r = runs.run(name, k) if space == "drive" else runs.run(name, k, gains=(("gain_space", "task"),))
                m = max_mm(r)
                dist = float(np.sqrt(np.mean(np.log10(m / pp) ** 2)))
                if k == 0:
                    readings[f"{name}, {space} space"] = dist
                lines.append(f"| {name}, {space} space{_status(r)} | {k} | {_axes3(m)} | {_axes3(tail_rms_mm(r), 4)} | "
                             f"{dist:.2f} |")
    best = min(readings, key=readings.get)
    lines += ["", f"At k = 0 the reading closest to the paper's PID magnitudes is **{best}** (distance "
              f"{readings[best]:.2f}; the others {', '.join(f'{k}: {v:.2f}' for k, v in readings.items() if k != best)}). "
              "The paper's Fig. 20 shows no feedforward; its PID magnitudes are those of a PID with the "
              "feedforward, or of another robot.", ""]
    return lines


def feedforward_section(out, runs: ControlRuns) -> str:
    """tau_0 of Eq. 12 from the rigid and from the flexible nominal model: the torques and what they
    do to tracking, torque and vibration for pid-ff, smc-bl and the ASMNN at every load.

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the controllers it runs with the flexible tau_0:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> sorted({c["controller"] for c, _ in runs.groups()["feedforward-flexible"]})
    ['asmnn', 'feedforward', 'pid-ff', 'smc-bl']
    """
    fig_dir = out / "figures"
    t, rigid = runs.tau0("rigid")
    _, flex = runs.tau0("flexible")
    d = flex - rigid
    rms = np.sqrt(np.mean(rigid**2, axis=0))
    feedforward_figure(t, rigid, flex, fig_dir / "control_feedforward_tau0.png")
    lines = ["## The feedforward of Eq. 12 from the rigid and from the flexible nominal model", "",
             "The paper's feedforward uses the rigid-flexible coupled model (M0, C0, K0, G0). `feedforward=\"rigid\"` "
             "(the default) is the rigid nominal model's inverse dynamics; `feedforward=\"flexible\"` is the drive "
             "torque of the nominal *flexible* robot (same mass errors, no payload, no friction) whose drives follow "
             "θ_d(t) exactly: the multipliers of a prescribed-drive run, from its static equilibrium "
             "(`runs.flexible_tau0_samples`). The pretraining and tuning runs keep the rigid τ0.", "",
             f"Paper circle: max |τ0,flex − τ0,rigid| = {_axes3(np.abs(d).max(axis=0))} N·m (drives 1 / 2 / 3), "
             f"RMS {_axes3(np.sqrt(np.mean(d**2, axis=0)))} N·m, i.e. {_axes3(100 * np.sqrt(np.mean(d**2, axis=0)) / rms, 2)} % "
             f"of the rigid τ0's RMS; for t ≥ {TAIL_FROM_S:g} s: max {_axes3(_peak_abs(d[t >= TAIL_FROM_S]))} N·m "
             "(the difference is the links' vibration excited by the velocity jump, and their sag).", "",
             image("control_feedforward_tau0.png", "tau0 rigid and flexible"), "", _describe(runs), "",
             "| k | controller | τ0 | max X / Y / Z (mm) | RMS t ≥ 1 s X / Y / Z (mm) | RMS τ (N·m) | vibration (µm) | "
             "vibration t ≥ 1 s (µm) |", "|---|---|---|---|---|---|---|---|"]
    for k in runs.settings.loads:
        for n in FEEDFORWARD_CONTROLLERS:
            for ff in ("rigid", "flexible"):
                r = runs.run(n, k, feedforward=ff)
                lines.append(f"| {k} | {n}{_status(r)} | {ff} | {_axes3(max_mm(r))} | {_axes3(tail_rms_mm(r), 4)} | "
                             f"{np.mean(r.summary()['rms_torque_Nm']):.2f} | {vibration_um(r):.2f} | "
                             f"{vibration_um(r, t0_s=TAIL_FROM_S):.2f} |")
    gain = []
    for k in runs.settings.loads:
        for n in FEEDFORWARD_CONTROLLERS:
            a, b = max_mm(runs.run(n, k)), max_mm(runs.run(n, k, feedforward="flexible"))
            gain.append(float(np.max(np.abs(b - a) / a)))
    lines += ["", f"Largest relative change of a max error from rigid to flexible τ0: {100 * max(gain):.1f} %. "
              "The flexible τ0 adds the torque that holds the links' sag and rings with their vibration; the "
              "feedback loops see the rest as a disturbance either way.", ""]
    return "\n".join(lines) + "\n"


def disturbance_section(out, runs: ControlRuns) -> str:
    """Disturbance rejection: a sinusoidal torque on every drive (``Scenario.disturbance_Nm``), k = 0,
    against the undisturbed runs.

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the controllers it disturbs:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> [c["controller"] for c, _ in runs.groups()["disturbance"]]
    ['pid-ff', 'ctc', 'asmnn']
    """
    fig_dir = out / "figures"
    grid = runs.groups()["disturbance"]
    res = {c["controller"]: runs.results(spec) for c, spec in grid}
    axis_figure([(n, r, st) for (n, r), st in zip(res.items(), ("--", "-.", "-"))],
                 f"Platform error under a {DISTURBANCE_NM:g} N·m, {DISTURBANCE_HZ:g} Hz drive disturbance, k = 0",
                 fig_dir / "control_disturbance.png")
    lines = ["## Disturbance rejection (beyond the paper)", "",
             f"A torque d_i(t) = {DISTURBANCE_NM:g} N·m · sin(2π {DISTURBANCE_HZ:g} Hz t + 2π i/3) on every drive "
             "(`Scenario.disturbance_Nm`, `--disturbance`), k = 0, paper circle; the ASMNN pretrained on the same "
             "disturbed robot's recording (it is part of its plant).", "",
             "| controller | max X / Y / Z (mm) | RMS t ≥ 1 s X / Y / Z (mm) | undisturbed RMS t ≥ 1 s (mm) | "
             "RMS τ (N·m) |", "|---|---|---|---|---|"]
    for n in DISTURBANCE_CONTROLLERS:
        r = res[n]
        lines.append(f"| {n}{_status(r)} | {_axes3(max_mm(r))} | {_axes3(tail_rms_mm(r), 4)} | "
                     f"{_axes3(tail_rms_mm(runs.run(n, 0)), 4)} | {np.mean(r.summary()['rms_torque_Nm']):.2f} |")
    lines += ["", image("control_disturbance.png", "disturbance rejection"), ""]
    return "\n".join(lines) + "\n"


def comparison_section(out, runs: ControlRuns) -> str:
    """Every controller x every load: accuracy, settling, torque, chattering, elastic energy, and the
    ``pid-tuned`` selection per load.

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the controllers it compares:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> runs.settings.controllers[:3]
    ('pid', 'pid-ff', 'pid-tuned')
    """
    fig_dir = out / "figures"
    lines = ["## Every controller under every load (beyond the paper)", "",
             "Paper circle, one revolution (π s). Chattering: total variation of the drive torque per second, "
             "Σ|Δτ|/T per drive (mean of the three). Elastic energy: the driven links' strain energy (J), mean and "
             "max over the run; vibration: RMS of the tip deflection above ≈ 5 Hz (µm). Settling time: after it the "
             "platform error norm stays below 0.5 mm (— if the run ends outside that band).", "", _describe(runs), "",
             _measurement_note(), "",
             "| k | controller | meas. | max X / Y / Z (mm) | RMS X / Y / Z (mm) | RMS t ≥ 1 s X / Y / Z (mm) | "
             "settling (s) | RMS τ (N·m) | chattering (N·m/s) | strain energy mean / max (J) | vibration (µm) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for k in runs.settings.loads:
        for n in runs.settings.controllers:
            r = runs.run(n, k)
            s = r.summary()
            tv = float(np.mean(r.info.get("torque_variation_Nm_per_s", [np.nan])))
            se = r.extra.get("strain_energy_J", np.array([np.nan]))
            lines.append(
                f"| {k} | {n}{_status(r)} | {r.info.get('measurement', '')} | {_axes3(max_mm(r))} | "
                f"{_axes3(s['rms_dev_mm'].values())} | {_axes3(tail_rms_mm(r), 4)} | "
                f"{_settling(r)} | {np.mean(s['rms_torque_Nm']):.1f} | {tv:.0f} | "
                f"{float(np.mean(se)):.4f} / {float(np.max(se)):.4f} | {vibration_um(r):.2f} |")
    lines.append("")
    cands = default_pid_candidates()
    lines += ["`pid-tuned`: the candidate K_P / K_I / K_D (N·m/rad, N·m/(rad·s), N·m·s/rad, all drives) with the lowest "
              "tuning cost (max error + 10 × RMS error for t ≥ 1 s, mm) on the jump-start tuning circle, per load:", "",
              "| k | " + " | ".join(candidate_label(c) for c in cands) + " | selected |", "|---|" + "---|" * (len(cands) + 1)]
    for k in runs.settings.loads:
        tun = runs.tuning(k)
        if tun is not None:
            lines.append(f"| {k} | " + " | ".join(_f(c, 2) for c in tun.costs) + f" | {candidate_label(tun.gains)} |")
    for k in runs.settings.loads:
        curves = [(n, runs.run(n, k), st) for n, st in (("pid-tuned", "--"), ("ctc", "-."), ("smc-bl", ":"), ("asmnn", "-"))]
        axis_figure(curves, f"Platform tracking error, tuned controllers, k = {k}", fig_dir / f"control_compare_k{k}.png")
        lines += ["", image(f"control_compare_k{k}.png", f"comparison k={k}")]
    lines += ["", "Pure against boundary-layer sliding mode (SPEC §4): `smc` switches with s/‖s‖ at 1 kHz, `smc-bl` "
              "with s/max(‖s‖, φ); compare their chattering, strain energy and vibration columns.", ""]
    return "\n".join(lines) + "\n"


def ablation_section(out, runs: ControlRuns) -> str:
    """The ASMNN's parts removed one at a time (``runs.settings.ablations``; ``asmnn-no-network`` is
    ``smc-bl``, one run).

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the variants it reads:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> runs.settings.ablations
    ('asmnn', 'asmnn-no-network', 'asmnn-no-pretrain')
    """
    lines = ["## Ablation of the ASMNN (beyond the paper)", "",
             "`asmnn-no-network`: τ_d = 0 (the sliding mode controller with the ASMNN's gains; identical to `smc-bl`, "
             "the same run); `asmnn-no-pretrain`: zero initial weights, online adaptation only; `asmnn-no-sliding`: "
             "k1 = 0 (the switching term removed, pretrained network kept); `asmnn-pure`: the paper's pure s/‖s‖ "
             "switching instead of the boundary layer.", "", _describe(runs), "",
             "| k | variant | max X / Y / Z (mm) | RMS t ≥ 1 s X / Y / Z (mm) | chattering (N·m/s) | max strain energy (J) |",
             "|---|---|---|---|---|---|"]
    for k in runs.settings.loads:
        for n in runs.settings.ablations:
            r = runs.run(n, k)
            tv = float(np.mean(r.info.get("torque_variation_Nm_per_s", [np.nan])))
            lines.append(f"| {k} | {n}{_status(r)} | {_axes3(max_mm(r))} | {_axes3(tail_rms_mm(r), 4)} | {tv:.0f} | "
                         f"{r.extra['strain_energy_J'].max():.4f} |")
    return "\n".join(lines) + "\n\n"


def robustness_section(out, runs: ControlRuns) -> str:
    """Sweep of the nominal model's mass error (``runs.settings.mass_errors``) at k = ROBUST_LOAD, for
    ROBUST_CONTROLLERS.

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the cases it reads:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> len(runs.groups()["robustness"]) == len(ROBUST_CONTROLLERS) * len(runs.settings.mass_errors)
    True
    """
    fig_dir = out / "figures"
    lines = ["## Robustness to the nominal mass error (beyond the paper)", "",
             f"Load k = {ROBUST_LOAD}; the nominal driving link, driven link and platform are (1 + e) times the true "
             "ones, the intermediate link (1 − e); everything else as in the other sections (the ASMNN is pretrained "
             "for each e on its own recording).", "",
             Scenario(mass_error=0.3).describe(runs.config.with_load(ROBUST_LOAD)).replace("±30 %", "±e"), "",
             "| mass error e | " + " | ".join(f"{n}: max X / Y / Z (mm)" for n in ROBUST_CONTROLLERS) + " |",
             "|---|" + "---|" * len(ROBUST_CONTROLLERS)]
    for e in runs.settings.mass_errors:
        lines.append(f"| {100 * e:.0f} % | " + " | ".join(_axes3(max_mm(runs.run(n, ROBUST_LOAD, e)))
                                                          for n in ROBUST_CONTROLLERS) + " |")
    lines += ["", "| mass error e | " + " | ".join(f"{n}: RMS t ≥ 1 s X / Y / Z (mm)" for n in ROBUST_CONTROLLERS) + " |",
              "|---|" + "---|" * len(ROBUST_CONTROLLERS)]
    for e in runs.settings.mass_errors:
        lines.append(f"| {100 * e:.0f} % | " + " | ".join(_axes3(tail_rms_mm(runs.run(n, ROBUST_LOAD, e)), 4)
                                                          for n in ROBUST_CONTROLLERS) + " |")
    robustness_figure([(n, st, [float(np.linalg.norm(tail_rms_mm(runs.run(n, ROBUST_LOAD, e))))
                                for e in runs.settings.mass_errors])
                       for n, st in zip(ROBUST_CONTROLLERS, ("s--", "^-.", "v:", "o-"))],
                      runs.settings.mass_errors, ROBUST_LOAD, fig_dir / "control_robustness.png")
    lines += ["", image("control_robustness.png", "robustness"), "",
              f"Wall time of the control runs so far: {runs.stats['wall_s']:.0f} s for {runs.stats['cases']} distinct cases with {runs.workers} worker(s).", ""]
    return "\n".join(lines) + "\n"


def table5_printed_modulus_section(out, runs: ControlRuns) -> str:
    """Table 5 again on the ``table2-as-printed`` robot (driven link E = 2.07e11 Pa): only its
    own cases (``TABLE5_CONTROLLERS`` x loads) are computed on that robot.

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the cases of that robot:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> printed = ControlRuns(tempfile.mkdtemp(), "table2-as-printed", settings=FAST, groups=("table5",))
    >>> len(printed.grid()) == len(TABLE5_CONTROLLERS) * len(FAST.loads)
    True
    """
    printed = ControlRuns(out, "table2-as-printed", workers=runs.workers, progress=runs.progress,
                          settings=runs.settings, groups=("table5",))
    return table5_section(out, printed)


#: (title, function(out, runs) -> markdown) of the control sections, in report order.
SECTIONS = [
    ("control: offline training of the network (Table 3, Fig. 10, Table 4)", training_section),
    ("control: convergence of the tracking error (Figs. 11-13)", convergence_section),
    ("control: tracking under payload (Figs. 14-16)", payload_section),
    ("control: elastic deflection with and without feedback (Figs. 17-19)", deflection_section),
    ("control: PID against ASMNN (Figs. 22-24, Table 5)", table5_section),
    ("control: rigid and flexible feedforward (Eq. 12)", feedforward_section),
    ("control: PID against ASMNN on the table2-as-printed robot (Table 5)", table5_printed_modulus_section),
    ("control: every controller under every load", comparison_section),
    ("control: ablation of the ASMNN", ablation_section),
    ("control: robustness to the nominal mass error", robustness_section),
    ("control: disturbance rejection", disturbance_section),
]


def claims_section(out, runs: ControlRuns) -> str:
    """Every claim of the paper beside our measured answer: reproduced / not reproduced / only in one
    reading, from the cases of the sections above.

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
    Running the section needs its cases (minutes; ``flexrobot paper --only TITLE``, or ``--fast``); the heaviest load its payload claim is judged at:

    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
    >>> max(runs.settings.loads), max(FULL.loads)
    (0, 5)
    """

    rows = []
    # Eq. 12: the rigid-flexible coupled feedforward
    change = []
    for k in runs.settings.loads:
        for n in FEEDFORWARD_CONTROLLERS:
            a, b = max_mm(runs.run(n, k)), max_mm(runs.run(n, k, feedforward="flexible"))
            change.append(100.0 * float(np.max((a - b) / a)))
    rows.append(("Contribution (1), Eq. 12: feedforward from the rigid-flexible coupled model (M0, C0, K0, G0)",
                 f"built (`feedforward=\"flexible\"`); against the rigid τ0 the max error changes by at most "
                 f"{max(np.abs(change)):.1f} % (best improvement {max(change):.1f} %) for pid-ff, smc-bl, asmnn at k = 0, 3, 5",
                 "reproduced (the model); no measurable benefit here" if max(change) < 5 else "reproduced"))
    # Table 3
    val = {n: np.sqrt(np.mean(np.linalg.norm(runs.results(s).deviation_mm, axis=1) ** 2))
           for n, s in runs.hidden_units(validation_trajectory())}
    best = min(val, key=val.get)
    rows.append(("Table 3: n = 5 hidden units is best (fewest steps, smallest error)",
                 f"training residual falls with n; closed loop on the validation trajectory: n = {best} best "
                 f"(RMS {_axes3([val[n] for n in runs.settings.hidden_units], 4)} mm for n = {', '.join(map(str, runs.settings.hidden_units))})",
                 "reproduced" if best == 5 else "not reproduced"))
    # Table 5 as printed and fair
    a0, p0, f0 = max_mm(runs.run("asmnn", 0)), max_mm(runs.run("pid", 0)), max_mm(runs.run("pid-ff", 0))
    red_pid, red_ff = 100 * (1 - a0 / p0), 100 * (1 - a0 / f0)
    rows.append(("Table 5: the ASMNN reduces the PID's max error by 12.1 / 38.8 / 50.3 % (X / Y / Z)",
                 f"k = 0: {_axes3(red_pid, 1)} % against the paper's gains without τ0 (a strawman: "
                 f"{_axes3(p0, 2)} mm); {_axes3(red_ff, 1)} % against the same gains with τ0 ({_axes3(f0, 2)} mm, "
                 "the reading closest to the paper's PID magnitudes)",
                 "reproduced only in this reading (with τ0)" if np.all(red_ff > 0) else
                 "reproduced only against the PID without τ0"))
    tuned = [bool(np.all(max_mm(runs.run("asmnn", k)) < max_mm(runs.run("pid-tuned", k)))) for k in runs.settings.loads]
    ctc = [int(np.sum(max_mm(runs.run("asmnn", k)) < max_mm(runs.run("ctc", k)))) for k in runs.settings.loads]
    rows.append(("The ASMNN is better than conventional control (Section 5.3, conclusions)",
                 f"below pid-tuned on every axis at k = {', '.join(str(k) for k, t in zip(runs.settings.loads, tuned) if t) or 'none'}; "
                 f"below ctc on {', '.join(f'{c} of 3' for c in ctc)} axes at k = {', '.join(map(str, runs.settings.loads))}",
                 "reproduced" if all(tuned) and min(ctc) >= 2 else "reproduced only against some baselines"))
    # Figs. 11-13
    r = runs.run("asmnn", 0)
    conv = max(_convergence(r, i)[2] for i in range(3))
    rows.append(("Figs. 11-13: the tracking error converges to about 0 within about 0.1 s",
                 f"ours converges by {conv:.3f} s (10 % of each axis' peak), on all three plants (convergence section)",
                 "reproduced" if conv <= 0.2 else "not reproduced"))
    # Figs. 14-16: train once, loads
    heavy = max(runs.settings.loads)
    tail5 = tail_rms_mm(runs.run("asmnn", heavy))
    tail5v = tail_rms_mm(runs.run("asmnn", heavy, pretraining_load=None))
    rows.append(("Figs. 14-16: one controller (one network) tracks under payloads k = 0, 3, 5; the vibration settles",
                 f"network trained once on the unloaded robot: RMS for t ≥ 1 s at k = {heavy} {_axes3(tail5, 4)} mm "
                 f"(pretrained per load: {_axes3(tail5v, 4)} mm)",
                 "reproduced" if np.all(tail5 < 0.1) else f"not reproduced at k = {heavy}"))
    # Figs. 17-19: vibration with and without control
    vib = {k: (float(np.linalg.norm(vibration_per_axis_um(runs.run("prescribed", k), t0_s=TAIL_FROM_S))),
               float(np.linalg.norm(vibration_per_axis_um(runs.run("asmnn", k), t0_s=TAIL_FROM_S))))
           for k in runs.settings.loads}
    rows.append(("Figs. 17-19: the controller suppresses the links' elastic vibration",
                 "vibration for t ≥ 1 s (µm, norm of X / Y / Z), prescribed drives vs ASMNN: "
                 + "; ".join(f"k = {k}: {p:.1f} vs {a:.1f}" for k, (p, a) in vib.items()),
                 "reproduced" if all(a < p for p, a in vib.values()) else
                 "reproduced only under payload" if any(a < p for p, a in vib.values()) else "not reproduced"))
    pres = max_mm(runs.run("prescribed", 0))
    rows.append(("(our earlier report) the ASMNN suppresses the platform's elastic deviation",
                 f"at k = 0 the ASMNN's platform error {_axes3(a0, 3)} mm is nowhere below the prescribed drives' "
                 f"elastic deviation {_axes3(pres, 3)} mm (X / Y / Z; its peak axis {max(a0) / max(pres):.0f}x "
                 "above); drive feedback cannot act on the elastic part", "withdrawn (not reproduced)"))
    rows.append(("The controller does not need to know the payload",
                 "the nominal model and the default network never see the payload (`nominal_knows_payload` False, "
                 "`pretraining_load` 0)", "reproduced (by construction)"))
    lines = ["## The paper's claims beside our measured answers", "",
             "Each claim of the paper (and one of our own earlier report), the figure we measured (from the sections "
             "above), and the verdict.", "", "| claim | ours, measured | verdict |", "|---|---|---|"]
    lines += [f"| {c} | {m} | {v} |" for c, m, v in rows]
    return "\n".join(lines) + "\n\n"
