"""The trade-off a designer chooses on: the least J1 each strut reaches against its J3.

Eq. 23 fixes one bound on the dynamic tyre load J3; a designer asks what a tighter or
looser bound buys. For a passive strut the curve is exact: the least stationary J1
(Lyapunov, :func:`isdref.design.optimize_h2`) under J2 <= fd/3 and J3 <= each bound
of a sweep, with the topology search's element bounds. The bounds run from just above
the least J3 the strut can reach (its J3 optimum) to the J3 of its J1 optimum under the
J2 bound alone, where the J3 bound stops binding: every point of the sweep has its own
J3. For S4 with the PDD law the damper settings are the design: the curve is the lower
envelope (Pareto front) of the Figure 4 grid of cmin x cmax, Monte Carlo means. S0 is
one point on the same axes.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import design, linear, paper, quartercar, topology
from .errors import IsdrefError, NumericalError
from .road import Road


@dataclass(frozen=True)
class Curve:
    """One strut's trade-off.

    Attributes
    ----------
    label : str
        The strut and how its curve was made.
    expression : str
    kind : {'exact', 'Monte Carlo'}
    points : list of dict
        ``J1`` (m/s^2), ``J2`` (m), ``J3`` (N) and ``params`` (SI) per point, by J3; for
        the passive curves also ``bound`` (the J3 bound, N) and ``converged``.
    """

    label: str
    expression: str
    kind: str
    points: list

    def to_dict(self) -> dict:
        """JSON-ready."""
        return {"label": self.label, "expression": self.expression, "kind": self.kind,
                "points": self.points}


@dataclass(frozen=True)
class Tradeoff:
    """J1 against J3 for ``k1 | c``, the search's best networks and S4 + PDD, with S0.

    Attributes
    ----------
    curves : list of Curve
    s0 : dict
        S0's exact J1, J2, J3.
    j2_bound : float
        The J2 bound every passive point keeps (m).
    designs : dict
        ``{label: {'J1', 'J2', 'J3', ...}}``: single designs on the same axes (S4 + PDD's
        Table 2 design, Monte Carlo); every passive curve has a point at each one's J3.
    j3_bound : dict or None
        The topology search's eq. 23 bound on J3, ``{'J3': N, 'reading': str}`` (None for
        an unconstrained search): the line the figure draws.
    """

    curves: list
    s0: dict
    j2_bound: float
    designs: dict = field(default_factory=dict)
    j3_bound: dict | None = None

    @classmethod
    def from_dict(cls, d: dict) -> "Tradeoff":
        """The result back from :meth:`to_dict`'s form (results.json)."""
        return cls([Curve(**c) for c in d["curves"]], d["s0"], d["j2_bound"], d["designs"],
                   d["j3_bound"])

    def to_dict(self) -> dict:
        """JSON-ready: ``curves`` (each with ``points``), ``s0``, ``j2_bound``, ``designs``,
        ``j3_bound``."""
        return {"curves": [c.to_dict() for c in self.curves], "s0": self.s0,
                "j2_bound": self.j2_bound, "designs": self.designs, "j3_bound": self.j3_bound}

    def to_frame(self):
        """One row per point: curve, kind, J3 bound, J1, J2, J3 (pandas DataFrame)."""
        import pandas as pd
        return pd.DataFrame([{"curve": c.label, "kind": c.kind, "J3 bound (N)": p.get("bound"),
                              "J1 (m/s^2)": p["J1"], "J2 (m)": p["J2"], "J3 (N)": p["J3"]}
                             for c in self.curves for p in c.points])

    def to_text(self) -> str:
        """Each curve's span, for people."""
        lines = [f"S0: J1 {self.s0['J1']:.4f} m/s^2 at J3 {self.s0['J3']:.0f} N (exact)"]
        for c in self.curves:
            p = c.points
            lines.append(f"{c.label}: {len(p)} points, J1 {p[-1]['J1']:.4f}-{p[0]['J1']:.4f} "
                         f"m/s^2 for J3 {p[0]['J3']:.0f}-{p[-1]['J3']:.0f} N")
        return "\n".join(lines)


def passive_curve(expression, params, points=8, road=None, k1_bounds=None, starts=4, seed=0,
                  also=()):
    """The least exact J1 of a passive strut against a sweep of J3 bounds.

    Parameters
    ----------
    expression : str
        The strut (a network expression with ``k1`` and ``c``).
    params : dict
        A design of it (SI): the sweep's first start.
    points : int
        Number of J3 bounds (at least 2).
    road : road.Road, optional
    k1_bounds : tuple, optional
        As the topology search's.
    starts : int
        Starts of each optimization (the previous point's optimum is tried first).
    seed : int
    also : sequence of float
        J3 bounds (N) to add to the sweep where they lie inside it (S0's own J3).

    Returns
    -------
    Curve
        Points by rising J3: J1, J2, J3, params, bound, converged.
    """
    if not (isinstance(points, int) and points >= 2):
        raise IsdrefError(f"points must be an integer of at least 2 (got {points!r})")
    road = road or Road()
    bounds, _ = topology._bounds_and_start(expression, k1_bounds)
    free = list(bounds)
    j2 = paper.constraints()["J2_max"]["value"]

    def solve(minimize, limits, start):
        return design.optimize_h2(expression, free, bounds, minimize, start, road,
                                  constraints=limits, starts=starts, seed=seed,
                                  start_points=[start])

    floor = solve("J3", {"J2": j2}, params)                 # the least J3 it can reach
    free_j1 = solve("J1", {"J2": j2}, params)               # where the J3 bound stops binding
    if not floor.feasible or not free_j1.feasible:
        raise NumericalError(f"{expression}: no design keeps J2 <= {j2:.4g} m")
    lo, hi = floor.J3 * (1 + 1e-3), free_j1.J3
    if not lo < hi:
        raise NumericalError(f"{expression}: its J1 optimum already has its least J3 "
                             f"({hi:.6g} N): no trade-off to sweep")
    out, start = [], dict(floor.params)
    sweep = sorted(set(np.geomspace(lo, hi, points).tolist())
                   | {float(b) for b in also if lo < b < hi})
    for bound in sweep:
        r = solve("J1", {"J2": j2, "J3": float(bound)}, start)
        if r.feasible:
            out.append({"bound": float(bound), "J1": r.J1, "J2": r.J2, "J3": r.J3,
                        "params": dict(r.params), "converged": r.converged})
            start = dict(r.params)
    return Curve(f"{expression} (exact optimum per J3 bound)", expression, "exact", out)


def pdd_curve(fig4, structure="S4"):
    """The Pareto front of S4 + PDD over the Figure 4 grid of damper settings.

    Parameters
    ----------
    fig4 : dict
        ``cmin``, ``cmax`` (N s/m) and ``J`` = [J1, J2, J3] grids (rows cmin, columns
        cmax; NaN where cmin > cmax), as :func:`isdref.figures.fig4_data` gives them.
    structure : str

    Returns
    -------
    Curve
        The grid points no other point beats in both J1 and J3, by rising J3; params
        ``cmin``, ``cmax``.
    """
    J1, J2, J3 = (np.asarray(j, dtype=float) for j in fig4["J"])
    pts = [{"J1": float(J1[i, j]), "J2": float(J2[i, j]), "J3": float(J3[i, j]),
            "params": {"cmin": float(fig4["cmin"][i]), "cmax": float(fig4["cmax"][j])}}
           for i in range(J1.shape[0]) for j in range(J1.shape[1])
           if np.isfinite(J1[i, j]) and np.isfinite(J3[i, j])]
    pts.sort(key=lambda p: (p["J3"], p["J1"]))
    front, best = [], np.inf
    for p in pts:
        if p["J1"] < best:
            front.append(p)
            best = p["J1"]
    return Curve(f"{structure} + PDD (Pareto front of the Fig. 4 grid of cmin, cmax)",
                 quartercar.build(structure).layout.expression, "Monte Carlo", front)


def run(topology_result, fig4, points=8, road=None, networks=2, designs=None):
    """The report's trade-off: ``k1 | c``, the search's best networks, S4 + PDD and S0.

    Parameters
    ----------
    topology_result : dict
        :func:`isdref.topology.run`'s result (its exact rows and k1 bounds).
    fig4 : dict
        The Figure 4 grid (:func:`pdd_curve`).
    points : int
        J3 bounds per passive curve.
    road : road.Road, optional
    networks : int
        How many of the search's best feasible networks (by J1) get a curve.
    designs : dict, optional
        ``{label: {'J1', 'J2', 'J3', ...}}`` to show on the same axes; each one's J3 is
        among every passive curve's bounds.

    Returns
    -------
    Tradeoff
    """
    road = road or Road()
    k1_bounds = topology_result.get("settings", {}).get("k1_bounds")
    rows = [r for r in topology_result["networks"] if r["stage"] == "linear" and r["feasible"]
            and not r.get("table2") and not r.get("equivalent_to")]
    tuned = next((r for r in rows if r["elements"] == 0), None)
    best = [r for r in rows if r["elements"] > 0][:networks]
    car = quartercar.build("S0")
    s0 = linear.stationary_rms(car, car.c, road)
    designs = dict(designs or {})
    also = (s0["J3"],) + tuple(d["J3"] for d in designs.values())
    curves = [passive_curve(r["expression"], r["params"], points, road, k1_bounds, also=also)
              for r in ([tuned] if tuned else []) + best]
    curves.append(pdd_curve(fig4))
    lim = topology_result.get("limits") or {}
    j3 = {"J3": lim["J3"], "reading": topology_result["settings"]["reading"]} \
        if "J3" in lim else None
    return Tradeoff(curves, s0, paper.constraints()["J2_max"]["value"], designs, j3)


def least_j1(curve, j3):
    """The least J1 of a curve's points with J3 <= `j3` (N), or None.

    Parameters
    ----------
    curve : dict
        A :class:`Curve` as ``to_dict()`` gives it.
    j3 : float
    """
    ok = [p["J1"] for p in curve["points"] if p["J3"] <= j3 * (1 + 1e-9)]
    return min(ok) if ok else None


def plot(fig, result):
    """J1 against J3: every curve, S0's point and the paper's J3 bound.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    result : dict
        A :class:`Tradeoff` as ``to_dict()`` gives it.
    """
    ax = fig.subplots()
    for c in result["curves"]:
        pts = c["points"]
        style = dict(marker="o", ms=3) if c["kind"] == "exact" else dict(marker="s", ms=3,
                                                                          ls="--")
        line, = ax.plot([p["J3"] for p in pts], [p["J1"] for p in pts], label=c["label"],
                        **style)
        loose = [p for p in pts if not p.get("converged", True)]     # Monte Carlo: no flag
        if loose:
            ax.plot([p["J3"] for p in loose], [p["J1"] for p in loose], "o", ms=8, mfc="none",
                    mec=line.get_color(), ls="none")
    if any(not p.get("converged", True) for c in result["curves"] for p in c["points"]):
        ax.plot([], [], "o", ms=8, mfc="none", mec="0.3", ls="none",
                label="not converged (the point as found)")
    s0 = result["s0"]
    ax.plot([s0["J3"]], [s0["J1"]], marker="*", ms=12, ls="none", color="k",
            label="S0 (the paper's passive strut, exact)")
    for label, d in result["designs"].items():
        ax.plot([d["J3"]], [d["J1"]], marker="D", ms=7, ls="none", color="0.25", label=label)
    if result["j3_bound"]:
        bound = result["j3_bound"]["J3"]
        ax.axvline(bound, color="0.5", lw=0.8, ls=":")
        ax.annotate(f"eq. 23: J3 <= {bound:.1f} N ({result['j3_bound']['reading']} reading)",
                    (bound, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -12),
                    textcoords="offset points", fontsize=8, color="0.4")
    ax.set_xlabel("dynamic tire load J3 (N)")
    ax.set_ylabel("least body acceleration J1 (m/s^2)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
