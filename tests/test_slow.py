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
    pr = optimize.DesignProblem("S4", tire_reading="relative")
    res = optimize.optimize(pr, "pio", budget=1500, seed=0)
    paper_J = pr.evaluate(pr.paper_point()[None])[0]
    assert res["feasible"] and res["J1"] < paper_J[0]
