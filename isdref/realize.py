"""One first-order realization of any mechanical network between masses, used by every engine.

A :class:`Mechanism` is a set of generalized coordinates q_g with a mass matrix
(the sprung and unsprung masses of a quarter car; body heave, pitch, roll and the
wheels of a vehicle), *terminal* nodes whose displacement is a fixed linear
combination of q_g (the strut's attachment points), internal *junction* nodes,
and two-terminal elements (springs, dampers, inerters) between nodes. Extra
stiffness on q_g (the tires), road inputs and control forces enter as
generalized forces:

    M q'' + C q' + K q = B_r z_r + B_u u.                                   (eq. 1)

The junctions carry no mass of their own, so M is singular and the equations are
a descriptor system. :func:`realize` reduces them *exactly*, using the graph of the
elements (never a numerical rank decision on M or C):

1. **inertia**: junctions joined by inerters, through other junctions, to a
   terminal keep second-order coordinates (their inertance block is positive
   definite). A group of junctions joined by inerters only among themselves has
   inertia only in its relative motion: its relative coordinates are second
   order, its common mode is massless;
2. **damping**: massless coordinates joined by dampers to anything else are
   first-order states (C_FF positive definite); the common mode of a group of
   massless coordinates joined by dampers only among themselves is static;
3. **stiffness**: the remaining (static) coordinates carry only springs and are
   eliminated by static condensation (a generalized star-delta transform);
4. **free integrators**: a coordinate combination that no spring holds (the
   position of the junction between the damper and the inerter of ``k | (c + b)``)
   never acts on anything: its position is dropped from the state (the null space
   of the condensed stiffness, which must not touch q_g: a mass that no spring
   holds has no static equilibrium and is refused).

The state is x = [positions of q_g, positions of the kept junction coordinates
(projected off the free integrators), velocities of the second-order
coordinates], with

    y_F' = -C_FF^-1 (C_FD v_D + K_F y),
    M_DD v_D' = B_r z_r + B_u u - (C_DD - C_DF C_FF^-1 C_FD) v_D - (K_D - C_DF C_FF^-1 K_F) y.

For a network without internal dampers or free integrators (the paper's S0-S4)
this is the classical [q, q'] form of eq. 1 with the same matrices.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._jit import njit
from . import guards
from .errors import IsdrefError, NumericalError


@dataclass(frozen=True)
class Mechanism:
    """Masses, attachment points, network elements and inputs (see the module docstring).

    Attributes
    ----------
    Mg : ndarray, (ng, ng)
        Mass matrix of the generalized coordinates (kg, kg m^2).
    Kg : ndarray, (ng, ng)
        Stiffness acting on them directly (the tires), N/m.
    attach : ndarray, (n_term, ng)
        Displacement of each terminal node = attach @ q_g.
    edges : list of Edge
        Elements between nodes: terminals 0 .. n_term - 1, junctions n_term ...
    n_nodes : int
        Number of nodes.
    Br, Bu : ndarray, (ng, n_road), (ng, n_u)
        Generalized force per road input (N/m) and per control force (1).
    names : tuple of str
        Names of the generalized coordinates.
    extra_springs : tuple of (str, float)
        Names and values of the springs inside Kg (the tires), for messages.
    translating : tuple of float
        The generalized coordinates' part of a rigid vertical translation by 1 m
        (1 for vertical displacements, 0 for angles).
    """

    Mg: np.ndarray
    Kg: np.ndarray
    attach: np.ndarray
    edges: list
    n_nodes: int
    Br: np.ndarray
    Bu: np.ndarray
    names: tuple = ()
    extra_springs: tuple = ()
    translating: tuple = ()

    @property
    def ng(self):
        """Number of generalized coordinates."""
        return self.Mg.shape[0]

    @property
    def n_term(self):
        """Number of terminal nodes."""
        return self.attach.shape[0]

    def node_rows(self):
        """Displacement of every node as a row over [q_g, junction coordinates] (integers
        and attachment coefficients: exact)."""
        nj = self.n_nodes - self.n_term
        rows = np.zeros((self.n_nodes, self.ng + nj))
        rows[:self.n_term, :self.ng] = self.attach
        rows[self.n_term:, self.ng:] = np.eye(nj)
        return rows


@dataclass(frozen=True)
class Realization:
    """x' = A x + B [z_r; u] of a mechanism, with maps back to every node.

    Attributes
    ----------
    A : ndarray, (n, n)
    B : ndarray, (n, n_road + n_u)
        Road inputs first (m), then control forces (N).
    n_road, n_u : int
    states : tuple of str
        State names: ``pos:<coord>``, ``pos:J<k>`` (junction positions, possibly
        combinations), ``vel:<coord>``.
    ng : int
        Generalized coordinates; their positions are x[:ng] and their velocities
        x[vel_index].
    vel_index : ndarray of int
        State index of each second-order coordinate's velocity (q_g first).
    node_pos : ndarray, (n_nodes, n)
        Displacement of every node = node_pos @ x.
    node_vel : ndarray, (n_nodes, n), node_vel_u : (n_nodes, n_road + n_u)
        Velocity of every node = node_vel @ x + node_vel_u @ [z_r; u] (zero for u:
        first-order junctions respond to positions and velocities only).
    acc : ndarray, (ng, n), acc_u : (ng, n_road + n_u)
        Generalized accelerations = acc @ x + acc_u @ [z_r; u].
    coords : dict
        ``{'dynamic', 'first_order', 'static', 'free'}``: how many coordinates of
        each class the reduction found.
    translation : ndarray, (n,)
        The state of a rigid vertical translation by 1 m of the generalized
        coordinates named in the mechanism's ``translating`` and of every
        junction, at rest (what a road displacement z_r does at equilibrium:
        A t + B_r = 0 for a translation-invariant strut).
    T : ndarray, (ng + nj, ng + nj)
        The reduction's coordinates: [q_g, junctions] = T @ y.
    D, F, S : tuple of int
        Indices (into y) of the second-order, first-order and static coordinates.
    Ps : ndarray
        y_S = Ps @ y[D + F] (static condensation).
    W : ndarray
        y[D + F] = W @ x[:len(positions)] (positions held by springs).
    """

    A: np.ndarray
    B: np.ndarray
    n_road: int
    n_u: int
    states: tuple
    ng: int
    vel_index: np.ndarray
    node_pos: np.ndarray
    node_vel: np.ndarray
    node_vel_u: np.ndarray
    acc: np.ndarray
    acc_u: np.ndarray
    coords: dict = field(default_factory=dict)
    translation: np.ndarray = None
    T: np.ndarray = None
    D: tuple = ()
    F: tuple = ()
    S: tuple = ()
    Ps: np.ndarray = None
    W: np.ndarray = None

    @property
    def n(self):
        """Number of states."""
        return self.A.shape[0]


# --- structure of the graph ---------------------------------------------------------------

def _components(coords, parts):
    """Connected components of `coords` under the edge incidence `parts`.

    Parameters
    ----------
    coords : list of int
        Coordinates considered.
    parts : list of dict
        Per element: ``{coord: coefficient}`` restricted to `coords` (one entry: the
        element ties the coordinate to something outside; two: an internal edge).

    Returns
    -------
    list of (list of int, bool)
        Components with a flag: anchored (some element ties them outside).
    """
    parent = {c: c for c in coords}

    def find(c):
        while parent[c] != c:
            parent[c] = parent[parent[c]]
            c = parent[c]
        return c

    anchored = set()
    for p in parts:
        keys = list(p)
        for a, b in zip(keys, keys[1:]):
            parent[find(a)] = find(b)
    for p in parts:
        if sum(p.values()) != 0 or len(p) == 1:        # not a pure internal difference
            anchored.update(find(c) for c in p)
    groups = {}
    for c in coords:
        groups.setdefault(find(c), []).append(c)
    return [(sorted(g), any(find(c) in anchored for c in g)) for g in groups.values()]


def _restrict(vec, coords):
    return {c: vec[c] for c in coords if vec[c] != 0.0}


def _split(n, coords, incid):
    """Coordinate change for one level of the reduction.

    Returns
    -------
    T : ndarray, (n, n)
        Old coordinates = T @ new coordinates (unimodular, entries 0 and 1).
    full : list of int
        Coordinates (new numbering = old numbering) of anchored components and the
        relative coordinates of the others: they take this level's class.
    rest : list of int
        The common modes of unanchored components: passed to the next level.
    """
    T = np.eye(n)
    full, rest = [], []
    for group, anchored in _components(coords, [_restrict(d, coords) for d in incid]):
        if anchored:
            full += group
            continue
        ref, others = group[0], group[1:]
        for c in others:                 # q_c = q_ref + delta_c: delta_c is relative
            T[c, ref] = 1.0
        full += others
        rest.append(ref)
    return T, sorted(full), sorted(rest)


def _condense(K, S, DF):
    """Schur complement of K on the static coordinates S."""
    if not S:
        return K[np.ix_(DF, DF)]
    return K[np.ix_(DF, DF)] - K[np.ix_(DF, S)] @ np.linalg.solve(K[np.ix_(S, S)],
                                                                   K[np.ix_(S, DF)])


@dataclass(frozen=True)
class _Structure:
    """What the graph alone decides: coordinates, classes, incidences, free directions."""

    T: np.ndarray
    D: list
    F: list
    S: list
    dyn: list
    incid: dict              # kind -> (m_kind, n) incidence rows in the reduction's coordinates
    W: np.ndarray
    n_free: int
    tau: np.ndarray          # translation in the reduction's coordinates


_STRUCTURES = {}


def _key(mech):
    edges = tuple((e.element.kind, e.i, e.j) for e in mech.edges)
    return (mech.ng, mech.n_nodes, edges, mech.attach.tobytes(), (mech.Mg != 0).tobytes(),
            np.sign(mech.Kg).tobytes(), tuple(mech.translating), mech.names)


def _structure(mech):
    """The structural reduction of a mechanism (cached by its graph)."""
    key = _key(mech)
    if key not in _STRUCTURES:
        _STRUCTURES[key] = _analyse(mech)
    return _STRUCTURES[key]


def _analyse(mech):
    ng, nj = mech.ng, mech.n_nodes - mech.n_term
    n = ng + nj
    junctions = list(range(ng, n))
    rows = mech.node_rows()
    incid = {kind: [rows[e.i] - rows[e.j] for e in mech.edges if e.element.kind == kind]
             for kind in ("inerter", "damper", "spring")}
    # level 1: inertia
    T1, dyn, massless = _split(n, junctions, incid["inerter"])
    # level 2: damping, on the massless coordinates (in T1's coordinates)
    damp = [T1.T @ d for d in incid["damper"]]
    T2, first, static = _split(n, massless, damp)
    T = T1 @ T2
    # level 3: stiffness must reach every static coordinate
    springs = [T.T @ d for d in incid["spring"]]
    for group, anchored in _components(static, [_restrict(d, static) for d in springs]):
        if not anchored:
            raise IsdrefError("a junction of the network is held by nothing (no spring, damper "
                              "or inerter path to a mass): the network is degenerate")
    inc = {k: np.array([T.T @ d for d in v]).reshape(len(v), n) for k, v in incid.items()}
    D = list(range(ng)) + dyn
    DF = D + first
    Ku = _condense(T.T @ _block(np.sign(mech.Kg), n) @ T + inc["spring"].T @ inc["spring"],
                   static, DF)
    W, n_free = _free_basis(Ku, ng, mech.names)
    tau = np.linalg.solve(T, np.r_[np.asarray(mech.translating, float), np.ones(nj)])
    return _Structure(T, D, first, static, dyn, inc, W, n_free, tau)


@njit(cache=True)
def _core(base_M, base_K, Db, vb, Dc, vc, Dk, vk, D, F, S, W, Bg):
    """The numbers of a realization: element matrices, static condensation, first-order
    form (module docstring). Real or complex (complex-step derivatives) inputs.

    Returns
    -------
    A, B, full_p, full_v : the realization and its maps to all coordinates
    Mdd, Kr : the mass matrix of the second-order coordinates and the condensed
        stiffness, for the conditioning checks
    M, C : the element matrices (for the exactness check)
    Ps : the static condensation, y_S = Ps y_DF
    """
    M = base_M + Db.T @ (vb.reshape(-1, 1) * Db)
    C = 0.0 * base_M + Dc.T @ (vc.reshape(-1, 1) * Dc)
    K = base_K + Dk.T @ (vk.reshape(-1, 1) * Dk)
    n = M.shape[0]
    DF = np.concatenate((D, F))
    nD, nF, ndf = D.shape[0], F.shape[0], DF.shape[0]
    KDF = K[DF][:, DF]
    if S.shape[0]:
        Ps = np.ascontiguousarray(-np.linalg.solve(K[S][:, S], K[S][:, DF]))
        Kr = KDF + K[DF][:, S] @ Ps
    else:
        Ps = np.zeros((0, ndf), dtype=M.dtype)
        Kr = KDF
    npos = W.shape[1]
    Wc = W.astype(M.dtype)
    Mdd = M[D][:, D]
    Minv = np.linalg.inv(Mdd)
    Kd, Kf = Kr[:nD], Kr[nD:]
    Cdd, Cdf = C[D][:, D], C[D][:, F]
    if nF:
        Cffinv = np.linalg.inv(C[F][:, F])
        yF_v = -Cffinv @ C[F][:, D]                          # y_F' per v_D
        yF_p = -Cffinv @ (Kf @ Wc)                           # y_F' per x_pos
    else:
        yF_v = np.zeros((0, nD), dtype=M.dtype)
        yF_p = np.zeros((0, npos), dtype=M.dtype)
    nx = npos + nD
    ydot_v = np.zeros((ndf, nD), dtype=M.dtype)             # [y_D'; y_F'] per v_D
    ydot_p = np.zeros((ndf, npos), dtype=M.dtype)           # ... per x_pos
    for i in range(nD):
        ydot_v[i, i] = 1.0
    ydot_v[nD:] = yF_v
    ydot_p[nD:] = yF_p
    A = np.zeros((nx, nx), dtype=M.dtype)
    A[:npos, :npos] = Wc.T @ ydot_p                          # x_pos' = W^T y'
    A[:npos, npos:] = Wc.T @ ydot_v
    A[npos:, :npos] = -Minv @ (Kd @ Wc + Cdf @ yF_p)
    A[npos:, npos:] = -Minv @ (Cdd + Cdf @ yF_v)
    B = np.zeros((nx, Bg.shape[1]), dtype=M.dtype)
    B[npos:] = Minv @ Bg.astype(M.dtype)
    full_p = np.zeros((n, nx), dtype=M.dtype)                # y = full_p x (all coordinates)
    full_v = np.zeros((n, nx), dtype=M.dtype)
    ydot_x = np.concatenate((ydot_p, ydot_v), axis=1)
    for r in range(ndf):
        full_p[DF[r], :npos] = Wc[r]
        full_v[DF[r]] = ydot_x[r]
    if S.shape[0]:
        PW, Pv = Ps @ Wc, Ps @ ydot_x
        for r in range(S.shape[0]):
            full_p[S[r], :npos] = PW[r]
            full_v[S[r]] = Pv[r]
    return A, B, full_p, full_v, Mdd, Kr, M, C, Ps


def _inputs(mech, st, dtype=float, values=None):
    """Arguments of :func:`_core` for a mechanism (element values overridable)."""
    n = st.T.shape[0]
    vals = {k: np.array([e.element.value for e in mech.edges if e.element.kind == k], dtype=dtype)
            for k in ("inerter", "damper", "spring")}
    if values is not None:
        vals.update({k: np.asarray(v, dtype=dtype) for k, v in values.items()})
    nD = len(st.D)
    Bg = np.zeros((nD, mech.Br.shape[1] + mech.Bu.shape[1]))
    Bg[:mech.ng] = np.hstack([mech.Br, mech.Bu])
    base_M = (st.T.T @ _block(mech.Mg, n) @ st.T).astype(dtype)
    base_K = (st.T.T @ _block(mech.Kg, n) @ st.T).astype(dtype)
    idx = lambda x: np.array(x, dtype=np.int64)              # noqa: E731
    return (base_M, base_K, st.incid["inerter"].astype(dtype), vals["inerter"],
            st.incid["damper"].astype(dtype), vals["damper"], st.incid["spring"].astype(dtype),
            vals["spring"], idx(st.D), idx(st.F), idx(st.S), st.W, Bg)


def realize(mech, values=None, check=True):
    """Reduce a mechanism to first-order form exactly (see the module docstring).

    The structural part (coordinate classes, free directions) depends on the graph
    only and is computed once per graph; the numbers are assembled per call by
    :func:`_core`, run here by numpy (a car is realized once per build: compiling it
    would cost a first simulation 10 s) and compiled where it runs thousands of times
    (the exact design objective, :mod:`isdref._exact`).

    Parameters
    ----------
    mech : Mechanism
    values : dict, optional
        ``{kind: array}`` element values replacing the mechanism's (same order as
        its edges of that kind); complex values give complex-step derivatives.
    check : bool
        Run the conditioning checks (off for perturbed copies in a design loop).

    Returns
    -------
    Realization

    Raises
    ------
    IsdrefError
        For a junction that nothing holds (no element class reaches it).
    NumericalError
        For a generalized coordinate that no spring holds (no static equilibrium),
        or an ill-conditioned mass or stiffness matrix.
    """
    st = _structure(mech)
    ng = mech.ng
    D, F, S, W = st.D, st.F, st.S, st.W
    springs = [(e.element.name, e.element.value) for e in mech.edges if e.element.kind == "spring"]
    dtype = complex if values and any(np.iscomplexobj(v) for v in values.values()) else float
    args = _inputs(mech, st, dtype, values)
    if check:                                  # before the core inverts it
        Mdd = (args[0] + args[2].T @ (args[3][:, None] * args[2]))[np.ix_(D, D)]
        guards.check_mass_matrix(Mdd, list(mech.names) + [f"junction {k}" for k in st.dyn])
    A, B, full_p, full_v, Mdd, Kr, Mfull, Cfull, Ps = _core.py_func(*args)
    if check:
        _check_exact(Mfull, Cfull, F, S)
        _check_held(W, Kr, springs + list(mech.extra_springs))
    nD, nF, npos = len(D), len(F), W.shape[1]
    rows = mech.node_rows() @ st.T
    states = (tuple(f"pos:{c}" for c in mech.names[:ng])
              + tuple(f"pos:J{k}" for k in range(npos - ng))
              + tuple(f"vel:{c}" for c in mech.names[:ng])
              + tuple(f"vel:D{k}" for k in range(nD - ng)))
    t = np.zeros(A.shape[0], dtype=A.dtype)
    t[:npos] = W.T @ st.tau[D + F]
    n_road = mech.Br.shape[1]
    return Realization(A, B, n_road, mech.Bu.shape[1], states, ng, np.arange(npos, npos + nD),
                       rows @ full_p, rows @ full_v, np.zeros((mech.n_nodes, B.shape[1]),
                                                             dtype=A.dtype),
                       A[npos:npos + ng], B[npos:npos + ng],
                       {"dynamic": nD - ng, "first_order": nF, "static": len(S),
                        "free": st.n_free}, t, st.T, tuple(D), tuple(F), tuple(S), Ps, W)


def energy(mech, real):
    """Stored energy and damper dissipation of a realized mechanism as forms in its state.

    E = x^T Q x / 2 (the masses Mg and the stiffness Kg on the generalized coordinates,
    every spring and inerter of the network) and P = sum_e c_e (g_e x)^2, the power the
    network's dampers dissipate. Without inputs dE/dt = -P along every solution, so an
    eigenmode (v, lambda) has Re lambda = -P(v) / (v^H Q v) exactly: a sum of squares
    that keeps its relative accuracy where an eigen-solver's absolute round-off (about
    eps times the norm of A) hides a very light damping.

    Parameters
    ----------
    mech : Mechanism
    real : Realization
        Its realization.

    Returns
    -------
    Q : ndarray, (n, n)
        Energy form, J per (state unit)^2.
    G : ndarray, (n_dampers, n)
        Relative velocity of each damper of the network per state (m/s).
    cd : ndarray, (n_dampers,)
        Their coefficients, N s/m.
    """
    n, ng = real.n, real.ng
    pos, vel = np.zeros((ng, n)), np.zeros((ng, n))
    pos[:, :ng] = np.eye(ng)
    vel[np.arange(ng), real.vel_index[:ng]] = 1.0
    Q = vel.T @ mech.Mg @ vel + pos.T @ mech.Kg @ pos
    G, cd = [np.zeros(n)], [0.0]
    for e in mech.edges:
        dpos, dvel = real.node_pos[e.i] - real.node_pos[e.j], real.node_vel[e.i] - real.node_vel[e.j]
        if e.element.kind == "spring":
            Q += e.element.value * np.outer(dpos, dpos)
        elif e.element.kind == "inerter":
            Q += e.element.value * np.outer(dvel, dvel)
        else:
            G.append(dvel)
            cd.append(e.element.value)
    return Q, np.array(G), np.array(cd, dtype=float)


def _block(X, n):
    out = np.zeros((n, n))
    out[:X.shape[0], :X.shape[1]] = X
    return out


def _check_exact(M, C, F, S):
    """Massless coordinates have exactly zero inertance rows; static ones zero damping."""
    if np.any(M[F + S] != 0.0) or np.any(C[S] != 0.0):
        raise AssertionError("realize: the structural reduction left inertance or damping on "
                             "a massless coordinate")


def _free_basis(Ku, ng, names):
    """Orthonormal basis of the position coordinates that some spring holds.

    The free directions are found on `Ku`, the condensed stiffness with every spring
    of value 1: which directions no spring holds depends on the graph only (the null
    space of a weighted Laplacian is that of its pattern), and with unit values the
    eigen-solver resolves it exactly, whatever the real stiffnesses (a 1e30 N/m
    spring beside the tire is ill-conditioned, not free: :func:`_check_held`).

    Returns
    -------
    W : ndarray, (m, m - n_free)
        Identity when every coordinate is held; otherwise the generalized
        coordinates keep their own columns and the junction block is projected off
        the free directions.
    n_free : int

    Raises
    ------
    NumericalError
        When a free direction moves a generalized coordinate (no static equilibrium).
    """
    m = Ku.shape[0]
    lam, vec = np.linalg.eigh(Ku)
    null = vec[:, lam <= 1e-10 * max(np.abs(lam).max(), 1.0)]
    if null.shape[1] and guards.exceeds(np.abs(null[:ng]).max(), 1e-6):
        raise NumericalError("no static equilibrium: no spring holds " + ", ".join(
            n for n, a in zip(names, np.abs(null[:ng]).max(axis=1)) if a > 1e-6)
            + ": the body drifts and the working space has no stationary value")
    k = null.shape[1]
    if not k:
        return np.eye(m), 0
    Nj, _ = np.linalg.qr(null[ng:])
    q, _ = np.linalg.qr(np.hstack([Nj, np.eye(m - ng)]))
    W = np.zeros((m, m - k))
    W[:ng, :ng] = np.eye(ng)
    W[ng:, ng:] = q[:, k:m - ng]
    return W, k


def _check_held(W, Kr, springs):
    """Refuse a held stiffness W^T Kr W that is singular or ill-conditioned."""
    cond = np.linalg.cond(W.T @ Kr @ W)
    if guards.exceeds(cond, guards.COND_LIMIT):
        listing = ", ".join(f"{k} = {v:g}" for k, v in springs) or "none"
        raise NumericalError(f"the stiffness matrix is singular or ill-conditioned (condition "
                             f"number {cond:.3g} > {guards.COND_LIMIT:g}; springs {listing} N/m): "
                             "either no spring holds a mass (no static equilibrium) or the "
                             "stiffnesses are too far apart to resolve")


