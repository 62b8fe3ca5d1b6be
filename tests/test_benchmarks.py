"""Every benchmark script runs at a tiny size, so that none can rot: each prints its JSON
with every key the speed table reads, and every rate is a positive finite number (no
timing is judged here: speed is the benchmarks' business)."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"

TINY = {
    "engine_bench.py": (["--runs", "10", "--duration", "0.2", "--repeats", "1"],
                        ["run_steps_per_s", "speedup_vs_scalar_numpy", "roofline",
                         "first_call_s"]),
    "mujoco_bench.py": (["--steps", "300", "--cars", "3", "--repeats", "1"],
                        ["steps_per_s_pdd_native", "steps_per_s_pdd_python",
                         "callback_cost_ratio", "car_steps_per_s_batched",
                         "car_steps_per_s_threads"]),
    "topology_bench.py": (["--repeats", "1", "--max-elements", "1"],
                          ["exact_evals_per_s", "linear_N1_2_workers", "linear_N1_1_worker",
                           "speedup_2_workers"]),
    "vehicle_bench.py": (["--steps", "300", "--repeats", "1"],
                         ["steps_per_s_pdd_callback", "steps_per_s_pdd_native",
                          "car_steps_per_s_threads", "fast_steps_per_s",
                          "fast_run_steps_per_s_batch"]),
}


def _numbers(value):
    if isinstance(value, dict):
        for v in value.values():
            yield from _numbers(v)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield value


def test_every_benchmark_script_is_covered():
    scripts = {p.name for p in BENCH.glob("*_bench.py")}
    assert scripts == set(TINY)


@pytest.mark.parametrize("script", sorted(TINY))
def test_benchmark_runs_at_a_tiny_size(script):
    args, keys = TINY[script]
    run = subprocess.run([sys.executable, script, *args], cwd=BENCH, capture_output=True,
                         text=True, timeout=500)
    assert run.returncode == 0, run.stderr[-2000:]
    out = json.loads(run.stdout)
    for key in keys:
        assert key in out, key
        numbers = list(_numbers(out[key]))
        assert numbers and all(math.isfinite(x) and x > 0 for x in numbers), (key, out[key])
