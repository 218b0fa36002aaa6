"""Throughput of ``flexrobot/FlexRobot-v0`` and of batched plants (1 step = one 1 ms control period).

1. The plants alone: plant-steps per second of a :class:`~flexrobot.batch.PlantBatch` of N plants (one compiled call
   per control period for all N) against N separate ``RobotPlant.advance`` calls, N = 1, 2, 4, 8, 16 (3x payload,
   holding torques plus a different 2 N m sinusoid per plant; the same trajectories, checked bit for bit).
2. The environment: steps per second of one ``FlexRobotEnv`` (direct torques, and a residual on ``ctc``), then of N
   environments as ``FlexRobotVectorEnv`` (the batch), ``gymnasium.vector.SyncVectorEnv`` and ``AsyncVectorEnv``
   (one process per environment, up to ``--async-max``).
3. ``--prange``: the batch's loop over the plants with ``numba.prange`` (a kernel defined here, not in the package)
   against the package's sequential loop, same results checked.

CPU time of this process (for AsyncVectorEnv: wall only, its work is in the child processes), wall time, medians of
``--repeat``; BLAS on one thread; the load average is printed before and after. Prints figures, asserts nothing.

    python benchmarks/bench_env.py [--plants 1 2 4 8 16] [--periods 200] [--steps 300] [--repeat 3] [--prange]
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import flexrobot.envs  # noqa: E402, F401
from flexrobot.batch import PlantBatch  # noqa: E402
from flexrobot.config import default_config  # noqa: E402
from flexrobot.dynamics import RobotPlant  # noqa: E402
from flexrobot.envs import ENV_ID, FlexRobotEnv, FlexRobotVectorEnv  # noqa: E402

PERIOD_S = 1e-3
P0_M = np.array([0.1, 0.0, -0.7])
#: the environments' case: 3.5 s episodes, the smooth circle, no payload (the single env's default)
ENV_OPTIONS = {"episode_s": 3.5}


def timed(func, repeat, setup=lambda: None):
    """Median (CPU s, wall s) of ``repeat`` calls of ``func(setup())`` (``setup`` not timed), and its last value."""
    cpu, wall = [], []
    for _ in range(repeat):
        arg = setup()
        c0, w0 = time.process_time(), time.perf_counter()
        value = func(arg)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(cpu), statistics.median(wall), value


def torques(hold, k):
    """Holding torques plus a different 2 N m sinusoid per plant (N m)."""
    return hold + 2.0 * np.sin(20.0 * k * PERIOD_S + np.arange(len(hold)))[:, None]


def plants_section(sizes, periods, repeat):
    config = default_config().with_load(3.0)
    template = RobotPlant(config, P0_M)
    hold1 = template.holding_torques
    print(f"1. plants alone: 3x payload, 4 elements, {periods} control periods of 1 ms, plant-steps/s "
          f"(CPU; wall in brackets), medians of {repeat}")
    print("   N | PlantBatch.advance | N x RobotPlant.advance | ratio (CPU) | same bits")
    for n in sizes:
        hold = np.tile(hold1, (n, 1))

        def batch_run(batch):
            for k in range(periods):
                batch.advance(PERIOD_S, torques(hold, k))
            return batch.q.copy()

        def separate_run(plants):
            for k in range(periods):
                tau = torques(hold, k)
                for i, plant in enumerate(plants):
                    plant.advance(plant.t + PERIOD_S, tau[i])
            return np.array([p.state.q for p in plants])

        def fresh_plants():
            template.reset(P0_M)  # the same equilibrium again (cached), a fresh stepper
            return [RobotPlant(config, P0_M, kinematics=template.kin) for _ in range(n)]

        batch_run(PlantBatch([template] * n))  # compile / load the cached kernels (both paths)
        separate_run(fresh_plants())
        cb, wb, qb = timed(batch_run, repeat, lambda: PlantBatch([template] * n))
        cs, ws, qs = timed(separate_run, repeat, fresh_plants)
        steps = n * periods
        print(f"  {n:2d} | {steps / cb:8.0f} ({steps / wb:6.0f}) | {steps / cs:8.0f} ({steps / ws:6.0f}) | "
              f"{cs / cb:5.2f} | {bool((qb == qs).all())}")


def overhead_section(sizes, calls=2000):
    """The cost of a call that takes no step: Python, numba's dispatch (the arguments' types), the loop."""
    import timeit

    template = RobotPlant(default_config(), P0_M)
    hold = template.holding_torques
    template.advance(template.t, hold)
    alone = min(timeit.repeat(lambda: template.advance(template.t, hold), number=calls, repeat=5)) / calls
    line = ", ".join(f"N = {n}: {1e6 * min(timeit.repeat(lambda: b.advance(0.0, tau), number=calls, repeat=5)) / calls:.1f}"
                     for n in sizes for b, tau in [(PlantBatch([template] * n), np.zeros((n, 3)))])
    print(f"   a call of no step (us, wall, best of 5): RobotPlant.advance {1e6 * alone:.1f}; PlantBatch.advance {line}")


def single(steps, **kwargs):
    env = gym.make(ENV_ID, **ENV_OPTIONS, **kwargs)
    _, info = env.reset(seed=0)
    direct = "base_controller" not in kwargs
    hold = info["privileged"]["holding_torque_Nm"] / env.unwrapped.torque_scale_Nm if direct else np.zeros(3)
    env.step(hold)  # compile / warm up
    c0, w0 = time.process_time(), time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(hold)
        if terminated or truncated:
            env.reset()
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    reset_cpu, _, _ = timed(lambda _: env.reset(seed=1), 3)
    env.close()
    return steps / cpu, steps / wall, reset_cpu


def _make():
    return FlexRobotEnv(**ENV_OPTIONS)


def vector(kind, n, steps, repeat):
    """(env-steps/s CPU, env-steps/s wall) of ``steps`` vector steps of N environments (medians of ``repeat``)."""
    if kind == "batch":
        envs = FlexRobotVectorEnv(n, **ENV_OPTIONS)
    elif kind == "sync":
        envs = gym.vector.SyncVectorEnv([_make] * n)
    else:
        envs = gym.vector.AsyncVectorEnv([_make] * n)
    _, info = envs.reset(seed=0)
    hold = (info["privileged"]["holding_torque_Nm"] / 200.0).astype(np.float32)  # the default direct torque scale
    envs.step(hold)

    def run(_):
        for _ in range(steps):
            envs.step(hold)

    cpu, wall, _ = timed(run, repeat)
    envs.close()
    return n * steps / cpu, n * steps / wall


def env_section(sizes, steps, repeat, async_max):
    print(f"2. environment {ENV_ID}, smooth circle, unloaded, 1 kHz control; env-steps/s (CPU; wall in brackets)")
    c, w, r = single(steps * 4)
    print(f"   single env, direct torques:   {c:7.0f} ({w:6.0f}); a reset {1e3 * r:.0f} ms CPU (median of 3)")
    c, w, r = single(steps, base_controller="ctc")
    print(f"   single env, residual on ctc:  {c:7.0f} ({w:6.0f}); a reset {1e3 * r:.0f} ms CPU (median of 3)")
    print(f"   N | FlexRobotVectorEnv | SyncVectorEnv | AsyncVectorEnv (wall) | ratio batch / sync (CPU)   "
          f"[{steps} vector steps, medians of {repeat}]")
    for n in sizes:
        bc, bw = vector("batch", n, steps, repeat)
        sc, sw = vector("sync", n, steps, repeat)
        asy = f"{vector('async', n, steps, 1)[1]:8.0f}" if n <= async_max else "       -"
        print(f"  {n:2d} | {bc:8.0f} ({bw:6.0f}) | {sc:8.0f} ({sw:6.0f}) | {asy} | {bc / sc:5.2f}")


def prange_section(sizes, periods, repeat):
    from numba import njit, prange

    from flexrobot.batch import _advance_batch
    from flexrobot.stepper import _OK, _advance

    @njit(parallel=True)
    def advance_parallel(shared, own, tau, n_steps, active, k, status):
        kd, drive, drive_index, coef, tol, max_iter, bounds, heads, ee_ptr, ee_col, log_q, log_lam, refresh_tol = shared
        (q, v, acc, a, lam, mass, force, phi, phi_q, scalars, tk, tc, hf, hw, hprev, touch, wt, sf, u_ptr, u_col, lu,
         piv, flags, q1, v1, acc1, lam1, sol, last, counters, axial, axial_now) = own
        for p in prange(q.shape[0]):
            if active[p] and status[p] == _OK:
                counters[p, 2] = 0
                status[p] = _advance(kd, drive, drive_index, k[p], tau[p], n_steps, coef, tol, max_iter, q[p], v[p],
                                     acc[p], a[p], lam[p], mass[p], force[p], phi[p], phi_q[p], scalars[p], tk[p],
                                     tc[p], bounds, heads, ee_ptr, ee_col, hf[p], hw[p], hprev[p], touch[p], wt[p],
                                     sf[p], u_ptr[p], u_col[p], lu[p], piv[p], flags[p], q1[p], v1[p], acc1[p],
                                     lam1[p], sol[p], last[p], 0, log_q, log_lam, counters[p], axial[p], axial_now[p],
                                     refresh_tol)
                k[p] += counters[p, 2]

    import numba

    template = RobotPlant(default_config().with_load(3.0), P0_M)
    print(f"3. the batch's loop over the plants with numba.prange ({numba.config.THREADING_LAYER} threading layer "
          f"requested, {numba.get_num_threads()} threads), plant-steps/s (CPU; wall)")
    print("   N | sequential (the package's) | prange | ratio (wall) | same bits")
    for n in sizes:
        hold = np.tile(template.holding_torques, (n, 1))

        def run(kernel, batch):
            for k in range(periods):
                batch._held[:, 0, :] = torques(hold, k)
                kernel(batch._shared, batch._own, batch._held, 1, batch._all, batch._k, batch._status)
            return batch.q.copy()

        def fresh():
            return PlantBatch([template] * n)

        run(advance_parallel, fresh())
        cs, ws, qs = timed(lambda b: run(_advance_batch, b), repeat, fresh)
        cp, wp, qp = timed(lambda b: run(advance_parallel, b), repeat, fresh)
        steps = n * periods
        print(f"  {n:2d} | {steps / cs:8.0f} ({steps / ws:6.0f}) | {steps / cp:8.0f} ({steps / wp:6.0f}) | "
              f"{ws / wp:5.2f} | {bool((qs == qp).all())}")
    print(f"   threading layer used: {numba.threading_layer()}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", type=int, nargs="+", default=[1, 2, 4, 8, 16], help="batch sizes N")
    ap.add_argument("--periods", type=int, default=200, help="control periods per plant run (section 1)")
    ap.add_argument("--steps", type=int, default=300, help="vector steps per run (section 2)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--async-max", type=int, default=4, help="largest N for AsyncVectorEnv (one process each)")
    ap.add_argument("--prange", action="store_true", help="section 3: the plant loop with numba.prange")
    ap.add_argument("--no-env", action="store_true", help="skip section 2")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()}, {os.cpu_count()} cores")
    plants_section(args.plants, args.periods, args.repeat)
    overhead_section(args.plants)
    if not args.no_env:
        env_section(args.plants, args.steps, args.repeat, args.async_max)
    if args.prange:
        prange_section(args.plants, args.periods, args.repeat)
    print(f"load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
