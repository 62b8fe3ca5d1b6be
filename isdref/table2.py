"""Table 2 regression: the paper's designs re-evaluated, with Monte Carlo bands, a
verdict per cell, ablations, and the findings for claims C1-C3.

Every structure runs on the same road seeds (common random numbers): S0 with its
passive damper, S1-S4 with the PDD law and Table 2's parameters. A cell's band is
the 5-95 % range of single runs of the given duration, so "within band" answers:
could one simulation like ours have printed the paper's number? Beside it, the 95 %
confidence interval of the mean over the seeds (Student's t) says how well the mean
itself is known.
"""
from __future__ import annotations

import math

import numpy as np

from . import engine, linear, paper, quartercar, registry
from .claims import Claim
from .montecarlo import ci95
from .road import Road

KEYS = ("J1", "J2", "J3")
UNITS = {"J1": "m/s^2", "J2": "m", "J3": "N"}


STRUCTURES = tuple(registry.names("wang2024"))


def _run(name, seeds, duration, dt, road, values=None, **options):
    return engine.simulate(name, values, registry.get(name).law, seeds, duration, dt, road,
                           **options)


def _cell(paper_value, samples):
    mean, lo, hi = float(samples.mean()), *map(float, np.percentile(samples, [5, 95]))
    sd = float(samples.std(ddof=1)) if samples.size > 1 else 0.0
    gap = (paper_value - mean) / mean
    within = lo <= paper_value <= hi
    _, half = ci95(samples)
    spread = (f"{(paper_value - mean) / sd:+.1f} sd of a single run" if sd > 0 else
              f"no spread to compare with: {samples.size} seed(s)")
    verdict = ("within band" if within else
               f"outside band: paper {100 * gap:+.1f} % vs mean ({spread})")
    return {"mean": mean, "band": [lo, hi], "ci95": [mean - half, mean + half], "sd": sd,
            "gap_rel": gap, "within": within, "verdict": verdict, "samples": samples.tolist()}


def network_off(name):
    """Parameter overrides that remove the whole intermediate network T(s): every element
    but the main spring k1 and the controlled damper."""
    lay = registry.get(name)
    return {k: 0.0 for k in lay.elements if k not in ("k1", lay.controlled)}


def evaluate(seeds=20, duration=100.0, dt=1e-3, road=None, ablations=True):
    """Evaluate Table 2's designs.

    Parameters
    ----------
    seeds : int
        Number of road seeds (0 .. seeds-1).
    duration, dt : float
        Run length and RK4 step in s.
    road : road.Road, optional
    ablations : bool
        Also run the ablations (network removed, b = 0, PDD interpretations).

    Returns
    -------
    dict
        Keys ``S0`` ... ``S4`` (each with ``paper``, ``computed``, ``band``,
        ``verdict``, ``cells``: per quantity the mean, band, sd, gap, verdict and the
        per-seed values ``samples``), and ``analysis`` (S0 exact RMS, changes vs S0,
        ablations, J3 vs the printed 1216.7 N, findings for C1-C3).
    """
    road = road or Road()
    seed_list = list(range(seeds))
    t2 = paper.table2()
    runs = {name: _run(name, seed_list, duration, dt, road) for name in STRUCTURES}
    J = {name: r.J[0] for name, r in runs.items()}
    out = {}
    for name in STRUCTURES:
        cells = {k: _cell(t2[name][k], J[name][:, i]) for i, k in enumerate(KEYS)}
        out[name] = {
            "paper": {k: t2[name][k] for k in KEYS},
            "computed": {k: cells[k]["mean"] for k in KEYS},
            "band": {k: cells[k]["band"] for k in KEYS},
            "verdict": {k: cells[k]["verdict"] for k in KEYS},
            "cells": cells,
        }
    analysis = {"config": {"seeds": seeds, "duration": duration, "dt": dt,
                           "road": {"grade": road.grade, "speed": road.speed,
                                    "gain_coeff": road.gain_coeff,
                                    "cutoff_coeff": road.cutoff_coeff}}}
    analysis["damper"] = {name: engine.summarize(r)["controller_stats"] | {"growth": float(
        r.growth[0].mean())} for name, r in runs.items()}
    analysis["s0_exact"] = _s0_exact(road, duration)
    analysis["changes_vs_s0"] = _changes(J, t2)
    analysis["j3_vs_printed"] = {name: {"computed": out[name]["computed"]["J3"],
                                        "printed": t2[name]["J3"],
                                        "ratio": out[name]["computed"]["J3"] / t2[name]["J3"]}
                                 for name in ("S1", "S2", "S3", "S4")}
    if ablations:
        analysis["ablations"] = _ablations(J, seed_list, duration, dt, road)
    analysis["findings"] = findings(out, analysis)
    out["analysis"] = analysis
    return out


def _s0_exact(road, duration):
    """Exact stationary RMS of S0 vs the paper's row, and the run lengths that would
    make the row a plausible single-run outcome (within 2 standard errors)."""
    car = quartercar.build("S0")
    exact = linear.stationary_rms(car, car.params["c"], road)
    se1 = linear.rms_standard_error(car, car.params["c"], road, 1.0)
    row = paper.table2()["S0"]
    res = {}
    for k in KEYS:
        gap = row[k] - exact[k]
        t_max = (2 * se1[k] / gap) ** 2 if gap else math.inf
        res[k] = {"exact": exact[k], "paper": row[k], "gap_rel": gap / exact[k],
                  "se_at_duration": se1[k] / math.sqrt(duration),
                  "z_at_duration": gap / (se1[k] / math.sqrt(duration)),
                  "longest_plausible_run_s": t_max}
    return res


def _changes(J, t2):
    """Per-seed relative changes vs S0 on common random numbers, in %."""
    out = {}
    for name in ("S1", "S2", "S3", "S4"):
        out[name] = {}
        for i, k in enumerate(("J1", "J2")):
            d = 100.0 * (J[name][:, i] / J["S0"][:, i] - 1.0)
            printed = t2[name].get(f"{k}_change_pct")
            lo, hi = np.percentile(d, [5, 95])
            mean, half = ci95(d)
            out[name][k] = {"mean_pct": float(d.mean()), "band_pct": [float(lo), float(hi)],
                            "ci95_pct": [mean - half, mean + half],
                            "paper_pct": printed,
                            "within": bool(lo <= printed <= hi) if printed is not None else None}
    return out


def _ablations(J, seeds, duration, dt, road):
    """J1 with the network removed, with b = 0, and with each PDD option toggled."""
    out = {}
    for name in ("S1", "S2", "S3", "S4"):
        base = J[name][:, 0]
        runs = {
            "network removed": dict(values=network_off(name)),
            "b = 0": dict(values={"b": 0.0}),
            "law held per step": dict(update="step"),
            "S1 loop lagged": dict(s1_loop="lagged"),
        }
        out[name] = {}
        for label, kw in runs.items():
            if label == "S1 loop lagged" and not _loop(name):
                out[name][label] = {"note": "identical by construction: F_T does not depend "
                                            "on the damper command for this network"}
                continue
            j1 = _run(name, seeds, duration, dt, road, **kw).J[0][:, 0]
            d = 100.0 * (j1 / base - 1.0)
            out[name][label] = {"J1": float(j1.mean()), "change_pct": float(d.mean()),
                                "band_pct": [float(x) for x in np.percentile(d, [5, 95])]}
    return out


def _loop(name):
    """True when the network force depends on the damper command (an inerter directly
    between the masses: the algebraic loop of eq. 12, DIGEST section 3)."""
    _, D = quartercar.build(name).measure()
    return abs(D[6, 1]) > 1e-12


def findings(rows, analysis):
    """Verdicts for claims C1-C3 with the numbers behind them."""
    ch, cfg = analysis["changes_vs_s0"], analysis["config"]
    s0 = analysis["s0_exact"]["J1"]
    road_gap = (f"the paper's S0 row is {100 * -s0['gap_rel']:.1f} % below the exact stationary "
                f"J1 = {s0['exact']:.4f} m/s^2 ({s0['z_at_duration']:+.1f} standard errors of one "
                f"{cfg['duration']:g} s run; plausible only for a single run shorter than "
                f"{s0['longest_plausible_run_s']:.0f} s, or a road of lower intensity)")
    c1 = ch["S4"]
    abl = analysis.get("ablations", {}).get("S4", {}).get("network removed")
    c1_text = (f"J1 {c1['J1']['mean_pct']:+.1f} % [{c1['J1']['band_pct'][0]:+.1f}, "
               f"{c1['J1']['band_pct'][1]:+.1f}] vs paper -23.1 % "
               f"({'within' if c1['J1']['within'] else 'outside'} the band); J2 "
               f"{c1['J2']['mean_pct']:+.1f} % [{c1['J2']['band_pct'][0]:+.1f}, "
               f"{c1['J2']['band_pct'][1]:+.1f}] vs paper -6.6 % "
               f"({'within' if c1['J2']['within'] else 'outside'}): the softer k1 "
               f"({paper.table2()['S4']['params']['k1']:g} vs 22000 N/m) and a damper at cmin = "
               f"{paper.table2()['S4']['params']['cmin']:g} N s/m for "
               f"{100 * analysis['damper']['S4']['frac_at_cmin']:.0f} % of the time let the "
               "working space grow; absolute values differ because " + road_gap)
    if abl:
        c1_text += (f"; removing S4's whole network changes J1 by {abl['change_pct']:+.2f} %: "
                    "k4 = 5 N/m all but disconnects it, so the gain comes from PDD and the "
                    "softer k1, not from the inerter")
    names = ("S1", "S2", "S3", "S4")
    order = {n: rows[n]["computed"]["J1"] for n in names}
    broken = [f"{a} {order[a]:.4g} <= {b} {order[b]:.4g}"
              for a, b in zip(names, names[1:]) if not order[a] > order[b]]
    c2_text = ("J1 (Monte Carlo mean) falls S1 > S2 > S3 > S4" if not broken else
               "order broken: " + "; ".join(broken))
    if broken and any("S2" in x for x in broken):
        c2_text += (" -- S2's Table 2 design keeps a 3.6 Hz mode (b = 5 kg on k2 = 2544 N/m) "
                    "that the damper barely reaches: its RMS grows with run length "
                    f"(J1 band {rows['S2']['band']['J1'][0]:.3g}-{rows['S2']['band']['J1'][1]:.3g})")
    j3 = analysis["j3_vs_printed"]
    printed = paper.constraints()["J3_max"]["value"]
    s0 = rows["S0"]["computed"]
    # eq. 23's J3 bound under the one reading (paper.DEFAULT_READING), S0 on the same roads
    limit = paper.eq23_limits(paper.DEFAULT_READING, [s0[k] for k in ("J1", "J2", "J3")])["J3"]
    on_bound = {n: abs(v["computed"] / limit - 1) < 0.01 for n, v in j3.items()}
    s0_j3 = s0["J3"]
    rel = {n: v["computed"] / s0_j3 for n, v in j3.items()}
    c3_text = (f"computed J3 of the published designs {min(v['computed'] for v in j3.values()):.0f}-"
               f"{max(v['computed'] for v in j3.values()):.0f} N against eq. 23's bound "
               f"{limit:.1f} N ({paper.DEFAULT_READING} reading; G/3 = {printed:.1f} N as "
               f"printed); the passive S0 itself gives {s0_j3:.0f} N on this road. Relative to S0 "
               f"the designs raise J3 by {100 * (min(rel.values()) - 1):.1f}-"
               f"{100 * (max(rel.values()) - 1):.1f} % (paper: "
               f"{100 * (printed / paper.table2()['S0']['J3'] - 1):.1f} %)")
    c1_claim = Claim("C1", {f"S4's {k} change vs S0 within the band of single runs":
                            c1[k]["within"] for k in ("J1", "J2")},
                     {k: c1[k]["mean_pct"] for k in ("J1", "J2")}, {"J1": -23.1, "J2": -6.6},
                     c1_text).to_dict()
    c1_claim["ours_band"] = {k: c1[k]["band_pct"] for k in ("J1", "J2")}
    c1_claim["ours_ci95"] = {k: c1[k]["ci95_pct"] for k in ("J1", "J2")}
    c3_claim = Claim("C3", {f"{n} on the bound": ok for n, ok in on_bound.items()},
                     {n: v["computed"] for n, v in j3.items()},
                     {n: v["printed"] for n, v in j3.items()}, c3_text).to_dict()
    c3_claim["bound"] = {"J3": limit, "reading": paper.DEFAULT_READING, "printed": printed}
    return [
        c1_claim,
        Claim("C2", {f"{a} > {b}": order[a] > order[b] for a, b in zip(names, names[1:])},
              order, {n: paper.table2()[n]["J1"] for n in names}, c2_text).to_dict(),
        c3_claim,
    ]


def format_text(res):
    """The regression as text lines for people."""
    lines = []
    cfg = res["analysis"]["config"]
    lines.append(f"Table 2 regression: {cfg['seeds']} seeds x {cfg['duration']:g} s, dt = "
                 f"{cfg['dt']:g} s, grade {cfg['road']['grade']} at {cfg['road']['speed']:g} m/s "
                 f"(band: 5-95 % of single runs)")
    for name in STRUCTURES:
        r = res[name]
        for k in KEYS:
            c = r["cells"][k]
            lines.append(f"  {name} {k} paper {r['paper'][k]:<9.5g} ours {c['mean']:<9.5g} "
                         f"[{c['band'][0]:.5g}, {c['band'][1]:.5g}] {UNITS[k]:6s} {c['verdict']}")
    lines.append("S0 exact stationary RMS (Lyapunov):")
    for k, v in res["analysis"]["s0_exact"].items():
        lines.append(f"  {k} exact {v['exact']:.5g}, paper {v['paper']:.5g} ({100 * v['gap_rel']:+.1f} %,"
                     f" {v['z_at_duration']:+.1f} se of one run); plausible only for runs shorter "
                     f"than {v['longest_plausible_run_s']:.0f} s")
    lines.append("Changes vs S0 (common random numbers, %):")
    for name, v in res["analysis"]["changes_vs_s0"].items():
        for k, c in v.items():
            lines.append(f"  {name} {k} ours {c['mean_pct']:+.1f} [{c['band_pct'][0]:+.1f}, "
                         f"{c['band_pct'][1]:+.1f}] paper {c['paper_pct']:+.1f} "
                         f"{'within' if c['within'] else 'outside'}")
    if "ablations" in res["analysis"]:
        lines.append("Ablations (change of J1 vs the published design, %):")
        for name, v in res["analysis"]["ablations"].items():
            parts = [f"{label}: {c['change_pct']:+.2f}" for label, c in v.items() if "change_pct" in c]
            lines.append(f"  {name}  " + "; ".join(parts))
    lines.append("Findings:")
    for f in res["analysis"]["findings"]:
        lines.append(f"  {f['claim']} {f['verdict']}: {f['explanation']}")
    return lines
