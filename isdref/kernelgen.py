"""Compiled RK4 kernels specialized to a realization's sparsity pattern.

The fast engine's right-hand side is x' = A x + b_r z_r + b_u u with the damper law
in the loop (:mod:`isdref.engine`). A strut's A is sparse (S4: 12 nonzeros of 36) and
its pattern is the same for every parameter set of a batch; a generic kernel spends
its time on index arithmetic and loops over zeros. This module writes, once per
pattern, a kernel whose right-hand side is straight-line code over local scalars
(one multiply-add per nonzero, nothing else), compiles it with numba and caches it on
disk, one per pattern and damping law (the law a compile-time constant, so that the
other laws' branches fold away): the generated source lives in
``<build>/kernels/k_<hash>.py``, ``<build>`` the cache folder of this build of the
compiled sources (:func:`isdref._jit.build_dir`), so that numba's own cache serves later
processes and a change to the law or the engine is never served stale.

Each run is integrated by the same arithmetic whatever the batch around it (runs are
independent loop iterations), so results do not depend on batching or threading, bit
for bit. The kernel releases the GIL; the engine splits a batch's runs over threads
(a numba ``parallel`` kernel would take four times as long to compile, per pattern).
The law is :func:`isdref.controllers.command` and the metrics are
:func:`isdref.engine._sample`: written once, called from the generated code.

The half and full cars' kernel (:func:`vehicle_kernel`) is generated the same way, once
per vehicle structure (its nonzero coefficients and wheel tracks; the law, S1's loop
and the update are run-time arguments, so that one compiled kernel serves them all): the
right-hand side and every corner's law as straight-line code over the nonzero
coefficients, each sum in the order of :func:`isdref.vehiclesim.corner_commands`, which
MuJoCo's callback calls, so the two give the same commands bit for bit.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import re
import sys

import numpy as np

from . import _jit
from .controllers import ALPHA, C_FIXED, CMAX, CMIN, F_MAX, N_SLOTS, TAU, V_TOL

_TEMPLATE = '''"""isdref generated kernel (isdref.kernelgen); pattern {key}."""
import numpy as np

from isdref import controllers
from isdref._jit import njit
from isdref.engine import BLOW_UP, _sample, load_metrics, stop_force, store_metrics

_FAST = {fast}   # fast-math flags, in the source so that a change recompiles
LAW = {law}                      # a compile-time constant: the other laws' branches fold away


@njit(cache=True, inline="always", fastmath=_FAST)
def _rhs(p, lagged, hold, c_hold, c_last, zr, {xargs}):
    """x' = A x + b_r z_r + b_u u and the law's command c; returns (dx..., c, acc, travel,
    tire). The damper's force is u = c v, or with its dynamics (controllers module
    docstring) u = x_c v for the realized coefficient x_c (the last state, x_c' =
    (c - x_c) / tau) and abs(u) <= f_max. `p` holds the run's values (a tuple: loaded once
    per run, kept in registers)."""
{rhs}


@njit(cache=True, nogil=True, error_model="numpy", fastmath=_FAST)
def run_chunk(v, seed, lagged, per_step, z, dt, k0, warm, X, c_last, acc_prev, regime,
              sums, counts, fail, rec, rec_every, r_start, r_stop):
    """Advance runs r_start .. r_stop - 1 over one chunk of road samples (RK4, eq. 1 +
    law). Releases the GIL: threads share a batch by splitting its runs."""
    m = z.shape[1] - 1
    for r in range(r_start, r_stop):
        if fail[r] >= 0:
            continue
        s = seed[r]
        p = ({values},)
{load}
        cl = c_last[r]
{load_c}
        met = load_metrics(sums, counts, acc_prev, regime, r)
        cmin, cmax, w_lift, s_stop = p[{i_cmin}], p[{i_cmax}], p[{i_wlift}], p[{i_sstop}]
        ctol = 1e-9 * max(cmax, 1.0)                      # as engine.metrics_from_history
        for j in range(m):
            k = k0 + j
            z0, z1 = z[s, j], z[s, j + 1]
            zm = 0.5 * (z0 + z1)
            {k1}, c, acc, trav, tire = _rhs(p, lagged, False, 0.0, cl, z0, {x})
            cl = c
            hold = per_step
            if k >= warm:
                met = _sample(met, k > warm, dt, acc, trav, tire, {c_real}, cmin, cmax, ctol,
                              w_lift, s_stop)
            else:
                met = met[:11] + (acc, met[12])
            if rec_every > 0 and k % rec_every == 0:
                i = k // rec_every
                if i < rec.shape[2]:
                    rec[r, 0, i] = acc
                    rec[r, 1, i] = trav
                    rec[r, 2, i] = tire
                    rec[r, 3, i] = {c_real}
            h = 0.5 * dt
            c1 = c
            {k2}, cl, _a, _t, _u = _rhs(p, lagged, hold, c1, cl, zm, {x_k1})
            {k3}, cl, _a, _t, _u = _rhs(p, lagged, hold, c1, cl, zm, {x_k2})
            {k4}, cl, _a, _t, _u = _rhs(p, lagged, hold, c1, cl, z1, {x_k3})
            g = dt / 6.0
{update}
            if not ({alive}):
                fail[r] = k
                break
{store}
        c_last[r] = {c_store}
        store_metrics(met, sums, counts, acc_prev, regime, r)
'''


def _source(key, pattern, law, lag=False, limit=False, liftoff=False, stops=False):
    """The kernel's source for one pattern, law and damper (see :func:`kernel`): with
    `lag`, the realized coefficient is state x_n; with `limit`, the force saturates; with
    `liftoff`, the tyre's dynamic load stops at its static load (it never pulls); with
    `stops`, bump stops act beyond the stroke as part of the passive strut."""
    n_strut = pattern["n"]
    n = n_strut + bool(lag)
    xs = [f"x{i}" for i in range(n)]
    o = pattern["offsets"]
    lines = []
    for i in range(n_strut):                                 # dx_i = b_r z_r + sum A_ij x_j
        terms = [f"v[{o['br'] + pattern['rB'].index(i)}, r] * zr"] if i in pattern["rB"] else []
        terms += [f"v[{o['A'] + k}, r] * x{j}" for k, (ii, j) in enumerate(pattern["A"]) if ii == i]
        lines.append(f"    d{i} = " + (" + ".join(terms) if terms else "0.0"))
    for q, name in enumerate(("trav", "vel", "vs", "vu", "tire")):
        terms = [f"v[{o['M'] + k}, r] * x{j}" for k, (qq, j) in enumerate(pattern["M"]) if qq == q]
        if name == "tire":
            terms.append(f"v[{o['dtire']}, r] * zr")
        lines.append(f"    {name} = " + (" + ".join(terms) if terms else "0.0"))
    if liftoff:    # the tyre's excess pull (tire - W) / kt, taken out along b_r = M^-1 e_u kt
        lines.append(f"    ex = min(v[{o['w_lift']}, r] - tire, 0.0) / v[{o['dtire']}, r]")
        lines += [f"    d{i} += v[{o['br'] + pattern['rB'].index(i)}, r] * ex"
                  for i in pattern["rB"]]
        lines.append(f"    tire = min(tire, v[{o['w_lift']}, r])")
    i_acc = pattern["i_acc"]
    f_max = f"v[{o['cp'] + F_MAX}, r]"
    clip = (lambda e: f"min(max({e}, -{f_max}), {f_max})") if limit else (lambda e: e)
    if lag or limit:          # what the law measures: the realized force of the damper
        c_was = f"x{n_strut}" if lag else "c_last"
        lines.append(f"    um = {clip(f'{c_was} * vel')}")
        u_lagged, acc_meas = f"v[{o['du_rest']}, r] * um", f"acc0 + v[{o['du_acc']}, r] * um"
    else:                     # the ideal damper: today's arithmetic, bit for bit
        u_lagged = f"v[{o['du_rest']}, r] * c_last * vel"
        acc_meas = f"acc0 + v[{o['du_acc']}, r] * c_last * vel"
    lines += [f"    acc0 = d{i_acc}"]
    if stops:      # the stops' force, u-like, in the passive strut: acc0 and f0 include it
        lines += [f"    fs = stop_force(trav, v[{o['stops']}, r], v[{o['stops'] + 1}, r])",
                  f"    acc0 = acc0 + v[{o['du_acc']}, r] * fs"]
    lines += [
        "    if hold:",
        "        c = c_hold",
        "    else:",
        f"        f0 = -v[{o['ms']}, r] * acc0                    # K x + F_T at c = 0 (eq. 12)",
        "        if lagged:",
        f"            f0 = f0 + {u_lagged}",
        "            slope = 1.0",
        "        else:",
        f"            slope = 1.0 + v[{o['du_rest']}, r]",
        "        c = controllers.command(LAW, "
        + ", ".join(f"v[{o['cp'] + slot}, r]" for slot in (CMIN, CMAX, C_FIXED, V_TOL, ALPHA))
        + f", trav, vel, vs, vu, f0, slope, {acc_meas})",
        f"    u = {clip(f'x{n_strut} * vel' if lag else 'c * vel')}",
    ]
    if lag:
        lines.append(f"    d{n_strut} = (c - x{n_strut}) / v[{o['cp'] + TAU}, r]   # its lag")
    if stops:
        lines.append("    u_all = u + fs")
    for i in pattern["rU"]:
        lines.append(f"    d{i} += v[{o['bu'] + pattern['rU'].index(i)}, r] * "
                     + ("u_all" if stops else "u"))
    lines.append(f"    acc = acc0 + v[{o['du_acc']}, r] * u")
    lines.append("    return " + ", ".join(f"d{i}" for i in range(n)) + ", c, acc, trav, tire")
    ks = {s: ", ".join(f"{s}{i}" for i in range(n)) for s in ("a", "b", "e", "f")}
    step = {
        "x_k1": ", ".join(f"x{i} + h * a{i}" for i in range(n)),
        "x_k2": ", ".join(f"x{i} + h * b{i}" for i in range(n)),
        "x_k3": ", ".join(f"x{i} + dt * e{i}" for i in range(n)),
        "x": ", ".join(xs),
    }
    xargs = ", ".join(xs)
    if n > _MAX_STATE_ARGS:
        # CPython compiles a call with more than 30 arguments as f(*args), which numba
        # cannot inline: pass the state as one tuple, unpacked in _rhs (same arithmetic)
        step = {k: f"({v},)" for k, v in step.items()}
        xargs = "x"
        lines.insert(0, f"    {', '.join(xs)}, = x")
    update = "\n".join(f"            x{i} += g * (a{i} + 2.0 * b{i} + 2.0 * e{i} + f{i})"
                       for i in range(n))
    text = _TEMPLATE.format(
        key=key, law=int(law), fast="{" + ", ".join(repr(f) for f in sorted(_jit.FASTMATH)) + "}",
        values=", ".join(f"v[{k}, r]" for k in range(pattern["rows"])), xargs=xargs,
        rhs="\n".join(lines),
        load="\n".join(f"        x{i} = X[{i}, r]" for i in range(n_strut)),
        store="\n".join(f"        X[{i}, r] = x{i}" for i in range(n_strut)),
        load_c=f"        x{n_strut} = cl" if lag else "",
        c_real=f"x{n_strut}" if lag else "c", c_store=f"x{n_strut}" if lag else "cl",
        k1=ks["a"], k2=ks["b"], k3=ks["e"], k4=ks["f"], i_cmin=o["cp"] + CMIN,
        i_cmax=o["cp"] + CMAX, i_wlift=o["w_lift"], i_sstop=o["stops"],
        alive=" and ".join(f"abs(x{i}) <= BLOW_UP" for i in range(n_strut)), update=update,
        **step)
    head, rhs_and_rest = text.split("def _rhs(", 1)
    rhs, rest = rhs_and_rest.split("@njit", 1)
    return head + "def _rhs(" + re.sub(r"v\[(\d+), r\]", r"p[\1]", rhs) + "@njit" + rest


def layout(A_nz, rB, rU, M_nz, n, i_acc):
    """The pattern of a batch and the row offsets of its value table.

    Parameters
    ----------
    A_nz : list of (int, int)
        Nonzeros of A.
    rB, rU : list of int
        Rows where b_r, b_u are nonzero.
    M_nz : list of (int, int)
        Nonzeros of the measurement rows (travel, v, vs, vu, tire).
    n : int
    i_acc : int
        The state whose derivative is z_s''.

    Returns
    -------
    dict
        ``A``, ``rB``, ``rU``, ``M``, ``n``, ``i_acc`` and ``offsets`` (first row in the
        value table of each block: A, br, bu, M, dtire, ms, du_acc, du_rest, cp, w_lift,
        stops),
        ``rows``.
    """
    offsets, k = {}, 0
    for name, size in (("A", len(A_nz)), ("br", len(rB)), ("bu", len(rU)), ("M", len(M_nz)),
                       ("dtire", 1), ("ms", 1), ("du_acc", 1), ("du_rest", 1), ("cp", N_SLOTS),
                       ("w_lift", 1), ("stops", 2)):
        offsets[name] = k
        k += size
    return {"A": [tuple(map(int, a)) for a in A_nz], "rB": [int(i) for i in rB],
            "rU": [int(i) for i in rU], "M": [tuple(map(int, a)) for a in M_nz], "n": int(n),
            "i_acc": int(i_acc), "offsets": offsets, "rows": k}


_LOADED = {}
_MAX_STATE_ARGS = 20     # states passed one by one to _rhs up to this many (6 + n < 30)


def kernel(pattern, law, lag=False, limit=False, liftoff=False, stops=False):
    """The compiled ``run_chunk`` for a pattern, a damping law (an index into
    :data:`isdref.controllers.LAWS`), a damper with or without lag and force limit and a
    tyre that can or cannot leave the road, with or without bump stops, generated, written
    and imported once."""
    lag, limit, liftoff, stops = bool(lag), bool(limit), bool(liftoff), bool(stops)
    text = repr(({k: pattern[k] for k in ("A", "rB", "rU", "M", "n", "i_acc")}, int(law),
                 pattern["n"] + lag > _MAX_STATE_ARGS, lag, limit, liftoff, stops))
    key = hashlib.sha256(text.encode()).hexdigest()[:16]
    if key not in _LOADED:
        _LOADED[key] = _load(key, _source(key, pattern, law, lag, limit, liftoff, stops),
                             "run_chunk")
    return _LOADED[key]


def _load(key, source, name):
    """Write `source` as ``<build>/kernels/k_<key>.py`` (atomically, unless it is there
    already, a regular file with this text) and import `name` from it."""
    folder = _jit.build_dir() / "kernels"
    folder.mkdir(exist_ok=True)
    path = folder / f"k_{key}.py"
    if path.is_symlink() or not path.is_file() or path.read_text() != source:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        os.replace(tmp, path)                           # atomic: concurrent writers agree
    spec = importlib.util.spec_from_file_location(f"isdref_kernel_{key}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return getattr(module, name)


# --- vehicles: any number of corners --------------------------------------------------------

_VEHICLE_TEMPLATE = '''"""isdref generated vehicle kernel (isdref.kernelgen); pattern {key}."""
from isdref._jit import njit
from isdref.vehiclesim import BLOW_UP, _interp, corner_law


@njit(cache=True)
def _rhs(p, law, lagged, hold, held, cl, z, x):
    """x' = A x + B [z_r; u] with u_i = c_i v_i, and every corner's command c_i
    (isdref.vehiclesim.corner_commands, the same arithmetic); returns (dx..., c...)."""
    {xs}, = x
    {zs}, = z
    {cls}, = cl
{rhs}


@njit(cache=True, nogil=True, error_model="numpy")
def run_batch(v, paths, X0, C0, dt, n_steps, law, lagged, per_step, rec_x, rec_z, rec_c, fail,
              r_start, r_stop):
    """RK4 of runs r_start .. r_stop - 1 (run r: values v[r], paths[r]), recording the
    state, the corner inputs and the commands at the start of every step; the law, S1's
    loop and the update as in isdref.vehiclesim.Setup. Releases the GIL: threads share a
    batch by splitting its runs."""
    h = 0.5 * dt
    g = dt / 6.0
    for r in range(r_start, r_stop):
        p = v[r]
        P = paths[r]
        x = ({x0},)
        cl = ({c0},)
        for k in range(n_steps):
            z = ({z_0},)
            {a}, {cs}, = _rhs(p, law, lagged, False, cl, cl, z, x)
            {rec}
            c1 = ({cs},)
            z = ({z_h},)
            {b}, {cls}, = _rhs(p, law, lagged, per_step, c1, c1, z, ({x_a},))
            {e}, {cls}, = _rhs(p, law, lagged, per_step, c1, ({cls},), z, ({x_b},))
            z = ({z_1},)
            {f}, {cls}, = _rhs(p, law, lagged, per_step, c1, ({cls},), z, ({x_e},))
            cl = ({cls},)
            x = ({update},)
            if not ({alive}):
                fail[r] = k
                break
'''


def vehicle_layout(nonzero, n, nc, tracks):
    """The pattern of a vehicle batch: which coefficients its value table holds.

    Parameters
    ----------
    nonzero : dict
        ``A`` (n, n), ``B`` (n, 2 nc), ``Cm`` (nc, N_ROWS, n), ``Dm`` (nc, N_ROWS, 2 nc):
        boolean masks of the coefficients that are nonzero in some run of the batch
        (:meth:`isdref.vehicle.VehicleModel.corner_rows`).
    n, nc : int
        States and corners.
    tracks : sequence of int
        Each corner's wheel track.

    Returns
    -------
    dict
        ``keys``: per row of the value table, the coefficient it holds: ``('A', j, m)``,
        ``('B', j, col)``, ``('Cm', i, row, j)``, ``('Dm', i, row, col)``, ``('shift', i)``
        or ``('cp', i, slot)``; and the structure (``n``, ``nc``, ``tracks``).
    """
    from .vehicle import BODY_ACC, F_REST, TRAVEL, V, VS, VU
    keys = [("A",) + tuple(map(int, jm)) for jm in np.argwhere(nonzero["A"])]
    keys += [("B",) + tuple(map(int, jc)) for jc in np.argwhere(nonzero["B"])]
    for i in range(nc):
        keys += [("Cm", i, int(row), int(j)) for row in (V, BODY_ACC, F_REST, TRAVEL, VS, VU)
                 for j in np.flatnonzero(nonzero["Cm"][i, row])]
        keys += [("Dm", i, int(row), int(col)) for row in (BODY_ACC, F_REST)
                 for col in np.flatnonzero(nonzero["Dm"][i, row])]
        keys += [("shift", i)] + [("cp", i, s) for s in (CMIN, CMAX, C_FIXED, V_TOL, ALPHA)]
    return {"keys": keys, "n": int(n), "nc": int(nc), "tracks": [int(t) for t in tracks]}


def _sum(terms):
    """Left to right, as the loops of isdref.vehiclesim sum them; 0.0 when empty."""
    return " + ".join(terms) if terms else "0.0"


def _vehicle_rhs(pattern):
    """_rhs's body: the corner laws of isdref.vehiclesim.corner_commands and the
    right-hand side of its loop, straight-line over the nonzero coefficients, every sum
    in that loop's order (so that the results are the same, bit for bit)."""
    from .vehicle import BODY_ACC, F_REST, TRAVEL, V, VS, VU
    n, nc = pattern["n"], pattern["nc"]
    at = {k: i for i, k in enumerate(pattern["keys"])}

    def dot(i, row, var, count, offset=0):
        return _sum([f"p[{at[('Cm' if var == 'x' else 'Dm', i, row, offset + j)]}] * {var}{j}"
                     for j in range(count)
                     if ("Cm" if var == "x" else "Dm", i, row, offset + j) in at])

    lines = [f"    v{i} = {dot(i, V, 'x', n)}" for i in range(nc)]
    lines += ["    if hold:"] + [f"        c{i} = held[{i}]" for i in range(nc)] + ["    else:"]
    lines += [f"        u{j} = cl{j} * v{j}" for j in range(nc)]
    for i in range(nc):
        acc = [f"({dot(i, BODY_ACC, 'x', n)})", f"({dot(i, BODY_ACC, 'z', nc)})"]
        acc += [f"p[{at[('Dm', i, BODY_ACC, nc + j)]}] * u{j}" for j in range(nc)
                if ("Dm", i, BODY_ACC, nc + j) in at]
        f0 = [f"({dot(i, F_REST, 'x', n)})", f"({dot(i, F_REST, 'z', nc)})"]

        def f0_sum(lagged):        # the corner's own force solved exactly unless lagged
            return _sum(f0 + [f"p[{at[('Dm', i, F_REST, nc + j)]}] * u{j}" for j in range(nc)
                              if ("Dm", i, F_REST, nc + j) in at and (j != i or lagged)])
        own = ("Dm", i, F_REST, nc + i)
        cp = ", ".join(f"p[{at[('cp', i, s)]}]" for s in (CMIN, CMAX, C_FIXED, V_TOL, ALPHA))
        lines += [f"        acc = {_sum(acc)}", "        if lagged:",
                  f"            f0 = {f0_sum(True)}", "            slope = 1.0", "        else:",
                  f"            f0 = {f0_sum(False)}",
                  f"            slope = {f'1.0 + p[{at[own]}]' if own in at else '1.0'}",
                  f"        c{i} = corner_law(law, {cp}, {dot(i, TRAVEL, 'x', n)}, "
                  f"v{i}, {dot(i, VS, 'x', n)}, {dot(i, VU, 'x', n)}, f0, slope, acc)"]
    for j in range(n):
        terms = [f"p[{at[('A', j, m)]}] * x{m}" for m in range(n) if ("A", j, m) in at]
        for i in range(nc):
            road, damper = ("B", j, i), ("B", j, nc + i)
            part = ([f"p[{at[road]}] * z{i}"] if road in at else []) + \
                   ([f"p[{at[damper]}] * c{i} * v{i}"] if damper in at else [])
            if part:
                terms.append(f"({' + '.join(part)})")
        lines.append(f"    d{j} = {_sum(terms)}")
    lines.append("    return " + ", ".join([f"d{j}" for j in range(n)]
                                          + [f"c{i}" for i in range(nc)]))
    return "\n".join(lines)


def _vehicle_source(key, pattern):
    """The vehicle kernel's source (see :func:`vehicle_kernel`)."""
    n, nc, tracks = pattern["n"], pattern["nc"], pattern["tracks"]
    at = {k: i for i, k in enumerate(pattern["keys"])}

    def names(prefix, count):
        return ", ".join(f"{prefix}{i}" for i in range(count))

    def road(h):                    # the sample index of the stage, as vehiclesim's loop
        return ", ".join(f"_interp(P, {tracks[i]}, k + {h} + p[{at[('shift', i)]}])"
                         for i in range(nc))

    rec = "\n            ".join([f"rec_x[r, k, {j}] = x[{j}]" for j in range(n)]
                                  + [f"rec_z[r, k, {i}] = z[{i}]" for i in range(nc)]
                                  + [f"rec_c[r, k, {i}] = c{i}" for i in range(nc)])
    return _VEHICLE_TEMPLATE.format(
        key=key, rhs=_vehicle_rhs(pattern),
        xs=names("x", n), zs=names("z", nc), cls=names("cl", nc), cs=names("c", nc),
        x0=", ".join(f"X0[r, {j}]" for j in range(n)),
        c0=", ".join(f"C0[r, {i}]" for i in range(nc)),
        z_0=road("0.0"), z_h=road("0.5"), z_1=road("1.0"),
        a=names("a", n), b=names("b", n), e=names("e", n), f=names("f", n),
        rec=rec,
        x_a=", ".join(f"x[{j}] + h * a{j}" for j in range(n)),
        x_b=", ".join(f"x[{j}] + h * b{j}" for j in range(n)),
        x_e=", ".join(f"x[{j}] + dt * e{j}" for j in range(n)),
        update=", ".join(f"x[{j}] + g * (a{j} + 2.0 * b{j} + 2.0 * e{j} + f{j})"
                         for j in range(n)),
        alive=" and ".join(f"abs(x[{j}]) < BLOW_UP" for j in range(n)))


def vehicle_kernel(pattern):
    """The compiled ``run_batch`` of a vehicle pattern (:func:`vehicle_layout`), generated,
    written and imported once."""
    key = "v" + hashlib.sha256(repr(pattern).encode()).hexdigest()[:16]
    if key not in _LOADED:
        _LOADED[key] = _load(key, _vehicle_source(key, pattern), "run_batch")
    return _LOADED[key]
