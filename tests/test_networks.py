"""Network algebra: composed impedances against the closed forms of eq. 13."""
import numpy as np
import pytest

from isdref import networks as N
from isdref import paper
from isdref.errors import IsdrefError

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


def _eval(num, den):
    return np.polyval(num, S) / np.polyval(den, S)


def _random_params(rng):
    return {"k2": rng.uniform(100, 1e4), "k3": rng.uniform(100, 1e4),
            "k4": rng.uniform(1, 1e4), "b": rng.uniform(1, 4000)}


@pytest.mark.parametrize("name", ["S0", "S1", "S2", "S3", "S4"])
def test_composed_impedance_equals_eq13(name, rng):
    # Table 2 parameters and 20 random sets; 1e-12 relative allows for the few
    # rounding steps of polynomial multiplication (double precision ~1e-16).
    sets = [paper.default_params(name)] + [_random_params(rng) for _ in range(20)]
    for p in sets:
        T = _eval(*N.impedance(N.get_structure(name).network(p)))
        ref = eq13(name, p)
        scale = np.maximum(np.abs(ref), 1e-300)
        assert np.max(np.abs(T - ref) / scale if name != "S0" else np.abs(T)) < 1e-12


@pytest.mark.parametrize("name", ["S1", "S2", "S3", "S4"])
def test_state_space_realization_equals_impedance(name, rng):
    # The node-graph realization (massless junctions condensed) is a different
    # computation from the rational algebra. It forms the force from inerter
    # momenta of size b|s||V| that cancel at high frequency, so round-off is
    # relative to |T| + b|s|: 1e-11 of that is ~100x double-precision round-off.
    for p in [paper.default_params(name)] + [_random_params(rng) for _ in range(10)]:
        net = N.get_structure(name).network(p)
        sys, b_direct = N.network_state_space(net)
        G = np.array([complex(np.squeeze(sys(s))) for s in S[::10]])
        T = G + b_direct * S[::10]
        ref = eq13(name, p)[::10]
        scale = np.abs(ref) + p["b"] * np.abs(S[::10])
        assert np.max(np.abs(T - ref) / scale) < 1e-11
        assert b_direct == pytest.approx(p["b"] if name == "S1" else 0.0, abs=1e-9)


def test_transfer_function_is_python_control():
    tf = N.transfer_function(N.get_structure("S2").network(paper.default_params("S2")))
    p = paper.default_params("S2")
    assert complex(tf(S[50])) == pytest.approx(eq13("S2", p)[50], rel=1e-12)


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
    num, den = N.impedance(N.get_structure("S2").network({"k2": 0.0, "b": 5.0}))
    assert np.all(num == 0)


def test_node_graph_internal_nodes():
    # S2: 1 junction with inertance; S3: 1; S4: 2, of which the spring-only one is
    # eliminated exactly (DIGEST section 2).
    for name, n_internal, n_kept in (("S1", 0, 0), ("S2", 1, 1), ("S3", 1, 1), ("S4", 2, 1)):
        edges, n = N.node_graph(N.get_structure(name).network(paper.default_params(name)))
        assert n - 2 == n_internal
        M, C, K = N.assemble(edges, n)
        assert len(N.condense(M, C, K, keep=(0, 1)).kept) - 2 == n_kept


def test_condensed_stiffness_is_star_delta():
    # Three springs meeting at a massless junction equal a delta of springs
    # k_ij = k_i k_j / (k_1 + k_2 + k_3) between the outer nodes.
    k = np.array([2.0, 3.0, 7.0])
    M = np.diag([1.0, 1.0, 1.0, 0.0])
    K = np.zeros((4, 4))
    for i in range(3):
        d = np.zeros(4)
        d[i], d[3] = 1, -1
        K += k[i] * np.outer(d, d)
    red = N.condense(M, np.zeros((4, 4)), K, keep=(0, 1, 2))
    kd = lambda i, j: k[i] * k[j] / k.sum()
    assert red.K[0, 1] == pytest.approx(-kd(0, 1))
    assert red.K[0, 2] == pytest.approx(-kd(0, 2))
    assert red.K[1, 2] == pytest.approx(-kd(1, 2))
    assert red.K[0, 0] == pytest.approx(kd(0, 1) + kd(0, 2))


def test_singular_inertance_is_rejected():
    # b between two junctions neither of which keeps inertance of its own
    net = N.series(N.spring(1.0), N.inerter(2.0), N.spring(3.0))
    with pytest.raises(IsdrefError, match="singular"):
        N.network_state_space(net)


def test_describe_and_unknown_structure():
    assert N.describe(N.get_structure("S4").network(paper.default_params("S4"))) == \
        "k4 + (k2 | (k3 + b))"
    assert N.get_structure("s3").name == "S3"
    with pytest.raises(IsdrefError, match="unknown structure"):
        N.get_structure("S5")
