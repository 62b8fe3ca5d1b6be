"""Benchmark of the MuJoCo engine: RK4 steps per second of the S4 model with the PDD
law in the Python control callback, and without any callback, timed in the same
process (read the ratio; these machines are shared and noisy).

    .venv/bin/python benchmarks/mujoco_bench.py [--steps 50000]
"""
import argparse
import json
import time

import mujoco
import numpy as np

from isdref import mjengine
from isdref.road import Road


def steps_per_s(model, data, n):
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    return n / (time.perf_counter() - t)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=50_000)
    args = ap.parse_args()
    dt = 1e-3
    z = Road().sample(args.steps, dt, np.random.default_rng(0))
    mjengine.simulate_path("S4", z[:100], dt, "pdd")                  # compile / load cache
    model, lay = mjengine.load("S4")
    data = mujoco.MjData(model)
    bare = steps_per_s(model, data, args.steps)
    t = time.perf_counter()
    mjengine.simulate_path("S4", z, dt, "pdd")
    with_cb = args.steps / (time.perf_counter() - t)
    print(json.dumps({
        "model": "mjmodels/s4.xml (PDD, RK4, dt = 1e-3 s)",
        "steps_per_s_no_callback": float(f"{bare:.3g}"),
        "steps_per_s_pdd_callback": float(f"{with_cb:.3g}"),
        "callback_cost_ratio": round(bare / with_cb, 2),
    }, indent=2))


if __name__ == "__main__":
    main()
