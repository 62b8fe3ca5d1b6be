"""Where S4's gain comes from: the paper's passive strut, re-tuned, given a better network,
given the PDD law, with and without S4's network, on the same roads.

Every row is a quarter car run by the fast engine on the same seeds (common random
numbers, the seeds of the Table 2 regression, so the S0 and S4 rows are that
regression's runs, bit for bit). Per row: J1's mean over the seeds with its 95 %
confidence interval, and J1's change against S0 seed by seed (paired, so that the road
variance cancels) with its interval (:func:`isdref.montecarlo.ci95`); a passive row also
has its exact stationary J1 (:func:`isdref.linear.stationary_rms`), which the mean must
approach. The passive optima come from a topology search (:func:`isdref.topology.run`,
eqs. 22-24 under its settings), so the rows answer: how much of S4's change is re-tuning
the paper's own passive strut, how much a network, how much the law?

Rows (:data:`ROWS`): S0 as printed; ``k1 | c`` re-tuned (the search's optimum without a
network); the search's best passive network; S4's strut with its damper fixed (passive);
S4 + PDD with its network removed (:func:`isdref.table2.network_off`); S4 + PDD as printed;
and, when the search ran its PDD stage, its best network re-optimized with the law (a
passive optimum given the law without re-optimizing is no answer: its damper was tuned
for the passive strut; measured on the paper's car, <= 2 elements, +4 % against S0).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import engine, linear, quartercar, registry, table2
from .errors import IsdrefError
from .montecarlo import ci95, seed_list
from .road import Road

ROWS = ("S0", "k1 | c re-tuned", "best passive network", "S4 damper fixed",
        "S4 + PDD without its network", "S4 + PDD", "best network + PDD")


@dataclass(frozen=True)
class Decomposition:
    """J1 of each step from S0 to S4 + PDD (:func:`run`).

    Attributes
    ----------
    rows : list of dict
        One per step of :data:`ROWS`: ``key``, ``label``, ``expression``, ``law``,
        ``params`` (SI), ``J1`` (mean, m/s^2), ``ci95`` ([low, high] of the mean),
        ``change_pct`` and ``change_ci95_pct`` (against S0, paired per seed, %), ``J2``
        (m), ``J3`` (N) means, ``exact_J1`` (passive rows; None with the law).
    settings : dict
        Vehicle, seeds, duration, dt, road, where the passive optima come from, and
        ``j3_bound``: the J3 bound they keep (N; None for an unconstrained search).
    """

    rows: list
    settings: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Plain data."""
        return {"rows": self.rows, "settings": self.settings}

    def to_frame(self) -> pd.DataFrame:
        """One row per step: label, network, law, J1 with its interval, the change."""
        return pd.DataFrame([{
            "step": r["label"], "network": r["expression"], "law": r["law"],
            "J1 (m/s^2)": r["J1"], "J1 95 % low": r["ci95"][0], "J1 95 % high": r["ci95"][1],
            "change vs S0 (%)": r["change_pct"], "change 95 % low (%)": r["change_ci95_pct"][0],
            "change 95 % high (%)": r["change_ci95_pct"][1], "exact J1 (m/s^2)": r["exact_J1"],
            "J2 (m)": r["J2"], "J3 (N)": r["J3"]} for r in self.rows])

    def to_text(self) -> str:
        """A table of the steps, then the settings."""
        s = self.settings
        w = max(len(r["label"]) for r in self.rows)
        lines = [f"Where the gain comes from: {s['vehicle']} quarter car, {s['seeds']} seeds x "
                 f"{s['duration']:g} s (common roads), dt {s['dt']:g} s, {s['road']}",
                 f"{'step':{w}s} {'J1 m/s^2':>9s} {'95 % CI':>17s} {'vs S0 %':>8s} "
                 f"{'95 % CI':>15s} {'exact':>7s}"]
        for r in self.rows:
            exact = f"{r['exact_J1']:7.4f}" if r["exact_J1"] is not None else f"{'-':>7s}"
            lines.append(f"{r['label']:{w}s} {r['J1']:9.4f} "
                         f"[{r['ci95'][0]:.4f}, {r['ci95'][1]:.4f}] {r['change_pct']:+8.2f} "
                         f"[{r['change_ci95_pct'][0]:+.2f}, {r['change_ci95_pct'][1]:+.2f}] "
                         f"{exact}")
        lines.append(f"passive optima: {s['optima']}")
        return "\n".join(lines)


def _passive_optimum(topology_result, elements):
    """The search's exact passive row of `elements` elements (0: k1 | c), or its best."""
    rows = [r for r in topology_result["networks"] if r["stage"] == "linear"
            and r["feasible"] and not r.get("table2") and not r.get("equivalent_to")]
    if elements == 0:
        rows = [r for r in rows if r["elements"] == 0]
    else:
        best = topology_result["best"]["linear"]
        rows = [best] if best else []
    if not rows:
        raise IsdrefError("the topology search has no feasible passive row "
                          f"{'for k1 | c' if elements == 0 else 'with a network'}: "
                          "nothing to decompose")
    return rows[0]


def steps(topology_result):
    """The rows' cars: {key: (label, structure, params or None, law)}.

    Parameters
    ----------
    topology_result : dict
        :func:`isdref.topology.run`'s result on the paper's car.
    """
    s4 = quartercar.build("S4").params
    tuned, best = _passive_optimum(topology_result, 0), _passive_optimum(topology_result, 1)
    best_pdd = topology_result["best"].get("pdd")
    out = {
        "S0": ("S0: the paper's passive strut (Table 2)", "S0", None, "passive"),
        "k1 | c re-tuned": ("k1 | c re-tuned for J1 (exact passive optimum)", "k1 | c",
                            tuned["params"], "passive"),
        "best passive network": (f"best passive network (exact optimum): {best['expression']}",
                                 best["expression"], best["params"], "passive"),
        "S4 damper fixed": (f"S4's strut, damper fixed at c = {s4['c']:g} N s/m (passive)", "S4",
                            None, "passive"),
        "S4 + PDD without its network": ("S4 + PDD without its network ("
                                         + ", ".join(f"{k} = 0" for k in table2.network_off("S4"))
                                         + ")", "S4", table2.network_off("S4"), "pdd"),
        "S4 + PDD": ("S4 + PDD: the paper's design (Table 2)", "S4", None, "pdd"),
    }
    if best_pdd:
        out["best network + PDD"] = (f"best network + PDD (re-optimized with the law): "
                                     f"{best_pdd['expression']}", best_pdd["expression"],
                                     best_pdd["params"], "pdd")
    return out


def run(topology_result, seeds=20, duration=100.0, dt=1e-3, road=None):
    """Run every step of :data:`ROWS` on common roads.

    Parameters
    ----------
    topology_result : dict
        :func:`isdref.topology.run`'s result on the paper's car (its passive optima).
    seeds : int
        Road seeds 0 .. seeds - 1 (at least 2: the intervals need them).
    duration, dt : float
        Run length and RK4 step, s.
    road : road.Road, optional
        Default: grade C at 20 m/s.

    Returns
    -------
    Decomposition
    """
    road = road or Road()
    seed = seed_list(seeds)
    vehicle = topology_result.get("settings", {}).get("vehicle", registry.DEFAULT_VEHICLE)
    if vehicle != registry.DEFAULT_VEHICLE:
        raise IsdrefError(f"the decomposition compares with the paper's S0 and S4 on its car "
                          f"({registry.DEFAULT_VEHICLE}); the search ran on {vehicle}")
    rows, base = [], None
    for key, (label, structure, params, law) in steps(topology_result).items():
        J = engine.simulate(structure, params, law, seed, duration, dt, road).J[0]
        base = J[:, 0] if base is None else base
        change = ci95(100.0 * (J[:, 0] / base - 1.0))
        mean, half = ci95(J[:, 0])
        exact = None
        if law == "passive":
            car = quartercar.build(structure, params)
            exact = float(linear.stationary_rms(car, car.c, road)["J1"])
        rows.append({"key": key, "label": label, "expression": quartercar.build(
            structure, params).layout.expression, "law": law,
            "params": dict(params or {}), "J1": mean, "ci95": [mean - half, mean + half],
            "change_pct": change[0], "change_ci95_pct": [change[0] - change[1],
                                                         change[0] + change[1]],
            "J2": float(J[:, 1].mean()), "J3": float(J[:, 2].mean()), "exact_J1": exact,
            })
    search = topology_result.get("settings", {})
    bounds = (f"eq. 23's J2 and J3 bounds, {search.get('reading')} reading"
              if search.get("constrained", True) else "no bounds")
    optima = (f"isdref topology, <= {search.get('max_elements', '?')} elements, {bounds}: "
              f"the exact passive stage"
              + (" and the PDD stage" if topology_result["best"].get("pdd") else
                 " (its PDD stage did not run: no 'best network + PDD' row)"))
    settings = {"vehicle": vehicle, "seeds": seeds, "duration": duration, "dt": dt,
                "road": road.describe(), "optima": optima,
                "j3_bound": (topology_result.get("limits") or {}).get("J3")}
    return Decomposition(rows, settings)


def sentence(d):
    """What the decomposition shows, in one sentence with its numbers (for the findings).

    Parameters
    ----------
    d : Decomposition
    """
    r = {x["key"]: x for x in d.rows}

    def pct(key):
        x = r[key]
        lo, hi = x["change_ci95_pct"]
        return f"{x['change_pct']:+.1f} % [{lo:+.1f}, {hi:+.1f}]"

    law = 100.0 * (r["S4 + PDD"]["J1"] / r["k1 | c re-tuned"]["J1"] - 1.0)
    network = 100.0 * (r["S4 + PDD"]["J1"] / r["S4 + PDD without its network"]["J1"] - 1.0)
    return (f"against S0 on the same roads (95 % intervals), re-tuning S0's own k1 and c "
            f"gives {pct('k1 | c re-tuned')}, the best passive network "
            f"{pct('best passive network')}, S4's strut with its damper fixed "
            f"{pct('S4 damper fixed')}, S4 + PDD {pct('S4 + PDD')} and S4 + PDD without its "
            f"network {pct('S4 + PDD without its network')}: S4 + PDD is {law:+.1f} % against "
            f"the re-tuned passive strut, and its network changes J1 by {network:+.2f} %")
