"""The closed loop on the flexible plant: real-time factor, cost per control period, the whole `simulate` command.

For each controller (default ``ctc``, ``asmnn`` and ``asmnn-plus``) on the default case of ``flexrobot simulate`` (flexible
plant, 4 beam elements, unloaded, paper circle, 1 kHz control, h = 1 ms): the set-up (building the run:
reference and tau_0 tables, pretraining for asmnn), then the same test run on the two loops of
:mod:`flexrobot.simulation`, ``--repeat`` times each, alternating, medians of CPU and wall time:

* the **compiled** loop (what ``Run.run`` takes for these controllers): split into the tables it builds
  before the run (``_compiled_parts``: the reference, tau_0, M0 and noise tables), the compiled kernel
  (``_loop_kernel``: plant steps, sensors, law, log, envelope) and the rest (P_d, the plant's reset and the
  reference's batch before the run, the results and their figures after it);
* the **Python** loop (forced by ``simulation._compiled_parts`` returning None), split per control period into
  controller, plant (advance, measure, outputs) and sensors, timed by wrapping those methods (the wrappers'
  own cost, ~1 us per call, is in "loop rest").

The two runs' results are compared (max |tau difference|, max |P difference|). Before them the nominal model's
cost per sample in a batch and one call per sample; last the whole command ``flexrobot simulate --controller
asmnn --t-end 3.5`` as a subprocess (numba cache warm). Prints figures, asserts nothing. BLAS on one thread.

    python benchmarks/bench_closed_loop.py [--t-end 3.5] [--controllers ctc asmnn asmnn-plus] [--repeat 3] [--no-command]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from flexrobot import sensors as sensors_module  # noqa: E402
from flexrobot import simulation  # noqa: E402
from flexrobot.runs import Run, RunSpec  # noqa: E402
from flexrobot.stepper import advance_held  # noqa: E402
from numba import njit  # noqa: E402


class Clock:
    """CPU seconds and calls spent in wrapped methods, per name."""

    def __init__(self):
        self.cpu, self.calls = {}, {}

    def wrap(self, name, func):
        def timed(*args, **kwargs):
            c0 = time.process_time()
            try:
                return func(*args, **kwargs)
            finally:
                self.cpu[name] = self.cpu.get(name, 0.0) + time.process_time() - c0
                self.calls[name] = self.calls.get(name, 0) + 1
        return timed


@njit(cache=True)
def _replay(args, taus, steps):
    """The plant's compiled steps alone, period by period, with the logged torques held (as in the loop)."""
    held = np.empty((1, 3))
    for k in range(taus.shape[0]):
        held[0] = taus[k]
        if advance_held(args, k * steps, held, steps) != 0:
            return k
    return taus.shape[0]


def plant_alone(run, res, repeat):
    """CPU us per period of the plant's steps alone along the run's logged torques (median of ``repeat``)."""
    plant = run.plant
    cpus = []
    for _ in range(repeat):
        plant.reset(run.trajectory.position(0.0))
        compiled = plant.compiled(1.0 / run.controller.control_rate_hz)
        c0 = time.process_time()
        done = _replay(compiled.step, np.ascontiguousarray(res.tau_Nm), compiled.steps_per_period)
        cpus.append(time.process_time() - c0)
    return 1e6 * float(np.median(cpus)) / max(done, 1)


def python_run(run, clock):
    """The test run on the Python loop, its methods wrapped by ``clock``."""
    plant, controller = run.plant, run.controller
    saved = {name: getattr(plant, name) for name in ("advance", "measure", "outputs")}
    for name, method in saved.items():
        setattr(plant, name, clock.wrap(f"plant.{name}", method))
    controller.torque = clock.wrap("controller.torque", controller.torque)
    read, parts = sensors_module.Sensors.read, simulation._compiled_parts
    sensors_module.Sensors.read = clock.wrap("sensors.read", read)
    simulation._compiled_parts = lambda *args: None
    try:
        return run.run()
    finally:
        sensors_module.Sensors.read, simulation._compiled_parts = read, parts
        for name in saved:
            delattr(plant, name)
        del controller.torque


def compiled_run(run, clock):
    """The test run on the compiled loop, its tables and its kernel timed by ``clock``."""
    parts, kernel = simulation._compiled_parts, simulation._loop_kernel
    simulation._compiled_parts = clock.wrap("tables (_compiled_parts)", parts)
    simulation._loop_kernel = clock.wrap("kernel (_loop_kernel)", kernel)
    try:
        return run.run()
    finally:
        simulation._compiled_parts, simulation._loop_kernel = parts, kernel


def one(controller, t_end_s, repeat=3, quiet=False):
    spec = RunSpec(controller=controller, t_end_s=t_end_s)
    c0, w0 = time.process_time(), time.perf_counter()
    run = Run(spec)
    setup_cpu, setup_wall = time.process_time() - c0, time.perf_counter() - w0
    timings = {"compiled": [], "python": []}
    results = {}
    for _ in range(repeat):
        for path, runner in (("compiled", compiled_run), ("python", python_run)):
            clock = Clock()
            it0 = run.plant.stepper.iterations if hasattr(run.plant, "stepper") else 0
            c0, w0 = time.process_time(), time.perf_counter()
            res = runner(run, clock)
            timings[path].append((time.process_time() - c0, time.perf_counter() - w0, clock))
            results[path] = res
            assert res.info["loop"] == path, res.info["loop"]
    if quiet:
        return results
    res = results["compiled"]
    n = len(res.t_s)
    summary = res.summary()
    dev = ", ".join(f"{a} {summary['max_dev_mm'][a]:.6f}" for a in "xyz")
    rms = ", ".join(f"{x:.6f}" for x in summary["rms_torque_Nm"])
    stepper = getattr(run.plant, "stepper", None)
    newton = "" if stepper is None else (f"; plant: {stepper.iterations / max(1, n):.2f} Newton iterations and "
                                         f"{stepper.factorizations / max(1, n):.3f} factorisations per step")
    same_tau = float(np.abs(results["compiled"].tau_Nm - results["python"].tau_Nm).max())
    same_p = float(np.abs(results["compiled"].p_m - results["python"].p_m).max())
    print(f"\n{controller}: {t_end_s:g} s, {n} control periods, status {res.info['status']}{newton}")
    print(f"  max |p - p_d| (mm): {dev}; RMS torque (N m): {rms}")
    print(f"  compiled against Python loop: max |tau difference| {same_tau:.3g} N m, max |P difference| {same_p:.3g} m")
    print(f"  set-up (Run(spec): tables{', pretraining' if controller.startswith('asmnn') else ''}): "
          f"{setup_cpu:.2f} s CPU, {setup_wall:.2f} s wall")
    for path in ("compiled", "python"):
        rows = timings[path]
        cpu = float(np.median([r[0] for r in rows]))
        wall = float(np.median([r[1] for r in rows]))
        print(f"  {path} loop, test run (median of {len(rows)}): {cpu:.3f} s CPU, {wall:.3f} s wall; real-time factor "
              f"{t_end_s / cpu:.2f} (CPU), {t_end_s / wall:.2f} (wall); {1e6 * cpu / n:.1f} us CPU per period")
        names = sorted({name for r in rows for name in r[2].cpu})
        order = ("tables (_compiled_parts)", "kernel (_loop_kernel)", "controller.torque", "sensors.read",
                 "plant.measure", "plant.outputs", "plant.advance")
        total = 0.0
        for name in [o for o in order if o in names]:
            us = float(np.median([1e6 * r[2].cpu.get(name, 0.0) / n for r in rows]))
            total += us
            print(f"    {name:26s} {us:8.1f} us / period")
        rest = "the reset, P_d, results and figures" if path == "compiled" else "logging, envelope, results"
        print(f"    {'rest':26s} {1e6 * cpu / n - total:8.1f} us / period  ({rest})")
        if path == "compiled" and hasattr(run.plant, "compiled"):
            print(f"    of the kernel, the plant's steps alone (replayed with the logged torques): "
                  f"{plant_alone(run, res, len(rows)):.1f} us / period")
    return results


def nominal(repeat=3):
    """The nominal (rigid) model's torques and reduced inertia: 6000 drive states (the pretraining's size) in one
    batch call, and 300 consecutive ones one call each (forward kinematics warm-started); CPU us per sample,
    best of ``repeat``."""
    import numpy as np

    from flexrobot.config import default_config
    from flexrobot.inverse_dynamics import RigidModel
    from flexrobot.kinematics import Kinematics
    from flexrobot.trajectories import smooth_circle

    cfg = default_config().with_load(3)
    kin, tr = Kinematics(cfg), smooth_circle()
    st = [tr.state(t) for t in np.linspace(0.0, 6.0, 6000)]
    p, pd, pdd = (np.array([s[j] for s in st]) for j in range(3))
    th, thd, thdd = (x[:, :, 0] for x in kin.joint_states(p, pd, pdd))
    model = RigidModel(cfg)
    model.torques_batch(th[:10], thd[:10], thdd[:10])  # compile / warm up
    batch, one = [], []
    for _ in range(repeat):
        c0 = time.process_time()
        model.torques_batch(th, thd, thdd)
        batch.append((time.process_time() - c0) / len(th))
        c0 = time.process_time()
        for a, b, c in zip(th[:300], thd[:300], thdd[:300]):
            model.torques(a, b, c)
        one.append((time.process_time() - c0) / 300)
    print(f"\nnominal model (rigid, 3x payload), torques and reduced inertia: batch of 6000 {1e6 * min(batch):.1f} us "
          f"per sample, one sample per call {1e6 * min(one):.1f} us (CPU)")


def command(t_end_s):
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "flexrobot.cli", "simulate", "--controller", "asmnn", "--t-end", f"{t_end_s:g}",
               "--quiet", "--out", out]
        w0 = time.perf_counter()
        ru0 = os.times()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        ru1 = os.times()
        wall = time.perf_counter() - w0
        cpu = (ru1.children_user - ru0.children_user) + (ru1.children_system - ru0.children_system)
    print(f"\nwhole command `flexrobot simulate --controller asmnn --t-end {t_end_s:g}`: {wall:.2f} s wall, "
          f"{cpu:.2f} s CPU (user + system)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=3.5)
    ap.add_argument("--controllers", nargs="+", default=["ctc", "asmnn", "asmnn-plus"])
    ap.add_argument("--repeat", type=int, default=3, help="runs of each loop (medians)")
    ap.add_argument("--no-command", action="store_true", help="skip the whole-command timing")
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.2f} (on {os.cpu_count()} cores)")
    one("ctc", 0.05, repeat=1, quiet=True)  # warm-up: numba cache, imports
    nominal()
    for c in args.controllers:
        one(c, args.t_end, args.repeat)
    if not args.no_command:
        command(args.t_end)
    print(f"\nload average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
