"""The passive limit (isdref.passivebound): its closed loop against the realized networks'
exact RMS, its families against the definition of positive realness, its gradient against
finite differences, and its optima against the network optima they must reach."""
import math

import numpy as np
import pytest

from isdref import design, expr, linear, passivebound as pb, quartercar, registry, standard
from isdref.road import Road

CAR = registry.vehicle("wang2024")


def _t_of(layout):
    """T of a wang2024 layout with its values bound (None for S0)."""
    car = quartercar.build(layout)
    t = expr.without(expr.without(car.layout.template, "k1"), "c")
    return car, (None if t is None else expr.bind(t, car.params))


# S2's 3.6 Hz mode has damping ratio 7e-7: its variance is ~1e6 times more sensitive to
# round-off than a well-damped strut's, so both codes agree to 1e-8 there, not 1e-10
@pytest.mark.parametrize("layout, rtol", [("S0", 1e-10), ("S1", 1e-10), ("S2", 1e-8),
                                          ("S3", 1e-10)])
def test_closed_loop_equals_the_realized_strut(layout, rtol):
    """The transfer-function closed loop (admittance fitted from the network's response)
    against the realization's Lyapunov RMS (isdref.linear): two codes, one number."""
    car, t = _t_of(layout)
    adm = pb.Admittance(np.zeros((0, 0)), np.zeros(0), np.zeros(0), 0.0) if t is None \
        else pb.network_admittance(t)
    want = linear.stationary_rms(car, car.c, Road())
    got = pb.rms(CAR, car.params["k1"], car.c, adm, Road())
    np.testing.assert_allclose(got, [want[k] for k in ("J1", "J2", "J3")], rtol=rtol)


@pytest.mark.parametrize("network, values, road", [
    ("k2 + c2", {"k2": 8e4, "c2": 900.0}, Road()),
    ("k2 + (c2 | b1)", {"k2": 6e3, "c2": 700.0, "b1": 150.0}, Road()),
    ("(k2 | c3) + b1 + c2", {"k2": 3e4, "c2": 1500.0, "b1": 90.0, "c3": 200.0},
     Road(kind="white-velocity", speed=25.0)),
])
def test_closed_loop_equals_the_realized_strut_on_networks_with_dampers(network, values, road):
    full = f"k1 | c | ({network})"
    params = {"k1": 12000.0, "c": 600.0, **values}
    car = quartercar.build(full, params)
    want = linear.stationary_rms(car, car.c, road)
    adm = pb.network_admittance(expr.bind(expr.parse(network), values))
    got = pb.rms(CAR, 12000.0, 600.0, adm, road)
    np.testing.assert_allclose(got, [want[k] for k in ("J1", "J2", "J3")], rtol=1e-8)


@pytest.mark.parametrize("name, degree", [("spectral", 1), ("spectral", 2), ("spectral", 4),
                                          ("spectral+inerter", 3), ("biquadratic", 2)])
def test_every_member_of_a_family_is_positive_real(name, degree):
    fam = pb.Family(name, degree)
    rng = np.random.default_rng(degree)
    w = np.logspace(-3, 4, 2000)
    n_pr = 0
    for _ in range(40):
        theta = fam.random(rng)
        Y = fam.admittance(theta)(1j * w)
        pr = bool(np.all(Y.real >= -1e-9 * np.abs(Y)))
        if name.startswith("biquadratic"):        # PR exactly where the margin is >= 0
            margin = fam.pr_margin(theta)
            if abs(margin) > 1e-3:
                assert pr == (margin > 0), (theta, margin, Y.real.min())
            n_pr += margin > 0
        else:
            assert pr, (theta, Y.real.min())
            n_pr += 1
    assert n_pr >= 5                              # the check saw PR members


def test_the_spectral_numerator_solves_its_identity():
    """N(s) D(-s) + N(-s) D(s) = 2 F(s) F(-s) at random complex s (ascending powers)."""
    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 5):
        d, f = rng.uniform(0.5, 2.0, n + 1), rng.standard_normal(n + 1)
        num = pb._numerator(d, f, n)
        P = lambda c, s: np.polyval(c[::-1], s)                          # noqa: E731
        for s in rng.standard_normal(4) + 1j * rng.standard_normal(4):
            lhs = P(num, s) * P(d, -s) + P(num, -s) * P(d, s)
            assert lhs == pytest.approx(2 * P(f, s) * P(f, -s), rel=1e-10, abs=1e-12)


def test_the_biquadratic_test_fails_a_function_that_is_not_positive_real():
    """(s^2 + 0.1 s + 4) / (s^2 + 0.1 s + 1): all coefficients positive, margin < 0, and
    Re Y(j w) < 0 between the two resonances."""
    fam = pb.Family("biquadratic", 2)
    theta = np.log([1.0, 0.1, 4.0, 0.1, 1.0])              # a2, a1, a0, d1, d0 (scaled)
    assert fam.pr_margin(theta) < 0
    Y = fam.admittance(theta)(1j * pb.W_SCALE * np.linspace(1.0, 2.0, 101))
    assert Y.real.min() < 0


def test_the_adjoint_gradient_is_the_derivative():
    problem = pb.default_problem()
    for name in ("spectral", "biquadratic+inerter"):
        fam = pb.Family(name, 2)
        ev = pb._Evaluator(problem, fam)
        rng = np.random.default_rng(7)
        x = np.concatenate([[0.3, 0.4], fam.random(rng)])
        J, dJ = ev(x, gradient=True)
        for k in range(len(x)):
            h = 1e-5
            xp, xm = x.copy(), x.copy()
            xp[k] += h
            xm[k] -= h
            fd = (ev(xp)[0] - ev(xm)[0]) / (2 * h)
            for i in range(3):
                assert dJ[i, k] == pytest.approx(fd[i], rel=2e-5, abs=1e-9 * J[i]), (name, i, k)


def _realized(network, values, bound):
    """J1-J3 of ``k1 | c | network`` at the bound's k1 and c, by isdref.linear."""
    car = quartercar.build(f"k1 | c | ({network})", {"k1": bound.k1, "c": bound.c, **values})
    J = linear.stationary_rms(car, car.c, bound.problem.road)
    return car, np.array([J[k] for k in ("J1", "J2", "J3")])


def test_the_bounds_of_degree_1_and_2_are_networks_the_linear_reference_confirms():
    """Degree 1 ends on the Maxwell strut k2 + c2, degree 2 on the series k2 + c2 + b
    (values far outside the search's element bounds): realized, the linear reference
    gives the bound's J1-J3 to 1e-8, and design.optimize_h2 started there finds nothing
    lower (the bound is an optimum of those networks too); the biquadratic search agrees
    with the spectral one."""
    printed = pb.default_problem(reading="absolute")    # the values below were measured there
    one = pb.bound(1, printed, starts=4)
    two = pb.bound(2, printed, starts=4, below=one)
    assert two.J1 < one.J1 < pb.bound(0, printed, starts=2).J1
    # Y = k c / (c s + k) = k / (s + k / c)
    num, den = one.admittance.polynomials()
    maxwell = {"k2": num[-1], "c2": num[-1] / den[-1]}
    # Y = k s / (s^2 + (k / c) s + k / b)
    num, den = two.admittance.polynomials()
    series = {"k2": num[-2], "c2": num[-2] / den[1], "b": num[-2] / den[2]}
    assert series["c2"] == pytest.approx(1203.6, rel=1e-3)
    assert series["b"] == pytest.approx(386.2, rel=1e-3)
    for network, values, b in (("k2 + c2", maxwell, one), ("k2 + c2 + b", series, two)):
        car, J = _realized(network, values, b)
        np.testing.assert_allclose(J, [b.J1, b.J2, b.J3], rtol=1e-8)
        free = ["k1", "c", *values]
        bounds = {"k1": b.problem.k1_bounds, "c": (0.0, 1e4), **{n: (0.0, 1e9) for n in values}}
        start = {**values, "k1": b.k1, "c": max(b.c, 1.0)}
        r = design.optimize_h2(car.layout, free, bounds, "J1", start, b.problem.road,
                               constraints=dict(b.problem.limits), starts=1, seed=0)
        assert r.J1 >= b.J1 * (1 - 1e-7), (network, r.J1, b.J1)
    biquad = min(v for k, vals in two.values.items() if k.startswith("biquadratic") for v in vals)
    spectral = min(v for k, vals in two.values.items() if k.startswith("spectral") for v in vals)
    assert biquad == pytest.approx(spectral, rel=1e-6)
    d = two.to_dict()
    assert d["admittance"]["mcmillan_degree"] == 2 and d["element_bounds_on_T"] is False
    # synthesized, the smallest series-parallel network that matches is that same strut
    syn = pb.synthesize(two)
    assert syn.strut == "k1 | (k2 + c2 + b1)" and syn.max_rel_error <= pb.REALIZE_RTOL
    assert syn.values["b1"] == pytest.approx(series["b"], rel=1e-6)
    assert syn.J["J1"] == pytest.approx(two.J1, rel=1e-8)


def test_smith_and_wang_single_inerter_optima_are_upper_limits_of_the_bound():
    """On the literature's quarter car (J1 alone, static stiffness k = 60 kN/m fixed),
    every registered layout with at most two springs and inerters besides k optimized
    exactly lies at or above the degree-2 bound."""
    road, k = standard.case_road(), 6e4
    problem = pb.Problem("smith_wang2004", road, {}, (k, k), (0.0, 1e6))
    limit = pb.bound(2, problem, starts=3).J1
    for lay in registry.layouts("literature"):
        free = [n for n in lay.elements if n != "k"]
        r = design.optimize_h2(lay, free, road=road, values={"k": k}, starts=2, seed=0,
                               gtol=1e-9)
        assert limit <= r.J1 * (1 + 1e-9), (lay.name, r.J1, limit)


def test_bad_problems_are_refused():
    with pytest.raises(pb.IsdrefError, match="degree"):
        pb.bound(7)
    with pytest.raises(pb.IsdrefError, match="J2 and J3"):
        pb.Problem(limits={"J1": 1.0})
    with pytest.raises(pb.IsdrefError, match="bounds of k1"):
        pb.Problem(k1_bounds=(2.0, 1.0))
    assert math.isfinite(pb.bound(0, starts=1).J1)


# slow: the engines' agreement on this topology (k | c | (c2 + k2 + b), a damper inside) is
# in the default run already (tests/test_mjcf.py); this check adds the limit's values
@pytest.mark.slow
def test_the_limit_of_degree_2_is_realized_and_passes_the_three_engine_crosscheck():
    """Synthesized (the smallest series-parallel network whose admittance matches), the
    limit is a strut like any other: MuJoCo, the fast engine and the exact response agree
    on it (isdref.crosscheck, at its own thresholds)."""
    from isdref import crosscheck
    printed = pb.default_problem(reading="absolute")      # the strut below was found there
    two = pb.bound(2, printed, starts=3)
    syn = pb.synthesize(two)
    assert syn.strut == "k1 | (k2 + c2 + b1)" and syn.max_rel_error <= pb.REALIZE_RTOL
    assert syn.J["J1"] == pytest.approx(two.J1, rel=1e-8)
    checks = crosscheck.check_structure(syn.strut, syn.values, duration=2.0)
    verdicts = {k: c["pass"] for k, c in checks.items() if "pass" in c}
    assert verdicts and all(verdicts.values()), checks
    # the limit of degree 3: no network of at most 5 elements (bridges included) matches it;
    # Bott-Duffin realizes it with 9 elements, and the engines agree on that strut too
    three = pb.bound(3, printed, starts=2)
    assert pb.synthesize(three, max_elements=5, bott_duffin=False) is None
    syn = pb.synthesize(three, max_elements=3)
    assert syn.method == "bott-duffin" and syn.max_rel_error <= pb.REALIZE_RTOL
    assert syn.J["J1"] == pytest.approx(three.J1, rel=1e-7)
    checks = crosscheck.check_structure(syn.strut, syn.values, duration=2.0)
    verdicts = {k: c["pass"] for k, c in checks.items() if "pass" in c}
    assert verdicts and all(verdicts.values()), checks


def test_where_no_small_network_matches_bott_duffin_realizes_the_limit():
    """The limit of degree 2 with room for one element only: the Bott-Duffin synthesis
    realizes it, and the linear reference gives the limit's J1 on that strut."""
    two = pb.bound(2, starts=2)
    assert pb.synthesize(two, max_elements=1, bott_duffin=False) is None
    syn = pb.synthesize(two, max_elements=1)
    assert syn.method == "bott-duffin" and syn.max_rel_error <= pb.REALIZE_RTOL
    assert syn.J["J1"] == pytest.approx(two.J1, rel=1e-8)
    assert syn.to_dict()["elements"] == len(syn.values)
    with pytest.raises(pb.IsdrefError, match="bott_duffin must be True or False"):
        pb.synthesize(two, max_elements=1, bott_duffin="no")


def test_the_command_line_gives_the_limit_and_refuses_bad_input(capsys):
    from isdref import cli, strictjson
    assert cli.main(["bound", "--degree", "0", "--starts", "1", "--json", "--reading",
                     "absolute"]) == 0
    out = strictjson.loads(capsys.readouterr().out)
    assert out["vehicle"] == "wang2024" and out["car"]["ms"] == 320.0
    assert out["limits"]["J3"] == pytest.approx(1216.6667, rel=1e-6)
    assert out["J1"] == pytest.approx(1.62153, rel=1e-5) and out["element_bounds_on_T"] is False
    assert out["reading"] == "absolute"
    # the default reading: G/3 scaled by S0's exact J3 against the paper's S0 row, 1150.3 N
    assert cli.main(["bound", "--degree", "0", "--starts", "1"]) == 0
    text = capsys.readouterr().out
    j3 = 3650 / 3 * linear.s0_exact(Road())[2] / 1150.3
    assert f"J3 <= {j3:.5g}" in text and "under the relative reading" in text
    for argv in (["bound", "--degree", "9"], ["bound", "--k1", "3:1"],
                 ["bound", "--starts", "0"], ["bound", "--vehicle", "nope"],
                 ["bound", "--realize", "9"], ["topology", "--k1", "0", "--max-elements", "1"]):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and err.startswith("isdref: error:"), (argv, err)


def test_every_rms_scales_with_the_square_root_of_the_road_roughness():
    """J is linear in the noise gain, so in sqrt(Gq): Gq / 4 halves it, and a road of
    Gq 1e300 m^3 gives finite numbers (the searches solve at unit gain and scale)."""
    adm = pb.network_admittance(expr.bind(expr.parse("k2 + c2"), {"k2": 8e4, "c2": 900.0}))
    base = pb.rms(CAR, 12000.0, 600.0, adm, Road(gq=4e-6))
    np.testing.assert_allclose(pb.rms(CAR, 12000.0, 600.0, adm, Road(gq=1e-6)), base / 2,
                               rtol=1e-12)
    huge = pb.rms(CAR, 12000.0, 600.0, adm, Road(gq=1e300))
    np.testing.assert_allclose(huge, base * math.sqrt(1e300 / 4e-6), rtol=1e-12)
    problem = pb.Problem(road=Road(gq=1e300))
    limit = pb.bound(0, problem, starts=1)
    assert math.isfinite(limit.J1) and limit.J1 > 1e140
