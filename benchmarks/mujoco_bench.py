"""Benchmark of the MuJoCo engine (same process, read the ratios: these machines are
shared and noisy).

    .venv/bin/python benchmarks/mujoco_bench.py [--steps 20000] [--cars 256] [--repeats 5]

Prints one JSON object: RK4 steps per second of the S4 model without any callback (the
floor), with the PDD law in the native (compiled) control callback and in the Python
one (the baseline), stepping only, and ``callback_cost_ratio`` = floor / native (target
<= 1.1); ``mjengine.simulate_path`` end to end (model built per call);
car-steps per second of N = 256 S4 cars in one model with one callback for all
(``mjengine.BatchModel``), native and Python, and of the same model without callback;
the same cars with PDD over the machine's threads (one rollout of all cars per thread,
``BatchModel.run(..., threads=...)``) against ``mujoco.rollout`` of the passive model
open loop. Medians of ``--repeats`` runs, with min and max.
"""
import argparse
import json
import os

import mujoco
import numpy as np
from mujoco import rollout
from timing import stats, timed

from isdref import mjcf, mjengine
from isdref.road import Road


def _floor(model, threads, nstep):
    """Steps of `model` per second without any callback, `threads` rollouts on as many
    threads (open loop, the road held per step)."""
    datas = [mujoco.MjData(model) for _ in range(threads)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, datas[0], state, spec)
    with mjengine.control_callback(None):
        return threads * nstep / timed(lambda: rollout.rollout(
            [model] * threads, datas, np.tile(state, (threads, 1)), nstep=nstep))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--cars", type=int, default=256)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    dt, n, N, R = 1e-3, args.steps, args.cars, args.repeats
    threads = os.cpu_count() or 1
    z = Road().sample(n, dt, np.random.default_rng(0))
    for native in (True, False):                                      # compile / load caches
        mjengine.simulate_path("S4", z[:100], dt, "pdd", native=native)
    one = mjengine.BatchModel("S4", [{}], dt)                         # stepping only
    bare = [_floor(one.model, 1, n) for _ in range(R)]
    native = [n / timed(lambda: one.run(z[None], "pdd", native=True)) for _ in range(R)]
    python = [n / timed(lambda: one.run(z[None], "pdd", native=False)) for _ in range(R)]
    whole = [n / timed(lambda: mjengine.simulate_path("S4", z, dt, "pdd")) for _ in range(R)]
    nb = max(n // 10, 200)
    zs = np.array([Road().sample(nb, dt, np.random.default_rng(s)) for s in range(N)])
    sets = [{"b": 3665.0 - i} for i in range(N)]
    batch = mjengine.BatchModel("S4", sets, dt)                       # built once
    batch.run(zs[:, :11], "pdd")
    b_native = [N * nb / timed(lambda: batch.run(zs, "pdd", native=True)) for _ in range(R)]
    b_python = [N * nb / timed(lambda: batch.run(zs, "pdd", native=False)) for _ in range(R)]
    big = mjengine.compile_model(mjcf.generate_batch("S4", sets)[0])
    b_floor = [N * _floor(big, 1, nb) for _ in range(R)]
    seeds = np.array([zs] * threads)
    multi = [threads * N * nb / timed(lambda: batch.run(seeds, "pdd", threads=threads))
             for _ in range(R)]
    multi_floor = [N * _floor(big, threads, nb) for _ in range(R)]
    med = lambda v: stats(v)["median"]                                # noqa: E731
    print(json.dumps({
        "model": "S4 (PDD, RK4, dt = 1e-3 s)",
        "native_callback": mjengine.native_available(),
        "steps_per_s_no_callback": stats(bare),
        "steps_per_s_pdd_native": stats(native),
        "steps_per_s_pdd_python": stats(python),
        "callback_cost_ratio": round(med(bare) / med(native), 2),
        "callback_cost_ratio_python": round(med(bare) / med(python), 2),
        "steps_per_s_simulate_path": stats(whole),
        "native_vs_python": round(med(native) / med(python), 2),
        "car_steps_per_s_batched": {"cars": N, **stats(b_native)},
        "car_steps_per_s_batched_python": {"cars": N, **stats(b_python)},
        "car_steps_per_s_batched_no_callback": {"cars": N, **stats(b_floor)},
        "callback_cost_ratio_batched": round(med(b_floor) / med(b_native), 2),
        "car_steps_per_s_threads": {"cars": N, "threads": threads, "law": "pdd, native",
                                    **stats(multi)},
        "car_steps_per_s_threads_no_callback": {"cars": N, "threads": threads,
                                                "law": "passive, open loop",
                                                **stats(multi_floor)},
        "repeats": R,
    }, indent=2))


if __name__ == "__main__":
    main()
