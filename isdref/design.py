"""Exact linear design: minimize a stationary RMS (Lyapunov, no simulation) over free
parameters of any strut.

The objective J_i (J1 body acceleration, J2 working space or J3 tire load) is the
exact stationary RMS of the linear quarter car with every element fixed at its value,
and its gradient is exact to round-off (adjoint Lyapunov equation and complex steps),
both evaluated in compiled code (:class:`isdref._exact.Objective`; the python-control
reference :func:`isdref.linear.stationary_rms` checks them in the tests).

The search runs in logarithmic coordinates scaled by the bounds (element values
span decades), with L-BFGS-B (SLSQP when
constraints are given: the paper's J2 <= fd/3 and J3 <= G/3 of eq. 23, with the
same exact gradients) from the layout's values and seeded log-uniform starts; the
best converged point is the result. Closed-form optima (the conventional strut
``k | c`` under road velocity white noise, tests) are found to 1e-6 relative.
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import minimize, nnls

from . import linear, paper, quartercar
from ._exact import Objective
from .errors import IsdrefError, NumericalError

OBJECTIVES = ("J1", "J2", "J3")
CONSTRAINTS = ("none", "paper")
MIN_FRACTION = 1e-6     # lower bounds at 0 become 1e-6 of the upper: the element stays present
FEASIBLE_RTOL = 1e-6    # a bound holds to 1e-6 relative (SLSQP ends within ~1e-9 of an active one)


@dataclass
class DesignResult:
    """Result of an exact linear design.

    Attributes
    ----------
    params : dict
        Every parameter at the optimum (SI units).
    J1, J2, J3 : float
        Exact stationary RMS at the optimum (m/s^2, m, N).
    feasible : bool
        Every constraint holds (always true without constraints).
    active_constraints : list of str
    objective : str
        The minimized quantity.
    free : list of str
    starts, n_evals : int
    seconds : float
    converged : bool
        The best start's optimizer reported convergence, or the optimum satisfies the
        first-order (KKT) conditions to 1e-6 (objective scaled to 1, log coordinates
        scaled to [0, 1]: :func:`kkt_residual`).
    message : str
    limits : dict
        The constraints' bounds.
    stationary : bool
        The optimum's least-damped mode has a damping ratio of at least
        :data:`isdref.linear.STATIONARY_DAMPING`: the exact RMS is one a finite run
        approaches (False: it is the exact value of a car that rings for ever).
    min_damping_ratio : float
        Of the modes that reach the outputs, at the optimum.
    active_bounds : list of str
        The free parameters' bounds the optimum rests on (within 1e-6 of their range),
        as ``'k1 >= 10000'``, ``'k2 <= 10000'`` or ``'b -> 0'`` (SI units; see
        active_bounds).
    """

    params: dict
    J1: float
    J2: float
    J3: float
    feasible: bool
    active_constraints: list
    objective: str
    free: list
    starts: int
    n_evals: int
    seconds: float
    converged: bool
    message: str = ""
    limits: dict = field(default_factory=dict)
    stationary: bool = True
    min_damping_ratio: float = math.nan
    active_bounds: list = field(default_factory=list)

    def to_dict(self):
        """Plain data (JSON-serializable)."""
        return asdict(self)

    def to_frame(self):
        """J1-J3 at the optimum with units, one row each (pandas DataFrame)."""
        import pandas as pd
        return pd.DataFrame([{"quantity": k, "value": getattr(self, k), "unit": u}
                             for k, u in (("J1", "m/s^2"), ("J2", "m"), ("J3", "N"))]
                            ).set_index("quantity")


class _Point:
    """A design point's J, with its gradient computed on first use: a line search asks
    for values only, and a gradient costs n_free more realizations."""

    def __init__(self, obj, theta, wanted):
        self.obj, self.theta, self.wanted = obj, theta, wanted
        self.J = obj.value(theta)
        self._grad = None

    def __getitem__(self, i):
        if i == 0:
            return self.J
        if self._grad is None:
            self._grad = self.obj.gradient(self.theta, self.wanted)
        return self._grad

    def __iter__(self):
        return iter((self[0], self[1]))


def kkt_residual(g, u, active):
    """How far a point is from the first-order (KKT) conditions of a minimum.

    Parameters
    ----------
    g : ndarray, (n,)
        Gradient of the objective in the search's coordinates u in [0, 1]^n.
    u : ndarray, (n,)
        The point; a coordinate at 0 or 1 lies on its bound.
    active : sequence of ndarray, (n,)
        Gradients of the constraints c_i(u) >= 0 that hold with equality there.

    Returns
    -------
    float
        The largest component of g that no combination of the active constraints'
        and bounds' gradients with non-negative multipliers balances (0 at a KKT
        point; the projected gradient when nothing is active).
    """
    columns = list(active) + [np.eye(len(u))[j] for j in np.flatnonzero(u <= 0.0)] + [
        -np.eye(len(u))[j] for j in np.flatnonzero(u >= 1.0)]
    if not columns:
        return float(np.abs(g).max())
    lam, _ = nnls(np.array(columns).T, np.asarray(g, dtype=float))
    return float(np.abs(g - np.array(columns).T @ lam).max())


def _contiguous(jac):
    """A gradient callback whose result is a C-contiguous float64 array: scipy 1.17.1's
    SLSQP silently returns a wrong optimum for a non-contiguous one (a row of a transposed
    Jacobian; minimizing (x0 - 1)^2 + 10 (x1 - 2)^2 then ends at [1, 0], 'successfully')."""
    def wrapped(u):
        return np.ascontiguousarray(jac(u), dtype=float)
    return wrapped


def _starts(lower, upper, x0, n, rng, usable):
    """The layout's point and log-uniform points inside (lower, upper): the first n at
    which the objective can be evaluated (at most 10 n tries)."""
    pts = []
    candidates = [x0]
    for _ in range(10 * n):
        if len(pts) == n:
            break
        x = candidates.pop() if candidates else np.exp(rng.uniform(np.log(lower),
                                                                    np.log(upper)))
        if usable(x):
            pts.append(x)
    return pts


def optimize_h2(layout, free, bounds=None, minimize_what="J1", values=None, road=None,
                constraints="none", vehicle=None, starts=6, seed=0, gtol=1e-11,
                start_bounds=None, start_points=(), reading=paper.DEFAULT_READING):
    """Minimize an exact stationary RMS over the free parameters of a strut.

    Parameters
    ----------
    layout : str or registry.Layout
        Registry name, network expression or Layout.
    free : sequence of str
        Parameters to optimize (elements of the strut; ``ms``, ``mu``, ``kt`` and
        the fixed ones keep their values).
    bounds : dict, optional
        ``{name: (low, high)}``; default the layout's bounds, else (0, 1e6).
    minimize_what : {'J1', 'J2', 'J3'}
    values : dict, optional
        Values of the other parameters.
    road : road.Road, optional
    constraints : {'none', 'paper'} or dict
        'paper': J2 <= fd/3 and J3 <= G/3 (eq. 23 under `reading`,
        :func:`eq23_bounds`); a dict ``{'J2': bound, 'J3': bound}`` gives the bounds (SI
        units).
    vehicle : str, optional
    starts : int
        Number of starting points (the layout's values, then seeded random).
    seed : int
    gtol : float
        Gradient tolerance of L-BFGS-B in scaled coordinates (1e-11: parameters to
        ~1e-8 relative at a smooth optimum; 1e-7 is ample for J to 1e-6).
    start_bounds : dict, optional
        ``{name: (low, high)}`` inside the bounds from which the random starts are
        drawn (default: the bounds). A topology search draws network elements from
        their upper decades, where they are present rather than negligible.
    start_points : sequence of dict, optional
        Further starts ``{name: value}`` of the free parameters (clipped to the
        bounds), tried after the layout's point and before the random ones; they
        do not count in `starts`.
    reading : {'relative', 'absolute'}
        Eq. 23's reading with ``constraints='paper'`` (:data:`isdref.paper.DEFAULT_READING`).

    Returns
    -------
    DesignResult

    Raises
    ------
    IsdrefError
        Unknown or duplicate free names, bad bounds, bad options.

    Examples
    --------
    >>> from isdref import design
    >>> from isdref.road import Road
    >>> road = Road(kind="white-velocity", speed=25.0, gq=5e-5)
    >>> r = design.optimize_h2("conventional", ["c"], road=road)
    >>> round(r.params["c"], 1)          # k sqrt((ms + mu) / kt), Scheibe & Smith 2009
    2615.3
    """
    from .road import Road
    road = road or Road()
    car0 = quartercar.build(layout, values or {}, vehicle)
    lay = car0.layout
    free = list(free)
    _check_free(lay, free)
    if minimize_what not in OBJECTIVES:
        raise IsdrefError(f"minimize_what must be one of {', '.join(OBJECTIVES)}",
                          param="minimize_what")
    if not isinstance(constraints, dict) and constraints not in CONSTRAINTS:
        raise IsdrefError(f"constraints must be one of {', '.join(CONSTRAINTS)}",
                          param="constraints")
    lower, upper = _bounds(lay, free, bounds or {})
    x0 = np.array([car0.params[n] for n in free])
    if np.any(x0 < lower):
        # a free element given 0 (or below its bounds) is absent from the realized network,
        # and every design step would perturb that absent element: start from its bounds
        car0 = quartercar.build(lay, {**(values or {}), **dict(zip(free, np.clip(
            x0, lower, upper).tolist()))}, vehicle)
    if reading not in paper.READINGS:
        raise IsdrefError(f"reading must be one of {', '.join(paper.READINGS)}", param="reading")
    i_obj = OBJECTIVES.index(minimize_what)
    limits = dict(constraints) if isinstance(constraints, dict) else (
        eq23_bounds(reading, road, car0.vehicle) if constraints == "paper" else {})
    for name, lim in limits.items():
        if name not in OBJECTIVES or not (math.isfinite(lim) and lim > 0):
            raise IsdrefError(f"constraint {name} <= {lim!r}: not an RMS J1-J3 with a positive "
                              "bound")
    wanted = tuple(sorted({i_obj} | {OBJECTIVES.index(n) for n in limits}))
    obj = Objective(car0, free, road)
    # log coordinates u in [0, 1]: theta = lower (upper / lower)^u, d theta / d u = theta log(..)
    logspan = np.log(upper / lower)
    scale = lambda u: lower * np.exp(u * logspan)                     # noqa: E731
    unscale = lambda x: np.log(x / lower) / logspan                   # noqa: E731
    dtheta = lambda u: scale(np.clip(u, 0.0, 1.0)) * logspan          # noqa: E731
    cache, refused = {}, []

    def ev(u):
        key = tuple(np.round(u, 15))
        if key not in cache:
            try:
                cache[key] = _Point(obj, scale(np.clip(u, 0.0, 1.0)), wanted)
            except (NumericalError, np.linalg.LinAlgError) as exc:
                cache[key] = None
                refused[:] = [str(exc)]
        return cache[key]

    x0_all = np.array([car0.params[n] for n in free])
    ref = ev(unscale(np.clip(x0_all, lower, upper)))
    norm = ref[0][i_obj] if ref is not None else 1.0           # f ~ 1: tolerances mean something

    def f(u):
        r = ev(u)
        return 1e300 if r is None else r[0][i_obj] / norm

    @_contiguous
    def df(u):
        r = ev(u)
        return np.zeros_like(u) if r is None else r[1][i_obj] * dtheta(u) / norm

    cons = []
    for name, lim in limits.items():
        i = OBJECTIVES.index(name)
        cons.append({"type": "ineq",
                     "fun": (lambda u, i=i, lim=lim: 1.0 - ev(u)[0][i] / lim if ev(u) else -1.0),
                     "jac": _contiguous(lambda u, i=i, lim=lim: -ev(u)[1][i] * dtheta(u) / lim
                                        if ev(u) else np.zeros_like(u))})
    t = time.perf_counter()
    rng = np.random.default_rng(seed)
    best = None
    s_lower, s_upper = _start_bounds(free, lower, upper, start_bounds or {})
    given = [np.clip([p[n] for n in free], lower, upper) for p in start_points]
    usable = [x for x in given if ev(unscale(x)) is not None]
    for start in usable + _starts(s_lower, s_upper, np.clip(x0_all, lower, upper), starts,
                                  rng, lambda x: ev(unscale(x)) is not None):
        u0 = unscale(start)
        if cons:
            r = minimize(f, u0, jac=df, method="SLSQP", bounds=[(0, 1)] * len(free),
                         constraints=cons, options={"maxiter": 500, "ftol": 1e-10})
        else:
            r = minimize(f, u0, jac=df, method="L-BFGS-B", bounds=[(0, 1)] * len(free),
                         options={"maxiter": 2000, "ftol": 1e-15, "gtol": gtol})
        r.x = np.clip(r.x, 0.0, 1.0)
        val = ev(r.x)
        if val is None:
            continue
        ok = all(c["fun"](r.x) >= -FEASIBLE_RTOL for c in cons)
        key = (not ok, val[0][i_obj])
        if best is None or key < best[0]:
            best = (key, r, val)
    if best is None:
        raise NumericalError(f"no stable design of {lay.expression!r} found from {starts} "
                             f"starts; the last refused: {refused[0] if refused else '?'}")
    (_, r, (J, grad)) = best
    x, success = r.x, r.success
    # SLSQP may end above a point it passed (it is not monotone): keep the best point
    # evaluated that is no less feasible than its end (trading a bound's 1e-6 tolerance for
    # objective would only end off the bound), judged converged by the KKT conditions
    u_seen = _best_seen(cache, i_obj, limits, _violation(J, limits))
    if u_seen is not None and cache[u_seen][0][i_obj] < J[i_obj] * (1 - 1e-12):
        x, success = np.array(u_seen), False
        J, grad = cache[u_seen]
    theta = scale(x)
    near = {n: lim for n, lim in limits.items() if J[OBJECTIVES.index(n)] >= (1 - 1e-3) * lim}
    g = grad[i_obj] * dtheta(x) / norm
    balance = [-grad[OBJECTIVES.index(n)] * dtheta(x) / lim for n, lim in near.items()]
    converged = bool(success or kkt_residual(g, x, balance) < 1e-6)
    params = {**car0.params, **dict(zip(free, theta.tolist()))}
    active = [f"{n} <= {lim:.5g}" for n, lim in near.items()]
    feasible = all(J[OBJECTIVES.index(n)] <= lim * (1 + FEASIBLE_RTOL)
                   for n, lim in limits.items())
    best = quartercar.build(car0.layout, params, car0.vehicle)
    m = linear.modes(best, best.c)
    return DesignResult(params, float(J[0]), float(J[1]), float(J[2]), feasible, active,
                        minimize_what, free, starts + len(usable), obj.n_evals,
                        time.perf_counter() - t, converged, str(r.message), limits,
                        m.stationary, m.min_damping_ratio,
                        active_bounds(free, theta, lower, upper))


def active_bounds(names, values, lower, upper, rtol=1e-6):
    """The element bounds that values rest on (within `rtol` of the range), as
    ``'k1 >= 10000'``, ``'k2 <= 10000'`` or, for an element bounded below by 0 (or by
    its floor, ``MIN_FRACTION`` of its upper bound), ``'b1 -> 0'`` (the element is
    absent): an element bound decides an optimum as a bound on J does (SI units). A
    fixed parameter (low = high) rests on no bound; a NaN value is on none."""
    out = []
    for name, v, lo, hi in zip(names, values, lower, upper):
        if not hi > lo:
            continue
        tol = rtol * (hi - lo)
        if v <= lo + tol:
            out.append(f"{name} -> 0" if lo in (0.0, MIN_FRACTION * hi)
                       else f"{name} >= {lo:.5g}")
        elif v >= hi - tol:
            out.append(f"{name} <= {hi:.5g}")
    return out


def _check_free(lay, free):
    if not free:
        raise IsdrefError("free needs at least one parameter", param="free")
    if len(set(free)) != len(free):
        raise IsdrefError(f"free names a parameter twice: {','.join(free)}", param="free")
    for name in free:
        if name not in lay.elements:
            raise IsdrefError(f"free {name}: not an element of {lay.expression!r} (elements: "
                              f"{', '.join(lay.elements)})", param="free")


def _bounds(lay, free, given):
    lower, upper = [], []
    for name in free:
        lo, hi = given.get(name, lay.bounds.get(name, (0.0, 1e6)))
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise IsdrefError(f"bounds of {name} must satisfy 0 <= low < high, got {lo:g}:{hi:g}")
        lower.append(max(lo, MIN_FRACTION * hi))       # an element at 0 is a different network
        upper.append(hi)
    for name in given:
        if name not in free:
            raise IsdrefError(f"bounds {name}: not a free parameter", param="bounds")
    return np.array(lower), np.array(upper)


def _best_seen(cache, i_obj, limits, slack):
    """The evaluated point (scaled coordinates) with the least objective among those
    within every bound to `slack` relative, or None."""
    ok = [(val[0][i_obj], u) for u, val in cache.items() if val is not None
          and _violation(val[0], limits) <= slack]
    return min(ok)[1] if ok else None


def _violation(J, limits):
    """The largest relative excess of J over its bounds (0 when every bound holds)."""
    return max([0.0] + [J[OBJECTIVES.index(n)] / lim - 1.0 for n, lim in limits.items()])


def _start_bounds(free, lower, upper, given):
    """Ranges of the random starts: the given ones, clipped to the bounds."""
    lo, hi = lower.copy(), upper.copy()
    for name, (a, b) in given.items():
        if name not in free or not (0 < a < b):
            raise IsdrefError(f"start bounds of {name} must be 0 < low < high of a free "
                              "parameter")
        i = free.index(name)
        lo[i], hi[i] = max(a, lower[i]), min(b, upper[i])
        if not lo[i] < hi[i]:
            raise IsdrefError(f"start bounds of {name} lie outside its bounds")
    return lo, hi


def eq23_bounds(reading, road, vehicle=None):
    """Eq. 23's J2 <= fd/3 and J3 <= G/3 on `road`, ``{'J2': m, 'J3': N}``: under the
    'absolute' reading the paper's numbers, under the 'relative' one scaled by the paper's
    S0 (:func:`isdref.paper.eq23_limits`) against the exact RMS of S0 on this road and
    quarter car (default the paper's): the exact stages' problem (design, topology
    search, passive limit)."""
    lim = paper.eq23_limits(reading, linear.s0_exact(road, vehicle) if reading == "relative"
                            else None)
    return {"J2": lim["J2"], "J3": lim["J3"]}
