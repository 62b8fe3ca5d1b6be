"""Fast time-domain engine: fixed-step RK4 of eq. 1 with a semi-active damper law,
batched over parameter sets x road seeds in one compiled (numba) kernel.

Time discretization (stated, see DIGEST section 3):

* classical RK4 with step dt; the road z_r is the exact OU sample path of eq. 14
  at t_k = k dt, linearly interpolated inside a step (the midpoint stages see
  (z_k + z_{k+1}) / 2), so a linear reference can treat exactly the same input
  (first-order hold);
* the damping law is evaluated at every RK4 stage (``update='stage'``, default) or
  once per step and held (``update='step'``);
* "measured" quantities that the laws may use (ADD's body acceleration, S1's
  lagged network force) are taken with the damper at its last command;
* outputs (J1-J3 samples, controller statistics) are taken at t_k, k = 0..N-1,
  from the first stage of each step; the run starts at rest on the road's
  stationary initial elevation (every coordinate = z_r(0): springs unstretched).

Common random numbers: the road of seed s is drawn from
``numpy.random.default_rng(s)`` and is the same for every parameter set and
structure in a batch.
"""
from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ._jit import FASTMATH, njit
from . import controllers, guards, kernelgen, quartercar, registry
from .controllers import ALPHA, C_FIXED, CMAX, CMIN, F_MAX, V_TOL
from .vehicle import BODY_ACC, F_REST, N_ROWS, TIRE_LOAD, TRAVEL, V, VS, VU
from .errors import IsdrefError, NumericalError
from .road import Road, RoadStream

THREADS = max(1, min(int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count() or 1)), 8))
_POOLS = {}            # process id -> its thread pool (a forked child makes its own)
BLOW_UP = 1e3          # |state| above this (m, m/s) counts as a blown-up run
GROWTH_FLAG = 1.5      # second-half / first-half RMS above this is flagged as not stationary


@dataclass(frozen=True)
class Packed:
    """Per-parameter-set arrays of the compiled kernel (padded to a common size n).

    The realization x' = A x + b_r z_r + b_u u of eq. 1 (u = c v, the controlled
    damper's force) and the measurement rows m = C x + d_r z_r + d_u u of
    :data:`isdref.vehicle.MEASURES` (body acceleration, working space, tire load,
    v, vs, vu, f_rest).

    Attributes
    ----------
    A : (P, n, n)
    br, bu : (P, n)
    Cm : (P, N_ROWS, n)
    dr, du : (P, 7)
    t : (P, n)       state of a rigid translation by 1 m (the initial state per metre)
    npos : int       index of the first velocity state (z_s') in every car's layout
    ms : (P,)        sprung mass, kg
    """

    A: np.ndarray
    br: np.ndarray
    bu: np.ndarray
    Cm: np.ndarray
    dr: np.ndarray
    du: np.ndarray
    t: np.ndarray
    npos: int
    ms: np.ndarray


def pack(cars):
    """Kernel arrays for a list of quarter cars of one layout.

    Every car's states are placed in one layout: its positions first, its velocities
    from index NPOS on (NPOS the most positions of any car); a car with fewer states (a
    network pruned by zero parameters) leaves inert states (zero rows and columns),
    which leave its dynamics unchanged.
    """
    npos = [car.real.W.shape[1] for car in cars]
    nvel = [car.n_states - k for car, k in zip(cars, npos)]
    NPOS, n = max(npos), max(npos) + max(nvel)
    P = len(cars)
    A, br, bu = np.zeros((P, n, n)), np.zeros((P, n)), np.zeros((P, n))
    nr = N_ROWS
    Cm, dr, du, t = np.zeros((P, nr, n)), np.zeros((P, nr)), np.zeros((P, nr)), np.zeros((P, n))
    for i, car in enumerate(cars):
        idx = np.r_[np.arange(npos[i]), NPOS + np.arange(nvel[i])]
        A[i][np.ix_(idx, idx)] = car.real.A                           # eq. 1
        br[i, idx], bu[i, idx] = car.real.B[:, 0], car.real.B[:, 1]
        C, D = car.measure()
        Cm[i][:, idx], dr[i], du[i] = C, D[:, 0], D[:, 1]
        t[i, idx] = car.real.translation
    return Packed(A, br, bu, Cm, dr, du, t, NPOS, np.array([car.params["ms"] for car in cars]))


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _row(C, p, i, x, n):
    s = 0.0
    for j in range(n):
        s += C[p, i, j] * x[j]
    return s


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _damping(p, Cm, dr, du, n, x, zr, c_last, law, cp, lagged, w_lift, s_stop, k_stop):
    """Measurements of the suspension and the law's damping command (N s/m).

    The rest of the strut's force f_rest is affine in the damper force u = c v:
    f_rest = C x + d_r z_r + d_u u; `lagged` evaluates the last term at the last
    (or, with the damper's lag, the realized) coefficient `c_last`, the force limited to
    f_max when the damper has one (S1's algebraic loop, DIGEST section 3). Returns (c, v,
    acc at u = 0). `w_lift` is the static tyre load (N) of a tyre that can leave the road
    (inf: it cannot), `s_stop` and `k_stop` the stroke (m, inf: none) and stiffness (N/m)
    of the bump stops, which the law sees as part of the strut, as in the generated kernel.
    """
    v = _row(Cm, p, V, x, n)
    acc0 = _row(Cm, p, BODY_ACC, x, n) + dr[p, BODY_ACC] * zr
    f0 = _row(Cm, p, F_REST, x, n) + dr[p, F_REST] * zr   # K x + F_T at c = 0 (eq. 12)
    if w_lift < np.inf:             # a lifted wheel: the tyre pulls with its static load only
        tire = _row(Cm, p, TIRE_LOAD, x, n) + dr[p, TIRE_LOAD] * zr
        acc0 += dr[p, BODY_ACC] * (min(w_lift - tire, 0.0) / dr[p, TIRE_LOAD])
    if s_stop < np.inf:             # a bump stop pushes like a spring of the strut
        trav = _row(Cm, p, TRAVEL, x, n)
        fs = stop_force(trav, s_stop, k_stop)
        acc0 += du[p, BODY_ACC] * fs
        f0 += du[p, F_REST] * fs + fs
    f_max = cp[p, F_MAX]
    if f_max < np.inf:                                    # the damper's realized force
        um = min(max(c_last * v, -f_max), f_max)
        acc_meas = acc0 + du[p, BODY_ACC] * um
        u_lagged = du[p, F_REST] * um
    else:                                                 # the ideal damper's arithmetic
        acc_meas = acc0 + du[p, BODY_ACC] * c_last * v
        u_lagged = du[p, F_REST] * c_last * v
    if lagged:
        f0 = f0 + u_lagged
        slope = 1.0
    else:
        slope = 1.0 + du[p, F_REST]
    c = controllers.command(law, cp[p, CMIN], cp[p, CMAX], cp[p, C_FIXED], cp[p, V_TOL],
                            cp[p, ALPHA], _row(Cm, p, TRAVEL, x, n), v, _row(Cm, p, VS, x, n),
                            _row(Cm, p, VU, x, n), f0, slope, acc_meas)
    return c, v, acc0


@njit(cache=True, fastmath=FASTMATH)
def damping_command(Cm, dr, du, x, zr, c_last, law, cp, lagged, w_lift, s_stop, k_stop):
    """The damping command for one state `x` of parameter set 0.

    Used by engines that integrate the model themselves (MuJoCo's control
    callback), so that they run the very same measurement and law code.
    """
    return _damping(0, Cm, dr, du, x.shape[0], x, zr, c_last, law, cp, lagged, w_lift, s_stop,
                    k_stop)[0]


@njit(cache=True, inline="always", fastmath=FASTMATH)
def stop_force(trav, s_stop, k_stop):
    """The bump stops' force (N, in the sense of the damper's u: resisting the travel):
    a spring k_stop acting beyond the stroke, abs(travel) <= s_stop (m), zero within it."""
    return k_stop * (trav - min(max(trav, -s_stop), s_stop))


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _sample(m, has_prev, dt, acc, trav, tire, c, cmin, cmax, ctol, w_lift, s_stop):
    """One output sample added to a run's streamed metrics (a pure function, so that the
    kernel keeps them in registers).

    ``m`` = (sum acc^2, sum travel^2, sum tire^2, sum jerk^2, samples at cmin, between,
    at cmax, regime switches, samples with the wheel off the road, samples on a bump stop,
    the largest travel beyond the stroke, last acc, last regime): J1-J3 and body jerk, the
    damper's time at cmin / in between / at cmax with the switches between them, the time
    the tyre's load is its static load `w_lift` (dynamic load >= w_lift: no contact
    force), and the time and depth beyond the stroke `s_stop`.
    """
    s0, s1, s2, s3, n0, n1, n2, sw, nl, ns, mx, acc_prev, regime = m
    if tire >= w_lift:
        nl += 1
    beyond = abs(trav) - s_stop
    if beyond > 0.0:
        ns += 1
        mx = max(mx, beyond)
    g = 0 if c <= cmin + ctol else (2 if c >= cmax - ctol else 1)
    if g == 0:
        n0 += 1
    elif g == 1:
        n1 += 1
    else:
        n2 += 1
    if has_prev:
        jerk = (acc - acc_prev) / dt
        s3 += jerk * jerk
        if g != regime:
            sw += 1
    return (s0 + acc * acc, s1 + trav * trav, s2 + tire * tire, s3, n0, n1, n2, sw, nl, ns, mx,
            acc, float(g))


@njit(cache=True)
def load_metrics(sums, counts, acc_prev, regime, r):
    """Run r's metrics as the tuple :func:`_sample` takes."""
    return (sums[r, 0], sums[r, 1], sums[r, 2], sums[r, 3], float(counts[r, 0]),
            float(counts[r, 1]), float(counts[r, 2]), float(counts[r, 3]), float(counts[r, 4]),
            float(counts[r, 5]), sums[r, 4], acc_prev[r], float(regime[r]))


@njit(cache=True)
def store_metrics(m, sums, counts, acc_prev, regime, r):
    """Write the tuple of :func:`_sample` back into run r's arrays."""
    for i in range(4):
        sums[r, i] = m[i]
    for i in range(6):
        counts[r, i] = int(m[4 + i])
    sums[r, 4] = m[10]
    acc_prev[r] = m[11]
    regime[r] = int(m[12])


@njit(cache=True)
def metrics_from_history(hist, dt, cmin, cmax, first, start, stop, sums, counts, acc_prev,
                         regime, w_lift, s_stop):
    """Stream samples start..stop-1 of one recorded run (rows: body acceleration,
    working space, tire load, damper command) into the metrics of run 0, as the
    kernel does while it integrates; `first` is the first measured sample."""
    ctol = 1e-9 * max(cmax, 1.0)
    m = load_metrics(sums, counts, acc_prev, regime, 0)
    for k in range(start, stop):
        m = _sample(m, k > first, dt, hist[0, k], hist[1, k], hist[2, k], hist[3, k], cmin,
                    cmax, ctol, w_lift, s_stop)
    store_metrics(m, sums, counts, acc_prev, regime, 0)


_ROWS = (TRAVEL, V, VS, VU, TIRE_LOAD)     # the measurement rows the kernel evaluates


def table(pk, cp, S, w_lift, stops):
    """The specialized kernel's pattern and value table for P parameter sets x S seeds.

    The pattern is the union over the batch of A's nonzeros, the rows of b_r and b_u and
    the nonzeros of the measurement rows travel, v, vs, vu, tire; z_s'' at u = 0 is the
    derivative of state NPOS (A's row, no row of its own) and f_rest = -ms z_s'' - u
    (eq. 1). Column r of the value table holds run r = p S + s.

    `w_lift` (P,) is each set's static tyre load, N (inf: the tyre never leaves the road);
    `stops` (P, 2) each set's stroke (m, inf: no stops) and stop stiffness (N/m).

    Returns
    -------
    pattern : dict
        See :func:`isdref.kernelgen.layout`.
    v : ndarray, (rows, P S)
    seed : ndarray of int, (P S,)
        The road row of each run.
    """
    P, n = pk.A.shape[0], pk.A.shape[1]
    nzA = np.argwhere(np.any(pk.A != 0.0, axis=0))
    M = pk.Cm[:, _ROWS]
    nzM = np.argwhere(np.any(M != 0.0, axis=0))
    rB = np.flatnonzero(np.any(pk.br != 0.0, axis=0))
    rU = np.flatnonzero(np.any(pk.bu != 0.0, axis=0))
    pattern = kernelgen.layout(nzA, rB, rU, nzM, n, pk.npos)
    blocks = [pk.A[:, nzA[:, 0], nzA[:, 1]], pk.br[:, rB], pk.bu[:, rU],
              M[:, nzM[:, 0], nzM[:, 1]], pk.dr[:, [TIRE_LOAD]], pk.ms[:, None],
              pk.du[:, [BODY_ACC]], pk.du[:, [F_REST]], cp, np.asarray(w_lift)[:, None],
              np.asarray(stops, dtype=float).reshape(P, 2)]
    per_set = np.hstack([b.reshape(P, -1) for b in blocks])                 # (P, rows)
    v = np.ascontiguousarray(np.repeat(per_set, S, axis=0).T)
    return pattern, v, np.tile(np.arange(S, dtype=np.int64), P)


@dataclass
class Result:
    """Output of :func:`simulate` for P parameter sets x S seeds.

    Attributes
    ----------
    J : ndarray, (P, S, 3)
        RMS body acceleration (m/s^2), working space (m), dynamic tire load (N).
    frac_min, frac_mid, frac_max : ndarray, (P, S)
        Fraction of samples with the damper at cmin, in between, at cmax.
    switches_per_s : ndarray, (P, S)
        Changes between those three regimes per second.
    frac_liftoff : ndarray, (P, S)
        Fraction of samples with the wheel off the road (runs with ``tire_liftoff``).
    frac_on_stops, beyond_stroke : ndarray, (P, S)
        Fraction of samples beyond the stroke, and the largest travel beyond it, m (runs
        with ``stops``).
    jerk_rms : ndarray, (P, S)
        RMS body jerk in m/s^3 (finite difference of the body acceleration).
    growth : ndarray, (P, S)
        RMS body acceleration of the second half of the run over that of the
        first half: ~1 for a stationary response, > 1 while a weakly damped mode
        is still building up.
    failed : list of (param_index, seed, step)
        Runs that blew up.
    t, history : ndarray or None
        Sample times (s) and (P, S, 4, n_rec) histories of body acceleration,
        working space, tire load and damper command, when recorded.
    warnings : list of str
        Accuracy warnings of the step size (see :mod:`isdref.guards`).
    """

    J: np.ndarray
    frac_min: np.ndarray
    frac_mid: np.ndarray
    frac_max: np.ndarray
    switches_per_s: np.ndarray
    jerk_rms: np.ndarray
    growth: np.ndarray
    failed: list
    seeds: list
    t: np.ndarray | None = None
    history: np.ndarray | None = None
    warnings: list = field(default_factory=list)
    frac_liftoff: np.ndarray | None = None
    frac_on_stops: np.ndarray | None = None
    beyond_stroke: np.ndarray | None = None


def check_run(duration, dt, warmup):
    """Validate run length, step and warm-up (IsdrefError on nonsense)."""
    for name, value in (("duration", duration), ("dt", dt)):
        if not (np.isfinite(value) and value > 0):
            raise IsdrefError(f"{name} must be a positive finite number, got {value!r}")
    if not (np.isfinite(warmup) and 0 <= warmup < duration):
        raise IsdrefError(f"warmup must be in [0, duration), got {warmup!r}")
    if round((duration - warmup) / dt) < 2:
        raise IsdrefError(f"the run must cover at least 2 steps after the warm-up "
                          f"(duration {duration:g} s, warmup {warmup:g} s, dt {dt:g} s)")


def simulate(structure, param_sets=None, law="pdd", seeds=(0,), duration=100.0, dt=1e-3,
             road=None, warmup=0.0, record_every=0, progress=False, road_paths=None,
             vehicle=None, tire_liftoff=False, stops=None, **options):
    """Simulate a strut on random roads, batched over parameter sets x seeds.

    Parameters
    ----------
    structure : str or registry.Layout
        A registry name ('S0' ... 'S4', 'series', ...), a network expression or a
        Layout.
    param_sets : dict or list of dict, optional
        Parameter overrides per set (default: the layout's values).
    law : str
        Damping law, one of :data:`isdref.controllers.LAWS`.
    seeds : sequence of int
        Road seeds (common to every parameter set).
    duration, dt : float
        Simulated time and RK4 step in s.
    road : road.Road or roadprofile.MeasuredRoad, optional
        Road model (default grade C at 20 m/s), or a measured profile at a speed (one
        path: one seed, which only labels the run).
    warmup : float
        Initial seconds left out of the RMS and statistics.
    record_every : int
        Record histories every this many steps (0: none).
    progress : bool
        Draw a progress bar on stderr.
    road_paths : ndarray, (S, N + 1), optional
        Road samples z_r(k dt) in m to use instead of drawing them from the seeds
        (the seeds then only label the runs).
    vehicle : str, optional
        Quarter car of the defaults (default: the layout's).
    tire_liftoff : bool
        The tyre can leave the road: it pushes, never pulls, so its dynamic load never
        exceeds the static load (ms + mu) g
        (:attr:`~isdref.quartercar.QuarterCar.static_tire_load`); the metrics count the
        time off the road. Default: the linear tyre of eq. 1.
    stops : (float, float), optional
        Bump stops: the stroke s in m (free travel abs(z_s - z_u) <= s) and the stops'
        stiffness in N/m beyond it (:func:`stop_force`); the metrics count the time on the
        stops and the deepest travel beyond the stroke. Default: none.
    **options
        Further :class:`~isdref.controllers.Controller` fields (v_tol, alpha,
        s1_loop, update, tau, f_max).

    Returns
    -------
    Result

    Raises
    ------
    IsdrefError
        Bad parameters or options.
    NumericalError
        A step beyond RK4's bounds, runs that blew up (with their indices),
        non-finite results.

    Examples
    --------
    >>> from isdref import engine
    >>> res = engine.simulate("S4", law="pdd", seeds=[0, 1], duration=5.0)
    >>> res.J.shape
    (1, 2, 3)
    """
    road = road or Road()
    check_run(duration, dt, warmup)
    if isinstance(param_sets, dict) or param_sets is None:
        param_sets = [param_sets or {}]
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise IsdrefError("at least one seed is needed")
    layout = registry.lookup(structure)
    cars = [quartercar.build(layout, ps, vehicle) for ps in param_sets]
    ctrls = [controllers.for_car(law, car, **options) for car in cars]
    warnings = check_step(cars, ctrls, dt, stops)
    pk = pack(cars)
    P, S = len(cars), len(seeds)
    R = P * S
    cp = np.array([c.as_array() for c in ctrls])
    n_steps = int(round(duration / dt))
    warm = int(round(warmup / dt))
    measured = measured_path(road, seeds, n_steps, dt)
    if measured is not None:
        if road_paths is not None:
            raise IsdrefError("give a measured road or road_paths, not both")
        road_paths = measured
    if road_paths is not None:
        road_paths = np.asarray(road_paths, dtype=float)
        if road_paths.shape != (S, n_steps + 1) or not np.all(np.isfinite(road_paths)):
            raise IsdrefError(f"road_paths must be finite with shape {(S, n_steps + 1)}")
        streams = [_PathStream(path) for path in road_paths]
    else:
        streams = [RoadStream(road, dt, np.random.default_rng(s)) for s in seeds]
    w_lift = [car.static_tire_load if tire_liftoff else math.inf for car in cars]
    s_stop, k_stop = check_stops(stops)
    pattern, v, seed = table(pk, cp, S, w_lift, [(s_stop, k_stop)] * P)
    run_chunk = kernelgen.kernel(pattern, ctrls[0].index, ctrls[0].tau > 0,
                                 ctrls[0].f_max < math.inf, bool(tire_liftoff),
                                 s_stop < math.inf)
    z0 = np.array([st.z for st in streams])
    # at rest on the road's first elevation, springs unstretched (padded states stay at 0)
    X = np.ascontiguousarray((np.repeat(pk.t, S, axis=0) * z0[seed][:, None]).T)
    c_last = np.array([c.c_fixed if c.law == "passive" else c.cmin for c in ctrls]).repeat(S)
    acc_prev, regime = np.zeros(R), np.zeros(R, dtype=np.int64)
    sums, counts = np.zeros((R, 5)), np.zeros((R, 6), dtype=np.int64)
    fail = np.full(R, -1, dtype=np.int64)
    n_rec = (n_steps + record_every - 1) // record_every if record_every > 0 else 0
    rec = np.full((R, 4, n_rec), np.nan) if n_rec else np.zeros((1, 4, 0))
    chunk = int(np.clip(2_000_000 // S, 100, 20_000))
    bar = _Progress(n_steps * R, enabled=progress)
    k0, half, first_half = 0, warm + (n_steps - warm) // 2, None
    while k0 < n_steps:
        m = min(chunk, n_steps - k0, half - k0 if k0 < half else n_steps)
        z = _road_chunk(streams, m)
        args = (v, seed, ctrls[0].s1_loop == "lagged",
                ctrls[0].update == "step", z, dt, k0, warm, X, c_last, acc_prev, regime, sums,
                counts, fail, rec, record_every)
        cuts = np.linspace(0, R, THREADS + 1).astype(int)
        list(_pool().map(lambda i: run_chunk(*args, cuts[i], cuts[i + 1]), range(THREADS)))
        k0 += m
        if k0 == half:
            first_half = sums[:, 0].copy()
        bar.update(m * R)
    bar.close()
    failed = [(int(r // S), seeds[r % S], int(fail[r])) for r in np.flatnonzero(fail >= 0)]
    if failed:
        shown = ", ".join(f"set {p} seed {s} at t = {k * dt:.3f} s" for p, s, k in failed[:5])
        raise NumericalError(f"{len(failed)} run(s) blew up (|state| > {BLOW_UP:g}): {shown}")
    res = _result(sums, counts, first_half, P, S, n_steps - warm, half - warm, dt, seeds)
    check_result(res, road if road_paths is None else None)
    res.warnings = warnings
    if n_rec:
        res.t = np.arange(n_rec) * record_every * dt
        res.history = rec.reshape(P, S, 4, n_rec)
    return res


def check_stops(stops):
    """(stroke m, stiffness N/m) of bump stops, checked; (inf, 0) for none.

    Raises
    ------
    IsdrefError
        A stroke or stiffness that is not a positive finite number.
    """
    if stops is None:
        return math.inf, 0.0
    try:
        s, k = (float(v) for v in stops)
    except (TypeError, ValueError):
        raise IsdrefError(f"stops must be (stroke m, stiffness N/m), got {stops!r}") from None
    if not (math.isfinite(s) and s > 0 and math.isfinite(k) and k > 0):
        raise IsdrefError(f"the stops' stroke and stiffness must be positive finite numbers, "
                          f"got {s!r} m and {k!r} N/m")
    return s, k


def measured_path(road, seeds, n_steps, dt):
    """The road path (1, n_steps + 1) of a measured road (None for a random one).

    Raises
    ------
    IsdrefError
        More than one seed (a measured road is one path), or a run longer than the profile.
    """
    from .roadprofile import MeasuredRoad
    if not isinstance(road, MeasuredRoad):
        return None
    if len(seeds) != 1:
        raise IsdrefError(f"a measured road is one path: give one seed (it only labels the "
                          f"run), not {len(seeds)}")
    return road.path(n_steps, dt)[None, :]


def damper_settings(ctrl):
    """The damper coefficients (N s/m) a controller can command: the passive law's
    fixed value, or the ends and the middle of [cmin, cmax]."""
    if ctrl.law == "passive":
        return [ctrl.c_fixed]
    return sorted({ctrl.cmin, 0.5 * (ctrl.cmin + ctrl.cmax), ctrl.cmax})


def check_step(cars, ctrls, dt, stops=None):
    """Refuse an RK4 step beyond the stability or accuracy bound of any car's modes at
    any damper setting its law can command, of the damper's lag and, with `stops`
    (stroke m, stiffness N/m), of the car on its bump stops (see :mod:`isdref.guards`).

    Returns
    -------
    list of str
        Warnings for steps past the 0.01 % accuracy bound.
    """
    modes = []
    for i, (car, ctrl) in enumerate(zip(cars, ctrls)):
        for c in damper_settings(ctrl):
            label = f"c = {c:g} N s/m" + (f", parameter set {i}" if len(cars) > 1 else "")
            modes.append((label, np.linalg.eigvals(car.dynamics(c)[0])))
    if ctrls and ctrls[0].tau > 0:            # the damper's lag is a mode of its own
        modes.append((f"the damper's lag tau = {ctrls[0].tau:g} s",
                      np.array([-1.0 / ctrls[0].tau])))
    s_stop, k_stop = check_stops(stops)
    if s_stop < math.inf:                     # on the stops: their spring joins the strut's
        for i, (car, ctrl) in enumerate(zip(cars, ctrls)):
            A = car.dynamics(damper_settings(ctrl)[-1])[0]
            C, _ = car.measure()
            modes.append((f"the bump stops ({k_stop:g} N/m) engaged", np.linalg.eigvals(
                A + k_stop * np.outer(car.real.B[:, 1], C[TRAVEL]))))
    return guards.check_rk4_step(dt, modes)


def check_result(res, road):
    """Refuse non-finite RMS values, and runs without motion under a nonzero road.

    Parameters
    ----------
    res : Result
    road : road.Road or None
        The road the runs were driven by (None: a given path, not checked for motion).
    """
    guards.check_finite(res.J, "the simulated RMS")
    if road is not None and road.variance > 0 and np.any(np.all(res.J[..., :2] == 0.0, axis=-1)):
        raise NumericalError("a run shows no motion (J1 = J2 = 0) under a nonzero road: the "
                             "model is numerically degenerate")


def _pool():
    """This process's thread pool.

    A pool inherited through fork has no threads behind it (a child that used it would
    wait forever), so each process id gets its own, made on first use.
    """
    pid = os.getpid()
    if pid not in _POOLS:
        _POOLS[pid] = ThreadPoolExecutor(THREADS)
    return _POOLS[pid]


def _road_chunk(streams, m):
    """The next m road samples of every stream, preceded by the current one.

    Rows are independent generators, filled by two threads (numpy releases the
    GIL while drawing); each row's numbers do not depend on the threading.
    """
    z = np.empty((len(streams), m + 1))

    def fill(rows):
        for i in rows:
            streams[i].take(m, include_start=True, out=z[i])

    halves = (range(0, len(streams) // 2), range(len(streams) // 2, len(streams)))
    if len(streams) < 64:
        fill(range(len(streams)))
    else:
        list(_pool().map(fill, halves))
    return z


class _PathStream:
    """Serve a given road path in pieces, like :class:`~isdref.road.RoadStream`."""

    def __init__(self, path):
        self.path, self.k = path, 0
        self.z = path[0]

    def take(self, n_steps, include_start=False, out=None):
        start = self.k if include_start else self.k + 1
        piece = self.path[start:self.k + 1 + n_steps]
        self.k += n_steps
        self.z = self.path[self.k]
        if out is None:
            return piece.copy()
        out[:] = piece
        return out


def _result(sums, counts, first_half, P, S, N, n1, dt, seeds):
    """A :class:`Result` from streamed sums over N samples (n1 in the first half)."""
    J = np.sqrt(sums[:, :3] / N).reshape(P, S, 3)
    frac = (counts[:, :3] / N).reshape(P, S, 3)
    lifted = (counts[:, 4] / N).reshape(P, S)
    on_stops, beyond = (counts[:, 5] / N).reshape(P, S), sums[:, 4].reshape(P, S)
    with np.errstate(divide="ignore", invalid="ignore"):
        growth = np.sqrt((sums[:, 0] - first_half) / (N - n1) / (first_half / n1))
    return Result(J, frac[..., 0], frac[..., 1], frac[..., 2],
                  (counts[:, 3] / ((N - 1) * dt)).reshape(P, S),
                  np.sqrt(sums[:, 3] / max(N - 1, 1)).reshape(P, S), growth.reshape(P, S),
                  [], seeds, frac_liftoff=lifted, frac_on_stops=on_stops, beyond_stroke=beyond)


def result_from_histories(histories, dt, cmin, cmax, seeds, warmup=0.0, w_lift=math.inf,
                          s_stop=math.inf):
    """Metrics of recorded runs of one parameter set (the MuJoCo engine's output),
    computed by the same streaming code as the kernel.

    Parameters
    ----------
    histories : sequence of ndarray, (4, N)
        Body acceleration, working space, tire load, damper command per seed.
    w_lift : float
        The static tyre load, N, of a tyre that can leave the road (inf: it cannot).
    s_stop : float
        The stroke, m, beyond which the bump stops act (inf: none).
    """
    S = len(histories)
    sums, counts = np.zeros((S, 5)), np.zeros((S, 6), dtype=np.int64)
    first = np.zeros(S)
    n = histories[0].shape[1]
    warm = int(round(warmup / dt))
    half = warm + (n - warm) // 2
    for i, h in enumerate(histories):
        s, c = np.zeros((1, 5)), np.zeros((1, 6), dtype=np.int64)
        acc_prev, regime = np.zeros(1), np.zeros(1, dtype=np.int64)
        metrics_from_history(h, dt, cmin, cmax, warm, warm, half, s, c, acc_prev, regime,
                             w_lift, s_stop)
        first[i] = s[0, 0]
        metrics_from_history(h, dt, cmin, cmax, warm, half, n, s, c, acc_prev, regime, w_lift,
                             s_stop)
        sums[i], counts[i] = s[0], c[0]
    return _result(sums, counts, first, 1, S, n - warm, half - warm, dt, list(seeds))


class _Progress:
    """A minimal progress bar on stderr, shown only on a terminal and after 1 s."""

    def __init__(self, total, enabled):
        self.total, self.done = total, 0
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.monotonic()
        self.shown = False

    def update(self, k):
        self.done += k
        if not self.enabled or time.monotonic() - self.start < 1.0:
            return
        frac = self.done / self.total
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r  [{bar:30s}] {100 * frac:5.1f} %  {time.monotonic() - self.start:5.1f} s")
        sys.stderr.flush()
        self.shown = True

    def close(self):
        if self.shown:
            sys.stderr.write("\n")


def summarize(result, index=0):
    """Monte Carlo summary of one parameter set of a :class:`Result`.

    Returns
    -------
    dict
        ``J1``, ``J2``, ``J3``: means over seeds (SI units); ``band``: 5-95 %
        percentiles of each over seeds; ``std``: their sample standard deviations;
        ``controller_stats``: means of the damper statistics; ``frac_liftoff``: mean
        fraction of the time off the road; ``frac_on_stops``: mean fraction of the time on
        the bump stops; ``beyond_stroke``: deepest travel beyond the stroke over the
        seeds, m; ``growth``: mean
        second-half / first-half RMS body acceleration; ``warnings``: the step
        size's accuracy warnings and a note when ``growth`` exceeds GROWTH_FLAG.
    """
    J = result.J[index]
    keys = ("J1", "J2", "J3")
    out = {k: float(J[:, i].mean()) for i, k in enumerate(keys)}
    out["band"] = {k: [float(np.percentile(J[:, i], 5)), float(np.percentile(J[:, i], 95))]
                   for i, k in enumerate(keys)}
    out["std"] = {k: float(J[:, i].std(ddof=1)) if len(J) > 1 else 0.0
                  for i, k in enumerate(keys)}
    out["controller_stats"] = {
        "frac_at_cmin": float(result.frac_min[index].mean()),
        "frac_between": float(result.frac_mid[index].mean()),
        "frac_at_cmax": float(result.frac_max[index].mean()),
        "switches_per_s": float(result.switches_per_s[index].mean()),
        "jerk_rms": float(result.jerk_rms[index].mean()),
    }
    out["frac_liftoff"] = (0.0 if result.frac_liftoff is None
                           else float(result.frac_liftoff[index].mean()))
    out["frac_on_stops"] = (0.0 if result.frac_on_stops is None
                            else float(result.frac_on_stops[index].mean()))
    out["beyond_stroke"] = (0.0 if result.beyond_stroke is None
                            else float(result.beyond_stroke[index].max()))
    out["growth"] = float(result.growth[index].mean())
    out["warnings"] = list(result.warnings)
    moving = bool(np.all(J[:, 0] > 0))         # a flat road: no growth to speak of
    if moving and guards.exceeds(out["growth"], GROWTH_FLAG):
        out["warnings"].append(f"the RMS body acceleration of the run's second half is "
                               f"{out['growth']:.2f}x its first half's: the response is still "
                               "building up (a weakly damped mode), so the RMS depends on the "
                               "run length")
    return out
