"""Where a compiled step goes: the parts of one generalized-alpha step, each alone in a compiled loop.

Prints (asserts nothing) CPU microseconds per call (``time.process_time`` over ``--calls`` calls in one numba
loop, the minimum of ``--repeat`` such loops, one core) at a real state (the prescribed-drive circle after
0.2 s, h = 1 ms, unloaded) for the models of ``bench_dynamics.CASES`` (rigid, full FE 2 / 4 / 8 / 16 elements,
Craig-Bampton 2 / 4 modes on 4 elements and 4 modes on 2): the model's evaluation of M, F, Phi, Phi_q (``system._evaluate_kernel``), the iteration matrix's
tangent K_t, C_t (``system.tangent_stiffness_damping_kernel``, once per factorisation), one Newton correction
(``stepper._correct``: residual and structured solve), and a whole step (``Stepper.advance`` over 300 steps),
with the Newton iterations and factorisations per step:

    .venv/bin/python benchmarks/bench_step_parts.py [--calls 3000] [--repeat 3]
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from flexrobot.config import default_config  # noqa: E402
from flexrobot.dynamics import PrescribedDriveRun  # noqa: E402
from flexrobot.stepper import Stepper, _correct  # noqa: E402
from flexrobot.system import _evaluate_kernel, tangent_stiffness_damping_kernel  # noqa: E402
from flexrobot.trajectories import smooth_circle  # noqa: E402

from bench_dynamics import CASES  # noqa: E402  (label, elements, modes, rigid: the same models as make bench)

STEPS = 300


@njit
def _evaluations(kd, q, v, tau, mass, force, phi, phi_q, scalars, n):
    geo, rods, pair_ptr, pair_col, pair_val, gs_nz, m_ee, kc_ptr, kc_col, kc_val, evecs, par = kd
    for _ in range(n):
        _evaluate_kernel(geo, rods, pair_ptr, pair_col, pair_val, gs_nz, m_ee, kc_ptr, kc_col, kc_val, evecs, par,
                         q, v, tau, True, True, mass, force, phi, phi_q, scalars)


@njit
def _tangents(kd, q, v, tk, tc, n):
    for _ in range(n):
        tangent_stiffness_damping_kernel(kd[7], kd[8], kd[9], kd[10], kd[5], kd[11], q, v, tk, tc)


@njit
def _corrections(args, n):
    (mass, force, phi, phi_q, bounds, heads, ee_ptr, ee_col, dense, hf, u_ptr, u_col, touch, wt, sf, lu, piv,
     beta_p, gamma_p, q, v, acc, lam, sol, out) = args
    q0, v0, a0, l0 = q.copy(), v.copy(), acc.copy(), lam.copy()
    for _ in range(n):  # each from the same iterate
        q[:] = q0
        v[:] = v0
        acc[:] = a0
        lam[:] = l0
        _correct(mass, force, phi, phi_q, bounds, heads, ee_ptr, ee_col, dense, hf, u_ptr, u_col, touch, wt, sf, lu,
                 piv, beta_p, gamma_p, q, v, acc, lam, sol, out)


def _cpu_us(fn, calls, repeat):
    fn(2)  # compile
    best = np.inf
    for _ in range(repeat):
        c0 = time.process_time()
        fn(calls)
        best = min(best, time.process_time() - c0)
    return 1e6 * best / calls


def parts(label, elements, modes, rigid, calls, repeat):
    cfg = default_config().with_fem(elements=elements, modes=modes)
    run = PrescribedDriveRun(cfg, smooth_circle(), 0.5, rigid=rigid)
    s0 = run.initial_state()
    st = Stepper(run.model, 1e-3, drive_angles=run.drive.table[:, 0, :])
    state = st.state_arrays(s0)
    st.advance(state, 200)
    kd, q, v, tau = st._kd, state.q.copy(), state.v.copy(), np.zeros(3)
    evaluation = _cpu_us(lambda n: _evaluations(kd, q, v, tau, st._mass, st._force, st._phi, st._phi_q, st._scalars, n),
                         calls, repeat)
    tangent = _cpu_us(lambda n: _tangents(kd, q, v, st._tk, st._tc, n), calls, repeat)
    work = [w.copy() for w in st._work]
    args = (st._mass, st._force, st._phi, st._phi_q, st._bounds, st._heads, st._ee_ptr, st._ee_col, st._flags[1] == 1,
            st._hf, st._u_ptr, st._u_col, st._touch, st._wt, st._sf, st._lu, st._piv, st._coef[5], st._coef[6],
            *work, np.zeros(5))
    correction = _cpu_us(lambda n: _corrections(args, n), calls, repeat)

    def steps(n_rep):
        for _ in range(n_rep):
            s = Stepper(run.model, 1e-3, drive_angles=run.drive.table[:, 0, :])
            s.advance(s.state_arrays(s0), STEPS)
        return s

    step = _cpu_us(steps, 1, repeat) / STEPS
    s = steps(1)
    print(f"| {label} | {run.model.n_coordinates} | {evaluation:.2f} | {tangent:.2f} | {correction:.2f} | {step:.1f} | "
          f"{s.iterations / STEPS:.2f} | {s.factorizations / STEPS:.3f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=3000, help="calls per timed loop")
    ap.add_argument("--repeat", type=int, default=3, help="timed loops per part (the minimum is reported)")
    args = ap.parse_args()
    print(f"load average at start {os.getloadavg()[0]:.2f}\n")
    print("| model | coordinates | evaluation us | tangent us | correction us | step us (300 steps, from rest) "
          "| Newton it. / step | factorisations / step |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for case in CASES:
        parts(*case, args.calls, args.repeat)
    print(f"\nload average at end {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
