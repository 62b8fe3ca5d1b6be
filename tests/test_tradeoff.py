"""The J1-J3 trade-off: exact passive optima per J3 bound and the PDD grid's front."""
import numpy as np
import pytest

from isdref import linear, paper, quartercar, tradeoff
from isdref.errors import IsdrefError
from isdref.road import Road

ROAD = Road()


@pytest.fixture(scope="module")
def s0():
    car = quartercar.build("S0")
    return linear.stationary_rms(car, car.c, ROAD)


@pytest.fixture(scope="module")
def curve(s0):
    return tradeoff.passive_curve("k1 | c", {"k1": 22000.0, "c": 1000.0}, points=6, road=ROAD,
                                  also=(s0["J3"],))


def test_every_point_is_feasible_and_recomputes(curve):
    # each point keeps its bounds, and its J1-J3 are the linear reference's for its params
    # (another code path: python-control's Lyapunov solve of the realized car)
    j2 = paper.constraints()["J2_max"]["value"]
    assert len({round(p["J3"], 6) for p in curve.points}) >= 6
    for p in curve.points:
        assert p["J3"] <= p["bound"] * (1 + 1e-9) and p["J2"] <= j2 * (1 + 1e-9)
        car = quartercar.build("k1 | c", p["params"])
        J = linear.stationary_rms(car, car.c, ROAD)
        for k in ("J1", "J2", "J3"):
            assert J[k] == pytest.approx(p[k], rel=1e-9)


def test_a_looser_bound_never_costs_comfort(curve):
    J1 = [p["J1"] for p in curve.points]
    J3 = [p["J3"] for p in curve.points]
    assert J3 == sorted(J3)
    assert all(b <= a * (1 + 1e-9) for a, b in zip(J1, J1[1:]))


def test_at_s0s_own_tire_load_re_tuning_beats_s0(curve, s0):
    # S0 is a k1 | c design with J3 = J3(S0): the optimum under that bound can only be
    # better, and the sweep holds that bound exactly
    at = next(p for p in curve.points if p["bound"] == pytest.approx(s0["J3"], rel=1e-12))
    assert at["J1"] < s0["J1"]
    assert tradeoff.least_j1(curve.to_dict(), s0["J3"]) == at["J1"]


def test_the_pdd_front_is_the_lower_envelope():
    # rows cmin, columns cmax; NaN where cmin > cmax. Hand-made: (J3, J1) pairs
    J1 = np.array([[1.5, 1.2, 1.1], [np.nan, 1.3, 1.0], [np.nan, np.nan, 1.4]])
    J3 = np.array([[900., 1000., 1200.], [np.nan, 950., 1300.], [np.nan, np.nan, 800.]])
    c = tradeoff.pdd_curve({"cmin": np.array([0., 500., 1000.]),
                            "cmax": np.array([1000., 2000., 3000.]), "J": [J1, J1 * 0.01, J3]})
    # (900, 1.5) is beaten by (800, 1.4): off the front
    assert [(p["J3"], p["J1"]) for p in c.points] == [(800., 1.4), (950., 1.3), (1000., 1.2),
                                                      (1200., 1.1), (1300., 1.0)]
    assert c.points[0]["params"] == {"cmin": 1000.0, "cmax": 3000.0}


def test_bad_sweeps_are_refused():
    with pytest.raises(IsdrefError, match="points must be an integer of at least 2"):
        tradeoff.passive_curve("k1 | c", {"k1": 22000.0, "c": 1000.0}, points=1)


def test_a_design_on_the_same_axes_gets_a_point_at_its_j3(s0):
    rows = [{"stage": "linear", "feasible": True, "elements": 0, "expression": "k1 | c",
             "params": {"k1": 22000.0, "c": 1000.0}}]
    grid = {"cmin": np.array([0.0]), "cmax": np.array([1000.0]),
            "J": [np.array([[1.6]]), np.array([[0.02]]), np.array([[1300.0]])]}
    design = {"J1": 1.5, "J2": 0.02, "J3": 1400.0, "J1_ci95": [1.49, 1.51]}
    tr = tradeoff.run({"networks": rows, "settings": {}}, grid, points=3,
                      designs={"a design": design}).to_dict()
    assert tradeoff.Tradeoff.from_dict(tr).to_dict() == tr
    passive = tr["curves"][0]
    assert [p["bound"] for p in passive["points"]].count(1400.0) == 1
    assert tradeoff.least_j1(passive, 1400.0) < tradeoff.least_j1(passive, s0["J3"])
    assert tr["designs"] == {"a design": design} and tr["curves"][-1]["points"][0]["J1"] == 1.6
