"""Benchmark of the fast engine, timed against baselines in the same process (machines
here are shared and noisy: read the ratios, not only the absolute numbers).

    .venv/bin/python benchmarks/engine_bench.py [--runs 1000] [--duration 100] [--repeats 5]

Prints one JSON object:

* ``run_steps_per_s``: 1000 PDD S4 runs x 100 s at dt = 1e-3 s, laid out as 100
  parameter sets x 10 seeds (common random numbers: each seed's road drawn once and
  shared by every set), and ``..._seeds``: 1 set x 1000 seeds (road drawing included);
* ratios to a scalar numpy RK4 loop and to ``scipy.integrate.solve_ivp`` (RK45, same
  model and law, same process);
* ``roofline``: the flops of one PDD RK4 step of S4 (counted from the kernel's
  sparsity pattern: 2 per multiply-add), the machine's achievable rate measured with a
  compiled kernel of the same shape (straight-line RK4 of the same nonzeros, no law,
  no metrics) and the engine's fraction of it;
* first-call cost with an empty and with a filled cache, and peak memory.

Every rate is the median of ``--repeats`` runs, with min and max.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc

import numba
import numpy as np
from scipy.integrate import solve_ivp
from timing import stats

from isdref import controllers, engine, quartercar
from isdref.road import Road

DT = 1e-3




def _rhs_numpy(car):
    """The engine's right-hand side written plainly in numpy (one run)."""
    pk = engine.pack([car])
    A, br, bu, Cm = pk.A[0], pk.br[0], pk.bu[0], pk.Cm[0]
    dr, du = pk.dr[0], pk.du[0]
    ctrl = controllers.for_car("pdd", car)

    def f(x, zr):
        a0 = A @ x + br * zr
        v = Cm[3] @ x
        f0 = Cm[6] @ x + dr[6] * zr
        c = controllers.pdd_cases(Cm[1] @ x, v, f0, 1.0 + du[6], ctrl.cmin, ctrl.cmax,
                                  ctrl.v_tol)
        return a0 + bu * c * v
    return f, pk.t[0]


def scalar_loop(duration):
    """Straightforward RK4 in numpy, one run of S4 with PDD: run-steps/s."""
    car = quartercar.build("S4")
    f, t0 = _rhs_numpy(car)
    z = Road().sample(int(duration / DT), DT, np.random.default_rng(0))
    x = t0 * z[0]
    start = time.perf_counter()
    for k in range(len(z) - 1):
        zm = 0.5 * (z[k] + z[k + 1])
        d1 = f(x, z[k])
        d2 = f(x + 0.5 * DT * d1, zm)
        d3 = f(x + 0.5 * DT * d2, zm)
        d4 = f(x + DT * d3, z[k + 1])
        x = x + DT / 6 * (d1 + 2 * d2 + 2 * d3 + d4)
    return (len(z) - 1) / (time.perf_counter() - start)


def rk45(duration):
    """solve_ivp (RK45, rtol 1e-6) on the same run: simulated steps of dt per second."""
    car = quartercar.build("S4")
    f, t0 = _rhs_numpy(car)
    z = Road().sample(int(duration / DT), DT, np.random.default_rng(0))
    start = time.perf_counter()
    solve_ivp(lambda t, x: f(x, np.interp(t, np.arange(len(z)) * DT, z)), (0, duration),
              t0 * z[0], method="RK45", rtol=1e-6, atol=1e-9)
    return (duration / DT) / (time.perf_counter() - start)


def flops_per_step(pattern):
    """Flops of one PDD RK4 step from the kernel's pattern (a multiply-add counts 2)."""
    n = pattern["n"]
    law_rows = [q for q, _ in pattern["M"] if q < 2]        # travel and v, every stage
    per_stage = 2 * (len(pattern["A"]) + len(pattern["rB"]) + len(pattern["rU"])
                     + len(law_rows)) + 12                 # law: f0, slope, W_d tests, -f0/v
    outputs = 2 * sum(1 for q, _ in pattern["M"] if q == 4) + 12   # tire, metrics
    return 4 * per_stage + 3 * 2 * n + 8 * n + outputs      # stages, x + h k, the update


@numba.njit(nogil=True, fastmath={"contract"}, inline="always")
def _shape_rhs(a, y0, y1, y2, y3, y4, y5):
    return (y3, y4, y5, a[0] * y0 + a[1] * y1 + a[2] * y2 + a[12] * y3,
            a[3] * y0 + a[4] * y1 + a[5] * y2 + a[13] * y3,
            a[6] * y0 + a[7] * y1 + a[8] * y2 + a[14] * y3)


@numba.njit(nogil=True, fastmath={"contract"})
def _shape_kernel(a, x, m, dt):
    """Achievable rate: straight-line RK4 of 6 states with 12 multiply-adds per stage
    (S4's 9 coupling nonzeros and 3 force terms), no law, no metrics: the engine's
    arithmetic without its logic."""
    h = 0.5 * dt
    g = dt / 6.0
    for r in range(x.shape[1]):
        x0, x1, x2, x3, x4, x5 = x[0, r], x[1, r], x[2, r], x[3, r], x[4, r], x[5, r]
        for _ in range(m):
            a0, a1, a2, a3, a4, a5 = _shape_rhs(a, x0, x1, x2, x3, x4, x5)
            b0, b1, b2, b3, b4, b5 = _shape_rhs(a, x0 + h * a0, x1 + h * a1, x2 + h * a2,
                                                x3 + h * a3, x4 + h * a4, x5 + h * a5)
            c0, c1, c2, c3, c4, c5 = _shape_rhs(a, x0 + h * b0, x1 + h * b1, x2 + h * b2,
                                                x3 + h * b3, x4 + h * b4, x5 + h * b5)
            d0, d1, d2, d3, d4, d5 = _shape_rhs(a, x0 + dt * c0, x1 + dt * c1, x2 + dt * c2,
                                                x3 + dt * c3, x4 + dt * c4, x5 + dt * c5)
            x0 += g * (a0 + 2 * b0 + 2 * c0 + d0)
            x1 += g * (a1 + 2 * b1 + 2 * c1 + d1)
            x2 += g * (a2 + 2 * b2 + 2 * c2 + d2)
            x3 += g * (a3 + 2 * b3 + 2 * c3 + d3)
            x4 += g * (a4 + 2 * b4 + 2 * c4 + d4)
            x5 += g * (a5 + 2 * b5 + 2 * c5 + d5)
        x[0, r], x[1, r], x[2, r], x[3, r], x[4, r], x[5, r] = x0, x1, x2, x3, x4, x5


def achievable(threads, m=20000):
    """run-steps/s and GFLOP/s of the shape kernel on `threads` threads (m steps)."""
    a = -np.abs(np.random.default_rng(1).standard_normal(15)) * 1e-2
    runs = 64 * threads
    x = np.zeros((6, runs))
    _shape_kernel(a, x[:, :1].copy(), 2, DT)
    start = time.perf_counter()
    list(engine._pool().map(lambda i: _shape_kernel(a, x[:, i::threads].copy(), m, DT),
                          range(threads)))
    rate = runs * m / (time.perf_counter() - start)
    flops = 4 * (2 * 12 + 2 * 6) + 8 * 6                   # stages: 12 MACs, 6 axpys; update
    return rate, rate * flops / 1e9


def first_call_cost():
    """Seconds for a first tiny simulation in a fresh process: cold (empty numba and
    kernel caches, includes compilation) and warm (caches loaded from disk)."""
    code = ("import time; t = time.perf_counter(); from isdref import engine; "
            "engine.simulate('S4', None, 'pdd', [0], 0.01); print(time.perf_counter() - t)")
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, ISDREF_CACHE_DIR=cache, NUMBA_CACHE_DIR=cache,
                   XDG_CACHE_HOME=cache)
        for label in ("cold", "warm"):
            r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                               text=True, check=True)
            out[label] = round(float(r.stdout.strip().splitlines()[-1]), 2)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    engine.simulate("S4", None, "pdd", [0], 0.01)                    # compile / load caches
    sets = [{"cmax": 9961.0 - i} for i in range(args.runs // 10)]
    batch, seeds_only = [], []
    for _ in range(args.repeats):
        t = time.perf_counter()
        engine.simulate("S4", sets, "pdd", range(10), args.duration, DT)
        batch.append(args.runs * args.duration / DT / (time.perf_counter() - t))
        t = time.perf_counter()
        engine.simulate("S4", None, "pdd", range(args.runs), args.duration, DT)
        seeds_only.append(args.runs * args.duration / DT / (time.perf_counter() - t))
    short = min(2.0, args.duration)
    scalar = [scalar_loop(short) for _ in range(args.repeats)]
    ivp = [rk45(short) for _ in range(args.repeats)]
    car = quartercar.build("S4")
    pk = engine.pack([car])
    pattern, _, _ = engine.table(pk, np.zeros((1, engine.controllers.N_SLOTS)), 1, [np.inf],
                                 [(np.inf, 0.0)])
    flops = flops_per_step(pattern)
    peak = [achievable(engine.THREADS, int(min(20.0, args.duration) / DT))
            for _ in range(args.repeats)]
    tracemalloc.start()
    engine.simulate("S4", None, "pdd", range(args.runs * 10), 0.5, DT)
    mem = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    med = stats(batch)["median"]
    peak_rate = stats([p[0] for p in peak])["median"]
    print(json.dumps({
        "engine": "fast (generated RK4 kernels, isdref.kernelgen)",
        "batch": f"{args.runs} PDD S4 runs x {args.duration:g} s at dt = {DT:g} s "
                 f"({len(sets)} parameter sets x 10 seeds)",
        "run_steps_per_s": stats(batch),
        "run_steps_per_s_seeds": {"layout": f"1 set x {args.runs} seeds (road drawn per seed)",
                                  **stats(seeds_only)},
        "scalar_numpy_steps_per_s": stats(scalar),
        "speedup_vs_scalar_numpy": round(med / stats(scalar)["median"], 1),
        "solve_ivp_rk45_steps_per_s": stats(ivp),
        "speedup_vs_solve_ivp": round(med / stats(ivp)["median"], 1),
        "roofline": {
            "flops_per_step": flops,
            "engine_gflops": round(med * flops / 1e9, 2),
            "shape_kernel_run_steps_per_s": stats([p[0] for p in peak]),
            "shape_kernel_gflops": stats([p[1] for p in peak]),
            "fraction_of_shape_kernel": round(med / peak_rate, 3),
        },
        "first_call_s": first_call_cost(),
        "peak_MB_rms_only": {"runs": args.runs * 10, "MB": round(mem / 2**20, 1)},
        "threads": engine.THREADS,
        "repeats": args.repeats,
    }, indent=2))


if __name__ == "__main__":
    main()
