"""The Full-vehicle study: do the paper's quarter-car gains of S4 with PDD over the
passive S0 survive on a full car?

Two full cars (:mod:`isdref.vehicle`): ``wang2024_full``, the paper's quarter car at every
corner on a body whose pitch inertia is ms a b with a = b (pitch and heave do not couple
through the front and rear springs), and ``bmw320i_full`` (a BMW 320i: a != b, its own
masses, tires and inertias), both with S0 and S4 at every corner (the paper's values). Each
has a rigid body whose roll couples left and right, a seat off the centre line, correlated
wheel tracks (coherence of :func:`isdref.vehicle.coherence`) and the rear wheels on the
front wheels' road a wheelbase later. Its quarter car (:func:`quarter_of`) is its front-left
corner alone: the static share of the body on that wheel, the wheel, tire and strut,
simulated by the same engine as a car of one corner. At each speed S0 (passive) and S4 with
the PDD law run on the same roads (common random numbers: the same seeds for both struts)
in the compiled engine, full car and quarter car alike. Reported: each corner's J1-J3, the
body's heave, pitch and roll, the ISO 2631-1 weighted seat (W_k), pitch and roll (W_e) RMS
and VDV, and for the quarter car its body's W_k. Every improvement is the mean of the
per-seed improvements (paired: S0 and S4 on one road) with its 95 % interval (Student's t,
:func:`isdref.montecarlo.ci95`).

Verdict (a criterion isdref states, not the paper's), like against like: the gains *survive*
on a car when, at every speed, every corner's J1 improvement is at least half of its quarter
car's J1 improvement and the seat's W_k improvement at least half of the quarter car's W_k
improvement; *weakened* when they improve by less; *lost* when any of them gets worse. The
study's verdict is the worse of the two cars'.
"""
from __future__ import annotations

import math

from . import montecarlo, vehicle, vehiclesim
from .errors import IsdrefError
from .road import Road

CARS = ("wang2024_full", "bmw320i_full")
VEHICLE = CARS[0]                    # the paper's car, whose MuJoCo model the report checks
CORNER = "FL"                        # the corner a full car's quarter car is made of
SPEEDS = (10.0, 15.0, 20.0, 25.0, 30.0)
BASE, TARGET = ("S0", "passive"), ("S4", "pdd")
WORDS = ("lost", "weakened", "survive")          # worst first
# A metric whose every run is below this fraction of the body's heave acceleration RMS is
# zero but for round-off (roll on identical tracks under a left-right symmetric car: 1e-16
# against 1): its change is no number (None), not a ratio of round-offs
ZERO_RTOL = 1e-9


def quarter_of(full, corner=None):
    """The quarter car of one corner of a full or half car.

    Parameters
    ----------
    full : vehicle.Vehicle
    corner : str, optional
        Default: :data:`CORNER` on a full car, the front corner on a half car.

    Returns
    -------
    vehicle.Vehicle
        Kind 'quarter': the corner's wheel, tire and strut under the static share of the
        body's mass on that wheel, ms b / (n (a + b)) at a front wheel and ms a / (n (a + b))
        at a rear one, n the wheels on the axle (kg).
    """
    names = [k.name for k in full.corners]
    corner = corner or (CORNER if CORNER in names else names[0])
    if corner not in names:
        raise IsdrefError(f"{full.name} has no corner {corner!r}; its corners: "
                          f"{', '.join(names)}")
    c = full.corners[names.index(corner)]
    axle = sum(k.rear == c.rear for k in full.corners)
    ms = full.ms * (full.a if c.rear else full.b) / (axle * full.wheelbase)
    wheel = vehicle.Corner("Q", 0.0, 0.0, c.mu, c.kt, c.layout, c.values, 0, False)
    return vehicle.Vehicle(f"{full.name} {corner}", "quarter", ms, 0.0, 0.0, 0.0, 0.0, 0.0,
                           0.0, (0.0, 0.0), (wheel,), full.source, full.provenance)


def run(cars=CARS, speeds=SPEEDS, seeds=(0, 1, 2, 3), duration=60.0, warmup=5.0, dt=1e-3,
        tracks="correlated", grade="C"):
    """S0 passive vs S4 with PDD on each full car and its quarter car at each speed.

    Returns
    -------
    list of dict
        Per car and speed: ``car``, ``speed``, ``tracks``, ``grade``, ``quarter_ms``
        (kg), ``S0`` and ``S4`` (:func:`isdref.vehiclesim.evaluate` of the full car),
        ``quarter`` (``{'S0', 'S4'}``: the same of its quarter car), ``change_pct``
        (improvements of S4 over S0, means of the per-seed improvements: per corner
        J1-J3, the body, the ISO values, and the quarter car's J1-J3 and W_k; positive =
        better; None for a metric zero in both, such as roll on identical tracks:
        :data:`ZERO_RTOL`) and ``change_ci95`` (their 95 % half-widths, same keys).
    """
    rows = []
    for name in cars:
        base = vehicle.load(name)
        for u in speeds:
            road = Road(grade=grade, speed=float(u))
            out = {"car": name, "speed": float(u), "tracks": tracks, "grade": grade,
                   "quarter_ms": quarter_of(base).ms, "quarter": {}}
            for strut, law in (BASE, TARGET):
                car = base.with_strut(strut)
                out[strut] = vehiclesim.evaluate(vehicle.build(car), law, road, seeds,
                                                 duration, warmup, dt, tracks)
                out["quarter"][strut] = vehiclesim.evaluate(vehicle.build(quarter_of(car)),
                                                            law, road, seeds, duration,
                                                            warmup, dt)
            out["change_pct"], out["change_ci95"] = _changes(out)
            rows.append(out)
    return rows


def _improvement(a, b, scale):
    """Mean and 95 % half-width of the per-seed improvement 100 (a - b) / a (%) of two
    metrics of :func:`isdref.vehiclesim.evaluate` on the same seeds; (None, None) where
    both are zero but for round-off against `scale` (:data:`ZERO_RTOL`)."""
    if all(abs(v) <= ZERO_RTOL * scale for v in (*a["values"], *b["values"])):
        return None, None
    return montecarlo.ci95([100.0 * (x - y) / x for x, y in zip(a["values"], b["values"])])


def _changes(row):
    a, b = row[BASE[0]], row[TARGET[0]]
    qa, qb = row["quarter"][BASE[0]], row["quarter"][TARGET[0]]
    pairs = {"corners": {c: {j: (a["corners"][c][j], b["corners"][c][j])
                             for j in ("J1", "J2", "J3")} for c in a["corners"]},
             "body": {q: (a["body"][q], b["body"][q]) for q in a["body"]},
             "iso2631": {k: {w: (a["iso2631"][k][w], b["iso2631"][k][w]) for w in ("rms", "vdv")}
                         for k in a["iso2631"]},
             "quarter": {**{j: (qa["corners"]["Q"][j], qb["corners"]["Q"][j])
                            for j in ("J1", "J2", "J3")},
                         "W_k": (qa["iso2631"]["seat_wk"]["rms"], qb["iso2631"]["seat_wk"]["rms"])}}

    scale = min(a["body"]["heave_acc"]["mean"], b["body"]["heave_acc"]["mean"])

    def walk(d, k):
        return {key: walk(v, k) if isinstance(v, dict) else _improvement(*v, scale)[k]
                for key, v in d.items()}

    return walk(pairs, 0), walk(pairs, 1)


def _car_verdict(rows):
    """(word, worst gain (%), its 95 % half-width, what it is, speed, ratio) of one car's
    rows by the module's criterion; a gain that is no number counts as the worst (lost)."""
    gains = []                               # (gain %, half-width, what, speed, like gain %)
    for r in rows:
        ch, ci, q = r["change_pct"], r["change_ci95"], r["change_pct"]["quarter"]
        gains += [(ch["corners"][c]["J1"], ci["corners"][c]["J1"], f"corner {c}'s J1",
                   r["speed"], q["J1"]) for c in ch["corners"]]
        gains.append((ch["iso2631"]["seat_wk"]["rms"], ci["iso2631"]["seat_wk"]["rms"],
                      "the seat's W_k RMS", r["speed"], q["W_k"]))
    worst = min(gains, key=lambda t: t[0] if t[0] >= -math.inf else -math.inf)
    ratio = min(g / ref if ref > 0 else -math.inf for g, _, _, _, ref in gains)
    if not all(g >= 0 for g, *_ in gains):
        word = "lost"
    else:
        word = "survive" if ratio >= 0.5 else "weakened"
    return (word,) + worst[:4] + (ratio,)


def verdict(rows):
    """('survive' | 'weakened' | 'lost', one sentence) by the module's criterion: per car,
    and the worse of the cars for the study."""
    parts, words = [], []
    for name in dict.fromkeys(r["car"] for r in rows):
        word, g, h, what, speed, ratio = _car_verdict([r for r in rows if r["car"] == name])
        words.append(word)
        interval = f"[{g - h:.1f}, {g + h:.1f}]" if h > 0 else "(one seed: no interval)"
        undecided = " -- its interval reaches below 0: not decided at these seeds" \
            if h > 0 and not g - h > 0 else ""
        parts.append(f"on {name} they {word} (smallest improvement: {what}, {g:.1f} % "
                     f"{interval} at {speed:g} m/s{undecided}; the smallest ratio to its "
                     f"quarter car's like improvement {ratio:.2f})")
    word = min(words, key=WORDS.index)
    text = (f"the quarter-car gains {word}: " + "; ".join(parts) + " (criterion: every "
            "corner's J1 and the seat's W_k improve by at least 0.5 of the quarter car's J1 "
            "and W_k improvements: survive; all > 0: weakened; any < 0: lost; 95 % intervals "
            "of paired per-seed means)")
    return word, text


def plot(fig, rows):
    """Improvement of S4-PDD over S0 vs speed, one row of panels per car: J1 per corner and
    the quarter car's J1, the seat's W_k and the quarter car's W_k (left); J3 per corner and
    the quarter car's (right); 95 % intervals as bars on the seat and the quarter car."""
    cars = list(dict.fromkeys(r["car"] for r in rows))
    axs = fig.subplots(len(cars), 2, sharex=True, squeeze=False)
    for row_axs, name in zip(axs, cars):
        mine = [r for r in rows if r["car"] == name]
        u = [r["speed"] for r in mine]
        for ax, j, label in zip(row_axs, ("J1", "J3"), ("body acceleration J1 and W_k",
                                                         "dynamic tire load J3")):
            for c in mine[0]["change_pct"]["corners"]:
                ax.plot(u, [r["change_pct"]["corners"][c][j] for r in mine], marker="o",
                        ms=3, lw=1, label=f"full car, corner {c}")
            ax.errorbar(u, [r["change_pct"]["quarter"][j] for r in mine],
                        yerr=[r["change_ci95"]["quarter"][j] for r in mine], fmt="k--s",
                        ms=3, capsize=2, label=f"quarter car, {j}")
            if j == "J1":
                ax.errorbar(u, [r["change_pct"]["iso2631"]["seat_wk"]["rms"] for r in mine],
                            yerr=[r["change_ci95"]["iso2631"]["seat_wk"]["rms"] for r in mine],
                            color="tab:purple", lw=2, marker="^", ms=4, capsize=2,
                            label="full car, seat W_k")
                ax.errorbar(u, [r["change_pct"]["quarter"]["W_k"] for r in mine],
                            yerr=[r["change_ci95"]["quarter"]["W_k"] for r in mine],
                            color="tab:purple", ls=":", marker="v", ms=4, capsize=2,
                            label="quarter car, W_k")
            ax.axhline(0, color="0.6", lw=0.8)
            ax.set_title(f"{name}: {label}", fontsize=9)
            ax.set_ylabel("improvement of S4-PDD over S0 (%)", fontsize=8)
            ax.grid(alpha=0.3)
        row_axs[0].legend(fontsize=6, ncol=2)
    for ax in axs[-1]:
        ax.set_xlabel("speed u (m/s)")
    fig.suptitle(f"Full cars ({', '.join(cars)}; {rows[0]['tracks']} tracks, grade "
                 f"{rows[0]['grade']}): do the quarter-car gains survive?")
