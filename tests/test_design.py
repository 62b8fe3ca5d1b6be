"""Exact linear design against closed-form optima and its own invariants."""
import math

import numpy as np
import pytest

from isdref import _exact, cli, design, linear, quartercar, strictjson
from isdref.errors import IsdrefError
from isdref.road import Road

ROAD = Road(kind="white-velocity", speed=25.0, gq=5e-5)     # kappa = 5e-7 m^3/cycle, u = 25 m/s
MS, MU, KT = 250.0, 35.0, 150e3


def closed_forms(k):
    """Optimal damping of the conventional strut k | c under road velocity white noise,
    with J1* and J3* (Scheibe & Smith 2009; derived independently in the closing note):
    c1* = k sqrt(M / kt), J1*^2 = q k sqrt(kt M) / ms^2; c3*^2 = R / (kt M^3),
    J3*^2 = q sqrt(kt M R) / ms^2, with M = ms + mu, R = (k M^2 - kt ms mu)^2 + kt^2 ms^3 mu
    and q = 4 pi^2 kappa u the road velocity's intensity."""
    M = MS + MU
    q = 4 * math.pi**2 * 5e-7 * 25.0
    R = (k * M**2 - KT * MS * MU) ** 2 + KT**2 * MS**3 * MU
    return (k * math.sqrt(M / KT), math.sqrt(q * k * math.sqrt(KT * M)) / MS,
            math.sqrt(R / (KT * M**3)), math.sqrt(q * math.sqrt(KT * M * R)) / MS)


@pytest.mark.parametrize("k", [10e3, 60e3, 120e3])
def test_conventional_strut_optimum_is_the_closed_form(k):
    # the optimum is flat (J ~ J* (1 + a dc^2)), so J alone pins c only to ~1e-8; the
    # exact gradient (adjoint Lyapunov + complex steps) reaches it to better than 1e-6
    c1, J1, c3, J3 = closed_forms(k)
    r1 = design.optimize_h2("conventional", ["c"], road=ROAD, values={"k": k})
    r3 = design.optimize_h2("conventional", ["c"], road=ROAD, values={"k": k}, minimize_what="J3")
    assert r1.params["c"] == pytest.approx(c1, rel=1e-6) and r1.J1 == pytest.approx(J1, rel=1e-9)
    assert r3.params["c"] == pytest.approx(c3, rel=1e-6) and r3.J3 == pytest.approx(J3, rel=1e-9)
    assert r1.converged and r3.converged


def test_gradient_against_central_differences():
    # adjoint + complex-step gradient vs a central difference of the exact RMS
    # (step 1e-5 relative: truncation ~1e-10, round-off ~1e-9 of the slope)
    car = quartercar.build("tid")
    obj = _exact.Objective(car, ["c", "k2", "b"], ROAD)
    theta = np.array([2400.0, 2.4e4, 190.0])
    J, g = obj.evaluate(theta)
    for k in range(3):
        h = 1e-5 * theta[k]
        up, dn = theta.copy(), theta.copy()
        up[k] += h
        dn[k] -= h
        fd = (obj.evaluate(up)[0] - obj.evaluate(dn)[0]) / (2 * h)
        np.testing.assert_allclose(g[:, k], fd, rtol=1e-6, atol=1e-12 * np.abs(J).max())


def test_series_layout_beats_conventional_and_matches_lyapunov():
    r = design.optimize_h2("series", ["c", "b"], road=ROAD)
    c1, J1, _, _ = closed_forms(60e3)
    assert r.J1 < J1                                          # the inerter helps ride comfort
    car = quartercar.build("series", r.params)
    assert linear.stationary_rms(car, 0.0, ROAD)["J1"] == pytest.approx(r.J1, rel=1e-12)


@pytest.mark.parametrize("reading", ["absolute", "relative"])
def test_paper_constraints_are_respected(reading):
    # S4's linear model (fixed damper free too) under eq. 23's J2, J3 bounds: the
    # unconstrained optimum violates J3 (1927 N), the constrained one sits on it; the
    # relative reading scales G/3 by S0's exact J3 against the paper's S0 row (1150.3 N)
    from isdref import linear
    g3 = 3650 / 3 * (linear.s0_exact(Road())[2] / 1150.3 if reading == "relative" else 1.0)
    free = ["k1", "c", "k2", "k3", "k4", "b"]
    free_run = design.optimize_h2("S4", free, road=Road(), starts=2)
    r = design.optimize_h2("S4", free, road=Road(), constraints="paper", starts=2,
                           reading=reading)
    assert free_run.J3 > g3 and r.feasible and r.J1 > free_run.J1
    assert r.J2 <= 0.08 / 3 * (1 + 1e-6) and r.J3 == pytest.approx(g3, rel=1e-6)
    assert r.active_constraints == [f"J3 <= {g3:.5g}"]
    # comfort wants the softest k1 eq. 24 allows: the optimum rests on its lower bound
    assert "k1 >= 10000" in r.active_bounds and r.params["k1"] == pytest.approx(1e4, rel=1e-6)


def test_the_element_bounds_an_optimum_rests_on_are_named():
    names = ["k1", "k2", "b", "c", "k3", "k4", "cmin", "k5"]
    values = [1e4, 1e4 * (1 - 1e-7), 4e-3, 500.0, float("nan"), 1e-3, 0.0, 7.0]
    lower = [1e4, 1e-2, 4e-3, 0.0, 1.0, 0.0, 0.0, 7.0]
    upper = [2.5e4, 1e4, 4000.0, 1e4, 2.0, 1e4, 1e4, 7.0]
    got = design.active_bounds(names, values, lower, upper)
    # c inside, k3 not a number, k5 fixed; k4 within 1e-6 of its range above 0, cmin at 0
    assert got == ["k1 >= 10000", "k2 <= 10000", "b -> 0", "k4 -> 0", "cmin -> 0"]


@pytest.mark.parametrize("kwargs, words", [
    (dict(free=["zeta"]), "not an element"),
    (dict(free=[]), "at least one"),
    (dict(free=["c", "c"]), "twice"),
    (dict(free=["c"], bounds={"c": (5.0, 1.0)}), "low < high"),
    (dict(free=["c"], bounds={"b": (0.0, 1.0)}), "not a free parameter"),
    (dict(free=["c"], minimize_what="J9"), "minimize_what must be one of"),
])
def test_bad_design_input(kwargs, words):
    with pytest.raises(IsdrefError, match=words):
        design.optimize_h2("series", road=ROAD, **kwargs)


def test_cli_optimize_h2_json(capsys):
    code = cli.main(["optimize", "--network", "k | c", "--objective", "h2", "--free", "c",
                     "--set", "k=60000", "--vehicle", "smith_wang2004", "--road",
                     "white-velocity", "--gq", "5e-5", "--speed", "25", "--json"])
    out = strictjson.loads(capsys.readouterr().out)
    assert code == 0 and {"params", "J1", "J2", "J3", "feasible"} <= set(out)
    assert out["params"]["c"] == pytest.approx(closed_forms(60e3)[0], rel=1e-6)


def test_every_gradient_handed_to_scipy_is_contiguous(monkeypatch):
    # scipy 1.17.1's SLSQP silently returns a wrong optimum when a gradient callback returns
    # a non-contiguous array (this g, unwrapped, ends at [1, 0] "successfully"); wrapped by
    # design._contiguous it finds [1, 2], and every jac isdref hands to scipy is wrapped
    from scipy import optimize as so

    def g(x):
        return np.array([[2 * (x[0] - 1), 0.0], [20 * (x[1] - 2), 0.0]]).T[0]

    def f(x):
        return (x[0] - 1) ** 2 + 10 * (x[1] - 2) ** 2

    ok = so.minimize(f, [0.0, 0.0], jac=design._contiguous(g), method="SLSQP").x
    assert np.allclose(ok, [1.0, 2.0], atol=1e-6)
    seen = []

    def spy(fun, x0, jac=None, constraints=(), **kw):
        for j in [jac] + [c["jac"] for c in constraints]:
            out = j(np.asarray(x0))
            seen.append(out.flags["C_CONTIGUOUS"] and out.dtype == np.float64)
        return so.minimize(fun, x0, jac=jac, constraints=constraints, **kw)

    monkeypatch.setattr(design, "minimize", spy)
    design.optimize_h2("S0", ["k1", "c"], constraints="paper", starts=1)
    design.optimize_h2("S0", ["k1", "c"], starts=1)
    assert seen and all(seen)


LITERATURE_ROAD = Road(kind="white-velocity", speed=25.0, gq=5e-7 / 0.1**2)   # layouts.toml


@pytest.mark.parametrize("name", ["conventional", "parallel", "series", "tid"])
def test_literature_defaults_said_j1_optimal_are(name):
    # layouts.toml calls these defaults J1-optimal at k = 60 kN/m: no search beats them
    # (beyond their rounding); the earlier tid defaults were 5.0 % above the optimum
    car = quartercar.build(name)
    free = [e for e in car.layout.elements if e != "k"]
    J0 = linear.stationary_rms(car, car.c, LITERATURE_ROAD)["J1"]
    r = design.optimize_h2(name, free, road=LITERATURE_ROAD, starts=12)
    assert r.J1 >= J0 * (1 - 1e-6) and r.J1 == pytest.approx(J0, rel=1e-5)


@pytest.mark.parametrize("name, bound", [("relaxed-parallel", 1e6), ("damper-series-kb", 1.0)])
def test_layouts_without_an_interior_optimum_end_on_their_k2_bound(name, bound):
    # relaxed-parallel improves as k2 grows (towards the parallel layout), damper-series-kb
    # as k2 -> 0 (towards the series layout; 1 N/m is the least value the search keeps)
    free = ["k2", "c", "b"]
    r = design.optimize_h2(name, free, road=LITERATURE_ROAD, starts=12)
    assert r.params["k2"] == pytest.approx(bound, rel=1e-9)
    if name == "relaxed-parallel":
        wider = design.optimize_h2(name, free, {"k2": (0.0, 1e7)}, road=LITERATURE_ROAD,
                                   starts=12)
        assert wider.J1 < r.J1 * (1 - 1e-2)
    else:
        series = design.optimize_h2("series", ["c", "b"], road=LITERATURE_ROAD)
        assert r.J1 == pytest.approx(series.J1, rel=1e-5)


def test_kkt_residual_balances_active_constraints_and_bounds_only():
    # minimum of f = u0 + u1 on c(u) = u0 + 2 u1 - 1 >= 0 with u in [0, 1]: u = (0, 0.5),
    # where g = (1, 1) = 0.5 grad c + 0.5 e0 (the bound u0 >= 0)
    g, grad_c = np.array([1.0, 1.0]), np.array([1.0, 2.0])
    assert design.kkt_residual(g, np.array([0.0, 0.5]), [grad_c]) < 1e-12
    assert design.kkt_residual(g, np.array([0.2, 0.4]), [grad_c]) > 0.1    # u0 could fall
    assert design.kkt_residual(-g, np.array([0.0, 0.5]), [grad_c]) > 0.1   # wrong sign
    assert design.kkt_residual(g, np.array([0.3, 0.3]), []) == 1.0         # nothing active


def test_a_constrained_optimum_stays_on_its_bound_and_is_judged_converged():
    # the best evaluated point used to replace SLSQP's end when it was lower by trading the
    # 1e-6 tolerance of J3's bound: it ended off the bound and 'not converged'
    from isdref import topology
    s = topology.Settings(max_elements=2, reading="absolute")     # where it was found
    bounds, start = topology._bounds_and_start("k1 | c | (k2 + c2)")
    r = design.optimize_h2("k1 | c | (k2 + c2)", list(bounds), bounds, "J1", start, s.road,
                           constraints=s.limits(), starts=4, seed=0)
    lim = s.limits()["J3"]
    assert r.converged and r.active_constraints == [f"J3 <= {lim:.5g}"]
    assert abs(r.J3 / lim - 1) < 1e-9
