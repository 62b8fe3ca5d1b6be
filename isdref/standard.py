"""The Standard-layouts study: exact optimal ride comfort and tire grip of the inerter
literature's strut layouts against static stiffness, in the style of Smith & Wang
(2004, Figs. 5-7).

For the literature's quarter car (registry vehicle ``smith_wang2004``: ms = 250 kg,
mu = 35 kg, kt = 150 kN/m) on road velocity white noise (u = 25 m/s, kappa =
5e-7 m^3/cycle, i.e. Gq(n0) = kappa / n0^2), each registered layout of group
``literature`` is optimized exactly (:func:`isdref.design.optimize_h2`) at each
static stiffness k: its other elements are free, J1 (RMS body acceleration) and
J3 (RMS dynamic tire load) are minimized separately, and the improvement over the
conventional strut ``k | c`` (optimized the same way) is reported. Each
stiffness starts from the optimum of the one before (continuation) and from
seeded random points.
"""
from __future__ import annotations

import numpy as np

from . import design, registry
from .road import N0, Road

BASELINE = "conventional"


def case_road():
    """The study's road: velocity white noise with Gq = kappa / n0^2."""
    case = registry.literature_case()
    return Road(kind=case["road"], speed=case["speed"], gq=case["kappa"] / N0**2)


def run(stiffness=None, starts=4, gtol=1e-7):
    """Optimal J1 and J3 of every literature layout at every static stiffness.

    Parameters
    ----------
    stiffness : sequence of float, optional
        Static stiffnesses k in N/m (default: the case's 10-120 kN/m).
    starts : int
        Starting points per optimization (two optimizations per point: from the
        last optimum and from the registry's values).
    gtol : float
        Gradient tolerance (see :func:`isdref.design.optimize_h2`).

    Returns
    -------
    list of dict
        One row per (layout, k, objective): ``layout``, ``expression``, ``k``,
        ``objective``, ``J`` (the optimum), ``params`` (free elements),
        ``improvement_pct`` over the conventional strut, ``converged``.
    """
    case = registry.literature_case()
    stiffness = case["static_stiffness"] if stiffness is None else stiffness
    road = case_road()
    rows = []
    for objective in ("J1", "J3"):
        best = {}
        for lay in registry.layouts("literature"):
            free = [n for n in lay.elements if n != "k"]
            warm = dict(lay.defaults)
            for k in stiffness:
                # continuation from the last optimum, and from the registry's values
                tries = [design.optimize_h2(lay, free, minimize_what=objective, road=road,
                                            values={**x, "k": float(k)}, starts=starts, seed=i,
                                            gtol=gtol)
                         for i, x in enumerate((warm, lay.defaults))]
                r = min(tries, key=lambda t: getattr(t, objective))
                warm = {n: r.params[n] for n in free}
                J = getattr(r, objective)
                best[(lay.name, k)] = J
                rows.append({"layout": lay.name, "expression": lay.expression, "k": float(k),
                             "objective": objective, "J": J, "params": warm,
                             "converged": r.converged})
        for row in rows:
            if row["objective"] == objective:
                base = best[(BASELINE, row["k"])]
                row["improvement_pct"] = 100.0 * (base - row["J"]) / base
    return rows


def table(rows, k):
    """Rows at one stiffness as {layout: {'J1', 'J3', 'J1 %', 'J3 %'}}."""
    out = {}
    for r in rows:
        if r["k"] == k:
            d = out.setdefault(r["layout"], {"expression": r["expression"]})
            d[r["objective"]] = r["J"]
            d[f"{r['objective']} %"] = r["improvement_pct"]
    return out


def plot(fig, rows):
    """Improvement over the conventional strut vs static stiffness, J1 and J3 panels; each
    layout in its own colour and marker, so that no curve hides another."""
    from .figures import OTHERS
    axs = fig.subplots(1, 2, sharex=True)
    layouts = [n for n in dict.fromkeys(r["layout"] for r in rows) if n != BASELINE]
    # later layouts drawn smaller on top: where two optima coincide both stay visible
    looks = {n: (OTHERS[i % len(OTHERS)], "osD^vP"[i % 6], 3 + 1.2 * (len(layouts) - 1 - i))
             for i, n in enumerate(layouts)}
    for ax, objective, label in zip(axs, ("J1", "J3"), ("ride comfort J1", "tire grip J3")):
        for name in layouts:
            mine = sorted((r for r in rows if r["layout"] == name
                           and r["objective"] == objective), key=lambda r: r["k"])
            k = np.array([r["k"] for r in mine])
            imp = np.array([r["improvement_pct"] for r in mine])
            expr = next(r["expression"] for r in rows if r["layout"] == name)
            color, marker, size = looks[name]
            ax.plot(k / 1e3, imp, marker=marker, ms=size, color=color, label=f"{name}: {expr}")
            # an optimum the search did not converge on, or below k | c: not a result
            bad = np.array([_suspect(r) for r in mine])
            ax.plot(k[bad] / 1e3, imp[bad], "o", ms=9, mfc="none", mec=color, ls="none",
                    label=None)
        if any(_suspect(r) for r in rows if r["objective"] == objective
               and r["layout"] != BASELINE):
            ax.plot([], [], "o", ms=8, mfc="none", mec="0.3", ls="none",
                    label="not converged, or below k | c")
        ax.set_xlabel("static stiffness k (kN/m)")
        ax.set_ylabel(f"improvement of optimal {label} over k | c (%)")
        ax.axhline(0, color="0.6", lw=0.8)
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7)
    fig.suptitle("Standard layouts on the Smith & Wang quarter car: exact H2 optima\n(road "
                 "velocity white noise, u = 25 m/s, kappa = 5e-7 m^3/cycle)")


def _suspect(row):
    """An optimum the search did not converge on, one below k | c by more than round-off
    (1e-3 %: a bound or a local optimum, not the layout's best), or no number at all."""
    return not row["converged"] or not (row["improvement_pct"] >= -1e-3)
