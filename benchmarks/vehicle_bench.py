"""Benchmark of the full car in both engines (same process, read the ratios: these
machines are shared and noisy).

    .venv/bin/python benchmarks/vehicle_bench.py [--steps 20000] [--repeats 5]

Prints one JSON object: RK4 steps per second of the full car with S4 at every corner
(wang2024_full, 11 joints) with the PDD law at every corner through MuJoCo's control
callback, Python route (target 2e4) and native route, of the same model without any
callback (MuJoCo's own cost, the baseline in this process), car-steps per second of
one rollout per thread (native), and of the compiled engine on the same road, one run
and a batch of one run per thread. Medians of ``--repeats`` runs, with min and max.
"""
import argparse
import json

import mujoco
import numpy as np
from mujoco import rollout
from timing import stats, timed

from isdref import engine, mjengine, vehicle, vehiclemjcf, vehiclesim
from isdref.road import Road


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    road = Road()
    model = vehicle.build(vehiclemjcf.example("wang2024_full", "S4"))
    su = vehiclesim.setup(model, "pdd", road.speed)
    paths = vehiclesim.road_paths(model, road, a.steps, su.dt, 0)
    mjv = vehiclesim.MujocoVehicle(su)
    mjv.run(paths[:, :su.pre + 101])                       # compile the callback
    vehiclesim.simulate(su, paths[:, :su.pre + 101])        # compile the kernel
    m = mjv.model
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    data = mujoco.MjData(m)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, data, state, spec)

    def bare():
        with mjengine.control_callback(None):
            rollout.rollout(m, data, state[None], nstep=a.steps)

    T = engine.THREADS
    cb = [a.steps / timed(lambda: mjv.run(paths, native=False)) for _ in range(a.repeats)]
    native = [a.steps / timed(lambda: mjv.run(paths, native=True)) for _ in range(a.repeats)]
    threads = [T * a.steps / timed(lambda: mjv.run_many([paths] * T, threads=T))
               for _ in range(a.repeats)]
    no_cb = [a.steps / timed(bare) for _ in range(a.repeats)]
    fast = [a.steps / timed(lambda: vehiclesim.simulate(su, paths)) for _ in range(a.repeats)]
    batch = [T * a.steps / timed(lambda: vehiclesim.simulate_batch([su] * T, [paths] * T))
             for _ in range(a.repeats)]
    out = {"model": "wang2024_full, S4 at every corner, PDD at every corner, RK4, dt = 1e-3 s",
           "joints": int(m.nq),
           "steps_per_s_pdd_callback": stats(cb),
           "steps_per_s_no_callback": stats(no_cb),
           "callback_cost_ratio": round(float(np.median(no_cb) / np.median(cb)), 2),
           "steps_per_s_pdd_native": stats(native),
           "native_cost_ratio": round(float(np.median(no_cb) / np.median(native)), 2),
           "car_steps_per_s_threads": stats(threads),
           "fast_steps_per_s": stats(fast),
           "fast_run_steps_per_s_batch": stats(batch),
           "fast_vs_mujoco_callback": round(float(np.median(fast) / np.median(cb)), 1),
           "repeats": a.repeats, "steps": a.steps, "threads": T}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
