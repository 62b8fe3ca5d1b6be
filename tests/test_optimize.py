"""PIO (eqs. 15-21) on known functions, against DE, and the design problem."""
import numpy as np
import pytest

from isdref import optimize as O
from isdref import paper
from isdref.errors import IsdrefError


def sphere(X):
    return (X**2).sum(axis=1)


def rosenbrock(X):
    return (100 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1 - X[:, :-1]) ** 2).sum(axis=1)


def rastrigin(X):
    return 10 * X.shape[1] + (X**2 - 10 * np.cos(2 * np.pi * X)).sum(axis=1)


# Median over 5 seeds of the best value after 3000 evaluations must be below `tol`.
# Tolerances are set from measured medians (in brackets) with a margin: basic PIO
# converges fast but prematurely, so the harder cases only reach the optimum's basin.
CASES = [
    (sphere, 2, 5.0, 1e-8),        # [8e-31]
    (sphere, 4, 5.0, 1e-4),        # [~1e-8]
    (sphere, 6, 5.0, 1e-2),        # [8e-5]
    (rosenbrock, 2, 2.0, 0.1),     # [5e-3]
    (rosenbrock, 4, 2.0, 5.0),     # [~1]: the banana valley, not its end
    (rastrigin, 2, 5.12, 1.0),     # [0]: global minimum in most runs
    (rastrigin, 6, 5.12, 20.0),    # [9]: a few local minima away (global 0)
]


@pytest.mark.parametrize("fun, d, half, tol", CASES,
                         ids=[f"{c[0].__name__}{c[1]}" for c in CASES])
def test_pio_on_known_functions(fun, d, half, tol):
    best = [O.pio(fun, [-half] * d, [half] * d, budget=3000, seed=s).f for s in range(5)]
    assert np.median(best) < tol


def test_pio_respects_budget_bounds_and_seed():
    calls = []

    def f(X):
        calls.append(len(X))
        assert np.all(X >= -1) and np.all(X <= 2)
        return sphere(X - 0.5)

    a = O.pio(f, [-1, -1], [2, 2], budget=500, seed=3)
    assert sum(calls) == a.n_evals <= 500
    b = O.pio(f, [-1, -1], [2, 2], budget=500, seed=3)
    assert np.array_equal(a.x, b.x) and a.f == b.f
    assert np.all(np.diff(a.history) <= 0)                   # best value never worsens


def test_de_comparison_same_budget():
    # DE on the same batch objective and budget: on these functions scipy's DE is
    # at least as good as basic PIO (a finding reported in the closing note).
    for fun, d, half in ((sphere, 4, 5.0), (rastrigin, 4, 5.12)):
        p = np.median([O.pio(fun, [-half] * d, [half] * d, 3000, seed=s).f for s in range(3)])
        r = [O.de(fun, [-half] * d, [half] * d, 3000, seed=s) for s in range(3)]
        assert all(x.n_evals <= 3000 + 30 for x in r)
        assert np.median([x.f for x in r]) <= p + 1e-12


@pytest.mark.parametrize("kwargs", [dict(budget=10), dict(n_pigeons=1)])
def test_pio_bad_arguments(kwargs):
    with pytest.raises(IsdrefError):
        O.pio(sphere, [0, 0], [1, 1], **({"budget": 100} | kwargs))


def test_design_problem_bounds_and_readings():
    a = O.DesignProblem("S4", seeds=(0,), duration=2.0, reading="absolute")
    assert a.names == ("k1", "k2", "k3", "k4", "b", "cmax", "cmin")
    assert a.lower[0] == 10000 and a.upper[4] == 4000
    assert O.DesignProblem("S4", seeds=(0,), duration=2.0, k1_reading="prose").lower[0] == 15000
    assert O.DesignProblem("S4", seeds=(0,), duration=2.0).reading == "relative"
    np.testing.assert_allclose(a.limits, [1.607, 0.08 / 3, 3650 / 3])
    rel = O.DesignProblem("S2", seeds=(0,), duration=2.0, reading="relative")
    s0 = rel.simulate_s0()
    assert rel.limits[2] == pytest.approx(3650 / 3 / 1150.3 * s0[2])
    assert rel.limits[0] == pytest.approx(s0[0])          # Jpass = S0's J1 on the same roads


def test_default_reading_has_a_feasible_design():
    # the paper's problem on this road: under the default (relative) reading a design
    # PIO found (b = 0, a soft k4) satisfies every bound with margin, while under the
    # absolute reading even S0's own J1 is above Jpass = 1.607 (the paper's S0 row is
    # 14 % below the exact RMS), so no PDD design got below it in PIO or DE
    x = np.array([10000.0, 10000.0, 6834.0, 250.0, 0.0, 1422.0, 900.0])
    rel = O.DesignProblem("S4")
    J = rel.evaluate(x[None])[0]
    assert np.all(J <= rel.limits) and rel.penalized(x[None])[0] == J[0]
    s0 = rel.simulate_s0()
    absolute = O.DesignProblem("S4", reading="absolute")
    assert s0[0] > absolute.limits[0] * 1.1


def test_design_penalty_and_paper_point():
    pr = O.DesignProblem("S3", seeds=(0, 1), duration=5.0)
    x = pr.paper_point()
    J = pr.evaluate(x[None])[0]
    f = pr.penalized(x[None])[0]
    expected = J[0] + O.MU * np.maximum(J / pr.limits - 1, 0).sum()
    assert f == pytest.approx(expected)
    y = x.copy()
    y[-1] = y[-2] + 500.0                                   # cmin > cmax: penalized
    assert pr.penalized(y[None])[0] > pr.penalized(np.r_[x[:-1], x[-2]][None])[0]


@pytest.mark.parametrize("kwargs", [dict(structure="S0"), dict(structure="S7"),
                                    dict(structure="S1", reading="maybe"),
                                    dict(structure="S1", k1_reading="x")])
def test_design_problem_bad_input(kwargs):
    with pytest.raises(IsdrefError):
        O.DesignProblem(**kwargs)


def test_optimize_small_run():
    pr = O.DesignProblem("S1", seeds=(0,), duration=5.0)
    res = O.optimize(pr, "pio", budget=90, seed=1)
    assert set(res) >= {"params", "J1", "J2", "J3", "feasible", "active_constraints"}
    b = paper.bounds()
    for name, v in res["params"].items():
        assert b[name][0] <= v <= b[name][1]
    assert res["n_evals"] <= 90


def test_a_design_the_engine_refuses_is_penalized_not_fatal():
    # b = 1 g behind k3 = 9778 N/m: a mode near 500 Hz, beyond RK4's accuracy bound at
    # dt = 1e-3 s. PIO explores such corners; one must not end the whole search.
    p = O.DesignProblem("S4", seeds=(0,), duration=2.0)
    good = p.paper_point()
    bad = good.copy()
    bad[p.names.index("b")] = 1e-3
    f = p.penalized(np.array([good, bad]))
    assert f[1] == O.REFUSED and p.n_refused == 1
    assert f[0] == p.penalized(good[None])[0]        # the others as if evaluated alone
