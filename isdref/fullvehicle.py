"""The Full-vehicle study: do the paper's quarter-car gains of S4 with PDD over the
passive S0 survive on a full car?

The car is ``wang2024_full`` (:mod:`isdref.vehicle`): the paper's quarter car at
every corner (S0 and S4 with the paper's values), a rigid body whose roll couples
left and right, a seat off the centre line, correlated wheel tracks (coherence of
:func:`isdref.vehicle.coherence`) and the rear wheels on the front wheels' road a
wheelbase later. At each speed, S0 (passive) and S4 with the PDD law at every corner
run on the same roads (common random numbers) in the compiled engine; the quarter
car runs the same comparison on the same road (its front-left track). Reported:
each corner's J1-J3, the body's heave, pitch and roll, and the ISO 2631-1 weighted
seat (W_k), pitch and roll (W_e) RMS and VDV.

Verdict (a criterion isdref states, not the paper's): the gains *survive* when, at
every speed, every corner's J1 and the seat's W_k RMS improve by at least half of
the quarter car's J1 improvement; *weakened* when they improve by less; *lost* when
any of them gets worse.
"""
from __future__ import annotations

import numpy as np

from . import engine, vehicle, vehiclesim
from .road import Road

VEHICLE = "wang2024_full"
SPEEDS = (10.0, 15.0, 20.0, 25.0, 30.0)
BASE, TARGET = ("S0", "passive"), ("S4", "pdd")


def _pct(base, new):
    return 100.0 * (base - new) / base


def run(speeds=SPEEDS, seeds=(0, 1, 2, 3), duration=60.0, warmup=5.0, dt=1e-3,
        tracks="correlated", grade="C"):
    """S0 passive vs S4 with PDD on the full car and on the quarter car at each speed.

    Returns
    -------
    list of dict
        Per speed: ``speed``, ``S0`` and ``S4`` (:func:`isdref.vehiclesim.evaluate`),
        ``quarter`` (``{'S0', 'S4'}``: J1-J3 means), ``change_pct`` (improvements of S4
        over S0: per corner J1-J3, the body and the ISO values; positive = better).
    """
    base = vehicle.load(VEHICLE)
    rows = []
    for u in speeds:
        road = Road(grade=grade, speed=float(u))
        out = {"speed": float(u)}
        for (strut, law) in (BASE, TARGET):
            model = vehicle.build(base.with_strut(strut))
            out[strut] = vehiclesim.evaluate(model, law, road, seeds, duration, warmup, dt,
                                             tracks)
            res = engine.simulate(strut, None, law, list(seeds), duration, dt, road=road,
                                  warmup=warmup)
            out.setdefault("quarter", {})[strut] = dict(zip(("J1", "J2", "J3"),
                                                            res.J[0].mean(axis=0).tolist()))
        out["change_pct"] = _changes(out)
        rows.append(out)
    return rows


def _changes(row):
    a, b = row[BASE[0]], row[TARGET[0]]
    ch = {"corners": {c: {j: _pct(a["corners"][c][j]["mean"], b["corners"][c][j]["mean"])
                          for j in ("J1", "J2", "J3")} for c in a["corners"]},
          "body": {q: _pct(a["body"][q]["mean"], b["body"][q]["mean"]) for q in a["body"]},
          "iso2631": {k: {w: _pct(a["iso2631"][k][w]["mean"], b["iso2631"][k][w]["mean"])
                          for w in ("rms", "vdv")} for k in a["iso2631"]},
          "quarter": {j: _pct(row["quarter"][BASE[0]][j], row["quarter"][TARGET[0]][j])
                      for j in ("J1", "J2", "J3")}}
    return ch


def verdict(rows):
    """('survive' | 'weakened' | 'lost', one sentence) by the module's criterion."""
    worst, ratio = np.inf, np.inf
    for r in rows:
        ch = r["change_pct"]
        gains = [ch["corners"][c]["J1"] for c in ch["corners"]] + [ch["iso2631"]["seat_wk"]["rms"]]
        worst = min(worst, min(gains))
        q = ch["quarter"]["J1"]
        ratio = min(ratio, min(gains) / q if q > 0 else -np.inf)
    if worst < 0:
        word = "lost"
    elif ratio >= 0.5:
        word = "survive"
    else:
        word = "weakened"
    text = (f"the quarter-car gains {word}: the smallest full-car improvement (any corner's "
            f"J1 or the seat's W_k RMS, any speed) is {worst:.1f} %, {ratio:.2f} of the "
            "quarter car's J1 improvement at that speed (criterion: all >= 0.5 survive, all "
            "> 0 weakened, any < 0 lost)")
    return word, text


def plot(fig, rows):
    """Improvement of S4-PDD over S0 vs speed: J1 per corner, seat W_k and the quarter
    car (left); J3 per corner and the quarter car (right)."""
    axs = fig.subplots(1, 2, sharex=True)
    u = [r["speed"] for r in rows]
    corners = list(rows[0]["change_pct"]["corners"])
    for ax, j, label in zip(axs, ("J1", "J3"), ("body acceleration J1", "dynamic tire load J3")):
        for c in corners:
            ax.plot(u, [r["change_pct"]["corners"][c][j] for r in rows], marker="o", ms=3,
                    label=f"full car, corner {c}")
        ax.plot(u, [r["change_pct"]["quarter"][j] for r in rows], "k--", marker="s", ms=3,
                label="quarter car")
        if j == "J1":
            ax.plot(u, [r["change_pct"]["iso2631"]["seat_wk"]["rms"] for r in rows],
                    color="tab:purple", lw=2, marker="^", ms=4, label="seat, ISO 2631 W_k")
        ax.axhline(0, color="0.6", lw=0.8)
        ax.set_xlabel("speed u (m/s)")
        ax.set_title(label, fontsize=9)
        ax.set_ylabel("improvement of S4-PDD over S0 (%)")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7)
    fig.suptitle("Full car (wang2024_full, correlated tracks, grade C): do the quarter-car "
                 "gains survive?")
