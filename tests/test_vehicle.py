"""Half and full cars: descriptions, MJCF models, reductions, the delay, the linear
reference, the two engines."""
import math
import re

import mujoco
import numpy as np
import pytest
from scipy.integrate import quad

from isdref import (crosscheck, engine, linear, quartercar, vehicle, vehiclelinear,
                    vehiclemjcf, vehiclesim)
from isdref.errors import IsdrefError
from isdref.road import Road

ROAD = Road()
EXAMPLES = vehiclemjcf.EXAMPLES
FILES = sorted(vehiclemjcf.MODEL_DIR.glob("*.xml"))


def _nrmse(a, b):
    return float(np.max(np.sqrt(np.mean((a - b) ** 2, axis=1) / np.mean(b**2, axis=1))))


# --- descriptions --------------------------------------------------------------------------

BASE = """
[car]
kind = "full"
ms = 1200.0
Ix = 300.0
Iy = 1800.0
a = 1.2
b = 1.4
track_front = 1.5
track_rear = 1.5
[car.axles.front]
mu = 40.0
kt = 180000.0
strut = "k1 | c"
values = {k1 = 20000.0, c = 1500.0}
[car.axles.rear]
mu = 40.0
kt = 180000.0
strut = "k1 | c"
values = {k1 = 20000.0, c = 1500.0}
"""

BAD = [
    (BASE.replace("Ix = 300.0\n", ""), "missing field 'Ix'"),
    (BASE.replace("Ix = 300.0", "Ix = -300.0"), "Ix must be > 0"),
    (BASE.replace("Iy = 1800.0", "Iy = nan"), "Iy must be > 0"),
    (BASE + "[car.corners.FM]\nmu = 40.0\n", "unknown corner 'FM'"),
    (BASE.replace("[car.axles.rear]", "[car.axles.middle]"), "unknown axle 'middle'"),
    (BASE.replace('kind = "full"', 'kind = "truck"'), "kind must be 'half' or 'full'"),
    (BASE.replace('strut = "k1 | c"', 'strut = "k1 | | c"', 1),
     "corner FL: bad network expression at character 6"),
    (BASE.replace("c = 1500.0}", "c = 1500.0, k9 = 1.0}", 1), "unknown parameter 'k9'"),
    (BASE.replace("Iyy", "").replace("Iy = 1800.0", "Iyy = 1800.0"), "unknown field 'Iyy'"),
    ("[car\n", "not a TOML file"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m for _, m in BAD])
def test_bad_vehicle_files_give_one_clear_message(tmp_path, text, message):
    path = tmp_path / "car.toml"
    path.write_text(text)
    with pytest.raises(IsdrefError, match=re.escape(message)):
        vehicle.load(str(path))


def test_a_good_file_and_per_corner_overrides(tmp_path):
    path = tmp_path / "car.toml"
    path.write_text(BASE + "[car.corners.RR]\nmu = 45.0\n")
    v = vehicle.load(str(path))
    assert [c.name for c in v.corners] == ["FL", "FR", "RL", "RR"]
    assert [c.mu for c in v.corners] == [40.0, 40.0, 40.0, 45.0]
    assert v.corners[0].x == 1.2 and v.corners[3].x == -1.4 and v.corners[1].y == -0.75
    # a controlled damper given without its range is a passive corner: cmin = cmax = c
    assert v.corners[0].values["cmin"] == v.corners[0].values["cmax"] == 1500.0


def test_registered_vehicles_carry_provenance():
    for name in vehicle.names():
        v = vehicle.load(name)
        assert v.source and v.provenance
        for key in ("ms", "Iy", "a", "b"):
            assert key in v.provenance


# --- MJCF --------------------------------------------------------------------------------

def test_every_example_has_a_committed_file():
    assert [p.name for p in FILES] == sorted(vehiclemjcf.example_name(*e) for e in EXAMPLES)


@pytest.mark.parametrize("name, strut", EXAMPLES)
def test_committed_vehicle_equals_generator(name, strut):
    path = vehiclemjcf.MODEL_DIR / vehiclemjcf.example_name(name, strut)
    assert path.read_text() == vehiclemjcf.generate(vehiclemjcf.example(name, strut)), \
        "regenerate with `isdref mjcf --vehicle NAME --write`"


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_vehicle_loads_and_steps_10_s_without_warnings(path, rng):
    # plain MuJoCo, no isdref code: a random road under each wheel (held 10 ms at a
    # time) and the dampers at random commands for 10 s
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    nc = m.nu // 2
    names = [m.actuator(i).name for i in range(m.nu)]
    assert names[0::2] == [f"tire_{n[len('damper_'):]}" for n in names[1::2]]
    for k in range(10_000):
        if k % 10 == 0:
            d.ctrl[0::2] = rng.normal(0.0, 0.01, nc)
            d.ctrl[1::2] = rng.uniform(500.0, 5000.0, nc)
        mujoco.mj_step(m, d)
    assert all(d.warning[i].number == 0 for i in range(len(d.warning)))
    assert np.all(np.isfinite(d.qpos)) and np.abs(d.qpos).max() < 0.5


@pytest.mark.parametrize("name, strut", EXAMPLES)
def test_mujoco_equations_are_the_linear_models_at_large_angles(name, strut, rng):
    # the body's yaw inertia = Iy makes the mass matrix of pitch and roll hinges in series
    # constant: MuJoCo's state derivative equals the realization's at 0.3 rad and 2 rad/s
    # to round-off (it would differ at first order in the angles with Iz != Iy)
    v = vehiclemjcf.example(name, strut)
    lay = vehiclemjcf.layout(v)
    m = mujoco.MjModel.from_xml_string(vehiclemjcf.generate(v))
    d = mujoco.MjData(m)
    c = lay.model.fixed_dampers()
    for _ in range(3):
        q, qd = rng.normal(0, 0.3, m.nq), rng.normal(0, 2.0, m.nv)
        zr = rng.normal(0, 0.01, len(c))
        d.qpos[:], d.qvel[:] = q, qd
        d.ctrl[0::2], d.ctrl[1::2] = zr, c
        mujoco.mj_forward(m, d)
        A, B, _, _ = lay.model.closed(c)
        x = lay.jm.to_state @ np.r_[q, qd]
        ref = A @ x + B @ zr
        got = lay.jm.to_state @ np.r_[qd, d.qacc]
        assert np.max(np.abs(got - ref)) < 1e-12 * np.max(np.abs(ref))


def test_passive_full_car_keeps_its_energy_balance(rng):
    # E(T) - E(0) = work of the actuators - dissipation in the tendon dampers, with E
    # MuJoCo's kinetic + tendon-spring energy plus the tires' spring energy; per-step
    # trapezoidal powers at dt = 2.5e-4 have relative error ~(w dt)^2 / 12 with w ~ 70
    # rad/s (wheel hop): 2.5e-5; tolerance 2e-4 of the work done
    v = vehiclemjcf.example("wang2024_full", "S4")
    m = mujoco.MjModel.from_xml_string(vehiclemjcf.generate(v, dt=2.5e-4))
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    nc, n = 4, 8000
    kt = np.array([c.kt for c in v.corners])
    z = np.array([Road().sample(n, 2.5e-4, rng) for _ in range(nc)]).T   # (n + 1, nc)
    c = np.array([cr.values["c"] for cr in v.corners])
    zu_idx = [m.jnt_qposadr[m.joint(f"zu_{cr.name}").id] for cr in v.corners]
    lay = vehiclemjcf.layout(v, 2.5e-4)
    J = np.array([vehiclemjcf.travel_coefficients(lay, i) for i in range(nc)])   # fixed tendons
    energy, zu, tv = np.empty(n + 1), np.empty((n + 1, nc)), np.empty((n + 1, nc))
    dt = m.opt.timestep

    def road(model, data):
        u = data.time / dt
        k = min(int(np.floor(u + 1e-9)), n - 1)
        data.ctrl[0::2] = z[k] + (u - k) * (z[k + 1] - z[k])

    d.qpos[zu_idx] = z[0]
    with crosscheck.mjengine.control_callback(road):
        for k in range(n + 1):
            d.ctrl[1::2] = c
            zu[k], tv[k] = d.qpos[zu_idx], J @ d.qvel           # the state at t_k
            mujoco.mj_step(m, d)                      # energy of the state at t_k
            energy[k] = d.energy.sum() + 0.5 * np.sum(kt * (zu[k] - z[k]) ** 2)
    assert all(d.warning[i].number == 0 for i in range(len(d.warning)))
    force = kt * (z - zu)                             # tire forces on the wheels
    work = np.sum(np.diff(z, axis=0) / dt * 0.5 * (force[:-1] + force[1:])) * dt
    dissipated = np.sum(c * 0.5 * (tv[:-1] ** 2 + tv[1:] ** 2)) * dt
    assert energy[n] - energy[0] + dissipated - work == pytest.approx(0.0, abs=2e-4 * abs(work))


# --- reductions ----------------------------------------------------------------------------

@pytest.mark.parametrize("strut, law", [("S0", "passive"), ("S4", "pdd")])
def test_full_car_on_identical_tracks_is_the_half_car(strut, law):
    # same corners, twice the body mass and inertias, one track under both sides: every
    # corner of the full car equals its half-car corner to round-off (RK4 of the same
    # equations in another state order: 1e-10 of the signal)
    full = vehicle.build(vehicle.load("wang2024_full").with_strut(strut))
    half = vehicle.build(vehicle.load("wang2024_half").with_strut(strut))
    su_f, su_h = (vehiclesim.setup(m, law, ROAD.speed) for m in (full, half))
    path = vehiclesim.road_paths(half, ROAD, 5000, 1e-3, 7)
    y_f = vehiclesim.simulate(su_f, np.vstack([path, path])).outputs()
    y_h = vehiclesim.simulate(su_h, path).outputs()
    names_f, names_h = full.output_names(), half.output_names()
    for side in ("L", "R"):
        for q in ("body_acc", "travel", "tire_load"):
            for axle in ("F", "R"):
                a = y_f[names_f.index(f"{q}_{axle}{side}")]
                b = y_h[names_h.index(f"{q}_{axle}")]
                assert np.sqrt(np.mean((a - b) ** 2) / np.mean(b**2)) < 1e-10
    assert np.max(np.abs(y_f[names_f.index("roll_acc")])) < 1e-10


@pytest.mark.parametrize("strut, law", [("S0", "passive"), ("S4", "pdd"), ("S1", "pdd")])
def test_decoupled_half_car_is_the_quarter_car(strut, law):
    # wang2024_half has Iy = ms a b and a = b: its front corner is the paper's quarter car
    # (ms / 2 = 320 kg), whose fast engine (an independent code path: generated kernel,
    # other state order) must agree to round-off on the same road, the law included
    half = vehicle.build(vehicle.load("wang2024_half").with_strut(strut))
    su = vehiclesim.setup(half, law, ROAD.speed)
    path = vehiclesim.road_paths(half, ROAD, 4000, 1e-3, 3)
    y = vehiclesim.simulate(su, path).outputs()
    z = path[:, su.pre:]
    q = engine.simulate(strut, None, law, [0], 4.0, 1e-3, road_paths=z,
                        record_every=1).history[0, 0, :3]
    names = half.output_names()
    mine = y[[names.index(f"{k}_F") for k in ("body_acc", "travel", "tire_load")]]
    assert _nrmse(mine, q) < 1e-9


@pytest.mark.parametrize("name, rel", [("S3", 1e-11), ("S4", 1e-9)])
def test_linear_reference_reduces_to_the_quarter_car_and_the_half_car(name, rel):
    # closed-form RMS: decoupled half car = quarter car (Lyapunov of eq. 1), full car on
    # identical tracks = half car, to round-off. S4's 0.17 Hz mode carries 6e-10 of the
    # working space's variance: every car drops it as hidden, each within 1e-9 of the
    # full solution, but in its own coordinates (road-relative for the quarter car,
    # absolute for the vehicles), so the quarter and half cars differ by 9e-11 there
    qc = quartercar.build(name)
    J = linear.stationary_rms(qc, qc.c, ROAD)
    half = vehicle.build(vehicle.load("wang2024_half").with_strut(name))
    full = vehicle.build(vehicle.load("wang2024_full").with_strut(name))
    h = vehiclelinear.rms(half, half.fixed_dampers(), ROAD, "identical")
    f = vehiclelinear.rms(full, full.fixed_dampers(), ROAD, "identical")
    for k, j in (("body_acc", "J1"), ("travel", "J2"), ("tire_load", "J3")):
        assert h[f"{k}_F"] == pytest.approx(J[j], rel=rel)
        assert h[f"{k}_R"] == pytest.approx(J[j], rel=rel)
        for corner in ("FL", "FR", "RL", "RR"):
            assert f[f"{k}_{corner}"] == pytest.approx(h[f"{k}_{corner[0]}"], rel=1e-11)
    for k in ("heave_acc", "pitch_acc", "seat_acc", "seat_wk", "pitch_we"):
        assert f[k] == pytest.approx(h[k], rel=1e-10)
    assert f["roll_acc"] < 1e-7 * f["pitch_acc"]


# --- the delay and the tracks -------------------------------------------------------------

@pytest.mark.parametrize("speed", [20.0, 17.3])
def test_rear_wheels_see_the_front_track_exactly_delayed(speed):
    # the input recorded under each rear wheel equals the front track's piecewise-linear
    # path at t - (a + b) / u: to round-off for an integer (20 m/s: 130 steps) and a
    # fractional (17.3 m/s) delay
    rd = Road(speed=speed)
    model = vehicle.build("wang2024_full")
    su = vehiclesim.setup(model, "passive", speed)
    paths = vehiclesim.road_paths(model, rd, 2000, 1e-3, 5, "independent")
    run = vehiclesim.simulate(su, paths)
    t = np.arange(2000) * 1e-3
    tau = model.vehicle.wheelbase / speed
    grid = (np.arange(paths.shape[1]) - su.pre) * 1e-3
    for i, c in enumerate(model.vehicle.corners):
        want = np.interp(t - (tau if c.rear else 0.0), grid, paths[c.track])
        assert np.max(np.abs(run.zr[:, i] - want)) < 1e-15 * 1e3
    if speed == 20.0:
        k = int(round(tau / 1e-3))
        np.testing.assert_array_equal(run.zr[k:, 2], run.zr[:-k, 0])


def test_correlated_tracks_have_the_stated_coherence():
    # the track filter's stationary covariance: each track is the road of eq. 14
    # (variance g^2 / 2 omega_c), and their covariance is int gamma G df
    from scipy.linalg import solve_continuous_lyapunov
    track = 1.5
    A, B, C = vehicle.track_filters(ROAD, track)
    P = C @ solve_continuous_lyapunov(A, -B @ B.T) @ C.T
    assert P[0, 0] == pytest.approx(ROAD.variance, rel=1e-12)
    assert P[1, 1] == pytest.approx(ROAD.variance, rel=1e-12)
    cov = quad(lambda f: vehicle.coherence(ROAD, track, f) * ROAD.psd(f), 0, np.inf,
               epsabs=0, epsrel=1e-12)[0]
    assert P[0, 1] == pytest.approx(cov, rel=1e-9)
    assert vehicle.coherence(ROAD, track, ROAD.speed * vehicle.OMEGA_P / track
                             / (2 * math.pi)) == pytest.approx(0.5)


def test_the_compiled_track_recursion_is_the_state_space_recursion():
    # vehicle._track_recursion (numba) against the recursion written with numpy: they sum
    # in different orders, so they agree to round-off, not bit for bit
    rng = np.random.default_rng(7)
    F, C = rng.normal(size=(4, 4)) * 0.4, rng.normal(size=(2, 4))
    x0, noise = rng.normal(size=4), rng.normal(size=(500, 4))
    out, start = np.empty((2, 501)), x0.copy()
    vehicle._track_recursion(F, C, x0, noise, out)
    assert np.array_equal(x0, start)                   # the caller's state is left alone
    want, x = np.empty((2, 501)), x0.copy()
    for k in range(501):
        want[:, k] = C @ x
        if k < 500:
            x = F @ x + noise[k]
    assert np.max(np.abs(out - want)) <= 1e-13 * np.max(np.abs(want))


def test_bump_is_the_half_cosine():
    z = vehicle.bump(3000, 1e-3, 10.0, 2, pre=0, height=0.08, length=4.0, start=1.0)
    assert z.shape == (2, 3001) and np.all(z[0] == z[1])
    assert z[0, 1000] == 0.0 and z[0, 1200] == pytest.approx(0.08) and z[0, 1401] == 0.0


def test_white_velocity_road_is_refused_for_a_vehicle():
    with pytest.raises(IsdrefError, match="filtered road"):
        vehiclelinear.rms(vehicle.build("wang2024_full"), np.full(4, 1000.0),
                          Road(kind="white-velocity"))


# --- linear reference and engines -----------------------------------------------------------

@pytest.mark.parametrize("name, tracks", [("bmw320i_full", "correlated"),
                                          ("wang2024_full", "independent")])
def test_closed_form_rms_equals_the_delay_exact_quadrature(name, tracks):
    # two evaluations of the same integral: expm(A tau) with a Lyapunov solution, and
    # adaptive quadrature with e^{-j omega tau}; tolerance: the quadrature's 1e-8 on
    # every variance (measured agreement 1e-12 - 4e-10)
    model = vehicle.build(name)
    c = model.fixed_dampers()
    a = vehiclelinear.rms(model, c, ROAD, tracks)
    b = vehiclelinear.rms_spectral(model, c, ROAD, tracks)
    assert set(a) == set(b)
    for k in a:
        assert b[k] == pytest.approx(a[k], rel=1e-7, abs=1e-12)


@pytest.mark.parametrize("speed", [10.0, 25.0])
def test_delay_against_the_quarter_cars_autocovariance(speed):
    # the decoupled half car is two quarter cars, the rear one seeing the front one's road
    # tau later, so its pitch acceleration (a_R - a_F) / (a + b) has variance
    # 2 (R(0) - R(tau)) / (a + b)^2 and its heave (a_F + a_R) / 2 has (R(0) + R(tau)) / 2,
    # with R the quarter car's body-acceleration autocovariance C e^{A tau} P C^T from
    # its own Lyapunov solution: an independent closed form of the delay
    from scipy.linalg import expm, solve_continuous_lyapunov
    rd = Road(speed=speed)
    qc = quartercar.build("S4")
    Aw, Bw, Cw = linear.noise_system(qc, qc.c, rd)
    P = solve_continuous_lyapunov(Aw, -Bw @ Bw.T)
    half = vehicle.build(vehicle.load("wang2024_half").with_strut("S4"))
    tau = half.vehicle.wheelbase / speed
    R0, Rt = (float(Cw[0] @ M @ P @ Cw[0]) for M in (np.eye(len(P)), expm(Aw * tau)))
    r = vehiclelinear.rms(half, half.fixed_dampers(), rd, "identical")
    L = half.vehicle.wheelbase
    assert r["pitch_acc"] ** 2 == pytest.approx(2 * (R0 - Rt) / L**2, rel=1e-10)
    assert r["heave_acc"] ** 2 == pytest.approx((R0 + Rt) / 2, rel=1e-10)


@pytest.mark.parametrize("name, strut, law", [("wang2024_full", "S4", "pdd"),
                                              ("bmw320i_half", None, "passive")])
def test_vehicle_crosscheck(name, strut, law):
    # the checks of `isdref crosscheck --vehicle` on a 3 s road (thresholds justified in
    # isdref.crosscheck)
    model = vehicle.build(vehiclemjcf.example(name, strut))
    res = crosscheck.check_vehicle(model, law=law, duration=3.0)
    failed = {k: v["error"] for k, v in res.items() if not v.get("pass", True)}
    assert not failed
    assert 0 < res["sensors_vs_small_angle"]["error"] < 1e-3


def test_vehicle_with_a_damper_inside_its_struts():
    # first-order junctions at every corner: MuJoCo carries parasitic inertances and
    # matches the fast path of what it integrates to round-off; their cost is measured
    v = vehicle.load("wang2024_half").with_strut(
        "k1 | c | (k2 + c2)", {"k1": 22000.0, "c": 1000.0, "k2": 8000.0, "c2": 1500.0})
    res = crosscheck.check_vehicle(vehicle.build(v), law="passive", duration=1.0)
    assert all(r.get("pass", True) for r in res.values())
    assert 0 < res["parasitic_cost"]["error"] < 5e-3


def test_same_seed_same_numbers():
    model = vehicle.build(vehiclemjcf.example("wang2024_full", "S4"))
    su = vehiclesim.setup(model, "pdd", ROAD.speed)
    runs = [vehiclesim.metrics(vehiclesim.simulate(su, vehiclesim.road_paths(
        model, ROAD, 3000, 1e-3, 11)), 1.0) for _ in range(2)]
    assert runs[0] == runs[1]


@pytest.mark.parametrize("strut, s1_loop", [("S4", "exact"), ("S1", "exact"),
                                             ("S1", "lagged")])
def test_generated_kernel_commands_are_the_corner_law_function(strut, s1_loop):
    # the fast engine's generated kernel writes every corner's law as straight-line code;
    # MuJoCo's callback calls vehiclesim.corner_commands. With the law once per step, the
    # command recorded at step k is corner_commands on the recorded state and inputs with
    # the commands of step k - 1: equal bit for bit (S1: an inerter couples body and wheel
    # directly, so each corner's own force is solved exactly or taken at its last command)
    model = vehicle.build(vehiclemjcf.example("wang2024_full", strut))
    su = vehiclesim.setup(model, "pdd", ROAD.speed, update="step", s1_loop=s1_loop)
    run = vehiclesim.simulate(su, vehiclesim.road_paths(model, ROAD, 600, 1e-3, 4))
    c, v = np.empty(model.nc), np.empty(model.nc)
    law = vehiclesim.controllers.LAWS.index("pdd")
    switching = 0
    for k in range(1, 600):
        vehiclesim.corner_commands(su.Cm, su.Dm, run.x[k], run.zr[k], run.c[k - 1], law, su.cp,
                                   s1_loop == "lagged", c, v)
        assert np.array_equal(c, run.c[k]), k
        switching += np.any(run.c[k] != run.c[k - 1])
    assert switching > 100                     # the law acts: the check is not vacuous


def test_a_vehicle_batch_gives_every_run_as_alone():
    # parameter sets x seeds in one call of the generated kernel, over threads: each run
    # equals the same run alone, bit for bit
    import dataclasses
    model = vehicle.build(vehiclemjcf.example("wang2024_half", "S4"))
    su = vehiclesim.setup(model, "pdd", ROAD.speed)
    soft = dataclasses.replace(su, cp=su.cp * np.array([1.0, 0.5, 1, 1, 1, 1, 1]))
    paths = [vehiclesim.road_paths(model, ROAD, 1500, 1e-3, s) for s in (1, 2)]
    setups = [su, su, soft, soft]
    batch = vehiclesim.simulate_batch(setups, paths + paths)
    for run, s, p in zip(batch, setups, paths + paths):
        alone = vehiclesim.simulate(s, p)
        assert np.array_equal(run.x, alone.x) and np.array_equal(run.c, alone.c)
    assert not np.array_equal(batch[0].x, batch[2].x)     # the values reach the kernel
    with pytest.raises(IsdrefError, match="at least one"):
        vehiclesim.simulate_batch([], [])
    with pytest.raises(IsdrefError, match="finite and of one shape"):
        vehiclesim.simulate_batch([su, su], [paths[0], paths[0][:, :-1]])
    with pytest.raises(IsdrefError, match="finite and of one shape"):
        vehiclesim.simulate_batch([su], [np.full_like(paths[0], np.nan)])
    with pytest.raises(IsdrefError, match="one structure"):
        vehiclesim.simulate_batch([su, vehiclesim.setup(model, "skyhook", ROAD.speed)],
                                  paths)


@pytest.mark.skipif(not vehiclesim.mjengine.native_available(),
                    reason="this MuJoCo build's mjData offsets were not found")
def test_mujoco_vehicle_native_callback_is_the_python_one_on_several_threads():
    # the compiled control callback runs the same _control as the Python route, on the
    # work array the rollout's userdata points at: the same bits, one rollout per thread
    # as alone
    model = vehicle.build(vehiclemjcf.example("wang2024_half", "S4"))
    mj = vehiclesim.MujocoVehicle(vehiclesim.setup(model, "pdd", ROAD.speed))
    paths = [vehiclesim.road_paths(model, ROAD, 800, 1e-3, s) for s in (3, 4)]
    python = mj.run(paths[0], native=False)
    native = mj.run(paths[0], native=True)
    assert np.array_equal(python.x, native.x) and np.array_equal(python.c, native.c)
    both = mj.run_many(paths, threads=2)
    assert np.array_equal(both[0].x, native.x)
    assert np.array_equal(both[1].x, mj.run(paths[1], native=False).x)
    assert not np.array_equal(both[0].x, both[1].x)
    with pytest.raises(IsdrefError, match="native"):
        mj.run_many(paths, native=False, threads=2)
    for bad in (0, 1.5, True):
        with pytest.raises(IsdrefError, match="positive integer"):
            mj.run_many(paths, threads=bad)


def test_a_step_beyond_rk4_accuracy_is_refused():
    with pytest.raises(IsdrefError, match="step"):
        vehiclesim.setup(vehicle.build("wang2024_full"), "passive", 20.0, dt=0.02)


@pytest.mark.slow
def test_monte_carlo_rms_matches_the_linear_reference():
    # fast path, passive S4 full car on correlated tracks, 12 seeds x 120 s: the mean
    # square of every output within 4 standard errors of the closed form (a dropped delay,
    # a wrong coherence or a wrong ISO filter state moves at least one by more)
    model = vehicle.build(vehiclemjcf.example("wang2024_full", "S4"))
    c = model.fixed_dampers()
    ref = vehiclelinear.rms(model, c, ROAD, "correlated")
    su = vehiclesim.setup(model, "passive", ROAD.speed)
    samples = []
    for seed in range(12):
        m = vehiclesim.metrics(vehiclesim.simulate(su, vehiclesim.road_paths(
            model, ROAD, 125_000, 1e-3, seed, "correlated")), 5.0)
        samples.append({**m["rms"], **{k: v["rms"] for k, v in m["iso2631"].items()}})
    for k in ref:
        ms = np.array([s[k] ** 2 for s in samples])
        se = ms.std(ddof=1) / math.sqrt(len(ms))
        assert abs(ms.mean() - ref[k] ** 2) < 4 * se + 1e-12, k


# --- command line -------------------------------------------------------------------------

def _cli(*args):
    import contextlib
    import io
    from types import SimpleNamespace
    from isdref import cli
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(list(args))
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def test_cli_vehicle_full_json():
    import json
    out = _cli("vehicle", "full", "S4", "--duration", "8", "--seeds", "2", "--json")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["controller"] == "pdd" and set(res["corners"]) == {"FL", "FR", "RL", "RR"}
    assert set(res["corners"]["FL"]) == {"J1", "J2", "J3"} and "se" in res["corners"]["FL"]["J1"]
    assert {"heave_acc", "pitch_acc", "roll_acc", "seat_acc"} == set(res["body"])
    assert {"seat_wk", "pitch_we", "roll_we"} == set(res["iso2631"])
    assert set(res["iso2631"]["seat_wk"]) == {"rms", "vdv"}
    assert res["linear_fixed_dampers"]["rms"]["seat_wk"] > 0


def test_cli_bad_vehicle_file_is_one_line_and_exit_2(tmp_path):
    path = tmp_path / "car.toml"
    path.write_text(BASE.replace("Ix = 300.0", "Ix = -300.0"))
    out = _cli("vehicle", "full", "--vehicle", str(path))
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.strip().splitlines() == [
        "isdref: error: vehicle car: Ix must be > 0, got -300.0"]
    out = _cli("vehicle", "half", "--vehicle", str(path))
    assert out.returncode == 2 and "a full car, not a half car" not in out.stderr \
        and "Ix must be > 0" in out.stderr


def test_cli_mjcf_vehicle_prints_the_committed_model():
    out = _cli("mjcf", "--vehicle", "full", "S4")
    assert out.returncode == 0
    assert out.stdout == (vehiclemjcf.MODEL_DIR / "wang2024_full_s4.xml").read_text()


def test_cli_crosscheck_vehicle():
    out = _cli("crosscheck", "--vehicle", "half", "--duration", "2")
    assert out.returncode == 0, out.stderr
    assert "mujoco_vs_fast_pdd" in out.stdout and "FAIL" not in out.stdout


def test_cli_inspect_names_a_vehicle_model_for_what_it_is():
    out = _cli("inspect", str(vehiclemjcf.MODEL_DIR / "wang2024_full.xml"))
    assert out.returncode == 2 and "a half or full car" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("n", [22, 30])
def test_a_mode_below_the_solvers_round_off_is_decided_alike_on_every_car(n):
    # the ladder k1 | c | (k2 + (k3 | ... b)) of issue 26: its mode's damping ratio (5e-12
    # at 22 stages) is below the eigen-solver's round-off, kept there and hidden at 30;
    # the half car decides as the quarter car does (one rule, linear.settle) and agrees
    # with it to the 1e-9 that a kept mode this light or a dropped one may cost
    e = "b"
    for i in range(n, 0, -1):
        e = f"(k{i + 1}{' + ' if i % 2 else ' | '}{e})"
    expr, vals = "k1 | c | " + e, {**{f"k{i}": 22000.0 for i in range(1, n + 2)},
                                   "b": 100.0, "c": 1000.0}
    qc = quartercar.build(expr, vals)
    J = linear.stationary_rms(qc, qc.c, ROAD)
    half = vehicle.build(vehicle.load("wang2024_half").with_strut(expr, vals, "c"))
    h = vehiclelinear.rms(half, half.fixed_dampers(), ROAD, "identical")
    for k, j in (("body_acc", "J1"), ("travel", "J2"), ("tire_load", "J3")):
        assert h[f"{k}_F"] == pytest.approx(J[j], rel=1e-9)
