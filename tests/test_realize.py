"""The one realization on small networks solved by hand: coordinate classes, the state
matrices, the maps back to the nodes, and the refusals (realize.py's module docstring).

Every mechanism here is one mass m (coordinate q, node 0) over the ground (node 1), or
two masses; the edges are placed by hand, so the junction numbering is known and each
expected matrix is written from the free-body equations of the network."""
import numpy as np
import pytest

from isdref import realize
from isdref.errors import IsdrefError, NumericalError
from isdref.networks import Edge, Element

M, KT = 250.0, 1.6e5                    # mass (kg) and tire-like stiffness on q (N/m)
K, K2, K0, C, C2, B = 2.0e4, 3.0e4, 5.0e3, 1.5e3, 800.0, 40.0

# The expected matrices are built from the same few products and quotients as the
# realization's (inverses of 2x2 matrices at most): 1e-12 relative to the largest entry
# covers their rounding (~10 eps).
TOL = 1e-12


def spring(k, i, j, name="k"):
    return Edge(Element("spring", k, name), i, j)


def damper(c, i, j, name="c"):
    return Edge(Element("damper", c, name), i, j)


def inerter(b, i, j, name="b"):
    return Edge(Element("inerter", b, name), i, j)


def one_mass(edges, n_nodes, kt=KT, translating=(1.0,), names=("q",)):
    """Mass m on q (node 0) over the ground (node 1), with a stiffness kt on q, a road
    input of generalized force kt (per m) and a control force -1 (per N)."""
    return realize.Mechanism(
        Mg=np.array([[M]]), Kg=np.array([[kt]]), attach=np.array([[1.0], [0.0]]),
        edges=edges, n_nodes=n_nodes, Br=np.array([[kt]]), Bu=np.array([[-1.0]]),
        names=names, extra_springs=(("kt", kt),) if kt else (), translating=translating)


def close(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    assert np.max(np.abs(a - b), initial=0.0) <= TOL * max(np.max(np.abs(b), initial=0.0), 1.0)


def check_maps(r):
    """The fields every realization derives from A and B the same way."""
    npos, nD = r.n - len(r.vel_index), len(r.vel_index)
    np.testing.assert_array_equal(r.vel_index, np.arange(npos, npos + nD))
    np.testing.assert_array_equal(r.acc, r.A[npos:npos + r.ng])
    np.testing.assert_array_equal(r.acc_u, r.B[npos:npos + r.ng])
    assert r.n_road == 1 and r.n_u == 1 and r.ng == 1


# --- hand-solved networks -----------------------------------------------------------------

def test_parallel_spring_damper_is_the_classical_form():
    # k | c: m q'' = -(kt + k) q - c q' + kt z_r - u
    r = realize.realize(one_mass([spring(K, 0, 1), damper(C, 0, 1)], 2))
    close(r.A, [[0, 1], [-(KT + K) / M, -C / M]])
    close(r.B, [[0, 0], [KT / M, -1 / M]])
    assert r.states == ("pos:q", "vel:q") and r.n == 2
    assert r.coords == {"dynamic": 0, "first_order": 0, "static": 0, "free": 0}
    check_maps(r)
    np.testing.assert_array_equal(r.node_pos, [[1, 0], [0, 0]])
    np.testing.assert_array_equal(r.node_vel, [[0, 1], [0, 0]])
    np.testing.assert_array_equal(r.node_vel_u, np.zeros((2, 2)))
    np.testing.assert_array_equal(r.translation, [1, 0])
    np.testing.assert_array_equal(r.T, [[1.0]])
    assert (r.D, r.F, r.S) == ((0,), (), ()) and r.Ps.shape == (0, 1)
    np.testing.assert_array_equal(r.W, [[1.0]])


def test_series_spring_damper_has_a_first_order_junction():
    # k + c (Maxwell) on the tire: the junction J (node 2) is massless and damped:
    # c J' = k (q - J); m q'' = -kt q - k (q - J) + kt z_r - u
    r = realize.realize(one_mass([spring(K, 0, 2), damper(C, 2, 1)], 3))
    close(r.A, [[0, 0, 1], [K / C, -K / C, 0], [-(KT + K) / M, K / M, 0]])
    close(r.B, [[0, 0], [0, 0], [KT / M, -1 / M]])
    assert r.states == ("pos:q", "pos:J0", "vel:q")
    assert r.coords == {"dynamic": 0, "first_order": 1, "static": 0, "free": 0}
    check_maps(r)
    close(r.node_pos, [[1, 0, 0], [0, 0, 0], [0, 1, 0]])
    close(r.node_vel, [[0, 0, 1], [0, 0, 0], [K / C, -K / C, 0]])
    np.testing.assert_array_equal(r.node_vel_u, np.zeros((3, 2)))
    np.testing.assert_array_equal(r.translation, [1, 1, 0])
    # a road displacement held at equilibrium translates everything: A t + B_r = 0
    close(r.A @ r.translation + r.B[:, 0], np.zeros(3))
    np.testing.assert_array_equal(r.T, np.eye(2))
    assert (r.D, r.F, r.S) == ((0,), (1,), ()) and r.Ps.shape == (0, 2)
    np.testing.assert_array_equal(r.W, np.eye(2))


def test_series_inerter_spring_has_a_second_order_junction():
    # b + k: the junction J carries inertance b relative to q: M = [[m + b, -b], [-b, b]],
    # K = diag(kt, k); x = [q, J, q', J'], A = [[0, I], [-M^-1 K, 0]], B = [0; M^-1 Bg]
    r = realize.realize(one_mass([inerter(B, 0, 2), spring(K, 2, 1)], 3))
    Mm = np.array([[M + B, -B], [-B, B]])
    Minv = np.array([[B, B], [B, M + B]]) / (M * B)                  # inverse by hand
    np.testing.assert_allclose(Minv @ Mm, np.eye(2), atol=1e-15)
    A = np.zeros((4, 4))
    A[:2, 2:] = np.eye(2)
    A[2:, :2] = -Minv @ np.diag([KT, K])
    close(r.A, A)
    close(r.B, [[0, 0], [0, 0], [KT / M, -1 / M], [KT / M, -1 / M]])
    assert r.states == ("pos:q", "pos:J0", "vel:q", "vel:D0")
    assert r.coords == {"dynamic": 1, "first_order": 0, "static": 0, "free": 0}
    check_maps(r)
    np.testing.assert_array_equal(r.vel_index, [2, 3])
    close(r.node_pos, [[1, 0, 0, 0], [0, 0, 0, 0], [0, 1, 0, 0]])
    close(r.node_vel, [[0, 0, 1, 0], [0, 0, 0, 0], [0, 0, 0, 1]])
    np.testing.assert_array_equal(r.translation, [1, 1, 0, 0])
    assert (r.D, r.F, r.S) == ((0, 1), (), ())


def test_damper_inerter_branch_has_a_free_integrator():
    # k | (c + b) without the tire: the junction J (node 2) has inertance b to the
    # ground but no spring holds its position: x = [q, q', J'],
    # m q'' = -k q - c (q' - J'), b J'' = c (q' - J')
    r = realize.realize(one_mass([spring(K, 0, 1), damper(C, 0, 2), inerter(B, 2, 1)], 3,
                                 kt=0.0))
    close(r.A, [[0, 1, 0], [-K / M, -C / M, C / M], [0, C / B, -C / B]])
    close(r.B, [[0, 0], [0, -1 / M], [0, 0]])
    assert r.states == ("pos:q", "vel:q", "vel:D0")
    assert r.coords == {"dynamic": 1, "first_order": 0, "static": 0, "free": 1}
    np.testing.assert_array_equal(r.vel_index, [1, 2])
    # the junction's position is the dropped free direction: it maps to nothing
    close(r.node_pos, [[1, 0, 0], [0, 0, 0], [0, 0, 0]])
    close(r.node_vel, [[0, 1, 0], [0, 0, 0], [0, 0, 1]])
    np.testing.assert_array_equal(r.W, [[1.0], [0.0]])
    np.testing.assert_array_equal(r.translation, [1, 0, 0])
    assert (r.D, r.F, r.S) == ((0, 1), (), ())


def test_series_springs_are_condensed():
    # c | (k + k2): the junction carries only springs; J = k q / (k + k2) and the strut
    # is the series stiffness k k2 / (k + k2)
    r = realize.realize(one_mass([damper(C, 0, 1), spring(K, 0, 2), spring(K2, 2, 1)], 3))
    e = K * K2 / (K + K2)
    close(r.A, [[0, 1], [-(KT + e) / M, -C / M]])
    assert r.states == ("pos:q", "vel:q")
    assert r.coords == {"dynamic": 0, "first_order": 0, "static": 1, "free": 0}
    close(r.Ps, [[K / (K + K2)]])
    close(r.node_pos, [[1, 0], [0, 0], [K / (K + K2), 0]])
    close(r.node_vel, [[0, 1], [0, 0], [0, K / (K + K2)]])
    np.testing.assert_array_equal(r.translation, [1, 0])
    assert (r.D, r.F, r.S) == ((0,), (), (1,))


def test_inerter_between_junctions_keeps_only_the_relative_motion():
    # k0 | c | (k + b + k2): the inerter joins the junctions J1 (node 2) and J2 (node 3)
    # only, so their difference d = J2 - J1 is second order and their common mode
    # s = J1 is static: [q, J1, J2] = T [q, s, d] with T = [[1,0,0],[0,1,0],[0,1,1]].
    # Springs: k on q - s, k2 on s + d: condensing s leaves e [[1, 1], [1, 1]] on [q, d]
    # (e = k k2 / (k + k2)); b d'' = -e (q + d).
    edges = [spring(K0, 0, 1, "k0"), damper(C, 0, 1), spring(K, 0, 2), inerter(B, 2, 3),
             spring(K2, 3, 1, "k2")]
    r = realize.realize(one_mass(edges, 4, kt=0.0))
    e = K * K2 / (K + K2)
    close(r.A, [[0, 0, 1, 0], [0, 0, 0, 1], [-(K0 + e) / M, -e / M, -C / M, 0],
                [-e / B, -e / B, 0, 0]])
    close(r.B, [[0, 0], [0, 0], [0, -1 / M], [0, 0]])
    assert r.states == ("pos:q", "pos:J0", "vel:q", "vel:D0")
    assert r.coords == {"dynamic": 1, "first_order": 0, "static": 1, "free": 0}
    np.testing.assert_array_equal(r.T, [[1, 0, 0], [0, 1, 0], [0, 1, 1]])
    assert (r.D, r.F, r.S) == ((0, 2), (), (1,))
    close(r.Ps, [[K / (K + K2), -K2 / (K + K2)]])                    # s = Ps [q, d]
    a, a2 = K / (K + K2), K2 / (K + K2)
    close(r.node_pos, [[1, 0, 0, 0], [0, 0, 0, 0], [a, -a2, 0, 0], [a, a, 0, 0]])
    close(r.node_vel, [[0, 0, 1, 0], [0, 0, 0, 0], [0, 0, a, -a2], [0, 0, a, a]])
    np.testing.assert_array_equal(r.translation, [1, 0, 0, 0])      # s = 1, d = 0


def test_damper_between_junctions_keeps_only_the_relative_motion():
    # k0 | (k + c + k2): as above with a damper: d = J2 - J1 is first order, s static,
    # c d' = -e (q + d); x = [q, d, q']
    edges = [spring(K0, 0, 1, "k0"), spring(K, 0, 2), damper(C, 2, 3), spring(K2, 3, 1, "k2")]
    r = realize.realize(one_mass(edges, 4, kt=0.0))
    e = K * K2 / (K + K2)
    close(r.A, [[0, 0, 1], [-e / C, -e / C, 0], [-(K0 + e) / M, -e / M, 0]])
    assert r.states == ("pos:q", "pos:J0", "vel:q")
    assert r.coords == {"dynamic": 0, "first_order": 1, "static": 1, "free": 0}
    np.testing.assert_array_equal(r.T, [[1, 0, 0], [0, 1, 0], [0, 1, 1]])
    assert (r.D, r.F, r.S) == ((0,), (2,), (1,))
    a, a2 = K / (K + K2), K2 / (K + K2)
    close(r.node_pos, [[1, 0, 0], [0, 0, 0], [a, -a2, 0], [a, a, 0]])
    # node velocities: J1' = a q' - a2 d', J2' = a q' + a d', d' = -e (q + d) / c
    dd = np.array([-e / C, -e / C, 0])
    close(r.node_vel, [[0, 0, 1], [0, 0, 0], a * np.array([0, 0, 1]) - a2 * dd,
                       a * np.array([0, 0, 1]) + a * dd])


def test_free_direction_projected_off_two_junctions():
    # k | c | (c2 + k2 + b): J1 (node 2) between c2 and k2 is first order, J2 (node 3)
    # between k2 and b second order; no spring holds J1 + J2. The kept position is
    # p = sigma (J2 - J1) / sqrt 2 (W is orthonormal; sigma = +-1 its sign):
    # J1' = q' + (k2 / c2) (J2 - J1), m q'' = -k q - c q' + k2 (J2 - J1),
    # b J2'' = -k2 (J2 - J1)
    edges = [spring(K, 0, 1), damper(C, 0, 1), damper(C2, 0, 2, "c2"), spring(K2, 2, 3, "k2"),
             inerter(B, 3, 1)]
    r = realize.realize(one_mass(edges, 4, kt=0.0))
    assert r.coords == {"dynamic": 1, "first_order": 1, "static": 0, "free": 1}
    assert (r.D, r.F, r.S) == ((0, 2), (1,), ())
    # W over [q, J2, J1] (second-order, then first-order coordinates)
    h, r2 = 1 / np.sqrt(2), np.sqrt(2)
    close(np.abs(r.W), [[1, 0], [0, h], [0, h]])
    close(r.W[2, 1], -r.W[1, 1])
    s = np.sign(r.W[1, 1])                          # J2 - J1 = sqrt 2 s p
    close(r.A, [[0, 0, 1, 0], [0, -K2 / C2, -s * h, s * h],
                [-K / M, r2 * s * K2 / M, -C / M, 0], [0, -r2 * s * K2 / B, 0, 0]])
    assert r.states == ("pos:q", "pos:J0", "vel:q", "vel:D0")
    close(r.node_pos, [[1, 0, 0, 0], [0, 0, 0, 0], [0, -s * h, 0, 0], [0, s * h, 0, 0]])
    close(r.node_vel, [[0, 0, 1, 0], [0, 0, 0, 0], [0, r2 * s * K2 / C2, 1, 0], [0, 0, 0, 1]])
    close(r.translation, [1, 0, 0, 0])              # W^T [1, 1, 1]: (1 - 1) / sqrt 2 = 0


def test_two_masses_without_junctions_are_eq1():
    # two coordinates, terminals at fixed combinations of them (attach not the identity):
    # M = Mg + b r r^T, C = c r r^T, K = Kg + k r r^T with r = attach[0] - attach[1];
    # x = [q, q'], A = [[0, I], [-M^-1 K, -M^-1 C]], B = [0; M^-1 [Br, Bu]]
    attach = np.array([[1.0, 0.3], [0.2, -0.5]])
    Mg, Kg = np.diag([300.0, 20.0]), np.diag([1e4, 5e4])
    Br, Bu = np.array([[0.0], [5e4]]), np.array([[-1.0], [0.4]])
    mech = realize.Mechanism(Mg, Kg, attach, [spring(K, 0, 1), damper(C, 0, 1), inerter(B, 1, 0)],
                             2, Br, Bu, names=("z", "theta"), translating=(1.0, 0.0))
    r = realize.realize(mech)
    rr = attach[0] - attach[1]
    Mm, Cm, Km = Mg + B * np.outer(rr, rr), C * np.outer(rr, rr), Kg + K * np.outer(rr, rr)
    A = np.zeros((4, 4))
    A[:2, 2:] = np.eye(2)
    A[2:] = np.hstack([-np.linalg.solve(Mm, Km), -np.linalg.solve(Mm, Cm)])
    np.testing.assert_allclose(r.A, A, rtol=1e-12, atol=1e-12 * np.abs(A).max())
    Bx = np.vstack([np.zeros((2, 2)), np.linalg.solve(Mm, np.hstack([Br, Bu]))])
    np.testing.assert_allclose(r.B, Bx, rtol=1e-12, atol=1e-12 * np.abs(Bx).max())
    assert r.states == ("pos:z", "pos:theta", "vel:z", "vel:theta") and r.ng == 2
    np.testing.assert_array_equal(r.vel_index, [2, 3])
    np.testing.assert_array_equal(r.acc, r.A[2:4])
    close(r.node_pos, np.hstack([attach, np.zeros((2, 2))]))
    close(r.node_vel, np.hstack([np.zeros((2, 2)), attach]))
    np.testing.assert_array_equal(r.translation, [1, 0, 0, 0])


def test_values_override_and_complex_step():
    # values replace the edge values kind by kind; a complex spring value gives the
    # derivative of A by complex step: d A[q'', q] / d k = -1 / m for k | c
    mech = one_mass([spring(K, 0, 1), damper(C, 0, 1)], 2)
    r = realize.realize(mech, {"spring": [2 * K]})
    close(r.A, [[0, 1], [-(KT + 2 * K) / M, -C / M]])
    h = 1e-20
    r = realize.realize(mech, {"spring": [K + 1j * h], "damper": [C]}, check=False)
    # every array of the realization is complex, so that its derivatives can be read off
    assert all(np.iscomplexobj(x) for x in (r.A, r.B, r.node_pos, r.node_vel, r.node_vel_u, r.acc,
                                            r.acc_u, r.translation))
    close(r.A.real, [[0, 1], [-(KT + K) / M, -C / M]])
    close(r.A.imag / h, [[0, 0], [-1 / M, 0]])
    r = realize.realize(mech, {"damper": [C + 1j * h]}, check=False)
    close(r.A.imag / h, [[0, 0], [0, -1 / M]])
    assert not np.iscomplexobj(realize.realize(mech, {"damper": [C]}).A)


def test_structure_cache_tells_graphs_apart():
    # two mechanisms in a row whose graphs differ in one feature each: the second gets
    # its own reduction (the cache is keyed by the graph)
    maxwell = [spring(K, 0, 2), damper(C, 2, 1)]
    assert realize.realize(one_mass(maxwell, 3)).coords["first_order"] == 1
    with pytest.raises(NumericalError, match="no spring holds q"):  # no tire: sign(Kg) differs
        realize.realize(one_mass(maxwell, 3, kt=0.0))
    # the same nodes with the element kinds swapped: inerter + spring
    swapped = [inerter(B, 0, 2), spring(K, 2, 1)]
    assert realize.realize(one_mass(swapped, 3)).coords["dynamic"] == 1
    # the same edges with a different `translating`
    r = realize.realize(one_mass([spring(K, 0, 1), damper(C, 0, 1)], 2, translating=(0.0,)))
    np.testing.assert_array_equal(r.translation, [0, 0])
    # the same edges with other names
    r = realize.realize(one_mass([spring(K, 0, 1), damper(C, 0, 1)], 2, names=("x",)))
    assert r.states == ("pos:x", "vel:x")
    # the same edges between other nodes: damper then spring
    r = realize.realize(one_mass([spring(K, 2, 1), damper(C, 0, 2)], 3))
    assert r.coords == {"dynamic": 0, "first_order": 1, "static": 0, "free": 0}
    close(r.A, [[0, 0, 1], [0, -K / C, 1], [-KT / M, -K / M, 0]])
    # the same graph with other attachment coefficients
    mech = one_mass([spring(K, 0, 1), damper(C, 0, 1)], 2)
    mech2 = realize.Mechanism(mech.Mg, mech.Kg, np.array([[2.0], [0.0]]), mech.edges, 2,
                              mech.Br, mech.Bu, mech.names, mech.extra_springs, (1.0,))
    close(realize.realize(mech2).A, [[0, 1], [-(KT + 4 * K) / M, -4 * C / M]])


# --- refusals -----------------------------------------------------------------------------

def test_a_junction_held_by_nothing_is_refused():
    # a junction (node 2) that no element touches, and two junctions joined by a
    # spring only to each other
    msg = ("a junction of the network is held by nothing (no spring, damper or inerter path "
           "to a mass): the network is degenerate")
    for edges, n in (([spring(K, 0, 1)], 3), ([spring(K, 0, 1), spring(K2, 2, 3)], 4)):
        with pytest.raises(IsdrefError) as info:
            realize.realize(one_mass(edges, n))
        assert str(info.value) == msg and not isinstance(info.value, NumericalError)


def test_a_mass_no_spring_holds_is_refused():
    tail = ": the body drifts and the working space has no stationary value"
    # k + c without the tire: the mass and the junction drift together
    with pytest.raises(NumericalError) as info:
        realize.realize(one_mass([spring(K, 0, 2), damper(C, 2, 1)], 3, kt=0.0))
    assert str(info.value) == "no static equilibrium: no spring holds q" + tail
    # c | (k + k2 + b): the springs reach the ground only through the inerter (the
    # static junction must be condensed to see it)
    with pytest.raises(NumericalError) as info:
        realize.realize(one_mass([damper(C, 0, 1), spring(K, 0, 2), spring(K2, 2, 3),
                                  inerter(B, 3, 1)], 4, kt=0.0))
    assert str(info.value) == "no static equilibrium: no spring holds q" + tail
    # two masses, a damper between them and a tire on the second only; then no tire
    two = dict(Mg=np.diag([300.0, 40.0]), attach=np.eye(2), edges=[damper(C, 0, 1)], n_nodes=2,
               Br=np.zeros((2, 1)), Bu=np.zeros((2, 1)), names=("zs", "zu"))
    with pytest.raises(NumericalError) as info:
        realize.realize(realize.Mechanism(Kg=np.diag([0.0, KT]), **two))
    assert str(info.value) == "no static equilibrium: no spring holds zs" + tail
    with pytest.raises(NumericalError) as info:
        realize.realize(realize.Mechanism(Kg=np.zeros((2, 2)), **two))
    assert str(info.value) == "no static equilibrium: no spring holds zs, zu" + tail


def test_ill_conditioned_stiffness_is_refused_with_the_springs():
    # zs -- k -- zu -- kt -- ground with k = 1e30: K = [[k, -k], [-k, k + kt]]
    def car(k, kt=KT):
        return realize.Mechanism(np.diag([300.0, 40.0]), np.diag([0.0, kt]), np.eye(2),
                                 [spring(k, 0, 1)], 2, np.array([[0.0], [kt]]),
                                 np.array([[-1.0], [1.0]]), ("zs", "zu"), (("kt", kt),),
                                 (1.0, 1.0))
    k = 1e30
    cond = np.linalg.cond(np.array([[k, -k], [-k, k + KT]]))
    with pytest.raises(NumericalError) as info:
        realize.realize(car(k))
    assert str(info.value) == (
        f"the stiffness matrix is singular or ill-conditioned (condition number {cond:.3g} > "
        f"1e+12; springs k = 1e+30, kt = 160000 N/m): either no spring holds a mass (no static "
        "equilibrium) or the stiffnesses are too far apart to resolve")
    realize.realize(car(k), check=False)                  # a design loop's copy: unchecked
    # no springs to list; the condition number of diag(1, 1e-12) is 1e12 exactly, at the
    # limit (accepted); just beyond it refused
    def bare(kg):
        return realize.Mechanism(np.diag([300.0, 40.0]), np.diag(kg), np.eye(2), [], 2,
                                 np.zeros((2, 1)), np.zeros((2, 1)), ("zs", "zu"), (), (1.0, 1.0))
    assert np.linalg.cond(np.diag([1.0, 1e-12])) == 1e12
    realize.realize(bare([1.0, 1e-12]))
    with pytest.raises(NumericalError, match=r"springs none N/m\)"):
        realize.realize(bare([1.0, 0.99e-12]))


def test_ill_conditioned_mass_is_refused_with_the_junctions():
    # b + k with b = 1e-13 m: the junction's inertance next to the mass's
    b = 1e-13 * M
    mech = one_mass([inerter(b, 0, 2), spring(K, 2, 1)], 3)
    Mm = np.array([[M + b, -b], [-b, b]])
    cond = np.linalg.cond(Mm)
    with pytest.raises(NumericalError) as info:
        realize.realize(mech)
    assert str(info.value) == (
        f"the mass matrix is ill-conditioned (condition number {cond:.3g} > 1e+12; diagonal "
        f"q {M + b:.3g} kg, junction 1 {b:.3g} kg): masses and inertances "
        "this far apart leave no significant digits")
    assert realize.realize(mech, check=False).coords["dynamic"] == 1
    # a static junction (node 2, coordinate 1) before the second-order one (node 3,
    # coordinate 2): the diagonal is that of the second-order coordinates [q, J2]
    mech = one_mass([spring(K, 0, 2), spring(K2, 2, 1), inerter(b, 0, 3), spring(K, 3, 1)], 4)
    with pytest.raises(NumericalError) as info:
        realize.realize(mech)
    assert f"diagonal q {M + b:.3g} kg, junction 2 {b:.3g} kg)" in str(info.value)


def test_exactness_check_message():
    # the structural reduction never leaves inertance on a massless coordinate or damping
    # on a static one; if it did, this is what realize raises
    msg = ("realize: the structural reduction left inertance or damping on a massless "
           "coordinate")
    z = np.zeros((3, 3))
    realize._check_exact(z, z, [1], [2])
    for Mx, Cx, F, S in ((np.eye(3), z, [1], []), (np.eye(3), z, [], [2]), (z, np.eye(3), [1], [2])):
        with pytest.raises(AssertionError) as info:
            realize._check_exact(Mx, Cx, F, S)
        assert str(info.value) == msg
    realize._check_exact(z, np.eye(3), [1], [])                   # damping on F is its point


def test_several_junction_groups_at_each_level():
    # k0 | c | (b + k2) | (k3 + b2 + k4) | (b3 + k5) | (k6 + b4 + k7): two inerter
    # junctions anchored to the mass (J_A, node 2; J_C, node 5) and two inerter pairs
    # joined only to each other (nodes 3, 4 and 6, 7: relative d_B, d_D second order,
    # common modes s_B, s_D static). Without internal dampers or free integrators the
    # realization is eq. 1 on [q, J_A, d_B, J_C, d_D]: M from the inerters, K from k0,
    # k2, k5 and the condensed pairs e (q + d) (test above), C = c on q.
    k2, k3, k4, k5, k6, k7 = 3e4, 1e4, 4e4, 2.5e4, 6e4, 1.5e4
    b2, b3, b4 = 25.0, 60.0, 15.0
    edges = [spring(K0, 0, 1, "k0"), damper(C, 0, 1),
             inerter(B, 0, 2), spring(k2, 2, 1, "k2"),
             spring(k3, 0, 3, "k3"), inerter(b2, 3, 4, "b2"), spring(k4, 4, 1, "k4"),
             inerter(b3, 0, 5, "b3"), spring(k5, 5, 1, "k5"),
             spring(k6, 0, 6, "k6"), inerter(b4, 6, 7, "b4"), spring(k7, 7, 1, "k7")]
    r = realize.realize(one_mass(edges, 8, kt=0.0))
    assert r.coords == {"dynamic": 4, "first_order": 0, "static": 2, "free": 0}
    assert (r.D, r.F, r.S) == ((0, 1, 3, 4, 6), (), (2, 5))
    eB, eD = k3 * k4 / (k3 + k4), k6 * k7 / (k6 + k7)
    Mm = np.array([[M + B + b3, -B, 0, -b3, 0], [-B, B, 0, 0, 0], [0, 0, b2, 0, 0],
                   [-b3, 0, 0, b3, 0], [0, 0, 0, 0, b4]])
    Km = np.array([[K0 + eB + eD, 0, eB, 0, eD], [0, k2, 0, 0, 0], [eB, 0, eB, 0, 0],
                   [0, 0, 0, k5, 0], [eD, 0, 0, 0, eD]])
    A = np.zeros((10, 10))
    A[:5, 5:] = np.eye(5)
    A[5:, :5] = -np.linalg.solve(Mm, Km)
    A[5:, 5] = -np.linalg.solve(Mm, np.eye(5)[:, 0]) * C
    # 1e-11 of the largest entry: a 5x5 solve with inertances 15 .. 400 kg (condition
    # number ~1e2) against the realization's inverse
    np.testing.assert_allclose(r.A, A, rtol=0, atol=1e-11 * np.abs(A).max())
    assert r.states == ("pos:q", "pos:J0", "pos:J1", "pos:J2", "pos:J3",
                        "vel:q", "vel:D0", "vel:D1", "vel:D2", "vel:D3")
    # the static common modes: s_B = (k3 q - k4 d_B) / (k3 + k4), node 3 = s_B,
    # node 4 = s_B + d_B; likewise nodes 6, 7
    pos = np.zeros((2, 10))
    pos[0, [0, 2]] = [k3 / (k3 + k4), -k4 / (k3 + k4)]
    pos[1, [0, 4]] = [k6 / (k6 + k7), -k7 / (k6 + k7)]
    close(r.node_pos[[3, 6]], pos)
    close(r.node_pos[[4, 7]], pos + np.eye(10)[[2, 4]])
    close(r.node_pos[[2, 5]], np.eye(10)[[1, 3]])
