"""Long checks, run by `make test-slow` (deselected from the default run)."""
import numpy as np
import pytest

from isdref import crosscheck, engine, linear, optimize, quartercar
from isdref.road import Road

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", ["S0", "S1", "S3"])
def test_long_passive_monte_carlo_matches_lyapunov(name):
    # 64 seeds x 400 s after a 5 s warm-up: 4 standard errors of the pooled RMS
    # (exact, from the Lyapunov solution) bound the Monte Carlo noise
    car, road = quartercar.build(name), Road()
    exact = linear.stationary_rms(car, 1000.0, road)
    se = linear.rms_standard_error(car, 1000.0, road, 64 * 400.0)
    J = engine.simulate(name, {"c": 1000.0}, "passive", range(64), 405.0, warmup=5.0).J[0]
    for i, k in enumerate(("J1", "J2", "J3")):
        assert np.sqrt((J[:, i] ** 2).mean()) == pytest.approx(exact[k], abs=4 * se[k])


@pytest.mark.parametrize("name", ["S1", "S4"])
def test_long_crosscheck(name):
    res = crosscheck.check_structure(name, duration=60.0, seed=7)
    assert all(v["pass"] for v in res.values())


def test_pio_beats_published_s4_under_relative_reading():
    # with J3 bounded relative to S0 on the same roads, PIO's default run finds a
    # design at least as good as Table 2's S4 that satisfies the constraints
    pr = optimize.DesignProblem("S4", reading="relative")
    res = optimize.optimize(pr, "pio", budget=1500, seed=0)
    paper_J = pr.evaluate(pr.paper_point()[None])[0]
    assert res["feasible"] and res["J1"] < paper_J[0]


def test_twenty_two_first_order_junctions_through_the_fast_engine():
    # 22 identical parallel branches (k_i + c_i) are the admittance of one branch
    # (22 k_i + 22 c_i); started at rest, identical branches stay identical, so the fast
    # engine must give the single branch's numbers to round-off (before: numba could not
    # compile the kernel, "Calling a closure with *args is unsupported")
    n = 22
    many = " | ".join(["k", "c"] + [f"(k{i} + c{i})" for i in range(2, 2 + n)])
    vals = {"k": 6e4, "c": 1500.0, **{f"k{i}": 1000.0 for i in range(2, 2 + n)},
            **{f"c{i}": 500.0 for i in range(2, 2 + n)}}
    one = {"k": 6e4, "c": 1500.0, "k2": n * 1000.0, "c2": n * 500.0}
    a = engine.simulate(many, vals, "passive", [0], 5.0, record_every=1)
    b = engine.simulate("k | c | (k2 + c2)", one, "passive", [0], 5.0, record_every=1)
    for row in range(3):                   # body acceleration, travel, tire load: 1e-9 of each
        ref = b.history[0, 0, row]
        np.testing.assert_allclose(a.history[0, 0, row], ref, rtol=0,
                                   atol=1e-9 * np.abs(ref).max())
