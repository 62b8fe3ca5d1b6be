"""MuJoCo engine: the MJCF models of :mod:`isdref.mjcf` driven by the damping laws
through ``mujoco.set_mjcb_control``.

The control callback runs at every RK4 stage (MuJoCo calls it from each
``mj_forwardSkip``, with ``d.time`` set to the stage time). It sets

* ``ctrl[tire]`` to the road elevation at ``d.time``, linearly interpolated
  between the samples (the input every isdref engine sees);
* ``ctrl[damper]`` to the law's command, computed by
  :func:`isdref.engine.damping_command` -- the fast engine's own measurement and
  law code -- from the MuJoCo state mapped exactly onto the model's coordinates.

The callback is process-global: :func:`control_callback` installs it for the
duration of a ``with`` block and restores the previous one afterwards.
"""
from __future__ import annotations

import contextlib
import math

import mujoco
from mujoco import rollout
import numpy as np

from ._jit import njit
from . import controllers, engine, mjcf
from .controllers import N_SLOTS
from .quartercar import N_ROWS
from .errors import IsdrefError, NumericalError

SENSORS = ("body_acc", "travel", "tire_load")


def _no_log_file():
    """MuJoCo writes warnings to MUJOCO_LOG.TXT in the working folder by default;
    isdref reads them from ``data.warning`` instead and leaves no file behind."""
    config = mujoco.MjLogConfig.get()
    config.logto_file = False
    config.set()


_no_log_file()


def load(structure, values=None, dt=mjcf.TIMESTEP, vehicle=None):
    """Compile the MJCF of a strut (generated for `values` and step `dt`) into an MjModel.

    Returns
    -------
    model : mujoco.MjModel
    layout : mjcf.Layout
    """
    lay = mjcf.layout(structure, values, dt=dt, vehicle=vehicle)
    with control_callback(None):                # compiling runs mj_forward: no user callback
        model = mujoco.MjModel.from_xml_string(mjcf.generate(lay.car.layout, lay.car.params,
                                                             dt=dt))
    return model, lay


def _reset(model, data, lay, z0):
    """At rest on the road's initial elevation, springs unstretched, keyframe ctrl."""
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.qpos[:] = 0.0
    data.qpos[0] = z0                          # zu = z_r(0); travel = theta = 0
    data.ctrl[0] = z0


# the control context: one float64 array (so the compiled callback takes few arguments), a
# header of named slots, then named blocks, each starting where its header slot says
(_N, _NJ, _LAW, _LAGGED, _PER_STEP, _DT, _C_LAST, _STAGE, _C1, _STEP, _O_CP, _O_CM, _O_DR,
 _O_DU, _O_S, _O_END) = range(16)
_HEADER = 16


def _context(lay, ctrl, dt):
    pk = engine.pack([lay.car])
    n, nj2 = lay.to_state.shape
    head = np.zeros(_HEADER)
    head[_N], head[_NJ], head[_LAW] = n, nj2 // 2, ctrl.index
    head[_LAGGED], head[_PER_STEP] = ctrl.s1_loop == "lagged", ctrl.update == "step"
    head[_DT] = dt
    head[_C_LAST] = head[_C1] = ctrl.c_fixed if ctrl.law == "passive" else ctrl.cmin
    blocks = [ctrl.as_array(), pk.Cm, pk.dr, pk.du, lay.to_state]
    start = _HEADER
    for slot, block in zip((_O_CP, _O_CM, _O_DR, _O_DU, _O_S), blocks):
        head[slot] = start
        start += np.size(block)
    head[_O_END] = start
    return np.concatenate([head] + [np.asarray(b, dtype=float).ravel() for b in blocks])


@njit(cache=True, inline="always")
def _block(ctx, slot, next_slot):
    """The context's block that starts at header[slot] and ends where the next begins."""
    return ctx[int(ctx[slot]):int(ctx[next_slot])]


@njit(cache=True)
def _control(ctx, z, c_rec, qpos, qvel, t, ctrl, q0, u0):
    """One control-callback call for one car: road at time t, then the shared damping
    law. The car's joints start at qpos[q0] (and qvel[q0]), its actuators at ctrl[u0].

    Writes ctrl[u0] = z_r(t) (linear between samples) and ctrl[u0 + 1] = c; records the
    first-stage command of each step in c_rec.
    """
    n, nj = int(ctx[_N]), int(ctx[_NJ])
    cp = _block(ctx, _O_CP, _O_CM).reshape((1, N_SLOTS))
    Cm = _block(ctx, _O_CM, _O_DR).reshape((1, N_ROWS, n))
    dr = _block(ctx, _O_DR, _O_DU).reshape((1, N_ROWS))
    du = _block(ctx, _O_DU, _O_S).reshape((1, N_ROWS))
    S = _block(ctx, _O_S, _O_END).reshape((n, 2 * nj))
    dt = ctx[_DT]
    u = t / dt
    k = min(max(int(math.floor(u + 1e-9)), 0), z.shape[0] - 2)
    zr = z[k] + (u - k) * (z[k + 1] - z[k])
    stage = int(ctx[_STAGE])
    if ctx[_PER_STEP] != 0.0 and stage != 0:
        c = ctx[_C1]
    else:
        x = np.zeros(n)
        for i in range(n):
            for j in range(nj):
                x[i] += S[i, j] * qpos[q0 + j] + S[i, nj + j] * qvel[q0 + j]
        c = engine.damping_command(Cm, dr, du, x, zr, ctx[_C_LAST], int(ctx[_LAW]), cp,
                                   ctx[_LAGGED] != 0.0)
    if stage == 0:
        ctx[_C1] = c
        step = int(ctx[_STEP])
        if step < c_rec.shape[0]:
            c_rec[step] = c
        ctx[_STEP] = step + 1
    ctx[_STAGE] = (stage + 1) % 4
    ctx[_C_LAST] = c
    ctrl[u0] = zr
    ctrl[u0 + 1] = c


@njit(cache=True)
def _control_batch(ctxs, z, c_rec, qpos, qvel, t, ctrl, nj):
    """The control callback of N cars in one model: the same per-car code, looped."""
    for i in range(ctxs.shape[0]):
        _control(ctxs[i], z[i], c_rec[i], qpos, qvel, t, ctrl, i * nj, 2 * i)


class _Control:
    """The control callback: road interpolation and the shared damping law."""

    def __init__(self, lay, ctrl, z, dt):
        self.ctx = _context(lay, ctrl, dt)
        self.z = np.ascontiguousarray(z, dtype=float)
        self.c_rec = np.zeros(len(z) - 1)
        self._data = self._views = None

    def __call__(self, m, d):
        if d is not self._data:                 # views into d's buffers stay valid
            self._data, self._views = d, (d.qpos, d.qvel, d.ctrl)
        qpos, qvel, ctrl = self._views
        _control(self.ctx, self.z, self.c_rec, qpos, qvel, d.time, ctrl, 0, 0)


class _BatchControl:
    """The control callback of N independent cars in one model (:func:`simulate_batch`)."""

    def __init__(self, lays, ctrls, z, dt):
        self.ctxs = np.array([_context(lay, ctrl, dt) for lay, ctrl in zip(lays, ctrls)])
        self.z = np.ascontiguousarray(z, dtype=float)
        self.c_rec = np.zeros((len(lays), z.shape[1] - 1))
        self.nj = len(lays[0].joints)
        self._data = self._views = None

    def __call__(self, m, d):
        if d is not self._data:
            self._data, self._views = d, (d.qpos, d.qvel, d.ctrl)
        qpos, qvel, ctrl = self._views
        _control_batch(self.ctxs, self.z, self.c_rec, qpos, qvel, d.time, ctrl, self.nj)


@contextlib.contextmanager
def control_callback(callback):
    """Install `callback` as MuJoCo's control callback, restoring the previous one."""
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(callback)
    try:
        yield
    finally:
        mujoco.set_mjcb_control(previous)


def simulate_path(structure, z, dt, law="passive", values=None, vehicle=None, **options):
    """Run one MuJoCo simulation on a given road path.

    Parameters
    ----------
    structure : str or registry.Layout
        Registry name, network expression or Layout.
    z : ndarray, (N + 1,)
        Road samples in m at t_k = k dt.
    dt : float
        Time step in s (the model's RK4 timestep is set to it).
    law : str
        Damping law.
    values : dict, optional
        Parameter overrides.
    vehicle : str, optional
    **options
        Further controller fields (v_tol, alpha, s1_loop, update).

    Returns
    -------
    ndarray, (4, N)
        Sensors body_acc (z component), travel, tire_load and the damper command
        at t_0 .. t_{N-1} (values at the start of each step, as the fast engine).
    """
    model, lay = load(structure, values, dt, vehicle)
    data = mujoco.MjData(model)
    ctrl = controllers.for_car(law, lay.car, **options)
    cb = _Control(lay, ctrl, np.asarray(z, dtype=float), dt)
    _reset(model, data, lay, z[0])
    adr = {name: model.sensor(name).adr[0] for name in SENSORS}
    n = len(z) - 1
    out = np.empty((4, n))
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    with control_callback(cb):
        # mj_step n times in C, recording the sensors of each step's initial state
        _, sensordata = rollout.rollout(model, data, state[None], nstep=n)
    sensordata = sensordata[0]
    out[0] = sensordata[:, adr["body_acc"] + 2]
    out[1] = sensordata[:, adr["travel"]]
    out[2] = sensordata[:, adr["tire_load"]]
    out[3] = cb.c_rec
    _check_warnings(data)
    if not np.all(np.isfinite(out)):
        raise NumericalError("MuJoCo simulation produced non-finite values")
    return out


class BatchModel:
    """N independent cars (parameter sets of one strut) in one MuJoCo model, with one
    control callback for all of them: the same per-car road and law code as
    :func:`simulate_path`, so that the Python cost of a step is shared by the N cars.

    Parameters
    ----------
    structure : str or registry.Layout
    value_sets : list of dict
        One parameter set per car (their networks must have the same joints).
    dt : float
    vehicle : str, optional
    """

    def __init__(self, structure, value_sets, dt=1e-3, vehicle=None):
        text, self.layouts = mjcf.generate_batch(structure, value_sets, dt=dt, vehicle=vehicle)
        with control_callback(None):
            self.model = mujoco.MjModel.from_xml_string(text)
        self.dt = dt
        self.adr = [[self.model.sensor(f"{s}_{i}").adr[0] + (2 if s == "body_acc" else 0)
                     for s in SENSORS] for i in range(len(self.layouts))]

    def run(self, z, law="passive", **options):
        """Simulate every car on its road.

        Parameters
        ----------
        z : ndarray, (N, n + 1)
            Each car's road samples at t_k = k dt, m.
        law : str

        Returns
        -------
        ndarray, (N, 4, n)
            Per car: body acceleration, travel, tire load, damper command at t_0 .. t_{n-1}.
        """
        model, lays = self.model, self.layouts
        data = mujoco.MjData(model)
        ctrls = [controllers.for_car(law, lay.car, **options) for lay in lays]
        z = np.asarray(z, dtype=float)
        cb = _BatchControl(lays, ctrls, z, self.dt)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        data.qpos[:] = 0.0
        nj = len(lays[0].joints)
        for i in range(len(lays)):
            data.qpos[i * nj] = z[i, 0]
            data.ctrl[2 * i] = z[i, 0]
        n = z.shape[1] - 1
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(model, spec))
        mujoco.mj_getState(model, data, state, spec)
        with control_callback(cb):
            _, sensordata = rollout.rollout(model, data, state[None], nstep=n)
        sensordata = sensordata[0]
        out = np.empty((len(lays), 4, n))
        for i, adr in enumerate(self.adr):
            out[i, :3] = sensordata[:, adr].T
            out[i, 3] = cb.c_rec[i]
        _check_warnings(data)
        if not np.all(np.isfinite(out)):
            raise NumericalError("MuJoCo simulation produced non-finite values")
        return out


def simulate_batch(structure, value_sets, z, dt, law="passive", vehicle=None, **options):
    """N cars in one model (:class:`BatchModel`), simulated once.

    Returns
    -------
    ndarray, (N, 4, n)
    """
    return BatchModel(structure, value_sets, dt, vehicle).run(z, law, **options)


def _check_warnings(data):
    counts = {mujoco.mjtWarning(i).name: data.warning[i].number
              for i in range(len(data.warning)) if data.warning[i].number}
    if counts:
        raise IsdrefError(f"MuJoCo raised warnings: {counts}")


def linearize(structure, values=None, c=None, eps=1e-6, dt=mjcf.TIMESTEP, vehicle=None):
    """Continuous-time linearization of a strut's generated MuJoCo model
    (see :func:`linearize_model`); the damper is held at `c` (default: its fixed
    value)."""
    model, lay = load(structure, values, dt, vehicle)
    return linearize_model(model, lay.car.c if c is None else c, eps)


def linearize_model(model, c, eps=1e-6):
    """Continuous-time linearization of an MJCF suspension model by central differences.

    The state is [qpos, qvel], the input the tire actuator's ctrl (z_r), the
    damper held at `c` N s/m; outputs are the three sensors (body_acc's vertical
    component). MuJoCo's forward dynamics of these models is linear, so central
    differences are exact up to round-off (~eps_machine |f| / eps).

    Returns
    -------
    A, B, C, D : ndarray
    """
    data = mujoco.MjData(model)
    nq, nv = model.nq, model.nv
    adr = [model.sensor(name).adr[0] + (2 if name == "body_acc" else 0) for name in SENSORS]
    i_tire, i_damper = model.actuator("tire").id, model.actuator("damper").id

    def f(x, u):
        data.qpos[:], data.qvel[:] = x[:nq], x[nq:]
        data.ctrl[i_tire], data.ctrl[i_damper] = u, c
        mujoco.mj_forward(model, data)
        return np.concatenate((data.qvel, data.qacc)), data.sensordata[adr].copy()

    x0 = np.zeros(nq + nv)
    cols = [(np.eye(nq + nv)[i], 0.0) for i in range(nq + nv)] + [(np.zeros(nq + nv), 1.0)]
    J = []
    for dx, du in cols:
        fp, yp = f(x0 + eps * dx, eps * du)
        fm, ym = f(x0 - eps * dx, -eps * du)
        J.append(np.concatenate((fp - fm, yp - ym)) / (2 * eps))
    J = np.array(J).T
    n = nq + nv
    return J[:n, :n], J[:n, n:], J[n:, :n], J[n:, n:]


def simulate(structure, values=None, law="passive", seeds=(0,), duration=100.0, dt=1e-3,
             road=None, warmup=0.0, vehicle=None, **options):
    """The fast engine's :func:`~isdref.engine.simulate` for one parameter set, run
    in MuJoCo: same roads (seeds), same law, same metrics code.

    Returns
    -------
    engine.Result
    """
    from .road import Road, RoadStream
    road = road or Road()
    engine.check_run(duration, dt, warmup)
    n_steps = int(round(duration / dt))
    car = mjcf.layout(structure, values, vehicle=vehicle).car
    ctrl = controllers.for_car(law, car, **options)
    warnings = engine.check_step([car], [ctrl], dt)
    hist = []
    for seed in seeds:
        z = RoadStream(road, dt, np.random.default_rng(int(seed))).take(n_steps, include_start=True)
        hist.append(simulate_path(car.layout, z, dt, law, car.params, vehicle=vehicle,
                                  **options))
    res = engine.result_from_histories(hist, dt, ctrl.cmin, ctrl.cmax, seeds, warmup)
    engine.check_result(res, road)
    res.warnings = warnings
    return res
