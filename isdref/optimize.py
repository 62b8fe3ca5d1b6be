"""Pigeon-inspired optimization (eqs. 15-21) and the design problem (eqs. 22-24).

PIO (Duan & Qiao 2014), as the paper describes it, with the choices the paper
leaves open made explicit (DIGEST section 6):

* map-and-compass phase, k = 1 .. nc1 (eqs. 15-17):
  V_i <- V_i exp(-R k) + rand (X_g - X_i),  X_i <- X_i + V_i;
* landmark phase, k = nc1 + 1 .. nc1 + nc2 (eqs. 18-21): sort by fitness, keep
  the better half (never fewer than 2 pigeons), centre
  X_c = sum X_i F(X_i) / sum F(X_i) (the printed extra division by Np is the
  known slip of the original paper and is not applied), X_i <- X_i + rand (X_c - X_i);
* rand: independent U(0, 1) per pigeon and dimension; X_g: best point seen;
* fitness for minimization: F = 1 / (f + 1e-12), f the (penalized) objective > 0;
* bounds: positions are clipped to the box after every move (velocities kept);
* the search runs in coordinates scaled to [0, 1] per variable;
* it stops when the evaluation budget is spent.

Design problem: minimize J1 subject to J1 <= Jpass, J2 <= [fd]/3, J3 <= G/3
(eq. 23), over k1, the network's parameters, cmax and cmin within eq. 24's bounds,
with every candidate simulated on the same roads (common random numbers). The
constraints enter as a static penalty f = J1 + MU * sum_j max(0, J_j / bound_j - 1)
(and the same for cmin > cmax), MU = 10 m/s^2, large against any J1 in play.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution

from . import design, engine, networks, paper, registry
from .errors import IsdrefError, NumericalError
from .road import Road

MU = 10.0                      # m/s^2 per unit of relative constraint violation
REFUSED = 1e9                  # f of a design the engine refuses to step (RK4 bounds): never kept


@dataclass
class OptResult:
    """Best point of an optimization run.

    Attributes
    ----------
    x : ndarray
        Best point (original units).
    f : float
        Its objective value.
    n_evals : int
        Objective evaluations spent.
    history : list of float
        Best value after each iteration (generation).
    """

    x: np.ndarray
    f: float
    n_evals: int
    history: list


def landmark_centre(U, f):
    """Centre of the landmark phase (eq. 20): X_c = sum X_i F(X_i) / sum F(X_i), with the
    fitness F = 1 / (f + 1e-12) of a minimization (better pigeons weigh more).

    Parameters
    ----------
    U : ndarray, (m, d)
        Positions.
    f : ndarray, (m,)
        Objective values (lower is better, > -1e-12).
    """
    F = 1.0 / (f + 1e-12)
    return (U * F[:, None]).sum(axis=0) / F.sum()


def pio(fun, lower, upper, budget=1500, n_pigeons=30, nc1=None, nc2=10, R=0.05, seed=0,
        x0=None):
    """Minimize a batch objective with pigeon-inspired optimization (eqs. 15-21).

    Parameters
    ----------
    fun : callable
        ``fun(X) -> f`` for X of shape (m, d), returning m values (lower is better;
        must be > -1e-12 for the fitness transform).
    lower, upper : array_like
        Box bounds (d,).
    budget : int
        Largest number of evaluations.
    n_pigeons : int
        Initial population Np.
    nc1 : int, optional
        Map-and-compass iterations (default: what the budget leaves after nc2
        landmark iterations).
    nc2 : int
        Landmark iterations.
    R : float
        Map-and-compass factor of eq. 16 (not given by the paper; 0.05 keeps the
        velocity memory for ~20 iterations: on the test functions it beat 0.2, the
        common choice, which collapses the flock onto X_g within a few iterations).
    seed : int
    x0 : array_like, optional
        A point to include in the initial population.

    Returns
    -------
    OptResult
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if lower.shape != upper.shape or np.any(upper < lower):
        raise IsdrefError("PIO bounds must have equal shapes with upper >= lower")
    if budget < n_pigeons or n_pigeons < 2:
        raise IsdrefError(f"PIO needs n_pigeons >= 2 and budget >= n_pigeons ({n_pigeons})")
    rng = np.random.default_rng(seed)
    d = lower.size
    span = np.where(upper > lower, upper - lower, 1.0)
    scale = lambda u: lower + u * span                       # noqa: E731
    landmark_cost = sum(max(math.ceil(n_pigeons / 2**k), 2) for k in range(1, nc2 + 1))
    if nc1 is None:
        nc1 = max((budget - n_pigeons - landmark_cost) // n_pigeons, 1)
    U = rng.uniform(size=(n_pigeons, d))
    if x0 is not None:
        U[0] = np.clip((np.asarray(x0, float) - lower) / span, 0, 1)
    V = np.zeros_like(U)
    state = {"g": None, "fg": np.inf, "n": 0, "history": []}

    def evaluate(U):
        """Objective of every pigeon; X_g tracks the best point seen."""
        f = np.asarray(fun(scale(U)), float)
        state["n"] += len(U)
        i = int(np.argmin(f))
        if f[i] < state["fg"]:
            state["g"], state["fg"] = U[i].copy(), f[i]
        state["history"].append(state["fg"])
        return f

    f = evaluate(U)
    for k in range(1, nc1 + 1):                              # map and compass, eqs. 15-17
        if state["n"] + len(U) > budget:
            break
        V = V * math.exp(-R * k) + rng.uniform(size=U.shape) * (state["g"] - U)
        U = np.clip(U + V, 0.0, 1.0)
        f = evaluate(U)
    for _ in range(nc2):                                     # landmark, eqs. 18-21
        order = np.argsort(f, kind="stable")
        keep = max(math.ceil(len(U) / 2), 2)                 # eq. 19
        U, f = U[order[:keep]], f[order[:keep]]
        if state["n"] + len(U) > budget:
            break
        centre = landmark_centre(U, f)                       # eq. 20
        U = np.clip(U + rng.uniform(size=U.shape) * (centre - U), 0.0, 1.0)   # eq. 21
        f = evaluate(U)
    return OptResult(scale(state["g"]), float(state["fg"]), state["n"], state["history"])


def de(fun, lower, upper, budget=1500, popsize=30, seed=0, x0=None):
    """scipy's differential evolution on the same batch objective and budget.

    Returns
    -------
    OptResult
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    d = lower.size
    pop = max(popsize // d, 1) * d                 # scipy's popsize is a multiplier of d
    maxiter = max(budget // pop - 1, 1)
    history, count = [], [0]

    def vec(X):                                    # scipy passes (d, m) when vectorized
        X = np.atleast_2d(X.T)
        count[0] += len(X)
        return np.asarray(fun(X), float)

    res = differential_evolution(vec, list(zip(lower, upper)), popsize=max(popsize // d, 1),
                                 maxiter=maxiter, seed=seed, polish=False, vectorized=True,
                                 updating="deferred", tol=0, x0=x0,
                                 callback=lambda intermediate_result: history.append(
                                     float(intermediate_result.fun)))
    return OptResult(np.asarray(res.x), float(res.fun), count[0], history)


# --- the design problem ------------------------------------------------------------------

def _design_vars(name):
    """Optimized parameters in Table 2's order: k1, network, cmax, cmin."""
    return tuple(paper.table2()[name]["params"])


@dataclass
class DesignProblem:
    """Eqs. 22-24 for one structure, evaluated on common random roads.

    Parameters
    ----------
    structure : str
        'S1' ... 'S4'.
    seeds : sequence of int
        Road seeds shared by every candidate.
    duration, dt : float
        Simulated time and step in s.
    k1_reading : {'constraint_line', 'prose'}
        Which k1 range of the paper (see :func:`isdref.paper.bounds`).
    reading : {'relative', 'absolute'}
        Eq. 23's reading (:data:`isdref.paper.DEFAULT_READING`, the one every study
        takes): J3 <= (G/3 / J3_S0,paper) * J3_S0 on the same roads, with the same
        scaling applied to Jpass (J1 <= (Jpass / J1_S0,paper) * J1_S0) -- on this road
        the paper's S0 row is 14 % below the exact RMS, and only this reading leaves the
        paper's problem a feasible solution -- or J3 <= G/3 as printed ('absolute': on
        this road the best design then sits on J1 = Jpass).
    road : road.Road, optional
    free : sequence of str, optional
        Design variables of any strut expression whose controlled damper is ``c``
        (default: Table 2's variables of S1-S4); ``cmin`` and ``cmax`` must be among
        them.
    bounds : dict, optional
        ``{name: (low, high)}`` of the variables outside eq. 24 (with `free`).
    """

    structure: str
    seeds: tuple = (0, 1, 2, 3)
    duration: float = 50.0
    dt: float = 1e-3
    k1_reading: str = "constraint_line"
    reading: str = paper.DEFAULT_READING
    road: Road | None = None
    free: tuple | None = None
    bounds: dict | None = None

    def __post_init__(self):
        if self.free is None:
            lay = registry.get(self.structure)
            if lay.group != "wang2024" or not lay.semi_active:
                raise IsdrefError(f"{lay.name} has nothing to optimize in the paper's design "
                                  "problem (its semi-active layouts: S1-S4); for any other "
                                  "network use the exact design, objective h2",
                                  param="objective")
            self.structure = lay.name
            self.free = _design_vars(self.structure)
        else:
            lay = registry.layout_for(self.structure)
            self.free = tuple(self.free)
            missing = {"cmin", "cmax"} - set(self.free)
            if lay.controlled != "c" or missing:
                raise IsdrefError(f"{lay.expression!r}: the PDD design needs the controlled "
                                  "damper c as a direct branch and cmin, cmax among the "
                                  "design variables")
        self.layout = lay
        if self.k1_reading not in paper.K1_READINGS:
            raise IsdrefError(f"k1 reading must be one of {paper.K1_READINGS}")
        if self.reading not in paper.READINGS:
            raise IsdrefError(f"reading must be one of {', '.join(paper.READINGS)}",
                              param="reading")
        self.road = self.road or Road()
        self.names = self.free
        b = {**paper.bounds(self.k1_reading), **(self.bounds or {})}
        unknown = [n for n in self.names if n not in b]
        if unknown:
            raise IsdrefError(f"no bounds for design variables {', '.join(unknown)}")
        self.lower = np.array([b[n][0] for n in self.names])
        self.upper = np.array([b[n][1] for n in self.names])
        self.n_evals = self.n_refused = 0
        self.limits = self._limits()

    def _limits(self):
        """Bounds of J1, J2, J3 (eq. 23) under the chosen reading."""
        s0 = self.simulate_s0() if self.reading == "relative" else None
        lim = paper.eq23_limits(self.reading, s0)
        return np.array([lim["J1"], lim["J2"], lim["J3"]])

    def simulate_s0(self):
        """S0's pooled J1-J3 on the problem's roads."""
        r = engine.simulate("S0", None, "passive", self.seeds, self.duration, self.dt, self.road)
        return np.sqrt((r.J[0] ** 2).mean(axis=0))

    def params(self, x):
        """Parameter dict of a design vector (cmin capped at cmax)."""
        p = dict(zip(self.names, (float(v) for v in x)))
        p["cmin"] = min(p["cmin"], p["cmax"])
        if "c" not in self.layout.defaults:     # a user network: c's passive value, unused by PDD
            p["c"] = p["cmax"]
        return p

    def evaluate(self, X, seeds=None):
        """Pooled J1-J3 (RMS over all seeds' samples) of design vectors X (m, d)."""
        X = np.atleast_2d(X)
        res = engine.simulate(self.structure, [self.params(x) for x in X], "pdd",
                              seeds or self.seeds, self.duration, self.dt, self.road)
        self.n_evals += len(X)
        return np.sqrt((res.J ** 2).mean(axis=1))

    def penalized(self, X):
        """f = J1 + MU * (relative violations of eq. 23 and of cmin <= cmax); REFUSED for
        a design the engine refuses to step at dt (a mode beyond RK4's stability or
        accuracy bound), counted in ``n_refused``."""
        X = np.atleast_2d(X)
        try:
            J = self.evaluate(X)
        except NumericalError:
            if len(X) > 1:                  # find the refused designs one by one
                return np.concatenate([self.penalized(x[None]) for x in X])
            self.n_refused += 1
            return np.array([REFUSED])
        viol = np.maximum(J / self.limits - 1.0, 0.0).sum(axis=1)
        i_min, i_max = self.names.index("cmin"), self.names.index("cmax")
        viol += np.maximum(X[:, i_min] - X[:, i_max], 0.0) / 1e4
        return J[:, 0] + MU * viol

    def active(self, J, rtol=0.01):
        """Names of the constraints within `rtol` of their bound or beyond it."""
        names = ("J1 <= Jpass", "J2 <= fd/3", "J3 <= G/3")
        return [n for n, j, lim in zip(names, J, self.limits) if j >= (1 - rtol) * lim]

    def active_bounds(self, params):
        """The design variables' bounds `params` rests on (:func:`isdref.design.active_bounds`)."""
        return design.active_bounds(self.names, [params[n] for n in self.names], self.lower,
                                    self.upper)

    def paper_point(self):
        """Table 2's optimum as a design vector."""
        p = paper.default_params(self.structure)
        return np.array([p[n] for n in self.names])


def optimize(problem, algorithm="pio", budget=1500, seed=0, **kwargs):
    """Run PIO or DE on a design problem.

    Returns
    -------
    dict
        ``params``, ``J1``-``J3`` on the optimization roads, ``feasible``,
        ``active_constraints``, ``limits``, ``n_evals``, ``seconds``,
        ``evals_per_s``, ``history``.
    """
    if algorithm not in ("pio", "de"):
        raise IsdrefError(f"unknown algorithm {algorithm!r}; choose pio or de")
    t = time.perf_counter()
    run = pio if algorithm == "pio" else de
    res = run(problem.penalized, problem.lower, problem.upper, budget=budget, seed=seed,
              **kwargs)
    seconds = time.perf_counter() - t
    J = problem.evaluate(res.x[None])[0]
    params = problem.params(res.x)
    net = problem.layout.passive_part({**problem.layout.defaults, **params})
    return {
        "structure": problem.structure, "algorithm": algorithm,
        "params": params, "network": networks.describe(net),
        "J1": float(J[0]), "J2": float(J[1]),
        "J3": float(J[2]), "feasible": bool(np.all(J <= problem.limits * (1 + 1e-12))),
        "active_constraints": problem.active(J), "active_bounds": problem.active_bounds(params),
        "limits": problem.limits.tolist(), "reading": problem.reading,
        "objective": res.f, "n_evals": res.n_evals, "n_refused": problem.n_refused,
        "seconds": seconds,
        "evals_per_s": res.n_evals / seconds, "history": res.history,
    }
