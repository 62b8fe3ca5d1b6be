"""Regenerate the documentation's speed table (docs/speed.md) from the benchmarks' JSON.

    .venv/bin/python benchmarks/engine_bench.py > benchmarks/engine.json
    .venv/bin/python benchmarks/mujoco_bench.py > benchmarks/mujoco.json
    .venv/bin/python benchmarks/vehicle_bench.py > benchmarks/vehicle.json
    .venv/bin/python benchmarks/topology_bench.py --n5 --n6 > benchmarks/topology.json
    .venv/bin/python benchmarks/speed_table.py benchmarks/engine.json benchmarks/mujoco.json \
        benchmarks/vehicle.json benchmarks/topology.json

rewrites the part of docs/speed.md between ``<!-- speed:begin -->`` and ``<!-- speed:end -->``.
"""
import json
import sys
from pathlib import Path

PAGE = Path(__file__).resolve().parents[1] / "docs" / "speed.md"


def rate(d):
    return f"{d['median']:.3g} (min {d['min']:.3g}, max {d['max']:.3g})"


def table(e, m, v, t):
    r = e["roofline"]
    rows = [
        (e["batch"], f"{rate(e['run_steps_per_s'])} run-steps/s (target 3e7)"),
        (e["run_steps_per_s_seeds"]["layout"], f"{rate(e['run_steps_per_s_seeds'])} run-steps/s"),
        ("scalar numpy RK4 loop, same model and law", f"{rate(e['scalar_numpy_steps_per_s'])} "
         f"steps/s: engine {e['speedup_vs_scalar_numpy']:g}x"),
        ("scipy solve_ivp (RK45, rtol 1e-6), same run", f"{rate(e['solve_ivp_rk45_steps_per_s'])}"
         f" steps of dt/s: engine {e['speedup_vs_solve_ivp']:g}x"),
        ("roofline: flops per PDD RK4 step of S4 (from the kernel's pattern)",
         f"{r['flops_per_step']}: engine {r['engine_gflops']} GFLOP/s"),
        ("roofline: kernel of the same shape (straight-line RK4, no law, no metrics)",
         f"{rate(r['shape_kernel_run_steps_per_s'])} run-steps/s, "
         f"{r['shape_kernel_gflops']['median']} GFLOP/s; engine at "
         f"{100 * r['fraction_of_shape_kernel']:.0f} % of it"),
        ("first call in a fresh process", f"{e['first_call_s']['cold']} s with empty caches "
         f"(numba and generated kernels), {e['first_call_s']['warm']} s with them"),
        ("peak memory, 10 000 RMS-only runs", f"{e['peak_MB_rms_only']['MB']} MB"),
        ("MuJoCo S4, RK4, PDD in the native (compiled) control callback, stepping",
         f"{rate(m['steps_per_s_pdd_native'])} steps/s: {m['callback_cost_ratio']:g}x the "
         "cost of no callback (target 1.1)"),
        ("... PDD in the Python control callback (the baseline)",
         f"{rate(m['steps_per_s_pdd_python'])} steps/s ({m['callback_cost_ratio_python']:g}x; "
         f"native {m['native_vs_python']:g}x faster)"),
        ("MuJoCo S4, RK4, no callback", f"{rate(m['steps_per_s_no_callback'])} steps/s"),
        (f"MuJoCo, {m['car_steps_per_s_batched']['cars']} S4 cars in one model, one native PDD "
         "callback", f"{rate(m['car_steps_per_s_batched'])} car-steps/s "
         f"({m['callback_cost_ratio_batched']:g}x the cost of no callback; Python callback "
         f"{rate(m['car_steps_per_s_batched_python'])})"),
        ("... the same model without callback (MuJoCo's own cost)",
         f"{rate(m['car_steps_per_s_batched_no_callback'])} car-steps/s"),
        (f"... PDD on {m['car_steps_per_s_threads']['threads']} threads (one rollout each, "
         "native callback)", f"{rate(m['car_steps_per_s_threads'])} car-steps/s (target 4e5; "
         f"open loop without callback {rate(m['car_steps_per_s_threads_no_callback'])})"),
        (f"MuJoCo full car ({v['joints']} joints, S4 at every corner), PDD at every corner in "
         "the control callback", f"{rate(v['steps_per_s_pdd_callback'])} steps/s (target 2e4)"),
        ("... the same model without callback (MuJoCo's own cost)",
         f"{rate(v['steps_per_s_no_callback'])} steps/s: the callback costs "
         f"{v['callback_cost_ratio']:g}x"),
        ("... the same, the law in the native (compiled) callback",
         f"{rate(v['steps_per_s_pdd_native'])} steps/s: the callback costs "
         f"{v['native_cost_ratio']:g}x"),
        (f"... one rollout per thread ({v['threads']} threads, native callback)",
         f"{rate(v['car_steps_per_s_threads'])} car-steps/s"),
        ("generated compiled RK4 kernel, the same full car and road",
         f"{rate(v['fast_steps_per_s'])} steps/s ({v['fast_vs_mujoco_callback']:g}x MuJoCo's "
         "Python route)"),
        (f"... a batch of one run per thread ({v['threads']} threads)",
         f"{rate(v['fast_run_steps_per_s_batch'])} run-steps/s"),
    ]
    rows += topology_rows(t)
    lines = ["| | value |", "|---|---|"] + [f"| {a} | {b} |" for a, b in rows]
    return "\n".join(lines) + f"\n\n(medians of {e['repeats']} repeats; {e['threads']} threads)"


def topology_rows(t):
    """The topology search's rows: exact evaluations, the linear stage, the speed-up."""
    two, one = t["linear_N4_2_workers"], t["linear_N4_1_worker"]
    x = t["exact_evals_per_s"]
    rows = [("exact J1-J3 of S4's strut, compiled (values; batched)",
             f"{rate(x['values'])} evaluations/s; {rate(x['values_batched'])} (target 2e4; "
             f"Python route {rate(x['python_values'])}: {x['speedup_values']:g}x)"),
            ("... with the exact gradient of six elements",
             f"{rate(x['with_gradient'])} evaluations/s; {rate(x['with_gradient_batched'])} "
             f"(target 5e3; Python route {rate(x['python_with_gradient'])}: "
             f"{x['speedup_with_gradient']:g}x)"),
            (f"topology search, linear stage, every network of <= 4 elements ({two['networks']})"
             f", 2-worker LocalCluster", f"{two['wall_s']:g} s with the cluster's start "
             f"({two['evals_per_s_per_worker']:g} evaluations/s per worker)"),
            ("... 1 worker", f"{one['wall_s']:g} s: 2 workers {t['speedup_2_workers']:g}x "
             "(target 1.7x)")]
    for size, target in ((5, 60), (6, 600)):
        if f"linear_N{size}_2_workers" in t:
            r = t[f"linear_N{size}_2_workers"]
            rows.append((f"... every network of <= {size} elements ({r['networks']}), 2 workers",
                         f"{r['wall_s']:g} s (target {target} s)"))
    return rows


def main():
    e, m, v, t = (json.loads(Path(p).read_text()) for p in sys.argv[1:5])
    text = PAGE.read_text()
    head, rest = text.split("<!-- speed:begin -->", 1)
    _, tail = rest.split("<!-- speed:end -->", 1)
    PAGE.write_text(head + "<!-- speed:begin -->\n" + table(e, m, v, t) + "\n<!-- speed:end -->"
                      + tail)


if __name__ == "__main__":
    main()
