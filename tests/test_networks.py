"""Network algebra and the one realization: composed impedances against eq. 13's closed
forms, and the realization's strut impedance against the rational T(s)."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isdref import expr, linear, paper, quartercar, registry
from isdref import networks as N

S = 1j * 2 * np.pi * np.logspace(-2, 3, 200)      # s = j w over 0.01 Hz .. 1 kHz


def eq13(name, p):
    """T(s) as printed in eq. 13 (S4 with the s^2 numerator, DIGEST section 2)."""
    b, s = p.get("b"), S
    k2, k3, k4 = p.get("k2"), p.get("k3"), p.get("k4")
    if name == "S0":
        return np.zeros_like(s)
    if name == "S1":
        return b * s
    if name == "S2":
        return k2 * b * s / (b * s**2 + k2)
    if name == "S3":
        return (k3 * b * s**2 + k2 * k3) / (b * s**3 + (k2 + k3) * s)
    return (k4 * (b * (k2 + k3) * s**2 + k2 * k3)
            / (b * (k2 + k3 + k4) * s**3 + k3 * (k2 + k4) * s))


def intermediate(name, p):
    """The paper's T(s) network: the layout without k1 and the controlled damper c."""
    lay = registry.get(name)
    return expr.without(expr.without(lay.network({**lay.defaults, **p}), "c"), "k1")


def _eval(num, den, s=S):
    return np.polyval(num, s) / np.polyval(den, s)


def _random_params(rng):
    return {"k2": rng.uniform(100, 1e4), "k3": rng.uniform(100, 1e4),
            "k4": rng.uniform(1, 1e4), "b": rng.uniform(1, 4000)}


@pytest.mark.parametrize("name", ["S0", "S1", "S2", "S3", "S4"])
def test_composed_impedance_equals_eq13(name, rng):
    # Table 2 parameters and 20 random sets; 1e-12 relative allows for the few
    # rounding steps of polynomial multiplication (double precision ~1e-16).
    sets = [paper.default_params(name)] + [_random_params(rng) for _ in range(20)]
    for p in sets:
        T = _eval(*N.impedance(intermediate(name, p)))
        ref = eq13(name, p)
        scale = np.maximum(np.abs(ref), 1e-300)
        assert np.max(np.abs(T - ref) / scale if name != "S0" else np.abs(T)) < 1e-12


def strut_impedance(car, s):
    """F_rest(s) / V(s) of a realized quarter car, from its responses to the road:
    the impedance of the whole strut without the controlled damper."""
    Cm, Dm = car.measure()
    A, B = car.real.A, car.real.B
    n = A.shape[0]
    out = []
    for si in s:
        x = np.linalg.solve(si * np.eye(n) - A, B[:, 0])
        out.append((Cm[6] @ x + Dm[6, 0]) / (Cm[3] @ x))
    return np.array(out)


def _check_realization(text, values, vehicle="wang2024"):
    # Two independent computations of the strut's impedance: the exact rational
    # algebra of eq. 13's building blocks, and the reduced first-order realization
    # (junction classes, static condensation, free integrators) driven through the
    # masses. Round-off is relative to |T| + (inertance) |s| (forces of momenta that
    # cancel): 1e-9 of that. From 0.1 Hz up: below it the car follows the road,
    # v -> 0, and the ratio of the two responses loses digits (~eps (f_body / f)^2).
    car = quartercar.build(text, values, vehicle)
    s = S[40::8]
    T = strut_impedance(car, s)
    ref = _eval(*N.impedance(car.network()), s)
    b_total = sum(v for k, v in values.items() if k.startswith("b"))
    scale = np.abs(ref) + b_total * np.abs(s) + 1.0
    assert np.max(np.abs(T - ref) / scale) < 1e-9


@pytest.mark.parametrize("name", ["S1", "S2", "S3", "S4"])
def test_realization_impedance_equals_rational(name, rng):
    for p in [{}] + [_random_params(rng) for _ in range(5)]:
        lay = registry.get(name)
        _check_realization(lay.expression, {**lay.defaults, **{k: v for k, v in p.items()
                                                               if k in lay.elements}})


@pytest.mark.parametrize("text, coords", [
    # (network, reduction classes): dampers inside, inerters between junctions,
    # free integrators, common modes of inerter and damper groups
    ("k | (c2 + b)", {"dynamic": 1, "first_order": 0, "static": 0, "free": 1}),
    ("k | c | (k2 + c2)", {"dynamic": 0, "first_order": 1, "static": 0, "free": 0}),
    ("k | c | (c2 + k2 + c3)", {"dynamic": 0, "first_order": 2, "static": 0, "free": 1}),
    ("k | c | (k2 + b + k3)", {"dynamic": 1, "first_order": 0, "static": 1, "free": 0}),
    ("k | c | (c2 + k2 + b)", {"dynamic": 1, "first_order": 1, "static": 0, "free": 1}),
    ("k | c | (k2 + (c2 | b) + k3)", {"dynamic": 1, "first_order": 0, "static": 1, "free": 0}),
    # no spring joins {c2's junction, k2-b, k3-b2} to a mass: their common position is free
    ("k | (c2 + ((k2 + b) | (k3 + b2)))", {"dynamic": 2, "first_order": 1, "static": 0,
                                           "free": 1}),
])
def test_reduction_classes_and_impedance(text, coords, rng):
    names = expr.names(expr.parse(text))
    values = {n: rng.uniform(500, 5000) if n[0] == "c" else (rng.uniform(10, 300) if n[0] == "b"
              else rng.uniform(5e3, 5e4)) for n in names}
    car = quartercar.build(text, values, "smith_wang2004")
    assert car.real.coords == coords
    _check_realization(text, values, "smith_wang2004")


def _networks(depth):
    """Random series-parallel networks of up to ~7 elements (names assigned later)."""
    leaf = st.sampled_from(["k", "c", "b"])
    return st.recursive(leaf, lambda kids: st.tuples(st.sampled_from(["+", "|"]),
                                                     st.lists(kids, min_size=2, max_size=3)),
                        max_leaves=depth)


def _text(tree, counter):
    if isinstance(tree, str):
        counter[tree] = counter.get(tree, 0) + 1
        return f"{tree}{counter[tree]}"
    op, parts = tree
    return "(" + f" {op} ".join(_text(p, counter) for p in parts) + ")"


@settings(max_examples=60, deadline=None)
@given(tree=_networks(6), seed=st.integers(0, 2**31))
def test_random_networks_round_trip_and_realize(tree, seed):
    # any strut k0 | c0 | T: the expression round-trips through the parser, and the
    # realization's impedance equals the rational T(s)
    text = f"k0 | c0 | {_text(tree, {})}"
    net = expr.parse(text)
    assert expr.parse(expr.format(net)) == net
    assert expr.canonical(expr.parse(expr.format(expr.canonical(net)))) == expr.canonical(net)
    rng = np.random.default_rng(seed)
    values = {n: rng.uniform(1e3, 5e4) if n[0] == "k" else (rng.uniform(200, 3000)
              if n[0] == "c" else rng.uniform(5, 300)) for n in expr.names(net)}
    _check_realization(text, values, "smith_wang2004")


def test_elementary_compositions():
    k, b, c = 3.0, 2.0, 5.0
    s = S[17]
    assert _eval(*N.impedance(N.parallel(N.spring(k), N.damper(c))))[17] == pytest.approx(k / s + c)
    # series spring-damper (Maxwell): 1 / (s/k + 1/c)
    assert _eval(*N.impedance(N.series(N.spring(k), N.damper(c))))[17] == pytest.approx(
        1 / (s / k + 1 / c), rel=1e-13)
    # series order does not matter for T(s)
    a = _eval(*N.impedance(N.series(N.inerter(b), N.spring(k))))
    z = _eval(*N.impedance(N.series(N.spring(k), N.inerter(b))))
    np.testing.assert_allclose(a, z, rtol=1e-14)


def test_zero_elements_are_open():
    assert N.prune(N.series(N.inerter(5.0), N.spring(0.0))) is None
    net = N.parallel(N.spring(0.0), N.inerter(2.0))
    assert N.prune(net) == N.inerter(2.0)
    num, den = N.impedance(intermediate("S2", {"k2": 0.0, "b": 5.0}))
    assert np.all(num == 0)


def test_paper_layout_junctions():
    # S2: 1 junction with inertance; S3: 1; S4: 2, of which the spring-only one is
    # eliminated exactly (DIGEST section 2)
    for name, n_internal, dyn, static in (("S1", 0, 0, 0), ("S2", 1, 1, 0), ("S3", 1, 1, 0),
                                           ("S4", 2, 1, 1)):
        car = quartercar.build(name)
        assert car.n_nodes - 2 == n_internal
        assert car.real.coords == {"dynamic": dyn, "first_order": 0, "static": static, "free": 0}


def test_identical_parallel_branches_hide_a_mode():
    # two equal spring-inerter branches in parallel: their antisymmetric mode is neither
    # excited by the road nor seen at the outputs; the strut is the merged one exactly
    from isdref.road import Road
    road = Road(kind="white-velocity", speed=25.0, gq=5e-5)
    twin = quartercar.build("k | c | ((k2 + b) | (k3 + b2))", dict(k=6e4, c=2e3, k2=1e4, b=30,
                            k3=1e4, b2=30), "smith_wang2004")
    one = quartercar.build("k | c | (k2 + b)", dict(k=6e4, c=2e3, k2=2e4, b=60), "smith_wang2004")
    a, b = linear.stationary_rms(twin, twin.c, road), linear.stationary_rms(one, one.c, road)
    for k in a:
        assert a[k] == pytest.approx(b[k], rel=1e-9)
    m = linear.modes(twin, twin.c)
    assert m.stable and m.hidden_hz == [pytest.approx(np.sqrt(1e4 / 30) / (2 * np.pi), rel=1e-6)]


def test_describe():
    assert N.describe(intermediate("S4", {})) == "k4 + (k2 | (k3 + b))"


# --- the element constructors and the tree helpers ----------------------------------

def test_element_constructors_default_names_and_float_values():
    # each constructor builds the element of its kind, named after the expression
    # language's first letters (k spring, b inerter, c damper), its value a float
    assert N.spring(3) == N.Element("spring", 3.0, "k") and type(N.spring(3).value) is float
    assert N.inerter(2) == N.Element("inerter", 2.0, "b") and type(N.inerter(2).value) is float
    assert N.damper("5") == N.Element("damper", 5.0, "c") and type(N.damper(5).value) is float
    assert N.spring(1.0, "k7").name == "k7" and N.inerter(1.0, "b2").name == "b2"
    assert N.damper(1.0, "c3").name == "c3"
    assert [N.spring(1).unit, N.inerter(1).unit, N.damper(1).unit] == ["N/m", "kg", "N s/m"]
    with pytest.raises(ValueError):
        N.spring("stiff")


def test_series_parallel_prune_and_elements():
    k, c, b = N.spring(2.0), N.damper(3.0), N.inerter(4.0)
    assert N.series(k, c) == N.Series((k, c)) and N.parallel(k, b) == N.Parallel((k, b))
    # a value of exactly 1 is a force-carrying element like any other non-zero value
    assert N.prune(N.spring(1.0)) == N.spring(1.0) and N.prune(None) is None
    # one-part groups unwrap; groups of two or more stay groups; zero parallel parts drop
    assert N.prune(N.series(k)) == k and N.prune(N.parallel(c)) == c
    assert N.prune(N.series(k, c)) == N.Series((k, c))
    assert N.prune(N.parallel(k, c, b)) == N.Parallel((k, c, b))
    assert N.prune(N.parallel(N.spring(0.0), N.series(c, b))) == N.Series((c, b))
    assert N.prune(N.parallel(N.spring(0.0), k, b)) == N.Parallel((k, b))
    assert N.prune(N.series(N.parallel(N.damper(0.0), c), k)) == N.Series((c, k))
    assert N.prune(N.parallel(N.spring(0.0), N.damper(0.0))) is None
    # depth-first element listing
    assert N.elements(None) == []
    assert N.elements(N.parallel(k, N.series(c, N.parallel(b, N.spring(5.0, "k5"))))) == \
        [k, c, b, N.spring(5.0, "k5")]


def test_single_element_impedances_are_exact_polynomials():
    # eq. 13's building blocks, highest power first: k / s, b s, c; open is 0 / 1
    for net, num, den in ((N.spring(3.0), [3.0], [1.0, 0.0]), (N.inerter(2.0), [2.0, 0.0], [1.0]),
                          (N.damper(5.0), [5.0], [1.0]), (None, [0.0], [1.0]),
                          (N.spring(0.0), [0.0], [1.0])):
        n, d = N.impedance(net)
        assert n.tolist() == num and d.tolist() == den, net


def test_impedance_cancels_factors_of_s_exactly():
    # k1 | k2 = (k1 + k2) / s and b1 + b2 = b1 b2 s / (b1 + b2): the common s of the
    # composed polynomials is cancelled, so the pole and zero at the origin do not appear
    # (exact: sums and products of small integers)
    n, d = N.impedance(N.parallel(N.spring(3.0), N.spring(5.0)))
    assert n.tolist() == [8.0] and d.tolist() == [1.0, 0.0]
    n, d = N.impedance(N.series(N.inerter(2.0), N.inerter(6.0)))
    assert n.tolist() == [12.0, 0.0] and d.tolist() == [8.0]
    # k | b = (b s^2 + k) / s: nothing to cancel
    n, d = N.impedance(N.parallel(N.spring(3.0), N.inerter(2.0)))
    assert n.tolist() == [2.0, 0.0, 3.0] and d.tolist() == [1.0, 0.0]
    # k + b = k b s / (b s^2 + k) (the S2 branch)
    n, d = N.impedance(N.series(N.spring(3.0), N.inerter(2.0)))
    assert n.tolist() == [6.0, 0.0] and d.tolist() == [2.0, 0.0, 3.0]


def test_impedance_of_cancelling_branches_is_the_zero_polynomial():
    # a negative element (a mathematical device, not a part) cancelling its twin in
    # parallel: k/s - k/s = 0 exactly, returned as the zero polynomial [0.] over s^2
    # (nothing more may be cancelled from a zero numerator)
    n, d = N.impedance(N.parallel(N.spring(3.0), N.spring(-3.0)))
    assert n.tolist() == [0.0] and d.tolist() == [1.0, 0.0, 0.0]
    # in series the sum below vanishes instead: b s (-b s) / 0, an exactly zero denominator
    # kept as [0.] (no factor s is cancelled from a zero polynomial)
    n, d = N.impedance(N.series(N.inerter(3.0), N.inerter(-3.0)))
    assert n.tolist() == [-9.0, 0.0, 0.0] and d.tolist() == [0.0]


def _direct_impedance(net, s):
    """T(s) by complex arithmetic on the tree: an independent evaluation of eq. 13's rules."""
    if isinstance(net, N.Element):
        return {"spring": net.value / s, "inerter": net.value * s, "damper": net.value + 0 * s}[
            net.kind]
    parts = [_direct_impedance(p, s) for p in net.parts]
    if isinstance(net, N.Parallel):
        return sum(parts)
    return 1.0 / sum(1.0 / t for t in parts)


@settings(max_examples=150, deadline=None)
@given(tree=_networks(7), seed=st.integers(0, 2**31))
def test_composed_impedance_equals_direct_evaluation_and_is_reduced(tree, seed):
    # any series-parallel network: the rational T(s) equals the tree evaluated by complex
    # arithmetic, and the fraction has no common factor s left (num(0) and den(0) are not
    # both zero) and no leading zeros. Values 0.5 .. 5 and |s| ~ 1 keep every coefficient
    # O(1..1e4); 1e-10 relative allows for the ~dozens of rounding steps of the products.
    rng = np.random.default_rng(seed)
    template = expr.parse(_text(tree, {}))
    net = expr.bind(template, {n: rng.uniform(0.5, 5.0) for n in expr.names(template)})
    s = np.array([0.3j, 1.0j, 2.7j, 0.5 + 1.5j, -0.2 + 0.7j])
    num, den = N.impedance(net)
    ref = _direct_impedance(net, s)
    np.testing.assert_allclose(np.polyval(num, s) / np.polyval(den, s), ref, rtol=1e-10)
    assert not (num[-1] == 0.0 and den[-1] == 0.0)
    assert num[0] != 0.0 and den[0] != 0.0


def test_transfer_function_is_the_impedance():
    # python-control's T(s) against the hand-derived impedances: k | c | b is k/s + c + b s
    # (improper: evaluated exactly), k + c is (s/k + 1/c)^-1, an open network is 0.
    # 1e-13 relative: a few roundings of a rational function of degree 2
    k, c, b = 3.0, 5.0, 2.0
    s = np.array([0.5j, 2.0j, 1.0 + 3.0j])
    G = N.transfer_function(N.parallel(N.spring(k), N.damper(c), N.inerter(b)))
    np.testing.assert_allclose([G(si) for si in s], k / s + c + b * s, rtol=1e-13)
    G = N.transfer_function(N.series(N.spring(k), N.damper(c)))
    np.testing.assert_allclose([G(si) for si in s], 1 / (s / k + 1 / c), rtol=1e-13)
    np.testing.assert_allclose(G.poles(), [-k / c], rtol=1e-13)      # the Maxwell pole
    G = N.transfer_function(None)
    assert [G(si) for si in s] == [0.0] * 3


def test_node_graph_places_elements_between_numbered_nodes():
    # S4's strut k1 | c | (k4 + (k2 | (k3 + b))): the parallel branches span the terminals,
    # each series link adds one junction, numbered depth first from n_nodes
    k1, c, k4, k2, k3, b = (N.spring(1.0, "k1"), N.damper(2.0, "c"), N.spring(3.0, "k4"),
                            N.spring(4.0, "k2"), N.spring(5.0, "k3"), N.inerter(6.0, "b"))
    net = N.parallel(k1, c, N.series(k4, N.parallel(k2, N.series(k3, b))))
    edges, n = N.node_graph(net)
    assert n == 4 and edges == [N.Edge(k1, 0, 1), N.Edge(c, 0, 1), N.Edge(k4, 0, 2),
                                N.Edge(k2, 2, 1), N.Edge(k3, 2, 3), N.Edge(b, 3, 1)]
    edges, n = N.node_graph(net, 5, 7, 9)
    assert n == 11 and edges == [N.Edge(k1, 5, 7), N.Edge(c, 5, 7), N.Edge(k4, 5, 9),
                                 N.Edge(k2, 9, 7), N.Edge(k3, 9, 10), N.Edge(b, 10, 7)]
    # three in series: two junctions in a chain; zero elements are pruned first
    edges, n = N.node_graph(N.series(k1, N.parallel(c, N.damper(0.0)), b))
    assert n == 4 and edges == [N.Edge(k1, 0, 2), N.Edge(c, 2, 3), N.Edge(b, 3, 1)]
    assert N.node_graph(None) == ([], 2) and N.node_graph(N.spring(0.0), 0, 1, 6) == ([], 6)
    assert N.node_graph(k1) == ([N.Edge(k1, 0, 1)], 2)


def test_describe_forms():
    k, c, b = N.spring(1.0), N.damper(1.0), N.inerter(1.0)
    assert N.describe(None) == "open" and N.describe(N.spring(0.0)) == "open"
    assert N.describe(N.parallel(k, N.series(c, b))) == "k | (c + b)"
    assert N.describe(N.series(k, N.parallel(c, b))) == "k + (c | b)"
    # a one-part group prints as its part, a name is printed as given (never parenthesized)
    assert N.describe(N.parallel(N.series(k), c)) == "k | c"
    assert N.describe(N.parallel(N.spring(1.0, "front k"), c)) == "front k | c"
