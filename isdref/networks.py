"""Element-level description of the suspension networks (paper eq. 13, Figure 2).

A network is a tree of two-terminal mechanical elements -- springs, inerters and
dampers -- joined in series or in parallel. From that one description isdref derives

* the velocity impedance T(s) = F(s) / V(s) in N s/m as an exact rational function
  (:func:`impedance`, :func:`transfer_function`), composed element by element;
* a node graph (:func:`node_graph`) from which the quarter-car model, the
  state-space realization of the network force and the MuJoCo models are built.

Conventions (force-current analogy): a spring k has impedance k/s, an inerter b has
b s, a damper c has c. Parallel elements add; series elements combine as
1 / (1/T1 + 1/T2) = T1 T2 / (T1 + T2). An element of value 0 carries no force (an
open branch) and is pruned before anything is built.

The structures S0-S4 of the paper are defined at the bottom of this module by
composition, never typed in as rational functions.
"""
from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from .errors import IsdrefError

KINDS = ("spring", "inerter", "damper")
_UNITS = {"spring": "N/m", "inerter": "kg", "damper": "N s/m"}


@dataclass(frozen=True)
class Element:
    """A two-terminal element.

    Parameters
    ----------
    kind : {'spring', 'inerter', 'damper'}
        Element type.
    value : float
        Stiffness in N/m, inertance in kg or damping in N s/m.
    name : str
        Parameter name (for example ``'k2'`` or ``'b'``).
    """

    kind: str
    value: float
    name: str

    @property
    def unit(self):
        """SI unit of :attr:`value`."""
        return _UNITS[self.kind]


@dataclass(frozen=True)
class Series:
    """Elements or networks in series (the same force flows through every part)."""

    parts: tuple


@dataclass(frozen=True)
class Parallel:
    """Elements or networks in parallel (every part sees the same relative velocity)."""

    parts: tuple


def spring(k, name="k"):
    """Spring of stiffness `k` in N/m."""
    return Element("spring", float(k), name)


def inerter(b, name="b"):
    """Inerter of inertance `b` in kg."""
    return Element("inerter", float(b), name)


def damper(c, name="c"):
    """Viscous damper of coefficient `c` in N s/m."""
    return Element("damper", float(c), name)


def series(*parts):
    """Compose `parts` in series."""
    return Series(tuple(parts))


def parallel(*parts):
    """Compose `parts` in parallel."""
    return Parallel(tuple(parts))


def prune(net):
    """Remove branches that carry no force.

    Parameters
    ----------
    net : Element, Series, Parallel or None

    Returns
    -------
    Element, Series, Parallel or None
        The equivalent network without zero-valued elements; None if the whole
        network is open (carries no force at any frequency).
    """
    if net is None:
        return None
    if isinstance(net, Element):
        return None if net.value == 0.0 else net
    parts = [prune(p) for p in net.parts]
    if isinstance(net, Series):
        if any(p is None for p in parts):
            return None
        return parts[0] if len(parts) == 1 else Series(tuple(parts))
    parts = [p for p in parts if p is not None]
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else Parallel(tuple(parts))


def elements(net):
    """All elements of `net`, depth first.

    Returns
    -------
    list of Element
    """
    if net is None:
        return []
    if isinstance(net, Element):
        return [net]
    return [e for p in net.parts for e in elements(p)]


# --- exact rational algebra -------------------------------------------------------

def _element_impedance(e):
    """Numerator and denominator of one element's impedance (eq. 13 building blocks)."""
    if e.kind == "spring":
        return np.array([e.value]), np.array([1.0, 0.0])      # k / s
    if e.kind == "inerter":
        return np.array([e.value, 0.0]), np.array([1.0])      # b s
    return np.array([e.value]), np.array([1.0])               # c


def _trim(p):
    p = np.trim_zeros(np.asarray(p, dtype=float), "f")
    return p if p.size else np.array([0.0])


def _cancel_s(num, den):
    """Cancel common factors of s (roots at the origin) exactly."""
    while num.size > 1 and den.size > 1 and num[-1] == 0.0 and den[-1] == 0.0:
        num, den = num[:-1], den[:-1]
    return num, den


def impedance(net):
    """Velocity impedance T(s) of a network as exact polynomials.

    Parameters
    ----------
    net : Element, Series, Parallel or None

    Returns
    -------
    num, den : ndarray
        Polynomial coefficients in s, highest power first, with T = num / den in
        N s/m. An open network returns ``([0.], [1.])``.
    """
    net = prune(net)
    if net is None:
        return np.array([0.0]), np.array([1.0])
    if isinstance(net, Element):
        return _element_impedance(net)
    num, den = impedance(net.parts[0])
    for part in net.parts[1:]:
        n2, d2 = impedance(part)
        if isinstance(net, Parallel):                          # T1 + T2
            num = np.polyadd(np.polymul(num, d2), np.polymul(n2, den))
            den = np.polymul(den, d2)
        else:                                                  # T1 T2 / (T1 + T2)
            num, den = (np.polymul(num, n2),
                        np.polyadd(np.polymul(num, d2), np.polymul(n2, den)))
        num, den = _cancel_s(_trim(num), _trim(den))
    return num, den


def transfer_function(net):
    """Velocity impedance T(s) as a python-control TransferFunction (N s/m).

    An impedance with more zeros than poles (a bare inerter, T = b s) is returned
    as an improper TransferFunction, which python-control evaluates exactly.
    """
    num, den = impedance(net)
    return control.tf(num, den)


# --- node graph -------------------------------------------------------------------

@dataclass(frozen=True)
class Edge:
    """An element placed between two nodes of a graph."""

    element: Element
    i: int
    j: int


def node_graph(net, first=0, second=1, n_nodes=2):
    """Place a network between nodes `first` and `second`.

    Series compositions create one internal node between consecutive parts;
    internal nodes are numbered from `n_nodes` upward in depth-first order.

    Parameters
    ----------
    net : Element, Series, Parallel or None
        The network (pruned before placing).
    first, second : int
        Terminal nodes.
    n_nodes : int
        Number of nodes already in use.

    Returns
    -------
    edges : list of Edge
    n_nodes : int
        Number of nodes in use afterwards.
    """
    net = prune(net)
    if net is None:
        return [], n_nodes
    if isinstance(net, Element):
        return [Edge(net, first, second)], n_nodes
    edges = []
    if isinstance(net, Parallel):
        for part in net.parts:
            new, n_nodes = node_graph(part, first, second, n_nodes)
            edges += new
        return edges, n_nodes
    left = first
    for k, part in enumerate(net.parts):
        if k == len(net.parts) - 1:
            right = second
        else:
            right, n_nodes = n_nodes, n_nodes + 1
        new, n_nodes = node_graph(part, left, right, n_nodes)
        edges += new
        left = right
    return edges, n_nodes


def assemble(edges, n_nodes):
    """Inertance, damping and stiffness matrices of a node graph.

    Each element between nodes i and j adds ``value * (e_i - e_j)(e_i - e_j)^T``
    to the matrix of its kind (kg, N s/m, N/m).

    Returns
    -------
    M, C, K : ndarray, shape (n_nodes, n_nodes)
    """
    mats = {kind: np.zeros((n_nodes, n_nodes)) for kind in KINDS}
    for e in edges:
        d = np.zeros(n_nodes)
        d[e.i], d[e.j] = 1.0, -1.0
        mats[e.element.kind] += e.element.value * np.outer(d, d)
    return mats["inerter"], mats["damper"], mats["spring"]


def describe(net):
    """One-line text form of a network, e.g. ``'k4 + (k2 | (k3 + b))'``.

    ``+`` joins parts in series, ``|`` in parallel.
    """
    net = prune(net)
    if net is None:
        return "open"
    if isinstance(net, Element):
        return net.name
    sep = " + " if isinstance(net, Series) else " | "
    inner = [describe(p) for p in net.parts]
    inner = [f"({s})" if (" " in s and not isinstance(p, Element)) else s
             for s, p in zip(inner, net.parts)]
    return sep.join(inner)


# --- the paper's structures (Figure 2, eq. 13) --------------------------------------

@dataclass(frozen=True)
class Structure:
    """One suspension layout of the paper.

    Attributes
    ----------
    name : str
        'S0' ... 'S4'.
    network_params : tuple of str
        Parameters of the intermediate network T(s).
    semi_active : bool
        True when the paper drives the damper with the PDD law (cmin, cmax).
    """

    name: str
    network_params: tuple
    semi_active: bool

    @property
    def params(self):
        """All parameter names: k1, the network's, the fixed damper c, cmin, cmax."""
        return ("k1",) + self.network_params + ("c", "cmin", "cmax")

    def network(self, p):
        """The intermediate network T(s) built from parameter values `p` (dict)."""
        return _BUILDERS[self.name](p)

    def suspension(self, p):
        """Everything between the masses except the controlled damper: k1 | T."""
        return parallel(spring(p["k1"], "k1"), self.network(p))


_BUILDERS = {
    "S0": lambda p: None,                                                 # k1 | C
    "S1": lambda p: inerter(p["b"]),                                      # b s
    "S2": lambda p: series(inerter(p["b"]), spring(p["k2"], "k2")),       # b + k2
    "S3": lambda p: series(parallel(spring(p["k2"], "k2"), inerter(p["b"])),
                           spring(p["k3"], "k3")),                        # (k2|b) + k3
    # k4 + (k2 | (k3 + b)); k3 is placed before b so that the junction between k4,
    # k2 and k3 is spring-only (condensed exactly) and the b node has inertance b.
    "S4": lambda p: series(spring(p["k4"], "k4"),
                           parallel(spring(p["k2"], "k2"),
                                    series(spring(p["k3"], "k3"), inerter(p["b"])))),
}

STRUCTURES = {
    "S0": Structure("S0", (), False),
    "S1": Structure("S1", ("b",), True),
    "S2": Structure("S2", ("k2", "b"), True),
    "S3": Structure("S3", ("k2", "k3", "b"), True),
    "S4": Structure("S4", ("k2", "k3", "k4", "b"), True),
}


def get_structure(name):
    """Look up a structure by name ('S0' ... 'S4', case-insensitive).

    Raises
    ------
    IsdrefError
        For an unknown name.
    """
    key = str(name).upper()
    if key not in STRUCTURES:
        raise IsdrefError(f"unknown structure {name!r}; choose one of {', '.join(STRUCTURES)}")
    return STRUCTURES[key]


# --- exact elimination of massless junctions ------------------------------------------

@dataclass(frozen=True)
class Reduced:
    """A node graph with its massless spring-only junctions eliminated exactly.

    The full node displacements are ``q_full = P @ q`` where ``q`` holds the
    displacements of the kept nodes ``kept`` (in that order). The reduced matrices
    are ``P.T @ X @ P``; for the stiffness this is the Schur complement (a
    generalized star-delta transform), for inertance and damping it is the
    restriction to the kept nodes, since eliminated nodes carry neither.
    """

    P: np.ndarray
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    kept: tuple


def condense(M, C, K, keep):
    """Eliminate internal nodes that carry no inertance (static condensation).

    Parameters
    ----------
    M, C, K : ndarray, shape (n, n)
        Inertance (including masses), damping and stiffness of a node graph.
    keep : sequence of int
        Nodes that are always kept (the terminals).

    Returns
    -------
    Reduced

    Raises
    ------
    IsdrefError
        If a massless junction touches a damper (it would be a first-order state,
        which this model does not represent) or if the kept internal nodes have a
        singular inertance block (reorder the series parts so each inerter touches
        a kept node).
    """
    n = M.shape[0]
    static = [i for i in range(n) if i not in keep and M[i, i] == 0.0]
    kept = [i for i in range(n) if i not in static]
    if any(C[i, i] != 0.0 for i in static):
        raise IsdrefError("a massless junction touches a damper: not supported")
    P = np.zeros((n, len(kept)))
    P[kept, np.arange(len(kept))] = 1.0
    if static:
        # K_ss q_s + K_sk q_k = 0 at a massless junction
        P[static, :] = -np.linalg.solve(K[np.ix_(static, static)], K[np.ix_(static, kept)])
    red = [P.T @ X @ P for X in (M, C, K)]
    internal = [k for k, i in enumerate(kept) if i not in keep]
    if internal and np.linalg.matrix_rank(red[0][np.ix_(internal, internal)]) < len(internal):
        raise IsdrefError("internal inertance block is singular: place each inerter "
                          "next to a node that keeps mass")
    return Reduced(P, *red, tuple(kept))


def network_state_space(net):
    """State-space realization of the force a network carries (eq. 13).

    Terminal 2 is held fixed and terminal 1 moves with relative velocity v(t).
    With the inerter-carrying internal nodes q_d and their generalized momenta
    p = M_dd q_d' + M_d1 v as states, the force on terminal 1 is

        F(s) = G(s) V(s) + b_direct s V(s),

    where G is proper and b_direct = M_11 - M_1d M_dd^-1 M_d1 is the inertance
    acting directly between the terminals (b for S1, 0 otherwise).

    Parameters
    ----------
    net : Element, Series, Parallel or None

    Returns
    -------
    sys : control.StateSpace
        Input v (m/s), output F (N); states [x, q_d, p] with x the terminal
        deflection in m.
    b_direct : float
        Direct inertance in kg.
    """
    edges, n_nodes = node_graph(net)
    M, C, K = assemble(edges, n_nodes)
    r = condense(M, C, K, keep=(0, 1))
    # ground terminal 2 (reduced index 1); internal kept nodes are indices 2..
    d = list(range(2, len(r.kept)))
    Mdd, Md1, M1d = r.M[np.ix_(d, d)], r.M[d, 0], r.M[0, d]
    Cdd, Cd1 = r.C[np.ix_(d, d)], r.C[d, 0]
    Kdd, Kd1 = r.K[np.ix_(d, d)], r.K[d, 0]
    nd = len(d)
    Minv = np.linalg.inv(Mdd) if nd else np.zeros((0, 0))
    # q_d' = Minv (p - Md1 v);  p' = -Kd1 x - Kdd q_d - Cdd q_d' - Cd1 v
    A = np.zeros((1 + 2 * nd, 1 + 2 * nd))
    B = np.zeros((1 + 2 * nd, 1))
    B[0, 0] = 1.0
    iq, ip = slice(1, 1 + nd), slice(1 + nd, 1 + 2 * nd)
    A[iq, ip] = Minv
    B[iq, 0] = -Minv @ Md1
    A[ip, 0] = -Kd1
    A[ip, iq] = -Kdd
    A[ip, ip] = -Cdd @ Minv
    B[ip, 0] = Cdd @ Minv @ Md1 - Cd1
    # F = M11 v' + M1d q_d'' + C11 v + C1d q_d' + K11 x + K1d q_d,
    # with M1d q_d'' = M1d Minv (p' - Md1 v')
    G = M1d @ Minv                       # shape (nd,), empty when nd == 0
    Cq = r.C[0, d]
    Cout = (G @ A[ip, :] + Cq @ A[iq, :]).reshape(1, -1)
    Cout[0, 0] += r.K[0, 0]
    Cout[0, iq] += r.K[0, d]
    D = r.C[0, 0] + G @ B[ip, 0] + Cq @ B[iq, 0]
    b_direct = r.M[0, 0] - G @ Md1
    return control.ss(A, B, Cout, [[D]]), float(b_direct)
