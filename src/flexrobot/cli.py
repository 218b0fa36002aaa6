"""Command-line interface: ``flexrobot <command> --help`` explains each command.

Exit codes (docs/reliability.md): 0 done; 2 a mistake in the input (bad option, configuration,
unreachable point, unusable output path; one line on stderr, nothing computed); 3 the simulation diverged
(one line; what it computed is written with ``status = "diverged"``); 130 / 143 interrupted by SIGINT /
SIGTERM (one line; what it computed is written with ``status = "interrupted"``).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from . import interrupt
from .config import FemConfig, PayloadConfig, field_range
from .errors import FlexrobotError, Interrupted, OutputError, SimulationError
from .limits import Range, check_run_size, coordinate_count, number_type
from .output import atomic_write, json_text, output_directory
from .results import RUN_FILES

EXIT_OK = 0
EXIT_USER_ERROR = 2
EXIT_DIVERGED = 3

# -- the physical range of every numeric option (the config's own ranges where an option overrides a key)
T_END = number_type(Range(0.0, 3600.0, "s", low_open=True))
STEP = number_type(Range(1e-6, 1e-2, "s"))
RATE = number_type(Range(1.0, 1e5, "Hz"))
MASS_ERROR = number_type(Range(0.0, 0.9))
DISTURBANCE = number_type(Range(0.0, 1e4, "N m"))
POSITION = number_type(Range(-10.0, 10.0, "m"))
LOAD = number_type(field_range(PayloadConfig, "load_factor"))
ELEMENTS = number_type(field_range(FemConfig, "elements"))
MODES = number_type(field_range(FemConfig, "modes"))
SEED = number_type(Range(0, 2**32 - 1, integer=True))
WORKERS = number_type(Range(1, 1024, integer=True))
COUNT = number_type(Range(1, 10000, integer=True))
SCALE = number_type(Range(0.0, 1e6, low_open=True))
FPS = number_type(Range(1.0, 120.0, "1/s"))
GAIN = number_type(Range(-1e9, 1e9))
FORCE = number_type(Range(-1e7, 1e7, "N"))
SPIN = number_type(Range(-1e4, 1e4, "rad/s"))
HUB_RADIUS = number_type(Range(0.0, 100.0, "m"))
OMEGA = number_type(Range(0.0, 1e3, "rad/s"))

def _out_help(files) -> str:
    return ("output directory (created if needed); the files of an earlier run in it (" + ", ".join(files)
            + ") are removed before the run starts, other files are left alone")


EXIT_CODES_HELP = ("exit codes: 0 done; 2 bad input (one line, nothing computed); 3 the simulation diverged; "
                   "130 / 143 interrupted by SIGINT / SIGTERM (3, 130, 143: what was computed is written, marked "
                   "in summary.json's status). See docs/reliability.md.")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit code 2
        print(f"{self.prog}: error: {_one_line(message)} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(EXIT_USER_ERROR)


def _one_line(text) -> str:
    return str(text).replace("\r", "\\r").replace("\n", "\\n")


def _say(text) -> None:
    """One line on stderr."""
    print(f"flexrobot: {_one_line(text)}", file=sys.stderr)


def _add_loop_options(p):
    """Options shared by the closed-loop commands (simulate, sweep)."""
    from .runs import ENGINES
    from .sensors import MEASUREMENTS

    p.add_argument("--measurement", choices=MEASUREMENTS, default=None,
                   help="error source of the controller: drive encoders, platform position (laser tracker), "
                        "or fused (encoders above 1 Hz, tracker below). Default: the registry's for the controller")
    p.add_argument("--disturbance", type=DISTURBANCE, default=0.0,
                   help="amplitude (N m) of a 1 Hz disturbance torque on every drive")
    p.add_argument("--feedforward", choices=("rigid", "flexible"), default="rigid",
                   help="nominal model of the feedforward tau_0 (Eq. 12) of the controllers that use it: the rigid "
                        "model's inverse dynamics (default), or the drive torques of the nominal flexible robot "
                        "along the desired drive angles (the paper's M0, C0, K0, G0)")
    p.add_argument("--rate", type=RATE, default=1000.0, help="control rate in Hz (default 1000)")
    p.add_argument("--step", type=STEP, default=1e-3, help="integrator step in s (default 0.001)")
    p.add_argument("--engine", choices=tuple(ENGINES), default="flexrobot",
                   help="plant: our flexible model (default), flexrobot-rigid (rigid driven links) or Exudyn (co-simulation)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, metavar="DIR", help=_out_help(RUN_FILES))


def _add_config(p):
    p.add_argument("--config", metavar="F", default=None,
                   help="robot TOML file (complete; start from `flexrobot config --show`) or a variant name: "
                        "paper-robot (default), table2-as-printed")


def _load(args):
    from .config import load_config

    cfg = load_config(args.config)
    if getattr(args, "load", None) is not None:
        cfg = cfg.with_load(args.load)
    if getattr(args, "elements", None) is not None or getattr(args, "modes", None) is not None:
        cfg = cfg.with_fem(elements=getattr(args, "elements", None), modes=getattr(args, "modes", None))
    return cfg


# -- commands ---------------------------------------------------------------------------------------
def cmd_config(args):
    cfg = _load(args)
    if args.show:
        print(cfg.to_toml(), end="")
    else:
        print(f"{cfg.name}: valid ({'default' if args.config is None else args.config})")
    return 0


def cmd_ik(args):
    from .kinematics import Kinematics

    cfg = _load(args)
    kin = Kinematics(cfg)
    theta = kin.inverse([args.x, args.y, args.z])
    if args.json:
        print(json.dumps({"theta": theta.tolist()}))
    else:
        for i, row in enumerate(theta):
            deg = ", ".join(f"{np.degrees(a):9.4f}" for a in row)
            print(f"chain {i + 1}: theta_1, theta_2, theta_3 = {deg} deg")
        cond = np.linalg.cond(kin.drive_jacobian_from_theta(theta))
        print(f"condition number of d(theta_1)/dP: {cond:.3f}")
    return 0


def cmd_modes(args):
    from .fem.modes import link_mesh, prestressed_modes

    cfg = _load(args)
    stiffening = cfg.fem.geometric_stiffening and not args.no_stiffening
    mesh = link_mesh(cfg, args.elements)
    modes = prestressed_modes(mesh, tip_axial_force_N=args.axial_force_N, spin_rad_s=args.spin_rad_s,
                              hub_radius_m=args.hub_radius_m, stiffening=stiffening)
    modes.update(elements=mesh.n_elements, axial_force_N=args.axial_force_N, spin_rad_s=args.spin_rad_s,
                 hub_radius_m=args.hub_radius_m, geometric_stiffening=stiffening)
    if args.json:
        print(json.dumps(modes))
    else:
        print(f"driven link clamped at D, free at the tip ({mesh.n_elements} elements, tip axial force "
              f"{args.axial_force_N:g} N, spin {args.spin_rad_s:g} rad/s at hub radius {args.hub_radius_m:g} m, "
              f"geometric stiffening {'on' if stiffening else 'off'}):")
        for kind in ("bending_out_of_plane_hz", "bending_in_plane_hz", "axial_hz", "torsion_hz"):
            print(f"  {kind[:-3].replace('_', ' '):22s} " + ", ".join(f"{f:.2f}" for f in modes[kind][:6]) + " Hz")
    return 0


def _out_dir(args, run_files=RUN_FILES) -> Path:
    """The checked output directory of ``--out`` (created; an earlier run's files removed), before any work."""
    return output_directory(args.out, run_files)


def _run_and_save(run, out: Path, t_planned_s: float, annotate=None):
    """Call ``run()`` -> Results, save them (whole, or marked as diverged / interrupted); return (results,
    exit code). A stop reports one line; ``annotate(results)`` may add to the info before saving."""
    try:
        res, stop = run(), None
    except SimulationError as err:
        if err.partial is None:
            raise
        res, stop = err.partial, err
    res.info["t_planned_s"] = float(t_planned_s)
    if annotate is not None:
        annotate(res)
    with interrupt.deferred():  # the files are written whole even if a signal comes now
        res.save(out)
    s = res.summary()
    written = ", ".join(name for name in RUN_FILES if (out / name).exists())
    if stop is None and interrupt.pending() is not None:
        stop = Interrupted(interrupt.pending())
        _say(f"{stop} after the run had finished; its results are whole, in {out}: {written}")
        return res, _exit_code(stop)
    if stop is not None:
        reached = "no step" if s["t_reached_s"] is None else f"t = {s['t_reached_s']:.6g} s of {t_planned_s:g} s"
        what = {"empty": "stopped at its first step"}.get(s["status"], s["status"])
        _say(f"simulation {what} ({stop}); results up to {reached} are in {out}: {written}")
        return res, _exit_code(stop)
    print(f"wrote {out}: {written}")
    return res, EXIT_OK


def _exit_code(err) -> int:
    if isinstance(err, Interrupted):
        return 128 + err.signum
    return EXIT_DIVERGED if isinstance(err, SimulationError) else EXIT_USER_ERROR


def cmd_dynamics(args):
    from .trajectories import trajectory_from

    cfg = _load(args)
    check_run_size(args.t_end, args.step, coordinate_count(cfg, args.rigid))
    out = _out_dir(args)
    trajectory = trajectory_from(args.trajectory)
    if args.engine == "exudyn":
        from .engines.exudyn_engine import simulate_prescribed

        def run():
            return simulate_prescribed(cfg, trajectory, args.t_end, rigid=args.rigid, elements=args.elements,
                                       step_s=args.step)
    else:
        from .dynamics import PrescribedDriveRun, RunOptions

        def run():
            return PrescribedDriveRun(cfg, trajectory, args.t_end, rigid=args.rigid,
                                      options=RunOptions(step_s=args.step, progress=not args.quiet)).run()
    res, code = _run_and_save(run, out, args.t_end)
    if code == EXIT_OK:
        s = res.summary()
        print("max |p - p_d| (mm): " + ", ".join(f"{k} {v:.4f}" for k, v in s["max_dev_mm"].items()))
        print("RMS torque (N m): " + ", ".join(f"{v:.3f}" for v in s["rms_torque_Nm"]))
        print(f"wall time {s['wall_s']:.2f} s for {s['steps']} steps")
    return code


def _run_spec(args, controller, config):
    """The run specification of ``simulate`` / ``sweep`` from the command line (the config enters here, once)."""
    from .runs import RunSpec, Scenario

    return RunSpec(controller=controller, trajectory=args.trajectory, t_end_s=args.t_end, load=args.load,
                   mass_error=args.mass_error, elements=args.elements, measurement=args.measurement,
                   engine=args.engine, step_s=args.step, control_rate_hz=args.rate,
                   scenario=Scenario(disturbance_Nm=args.disturbance), config=config,
                   feedforward=args.feedforward)


def cmd_simulate(args):
    import time

    from .runs import simulate

    cfg = _load(args)
    check_run_size(args.t_end, 1.0 / args.rate, 0, what="--t-end (control periods)")
    check_run_size(args.t_end, args.step, coordinate_count(cfg))
    spec = _run_spec(args, args.controller, cfg)
    out = _out_dir(args)
    t0 = time.perf_counter()

    def annotate(res):
        res.info["wall_s"] = time.perf_counter() - t0

    res, code = _run_and_save(lambda: simulate(spec, progress=not args.quiet), out, args.t_end, annotate)
    if code == EXIT_OK:
        s = res.summary()
        print(f"{s['controller']}, load {s['load_factor']:g}: max |p - p_d| (mm) "
              + ", ".join(f"{k} {v:.4f}" for k, v in s["max_dev_mm"].items())
              + "; RMS (mm) " + ", ".join(f"{k} {v:.4f}" for k, v in s["rms_dev_mm"].items()))
    return code


def _values(one):
    """An argparse type: comma-separated values, each parsed (and range-checked) by the type ``one``."""
    def parse(text):
        items = [t.strip() for t in text.split(",")]
        if not all(items):
            raise argparse.ArgumentTypeError(f"empty value in {text!r}")
        return [one(t) for t in items]

    return parse


def _gain(text):
    name, sep, values = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=V1[,V2...]")
    return name.strip(), _values(GAIN)(values)


def cmd_sweep(args):
    from .sweep import sweep

    given = {k: getattr(args, k) for k in ("controller", "load", "mass_error", "trajectory", "elements", "seed")
             if getattr(args, k) is not None}
    axes = {k: v for k, v in given.items() if len(v) > 1}  # one value is fixed, several are a dimension
    first = {k: v[0] for k, v in given.items()}
    args.load = first.get("load")
    args.mass_error = first.get("mass_error", 0.10)
    args.elements = first.get("elements")
    args.trajectory = first.get("trajectory", "paper-circle")
    base = _run_spec(args, first["controller"], _load(args))
    if "seed" in first:
        base = replace(base, seed=first["seed"])
    output_directory(args.out)  # a usable directory, before any work
    gains = dict(args.gain or [])
    if not axes and not any(len(v) > 1 for v in gains.values()):
        axes = {"controller": given["controller"]}  # a sweep has at least one dimension
    ds = sweep(args.out, base, gains=gains, workers=args.workers, scheduler=args.scheduler,
               progress=not args.quiet, **axes)
    n_bad = int((ds["status"] != "ok").sum())
    print(f"wrote {args.out}/sweep.nc ({int(ds['status'].size)} cases, {n_bad} not ok) and each case in {args.out}/cases/")
    print(ds["max_dev_mm"].to_dataframe()["max_dev_mm"].unstack("axis").to_string())
    return 0


def cmd_linearize(args):
    from .linearization import linearize, plot_bode

    cfg = _load(args)
    lin = linearize(cfg, [args.x, args.y, args.z])
    freq, zeta = lin.poles()
    data = {
        "point_m": lin.point_m.tolist(),
        "load": cfg.payload.load_factor,
        "elements": cfg.fem.elements,
        "states": len(lin.state_names),
        "holding_torque_Nm": lin.tau0_Nm.tolist(),
        "free_drive_poles": [{"hz": float(f), "damping": float(z)} for f, z in zip(freq, zeta)],
        "locked_drive_modes_hz": [float(f) for f in lin.locked_drive_modes_hz],
    }
    written = []
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "linearization.json").write_text(json.dumps(data, indent=2) + "\n")
        np.savez(out / "statespace.npz", A=lin.A, B=lin.B, C=lin.C, D=lin.D, y0=lin.y0, q0=lin.q0,
                 state_names=np.array(lin.state_names), input_names=np.array(lin.input_names),
                 output_names=np.array(lin.output_names))
        plot_bode(lin, out / "bode.png")
        written = [f"{out}/linearization.json, statespace.npz, bode.png"]
    if args.json:
        print(json.dumps(data))
        return 0
    p = lin.point_m
    print(f"linearised at P = ({p[0]:g}, {p[1]:g}, {p[2]:g}) m, load {cfg.payload.load_factor:g}: "
          f"{len(lin.state_names)} states (3 drive angles + {len(lin.state_names) // 2 - 3} elastic coordinates, "
          f"and rates), holding torques " + ", ".join(f"{t:.3f}" for t in lin.tau0_Nm) + " N m")
    shown = args.poles
    print(f"free-drive poles (lowest {min(shown, len(freq))} of {len(freq)}; damping < 0: unstable):")
    for f, z in list(zip(freq, zeta))[:shown]:
        print(f"  {f:10.3f} Hz   damping {z:8.4f}")
    print("locked-drive natural frequencies (Hz): "
          + ", ".join(f"{f:.2f}" for f in lin.locked_drive_modes_hz[:shown]))
    for line in written:
        print(f"wrote {line}")
    return 0


def cmd_animate(args):
    from .animation import animate

    run = Path(args.run_dir)
    anim = animate(run, scale=args.scale)
    out = Path(args.out) if args.out else run / "animation.gif"
    written = anim.save(out, fps=args.fps)
    if written != out:
        print(f"ffmpeg not found: wrote a GIF instead of {out.name}")
    still = anim.still(written.with_suffix(".png"))
    print(f"wrote {written} ({len(anim.t_s)} frames) and {still}; elastic deflection magnified x{anim.scale:g} "
          f"(largest tip deflection {1e3 * anim.max_tip_deflection_m:.3g} mm)")
    return 0


def cmd_compare(args):
    from .experiments.compare import compare_experiment

    check_run_size(args.t_end, 1e-3, coordinate_count(_load_default()))
    out = _out_dir(args, ("compare.md",))
    (out / "figures").mkdir(exist_ok=True)
    text = compare_experiment(out, t_end_s=args.t_end, loads=tuple(args.loads), workers=args.workers)
    atomic_write(out / "compare.md", text)
    print(text)
    print(f"wrote {out}/compare.md and figures in {out}/figures")
    return EXIT_OK


def _load_default():
    from .config import default_config

    return default_config()


def cmd_spinup(args):
    from .spinup import plot_spinup, simulate_spinup

    res = simulate_spinup(final_rate_rad_s=args.omega_rad_s, ramp_s=args.ramp_s, t_end_s=args.t_end,
                          n_elements=args.elements, stiffening=not args.no_stiffening, step_s=args.step)
    out = _out_dir(args, ("timeseries.csv", "summary.json", "spinup.png"))
    res.save_csv(out / "timeseries.csv")
    plot_spinup([res], out / "spinup.png")
    k = int(np.argmax(np.abs(res.tip_transverse_m)))
    summary = {"benchmark": "spin-up beam, Kane, Ryan & Banerjee, J. Guidance 10(2), 1987",
               "final_rate_rad_s": args.omega_rad_s, "ramp_s": args.ramp_s, "t_end_s": float(res.t_s[-1]),
               "elements": args.elements, "step_s": args.step, "geometric_stiffening": res.stiffening,
               "peak_tip_transverse_m": float(res.tip_transverse_m[k]), "peak_at_s": float(res.t_s[k]),
               "final_tip_transverse_m": float(res.tip_transverse_m[-1]), "status": res.status}
    atomic_write(out / "summary.json", json_text(summary))
    print(f"tip transverse deflection: peak {1e3 * summary['peak_tip_transverse_m']:.1f} mm at "
          f"{summary['peak_at_s']:.2f} s, final {1e3 * summary['final_tip_transverse_m']:.1f} mm; {res.status}")
    print(f"wrote {out}/timeseries.csv, summary.json, spinup.png")
    if res.status != "ok":
        return EXIT_DIVERGED
    return 0


def cmd_paper(args):
    from .experiments.report import sections, write_report

    titles = [title for title, _ in sections(args.out, progress=False, fast=args.fast)]
    if args.only is not None and not any(args.only in t for t in titles):
        raise FlexrobotError(f"--only {args.only!r} matches no section (sections: {'; '.join(titles)})")
    out = _out_dir(args, ("report.md",))
    report = write_report(out, only=args.only, progress=not args.quiet, fast=args.fast, workers=args.workers)
    print(f"wrote {report}")
    return EXIT_OK


@functools.cache
def build_parser() -> argparse.ArgumentParser:
    """The ``flexrobot`` argument parser: one subcommand per command, each with a ``--help`` of its own (built once
    per process: parsing does not change it).

    Examples
    --------
    >>> args = build_parser().parse_args(["ik", "0.1", "0", "-0.7"])
    >>> args.command, args.x, args.z
    ('ik', 0.1, -0.7)
    """
    from .trajectories import TRAJECTORIES

    parser = _Parser(prog="flexrobot", description=(
        "Model, simulate and control the flexible 3-chain spatial parallel robot of the paper "
        "(FE beam links in a floating frame, closed kinematic loops, ASMNN control)."), epilog=EXIT_CODES_HELP)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("config", help="validate a robot configuration, or print the default one",
                       description="Validate a robot TOML file; --show prints it (the default robot if no --config).")
    _add_config(p)
    p.add_argument("--show", action="store_true", help="print the complete configuration as TOML")
    p.set_defaults(func=cmd_config)

    p = sub.add_parser("ik", help="inverse kinematics of a platform position",
                       description="Joint angles (rad) of the three chains for platform centre (X, Y, Z) in m, R_P = I.")
    p.add_argument("x", type=POSITION, help="X (m)")
    p.add_argument("y", type=POSITION, help="Y (m)")
    p.add_argument("z", type=POSITION, help="Z (m)")
    _add_config(p)
    p.add_argument("--json", action="store_true",
                   help='print {"theta": [[th11, th12, th13], ...]} in rad (rows: chains 1-3)')
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("modes", help="natural frequencies of one driven link (clamped at D, free tip)",
                       description="Bending, axial and torsion natural frequencies (Hz) of a driven link, FE model.")
    _add_config(p)
    p.add_argument("--elements", type=ELEMENTS, default=None, help="beam elements (default: config fem.elements)")
    p.add_argument("--axial-force-N", type=FORCE, default=0.0, metavar="P",
                   help="constant tip force along the link's axis (N, tension positive; the first bending frequency "
                        "falls to 0 at the Euler load -pi^2 EI/(4 L^2))")
    p.add_argument("--spin-rad-s", type=SPIN, default=0.0, metavar="W",
                   help="the clamp (hub) spins at W rad/s about an axis perpendicular to the link (rotating cantilever)")
    p.add_argument("--hub-radius-m", type=HUB_RADIUS, default=0.0, metavar="R",
                   help="distance of the clamp from the spin axis (m)")
    p.add_argument("--no-stiffening", action="store_true",
                   help="leave out the geometric (axial-force) stiffening: the linear floating-frame model")
    p.add_argument("--json", action="store_true",
                   help="print {bending_hz, axial_hz, torsion_hz, bending_in_plane_hz, bending_out_of_plane_hz, ...}")
    p.set_defaults(func=cmd_modes)

    p = sub.add_parser("dynamics", help="drive torques along a trajectory (prescribed drives)",
                       description=("The drives follow the rigid IK of the trajectory; the flexible (or rigid) robot "
                                    "is integrated and its drive torques and platform position are written."))
    _add_config(p)
    p.add_argument("--trajectory", default="smooth-circle", metavar="NAME|FILE",
                   help="desired trajectory: " + ", ".join(TRAJECTORIES) + ", or a .csv / .toml file (default smooth-circle)")
    p.add_argument("--t-end", type=T_END, default=3.5, help="simulated time in s (default 3.5)")
    p.add_argument("--elements", type=ELEMENTS, default=None, help="beam elements per driven link")
    p.add_argument("--modes", type=MODES, default=None,
                   help="Craig-Bampton modes per link (0 = full FE coordinates)")
    p.add_argument("--rigid", action="store_true", help="rigid driven links")
    p.add_argument("--load", type=LOAD, default=None,
                   help="payload as a multiple of the total link mass (paper: 0, 3, 5)")
    p.add_argument("--step", type=STEP, default=1e-3, help="time step in s (default 0.001)")
    p.add_argument("--engine", choices=["flexrobot", "exudyn"], default="flexrobot",
                   help="our model (default) or the independent Exudyn model")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, metavar="DIR", help=_out_help(RUN_FILES))
    p.set_defaults(func=cmd_dynamics)

    from .control.registry import CONTROLLER_NAMES

    p = sub.add_parser("simulate", help="closed-loop simulation of a controller on the flexible plant",
                       description=("Runs a controller (it knows only a nominal rigid model with mass errors and no "
                                    "payload) on the flexible plant (payload, friction, damping, sensor noise), "
                                    "along a trajectory; writes timeseries.csv, summary.json and plots."))
    _add_config(p)
    p.add_argument("--controller", required=True, choices=CONTROLLER_NAMES, metavar="NAME",
                   help="one of: " + ", ".join(CONTROLLER_NAMES))
    p.add_argument("--load", type=LOAD, default=None,
                   help="payload on the plant, x total link mass (paper: 0, 3, 5; default: the config's)")
    p.add_argument("--trajectory", default="paper-circle", metavar="NAME|FILE",
                   help="desired trajectory: " + ", ".join(TRAJECTORIES) + ", or a .csv / .toml file (default paper-circle)")
    p.add_argument("--t-end", type=T_END, default=3.5, help="simulated time in s (default 3.5)")
    p.add_argument("--mass-error", type=MASS_ERROR, default=0.10,
                   help="relative error of the nominal masses (default 0.10)")
    _add_loop_options(p)
    p.add_argument("--elements", type=ELEMENTS, default=None, help="beam elements per driven link of the plant")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("sweep", help="a parameter study: every combination of the given values, in parallel",
                       description=("Runs the Cartesian product of the comma-separated values (e.g. --controller "
                                    "pid-ff,ctc --load 0,3,5) once each, cached by case in OUT (a rerun computes only "
                                    "new cases), on all cores or a Dask cluster; writes OUT/sweep.nc (xarray: the "
                                    "swept parameters as dimensions) and each case's results in OUT/cases/."))
    _add_config(p)
    p.add_argument("--controller", required=True, type=_values(str), metavar="NAMES",
                   help="controllers, comma-separated, of: " + ", ".join(CONTROLLER_NAMES))
    p.add_argument("--load", type=_values(LOAD), default=None, help="payload factors, e.g. 0,3,5")
    p.add_argument("--mass-error", type=_values(MASS_ERROR), default=None, help="nominal mass errors, e.g. 0,0.1")
    p.add_argument("--trajectory", type=_values(str), default=None,
                   help="trajectories (names or files), comma-separated (default paper-circle)")
    p.add_argument("--elements", type=_values(ELEMENTS), default=None, help="beam elements per driven link")
    p.add_argument("--seed", type=_values(SEED), default=None, help="measurement-noise seeds")
    p.add_argument("--gain", type=_gain, action="append", metavar="NAME=V1,V2",
                   help="a controller parameter to sweep (repeatable), e.g. kp_Nm_rad=100,200")
    p.add_argument("--t-end", type=T_END, default=float(np.pi), help="simulated time in s (default pi)")
    p.add_argument("--workers", type=WORKERS, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a Dask scheduler (e.g. tcp://host:8786): run the cases on that cluster")
    _add_loop_options(p)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("linearize", help="state-space model of the robot about its equilibrium at a point",
                       description=("Linearises the flexible robot about its static equilibrium at platform centre "
                                    "(X, Y, Z) in m, in minimal coordinates (drive angles + elastic coordinates). "
                                    "Prints the free-drive poles (Hz, damping ratio) and the natural frequencies "
                                    "with the drives locked; --out writes them as JSON, the matrices (A, B, C, D "
                                    "with names) as statespace.npz and a Bode plot drive torque -> platform "
                                    "position per axis."))
    p.add_argument("x", type=POSITION, help="X (m)")
    p.add_argument("y", type=POSITION, help="Y (m)")
    p.add_argument("z", type=POSITION, help="Z (m)")
    _add_config(p)
    p.add_argument("--load", type=LOAD, default=None,
                   help="payload as a multiple of the total link mass (paper: 0, 3, 5)")
    p.add_argument("--elements", type=ELEMENTS, default=None, help="beam elements per driven link")
    p.add_argument("--poles", type=COUNT, default=12, help="poles and modes to print (default 12)")
    p.add_argument("--json", action="store_true",
                   help="print {point_m, load, free_drive_poles: [{hz, damping}], locked_drive_modes_hz, ...}")
    p.add_argument("--out", default=None, metavar="DIR", help="write linearization.json, statespace.npz, bode.png")
    p.set_defaults(func=cmd_linearize)

    p = sub.add_parser("animate", help="3D animation of a run with the driven links drawn deformed",
                       description=("Draws a run of `flexrobot dynamics` or `simulate` (its states.npz and "
                                    "config.toml): base, chains with the driven links deformed by the beam "
                                    "elements' shape functions (deflection magnified, the factor on the figure), "
                                    "platform, desired and actual path. Writes an animated GIF (MP4 if FILE ends "
                                    "in .mp4 and ffmpeg is installed) and a still PNG of the largest deflection."))
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run's output directory")
    p.add_argument("--scale", type=SCALE, default=None,
                   help="magnification of the elastic deflection (default: a round factor that draws the "
                        "largest tip deflection as 8 %% of the link length)")
    p.add_argument("--fps", type=FPS, default=20.0, help="frames per second of the file (default 20)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="animation file (.gif, or .mp4 with ffmpeg; default RUN_DIR/animation.gif)")
    p.set_defaults(func=cmd_animate)

    p = sub.add_parser("compare", help="our model against the independent Exudyn model",
                       description=("Smooth-start circle, prescribed drives, rigid and flexible (with geometric "
                                    "stiffening, and without it for comparison), for each load: drive torques and "
                                    "platform deviation of both engines overlaid, a table of their differences "
                                    "against the tolerances, and a mesh study on both sides."))
    p.add_argument("--t-end", type=T_END, default=3.5, help="simulated time in s (default 3.5)")
    p.add_argument("--loads", type=LOAD, nargs="+", default=[0.0, 3.0, 5.0], help="payload factors (default 0 3 5)")
    p.add_argument("--workers", type=WORKERS, default=None, metavar="N",
                   help="worker processes of the runs (default: all cores; 1: in this process)")
    p.add_argument("--out", required=True, metavar="DIR", help=_out_help(("compare.md",)))
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("spinup", help="the spin-up beam benchmark of geometric stiffening (Kane, Ryan & Banerjee 1987)",
                       description=("An 8 m beam on a hub whose rate rises smoothly from 0 to OMEGA in RAMP s (their "
                                    "law), hub angle prescribed; writes the tip displacement in the rotating frame "
                                    "(timeseries.csv: t_s, hub_angle_rad, tip_axial_m, tip_transverse_m), "
                                    "summary.json and spinup.png. Without stiffening the beam diverges once OMEGA "
                                    "exceeds its first bending frequency (2.9 rad/s): exit code 3, samples kept."))
    p.add_argument("--omega-rad-s", type=OMEGA, default=4.0, help="final hub rate (rad/s, default 4)")
    p.add_argument("--ramp-s", type=T_END, default=15.0, help="duration of the spin-up (s, default 15)")
    p.add_argument("--t-end", type=T_END, default=20.0, help="simulated time (s, default 20)")
    p.add_argument("--elements", type=ELEMENTS, default=10, help="beam elements (default 10)")
    p.add_argument("--step", type=number_type(Range(1e-6, 0.1, "s")), default=5e-3, help="time step (s, default 0.005)")
    p.add_argument("--no-stiffening", action="store_true", help="the linear floating-frame model (diverges)")
    p.add_argument("--out", required=True, metavar="DIR", help=_out_help(("timeseries.csv", "summary.json", "spinup.png")))
    p.set_defaults(func=cmd_spinup)

    p = sub.add_parser("paper", help="reproduce the paper's experiments and write a Markdown report",
                       description="Runs every experiment of the paper (model, control, cross-check) and writes "
                                   "OUT/report.md with its figures in OUT/figures.")
    p.add_argument("--out", default="results/paper", metavar="DIR",
                   help=_out_help(("report.md",)) + " (default results/paper)")
    p.add_argument("--only", default=None, metavar="TEXT", help="run only the sections whose title contains TEXT")
    p.add_argument("--fast", action="store_true",
                   help="the fast configuration: every section with runs of milliseconds, one load, a few "
                        "controllers (about a minute; the numbers mean nothing)")
    p.add_argument("--workers", type=WORKERS, default=None, metavar="N",
                   help="worker processes of the closed-loop sweeps (default: all cores)")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    p.set_defaults(func=cmd_paper)
    return parser


def main(argv=None) -> int:
    """Run ``flexrobot`` with ``argv`` (default: the command line); return the exit code (see the module).

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``flexrobot``; None reads ``sys.argv``.

    Examples
    --------
    >>> main(["ik", "0.1", "0", "-0.7"])
    chain 1: theta_1, theta_2, theta_3 =    4.3408,   36.6144,    0.0000 deg
    chain 2: theta_1, theta_2, theta_3 =   20.6235,   32.3143,   -6.2146 deg
    chain 3: theta_1, theta_2, theta_3 =   20.6235,   32.3143,    6.2146 deg
    condition number of d(theta_1)/dP: 1.645
    0
    >>> main(["ik", "0", "0", "-2"])   # bad input: one line on stderr, exit code 2
    2
    """
    with interrupt.handling_signals():
        try:
            parser = build_parser()
            try:
                args = parser.parse_args(argv)
            except SystemExit as exit_:  # --help (0) or a bad argument (2, one line printed)
                return exit_.code if isinstance(exit_.code, int) else EXIT_USER_ERROR
            # one BLAS thread: the model's dense solves are small (n <= a few hundred), where a second thread
            # costs more than it gives (a static equilibrium at 16 elements: 26x slower with 2 threads on a
            # loaded 2-core machine, docs/performance.md); the parallelism is the worker processes'
            with threadpool_limits(limits=1, user_api="blas"):
                code = args.func(args)
            sys.stdout.flush()
            return code
        except Interrupted as err:
            _say(f"{err}: stopped before any result was written")
            return _exit_code(err)
        except SimulationError as err:
            _say(f"simulation stopped: {err}")
            return EXIT_DIVERGED
        except FlexrobotError as err:
            _say(f"error: {err}")
            return EXIT_USER_ERROR
        except OSError as err:  # e.g. stdout on a full disk or a closed pipe
            _stdout_to_devnull()
            _say(f"error: {OutputError(f'cannot write the output: {err.strerror or err}')}")
            return EXIT_USER_ERROR


def _stdout_to_devnull():
    """After a failed write to stdout, point it at /dev/null so that the exit's flush does not fail again."""
    with contextlib.suppress(OSError, ValueError, AttributeError, Exception):
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())


if __name__ == "__main__":
    sys.exit(main())
