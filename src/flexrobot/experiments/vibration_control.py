"""Vibration and payload control beyond the paper (issue 10): ``asmnn-plus`` and its ablations against today's
controllers, measured against the issue's targets, as report sections.

The paper-circle cases (k = 0, 3, 5) are the report's own (:class:`~flexrobot.experiments.control_runs.ControlRuns`:
``asmnn-plus``, its ablations and the ``smc-*`` rows are in its every-controller group; "today's ASMNN" is the
ASMNN pretrained at each load, its per-load-pretraining group), so the sections compute nothing new for them. The
one case of their own is the generalisation case: the pick-and-place file ``examples/trajectories/pick_and_place.csv``
at k = 4 (a load used for no pretraining; nothing was tuned on it), computed into the same sweep directory
(cached there). ``python -m flexrobot.experiments.vibration_control OUT`` computes only the cases these
sections read and prints their markdown.

Figures of a run (:func:`figures`): RMS platform error per axis for t >= 1 s and max error (mm); residual
vibration (um, t >= 1 s): the platform error and the tip deflections minus their 0.1 s moving average, RMS
(:func:`platform_vibration_um`, :func:`flexrobot.metrics.vibration_um`); the payload estimate at the end and the
time it first comes within 5 % of it (or 0.5 kg).

Examples
--------
>>> [title for title, _ in SECTIONS]
['vibration control: asmnn-plus against the targets of issue 10', 'vibration control: tip deflection with and without (Figs. 17-19 layout)']
>>> CONTROLLERS[0], PICK_LOAD
('asmnn-plus', 4.0)
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..control.asmnn_plus import ASMNNPlus
from ..control.registry import CONTROLLERS as REGISTRY
from ..metrics import TAIL_FROM_S, max_mm, residual_mean_square, tail_rms_mm, vibration_per_axis_um, vibration_um
from ..plots import save_figure, subplots
from ..sweep import cases, run_cases
from .control_runs import MASS_ERROR, ControlRuns, canonical

#: The new controller, its ablations and the single blocks on the sliding law: the registry's rows of ASMNNPlus (all in
#: the report's every-controller and ablation groups).
CONTROLLERS = tuple(n for n, row in REGISTRY.items() if row.cls is ASMNNPlus)
#: The references of the targets: (label, registry name, RunSpec fields of the report's case).
REFERENCES = (("asmnn (pretrained at the load)", "asmnn", {"pretraining_load": None}), ("pid-ff", "pid-ff", {}))
PICK_AND_PLACE = Path(__file__).resolve().parents[3] / "examples" / "trajectories" / "pick_and_place.csv"
PICK_LOAD = 4.0
#: The rows held against the issue's targets (each also on the pick-and-place file).
CANDIDATES = ("asmnn-plus", "asmnn-plus-split", "asmnn-plus-soft")

#: The payload estimate is "settled" within 5 % of its final value or this (kg), whichever is larger.
SETTLE_BAND_KG = 0.5
#: The issue's targets.
TARGET_TAIL_RMS_MM = 0.05
TARGET_PICK_RMS_MM = 0.1
TARGET_PICK_MAX_MM = 0.5
AXES = "xyz"


def platform_vibration_um(results, window_s: float = 0.1, t0_s: float = TAIL_FROM_S) -> float:
    """RMS over the axes of the platform error minus its centred moving average over ``window_s`` (um), t >= t0_s.

    Parameters
    ----------
    results : Results
        A closed-loop run.
    window_s, t0_s : float
        The moving average's width and the start of the interval (s).

    Examples
    --------
    >>> from flexrobot.results import Results
    >>> t = np.arange(2000) * 1e-3
    >>> p = np.zeros((2000, 3)); p[:, 0] = 1e-6 * np.sin(2 * np.pi * 50.0 * t)   # 1 um at 50 Hz along X
    >>> round(platform_vibration_um(Results(t, np.zeros((2000, 3)), p, np.zeros((2000, 3)))), 3)
    0.408
    """
    return 1e3 * float(np.sqrt(np.mean(residual_mean_square(results.t_s, results.deviation_mm, window_s, t0_s))))


def pick_and_place_spec(runs: ControlRuns, controller: str = "asmnn-plus"):
    """The generalisation case: ``controller`` along the pick-and-place file at k = :data:`PICK_LOAD`, on the
    report's robot and scenario (``runs.base``).

    Parameters
    ----------
    runs : ControlRuns
        The report's cases (its base RunSpec).
    controller : str
        A registry name.

    Examples
    --------
    >>> import tempfile
    >>> spec = pick_and_place_spec(ControlRuns(tempfile.mkdtemp(), progress=False))
    >>> spec.controller, spec.load, spec.t_end_s
    ('asmnn-plus', 4.0, 3.0)
    """
    return replace(runs.base, controller=controller, load=PICK_LOAD, trajectory=str(PICK_AND_PLACE),
                   t_end_s=runs.settings.t_pick_and_place_s)


def specs(runs: ControlRuns) -> list:
    """Every RunSpec the sections read (the report's paper-circle cases and the pick-and-place case).

    Parameters
    ----------
    runs : ControlRuns
        The report's cases.

    Examples
    --------
    >>> import tempfile
    >>> all_specs = specs(ControlRuns(tempfile.mkdtemp(), progress=False))
    >>> len(all_specs) == 3 * (len(CONTROLLERS) + len(REFERENCES)) + len(CANDIDATES)   # three loads
    True
    """
    out = []
    for k in runs.settings.loads:
        for name in CONTROLLERS:
            out += [spec for _, spec in cases(runs.base, controller=[name], load=[float(k)], mass_error=[MASS_ERROR])]
        for _, name, fields in REFERENCES:
            out += [spec for _, spec in cases(replace(runs.base, **fields), controller=[name], load=[float(k)],
                                              mass_error=[MASS_ERROR])]
    return [canonical(spec) for spec in out + [pick_and_place_spec(runs, name) for name in CANDIDATES]]


def figures(res) -> dict:
    """The issue's figures of one run: ``max_mm``, ``tail_rms_mm`` (3,), ``platform_vib_um``, ``tip_vib_um``,
    ``status`` and, with an identification, ``payload_kg`` (final estimate) and ``payload_settle_s``.

    Parameters
    ----------
    res : Results
        A closed-loop run.

    Examples
    --------
    >>> from flexrobot.results import Results
    >>> t = np.arange(1500) * 1e-3
    >>> row = figures(Results(t, np.zeros((1500, 3)), np.zeros((1500, 3)), np.zeros((1500, 3))))
    >>> float(row["platform_vib_um"]), row["status"]
    (0.0, 'ok')
    """
    row = {"max_mm": max_mm(res), "tail_rms_mm": tail_rms_mm(res), "platform_vib_um": platform_vibration_um(res),
           "tip_vib_um": vibration_um(res, t0_s=TAIL_FROM_S), "status": res.info.get("status", "ok")}
    m = res.extra.get("payload_estimate_kg")
    if m is not None and len(m):
        final = float(m[-1])
        inside = np.nonzero(np.abs(m - final) <= max(0.05 * abs(final), SETTLE_BAND_KG))[0]
        row["payload_kg"], row["payload_settle_s"] = final, float(res.t_s[inside[0]]) if len(inside) else None
    return row


def _pick(runs: ControlRuns, controller: str = "asmnn-plus"):
    """The pick-and-place run (computed into the report's sweep directory if it is not there yet)."""
    return runs.results(pick_and_place_spec(runs, controller))


def _v(x, d=3):
    return " / ".join(f"{v:.{d}f}" for v in x)


def _row(label, k, traj, r, true_kg=None) -> str:
    pay = "—"
    if "payload_kg" in r:
        settle = "—" if r["payload_settle_s"] is None else f"{r['payload_settle_s']:.2f} s"
        pay = f"{r['payload_kg']:.1f}" + ("" if true_kg is None else f" (true {true_kg:.1f})") + f", ±5 % from {settle}"
    status = "" if r["status"] == "ok" else " (diverged)"
    return (f"| {k:g} | {traj} | {label}{status} | {_v(r['max_mm'])} | {_v(r['tail_rms_mm'])} | "
            f"{r['platform_vib_um']:.2f} | {r['tip_vib_um']:.2f} | {pay} |")


def _payload_kg(runs: ControlRuns, k: float) -> float:
    return float(k) * runs.config.total_link_mass_kg


def targets_section(out, runs: ControlRuns) -> str:
    """Markdown: ``asmnn-plus``, its ablations and the single blocks against the issue's targets, the payload
    estimate m_hat(t) (figure), met / missed stated per target with the figures.

    Parameters
    ----------
    out : Path
        The report's directory (figures in ``out/figures``).
    runs : ControlRuns
        The report's cases.

    Returns
    -------
    str
        The section's markdown.

    Examples
    --------
    The report's cases take most of an hour (``make paper``); on a report directory that holds them:

    >>> runs = ControlRuns("results/paper", progress=False)              # doctest: +SKIP
    >>> print(targets_section(Path("results/paper"), runs).splitlines()[0])  # doctest: +SKIP
    ## Vibration suppression and payload identification (beyond the paper, issue 10)
    """
    out = Path(out)
    header = ["| k | trajectory | controller | max X / Y / Z (mm) | RMS t ≥ 1 s X / Y / Z (mm) | platform vib. (µm) | "
              "tip vib. (µm) | payload estimate (kg) |", "|---|---|---|---|---|---|---|---|"]
    lines = ["## Vibration suppression and payload identification (beyond the paper, issue 10)", "",
             "`asmnn-plus`: the ASMNN (network pretrained once, without payload) with the payload identified online "
             "(composite adaptive law), the quasi-static deflection compensation of the drive references (ramped in "
             "over the first 0.5 s), the "
             "strain-rate damping of the links (root strain gauges, gain designed on the linearised robot under the "
             "sampled servo) and a boundary layer 3× the ASMNN's (docs/control.md). Paper circle, the report's "
             "scenario (payload unknown to the nominal model, ±10 % masses, friction, sensor noise, the gauges' "
             "noise). Residual vibration: the platform error and the tip deflections minus their 0.1 s moving "
             "average, RMS, t ≥ 1 s. Today's ASMNN: the ASMNN pretrained at the test load. `asmnn-plus-split`: "
             "`asmnn-plus` with the error rate split at 30 Hz (half of it above, the full rate below boosted with the "
             "identified payload) and no strain-rate damping. `asmnn-plus-soft`: `asmnn-plus-split` with the drives' "
             "friction (Coulomb and viscous, identified on the network's pretraining recording, the training "
             "trajectory) fed forward at the reference's drive rate, and a softer sliding loop (boundary layer 0.5 rad/s, "
             "k2 = 70 1/s, the compensation ramped in over 0.75 s).", ""] + header
    rows = {}
    for k in runs.settings.loads:
        for label, name, fields in REFERENCES:
            rows[(label, k)] = figures(runs.run(name, k, **fields))
        for name in CONTROLLERS:
            rows[(name, k)] = figures(runs.run(name, k))
        for (label, kk), r in rows.items():
            if kk == k:
                lines.append(_row(label, k, "paper circle", r, _payload_kg(runs, k) if "payload_kg" in r else None))
    pick_res = {name: _pick(runs, name) for name in CANDIDATES}
    picks = {name: figures(res) for name, res in pick_res.items()}
    for name in CANDIDATES:
        lines.append(_row(name, PICK_LOAD, "pick-and-place", picks[name], _payload_kg(runs, PICK_LOAD)))
    lines += ["", f"(Pick-and-place: `{PICK_AND_PLACE.name}`, {runs.settings.t_pick_and_place_s:g} s, k = {PICK_LOAD:g}, a load no network "
              "was pretrained on; nothing was tuned on this file.)", "", "Targets:"]
    today, pid = REFERENCES[0][0], REFERENCES[1][0]
    for name in CANDIDATES:
        lines.append(f"* `{name}`:")
        for k in runs.settings.loads:
            plus, asmnn, pidr = rows[(name, k)], rows[(today, k)], rows[(pid, k)]
            ok = bool(np.all(plus["tail_rms_mm"] < TARGET_TAIL_RMS_MM))
            lines.append(f"  * k = {k:g}: RMS t ≥ 1 s {_v(plus['tail_rms_mm'])} mm, target < {TARGET_TAIL_RMS_MM} on "
                         f"every axis: **{'met' if ok else 'missed'}**.")
            ok = bool(np.all(plus["max_mm"] <= asmnn["max_mm"] * 1.0001))
            lines.append(f"    Max {_v(plus['max_mm'])} mm vs today's ASMNN {_v(asmnn['max_mm'])}: "
                         f"**{'met' if ok else 'missed'}**.")
            for key, what in (("platform_vib_um", "platform"), ("tip_vib_um", "tips")):
                ok = plus[key] <= 0.5 * asmnn[key] and plus[key] <= pidr[key]
                lines.append(f"    Residual vibration ({what}) {plus[key]:.2f} µm vs ≤ ½ today's ASMNN's {asmnn[key]:.2f} "
                             f"and ≤ pid-ff's {pidr[key]:.2f}: **{'met' if ok else 'missed'}**.")
        pick = picks[name]
        ok = bool(np.all(pick["tail_rms_mm"] < TARGET_PICK_RMS_MM) and np.all(pick["max_mm"] < TARGET_PICK_MAX_MM))
        lines.append(f"  * Pick-and-place at k = {PICK_LOAD:g}: RMS t ≥ 1 s {_v(pick['tail_rms_mm'])} mm "
                     f"(< {TARGET_PICK_RMS_MM}), max {_v(pick['max_mm'])} mm (< {TARGET_PICK_MAX_MM}): "
                     f"**{'met' if ok else 'missed'}**.")
    lines += ["", "Where the residual vibration comes from (measured, docs/control.md): at t ≥ 1 s the tip vibration of "
              "the stiff loops is the sensors' noise fed through the feedback gains into the torque, its power at "
              "70–250 Hz (the links' higher modes, which the drives barely damp); without sensor noise "
              "it is 1.3 µm for the sliding loop with or without identification (7.1 and 16 µm with noise). A "
              "model-based drive-rate observer in place of the differenced encoders (an option of asmnn-plus, "
              "`rate_observer_hz`) cuts that noise but also the servo's collocated damping of the links' modes, "
              "which lies in the same band: 8.9–3990 µm at k = 3 against 6.7 µm; so does a steady-state Kalman filter. "
              "`asmnn-plus-split` splits the error rate instead: the full rate below 30 Hz (boosted up to 1.5× with the "
              "identified payload's inertia), half of it above, which keeps the links' first pair damped and halves "
              "the noise torque at 70–250 Hz (tips −34 to −35 % against asmnn-plus); the strain-rate damping does not "
              "combine with it (every combination went unstable). The platform's residual vibration is not noise: it is "
              "the drives' Coulomb friction reversing (each drive twice per revolution), which rings the payload's "
              "low mode on the servo (5–10 Hz); the payload-scheduled boost damps that mode when loaded "
              "(docs/control.md). `asmnn-plus-soft` cancels that step with the identified friction at the "
              "reference's rate (known sign, in advance); what is left of both residual vibrations is then the "
              "encoders' noise (without it, with the split's gains: tips 0.29 / 0.74 µm, platform 0.29 / 0.25 µm at "
              "k = 0 / 3), which its softer loop feeds less into the torque."]
    fig, ax = subplots(1, 1, figsize=(8, 4))
    for k in runs.settings.loads:
        r = runs.run("asmnn-plus", k)
        if "payload_estimate_kg" in r.extra:
            line, = ax.plot(r.t_s, r.extra["payload_estimate_kg"], lw=1.0, label=f"paper circle, k = {k:g}")
            ax.axhline(_payload_kg(runs, k), color=line.get_color(), ls=":", lw=0.8)
    if "payload_estimate_kg" in pick_res["asmnn-plus"].extra:
        line, = ax.plot(pick_res["asmnn-plus"].t_s, pick_res["asmnn-plus"].extra["payload_estimate_kg"], lw=1.0,
                        label=f"pick-and-place, k = {PICK_LOAD:g}")
        ax.axhline(_payload_kg(runs, PICK_LOAD), color=line.get_color(), ls=":", lw=0.8)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("payload estimate m̂ (kg); dotted: true")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("asmnn-plus: the identified payload")
    save_figure(fig, out / "figures" / "vibration_control_payload.png")
    lines += ["", "![payload estimate](figures/vibration_control_payload.png)", ""]
    return "\n".join(lines) + "\n"


#: The with / without curves of the tip-deflection figures: (label, registry name, RunSpec fields, line style).
WITH_WITHOUT = (("today's ASMNN (pretrained at the load)", "asmnn", {"pretraining_load": None}, "--"),
                ("asmnn-plus", "asmnn-plus", {}, "-"),
                ("asmnn-plus-split", "asmnn-plus-split", {}, "-."),
                ("asmnn-plus-soft", "asmnn-plus-soft", {}, ":"))


def tip_section(out, runs: ControlRuns) -> str:
    """Markdown and figures: each driven link's tip deflection per global axis (paper Figs. 17-19 layout), today's
    ASMNN against ``asmnn-plus``, ``asmnn-plus-split`` and ``asmnn-plus-soft`` (:data:`WITH_WITHOUT`), at k = 0, 3, 5.

    Parameters
    ----------
    out : Path
        The report's directory (figures in ``out/figures``).
    runs : ControlRuns
        The report's cases.

    Returns
    -------
    str
        The section's markdown.

    Examples
    --------
    On a report directory that holds the report's cases (``make paper``):

    >>> runs = ControlRuns("results/paper", progress=False)          # doctest: +SKIP
    >>> print(tip_section(Path("results/paper"), runs).splitlines()[0])  # doctest: +SKIP
    ## Tip deflection with and without the vibration control (Figs. 17-19 layout, issue 10)
    """
    out = Path(out)
    lines = ["## Tip deflection with and without the vibration control (Figs. 17-19 layout, issue 10)", "",
             "Each driven link's tip elastic deflection along X / Y / Z, paper circle: " +
             ", ".join(label for label, *_ in WITH_WITHOUT) + ". Per-axis residual vibration: RMS over the chains "
             "of the deflection minus its 0.1 s moving average, t ≥ 1 s.", "",
             "| k | run | tip vibration X / Y / Z (µm) | largest tip deflection X / Y / Z (µm) |", "|---|---|---|---|"]
    for k in runs.settings.loads:
        results = [(label, runs.run(name, k, **fields), style) for label, name, fields, style in WITH_WITHOUT]
        fig, axes = subplots(3, 3, figsize=(11, 8), sharex=True)
        for label, r, style in results:
            peak = []
            for j, axis in enumerate(AXES):
                for i in range(3):
                    y = r.extra.get(f"tip_deflection{i + 1}_{axis}_m")
                    if y is not None:
                        axes[i, j].plot(r.t_s, 1e6 * y, style, lw=0.8, label=label)
                peak.append(max((1e6 * float(np.max(np.abs(r.extra[f"tip_deflection{i + 1}_{axis}_m"])))
                                 for i in range(3) if f"tip_deflection{i + 1}_{axis}_m" in r.extra), default=float("nan")))
            lines.append(f"| {k:g} | {label} | {_v(vibration_per_axis_um(r, t0_s=TAIL_FROM_S), 2)} | {_v(peak, 1)} |")
        for i in range(3):
            for j, axis in enumerate(AXES):
                axes[i, j].set_ylabel(f"chain {i + 1} tip {axis.upper()} (µm)")
                axes[i, j].grid(True, alpha=0.3)
        for j in range(3):
            axes[-1, j].set_xlabel("time t (s)")
        axes[0, 0].legend(fontsize=6)
        fig.suptitle(f"Tip elastic deflection per axis with and without the vibration control, k = {k:g}")
        save_figure(fig, out / "figures" / f"vibration_control_tip_xyz_k{k:g}.png")
    lines.append("")
    for k in runs.settings.loads:
        lines += [f"![tip deflection with and without, k = {k:g}](figures/vibration_control_tip_xyz_k{k:g}.png)", ""]
    return "\n".join(lines) + "\n"


#: (title, function(out, runs) -> markdown) of the sections, in report order.
SECTIONS = [
    ("vibration control: asmnn-plus against the targets of issue 10", targets_section),
    ("vibration control: tip deflection with and without (Figs. 17-19 layout)", tip_section),
]


def main(argv=None) -> int:
    """``python -m flexrobot.experiments.vibration_control [OUT]``: compute the sections' cases (only those) into
    ``OUT/sweeps`` (default ``results/vibration_control``), write the figures and print the markdown.

    Parameters
    ----------
    argv : list of str, optional
        The command line (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status (0).

    Examples
    --------
    The sections' cases only (about 40 closed-loop runs; the report shares them):

    >>> main(["results/vibration_control"])   # doctest: +SKIP
    0
    """
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0] if argv else "results/vibration_control")
    (out / "figures").mkdir(parents=True, exist_ok=True)
    runs = ControlRuns(out)
    run_cases(runs.dir, specs(runs), runs.workers, progress=True)
    for _, func in SECTIONS:
        print(func(out, runs))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
