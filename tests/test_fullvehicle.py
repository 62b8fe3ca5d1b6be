"""The Full-vehicle study (isdref.fullvehicle): each car against its own quarter car, like
against like, with paired intervals."""
import math

import numpy as np
import pytest
from scipy import stats

from isdref import fullvehicle, quartercar, vehicle


def test_the_paper_cars_quarter_car_is_the_papers_quarter_car():
    # wang2024_full is the paper's quarter car at four corners: its front-left corner alone
    # must be that car, mechanism and all
    one = vehicle.build(fullvehicle.quarter_of(vehicle.load("wang2024_full").with_strut("S4")))
    paper = quartercar.build("S4")
    for name in ("Mg", "Kg", "attach", "Br", "Bu"):
        assert np.array_equal(getattr(one.mech, name), getattr(paper.mech, name))
    assert np.array_equal(one.real.A, paper.real.A)


def test_a_quarter_car_carries_its_static_share_of_the_body():
    # the four shares add up to the body and balance its moment about the centre of gravity
    v = vehicle.load("bmw320i_full")
    share = {c.name: fullvehicle.quarter_of(v, c.name).ms for c in v.corners}
    assert sum(share.values()) == pytest.approx(v.ms, rel=1e-14)
    front, rear = share["FL"] + share["FR"], share["RL"] + share["RR"]
    assert front * v.a == pytest.approx(rear * v.b, rel=1e-14)
    assert share["FL"] == share["FR"] and share["FL"] != share["RL"]


def test_an_improvement_is_the_paired_per_seed_mean_with_its_t_interval():
    s0 = {"values": [2.0, 2.2, 1.9, 2.1]}
    s4 = {"values": [1.6, 1.9, 1.5, 1.8]}
    mean, half = fullvehicle._improvement(s0, s4, 1.0)
    per_seed = [100 * (a - b) / a for a, b in zip(s0["values"], s4["values"])]
    lo, hi = stats.t.interval(0.95, 3, loc=np.mean(per_seed), scale=stats.sem(per_seed))
    assert mean == pytest.approx(np.mean(per_seed)) and half == pytest.approx((hi - lo) / 2)


def _row(car, corner_j1, seat_wk, quarter_j1, quarter_wk):
    corners = {c: {"J1": corner_j1, "J2": 0.0, "J3": -5.0} for c in ("FL", "FR", "RL", "RR")}
    pct = {"corners": corners, "iso2631": {"seat_wk": {"rms": seat_wk, "vdv": seat_wk}},
           "quarter": {"J1": quarter_j1, "J2": 0.0, "J3": -5.0, "W_k": quarter_wk}}
    zero = {"corners": {c: {"J1": 1.0} for c in corners},
            "iso2631": {"seat_wk": {"rms": 1.0}}}
    return {"car": car, "speed": 20.0, "change_pct": pct, "change_ci95": zero}


def test_the_verdict_compares_the_seat_w_k_with_the_quarter_cars_w_k():
    # W_k-weighted improvements are smaller than unweighted ones: 8 % of W_k against the
    # quarter car's 10 % of W_k is 0.8 of it (survive), though 8 / 20 of its J1 would be 0.4
    word, text = fullvehicle.verdict([_row("A", 18.0, 8.0, 20.0, 10.0)])
    assert word == "survive" and "0.80" in text
    assert fullvehicle.verdict([_row("A", 18.0, 4.0, 20.0, 10.0)])[0] == "weakened"
    assert fullvehicle.verdict([_row("A", 18.0, -1.0, 20.0, 10.0)])[0] == "lost"
    assert fullvehicle.verdict([_row("A", math.nan, 8.0, 20.0, 10.0)])[0] == "lost"


def test_the_study_takes_the_worse_car():
    rows = [_row("A", 18.0, 8.0, 20.0, 10.0), _row("B", 18.0, 4.0, 20.0, 10.0)]
    word, text = fullvehicle.verdict(rows)
    assert word == "weakened" and "on A they survive" in text and "on B they weakened" in text


def test_the_study_runs_each_car_and_its_quarter_car_on_shared_seeds():
    rows = fullvehicle.run(cars=("bmw320i_full",), speeds=(20.0,), seeds=(0, 1), duration=3.0,
                           warmup=0.5)
    (r,) = rows
    assert r["car"] == "bmw320i_full" and r["quarter_ms"] == pytest.approx(
        965.71 * 1.4227 / (2 * (1.1562 + 1.4227)))
    assert r["S0"]["seeds"] == r["quarter"]["S4"]["seeds"] == [0, 1]
    q = r["quarter"]
    ch = 100 * (1 - np.array(q["S4"]["iso2631"]["seat_wk"]["rms"]["values"])
                / np.array(q["S0"]["iso2631"]["seat_wk"]["rms"]["values"]))
    assert r["change_pct"]["quarter"]["W_k"] == pytest.approx(ch.mean())
    assert r["change_ci95"]["quarter"]["W_k"] > 0


def test_a_metric_zero_by_symmetry_has_no_change():
    # identical tracks under the paper's left-right symmetric car: no roll in exact
    # arithmetic (1e-16 rad/s^2 of round-off here), so its "change" is no number, while
    # heave and pitch are
    (r,) = fullvehicle.run(cars=("wang2024_full",), speeds=(20.0,), seeds=(0, 1),
                           duration=2.0, warmup=0.5, tracks="identical")
    heave = r["S0"]["body"]["heave_acc"]["mean"]
    assert r["S0"]["body"]["roll_acc"]["mean"] < 1e-12 * heave
    ch, ci = r["change_pct"], r["change_ci95"]
    assert ch["body"]["roll_acc"] is None and ci["body"]["roll_acc"] is None
    assert ch["iso2631"]["roll_we"]["rms"] is None
    assert all(isinstance(ch["body"][k], float) for k in ("heave_acc", "pitch_acc", "seat_acc"))
    assert fullvehicle.verdict([r])                       # the verdict reads no roll


def test_a_half_cars_quarter_car_and_a_corner_it_does_not_have():
    half = vehicle.load("wang2024_half")
    assert fullvehicle.quarter_of(half).ms == pytest.approx(320.0)        # its front corner
    with pytest.raises(fullvehicle.IsdrefError, match="has no corner 'FL'"):
        fullvehicle.quarter_of(half, "FL")


def test_the_verdict_says_when_an_interval_leaves_it_undecided():
    row = _row("A", 18.0, 8.0, 20.0, 10.0)
    row["change_ci95"]["iso2631"]["seat_wk"]["rms"] = 9.0          # 8 % +- 9 %
    assert "not decided at these seeds" in fullvehicle.verdict([row])[1]
