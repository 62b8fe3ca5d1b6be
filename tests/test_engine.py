"""Time-domain engine against the linear reference and its own invariants."""
import numpy as np
import pytest

from isdref import engine, linear, quartercar
from isdref.errors import IsdrefError, NumericalError
from isdref.road import Road

NAMES = ["S0", "S1", "S2", "S3", "S4"]


def test_passive_long_runs_match_lyapunov():
    # 16 seeds x 400 s of S0 after a 5 s warm-up. The standard error of J from
    # T = 6400 s of data is computed exactly from the Lyapunov solution
    # (linear.rms_standard_error); 4 standard errors bound the Monte Carlo noise,
    # and the RK4 bias at dt = 1e-3 (~1e-6 relative) is negligible beside it.
    car, road = quartercar.build("S0"), Road()
    exact = linear.stationary_rms(car, 1000.0, road)
    res = engine.simulate("S0", law="passive", seeds=range(16), duration=405.0, warmup=5.0)
    J = res.J[0] ** 2                                   # pool mean squares over seeds
    se = linear.rms_standard_error(car, 1000.0, road, 16 * 400.0)
    for i, key in enumerate(("J1", "J2", "J3")):
        assert np.sqrt(J[:, i].mean()) == pytest.approx(exact[key], abs=4 * se[key])


@pytest.mark.parametrize("name", NAMES)
def test_rk4_matches_exact_linear_path(name):
    # Passive runs against the exact first-order-hold solution for the road of
    # seed 11 drawn independently here (so every structure sees the seed's road:
    # common random numbers): RK4's local error O(dt^5) gives NRMSE ~5e-7 at
    # dt = 1e-3 over 20 s; 5e-6 leaves a factor 10.
    road, dt = Road(), 1e-3
    z = road.sample(20_000, dt, np.random.default_rng(11))
    car = quartercar.build(name)
    exact = linear.path_response(car, 1000.0, z, dt)
    res = engine.simulate(name, {"c": 1000.0}, "passive", [11], 20.0, dt, record_every=1)
    sim = res.history[0, 0, :3]
    nrmse = np.sqrt(np.mean((sim - exact) ** 2, axis=1) / np.mean(exact**2, axis=1))
    assert np.all(nrmse < 5e-6)


@pytest.mark.parametrize("name", NAMES)
def test_pdd_with_equal_bounds_is_passive(name):
    # cmin = cmax = c: every case of eq. 12 returns c exactly, so PDD and the
    # passive law take identical steps (bit for bit).
    p = {"c": 1000.0, "cmin": 1000.0, "cmax": 1000.0}
    a = engine.simulate(name, p, "pdd", [4, 5], 10.0)
    b = engine.simulate(name, p, "passive", [4, 5], 10.0)
    np.testing.assert_array_equal(a.J, b.J)


@pytest.mark.parametrize("law", ["pdd", "skyhook", "groundhook", "add", "sh-add"])
def test_command_stays_in_range(law):
    for name in ("S1", "S4"):
        res = engine.simulate(name, None, law, [2], 5.0, record_every=1)
        p = quartercar.build(name).params
        c = res.history[0, 0, 3]
        assert np.all((c >= p["cmin"]) & (c <= p["cmax"]))


def test_same_seed_is_bit_identical_and_batch_independent():
    a = engine.simulate("S3", None, "pdd", [5], 10.0)
    b = engine.simulate("S3", None, "pdd", [5], 10.0)
    c = engine.simulate("S3", [{}, {"b": 1000.0}], "pdd", [3, 5, 7], 10.0)
    np.testing.assert_array_equal(a.J, b.J)
    np.testing.assert_array_equal(a.J[0, 0], c.J[0, 1])
    assert not np.array_equal(c.J[0, 1], c.J[1, 1])


def _fine_from_coarse(z):
    """Insert midpoints: the same piecewise-linear road on a grid of dt/2."""
    fine = np.empty(2 * len(z) - 1)
    fine[::2], fine[1::2] = z, 0.5 * (z[:-1] + z[1:])
    return fine


@pytest.mark.parametrize("name, law, update, order, tol", [
    ("S0", "passive", "stage", 3.5, 1e-6),
    ("S4", "pdd", "stage", 1.7, 5e-3),
    ("S1", "pdd", "stage", 1.7, 5e-3),
    ("S4", "pdd", "step", 0.8, 1e-1),
])
def test_dt_convergence(name, law, update, order, tol):
    # The same continuous road (piecewise linear on the coarse grid) at dt, dt/2
    # and dt/4, compared at the common sample times. Passive RK4 is 4th order;
    # PDD's clip makes the right-hand side non-smooth: 2nd order when the law is
    # evaluated per stage, 1st when it is held per step. Measured at dt = 1e-3
    # (NRMSE of dt vs dt/2): passive 5e-8, PDD stage 7e-4, PDD step 1.5e-2;
    # `tol` leaves a factor ~7-20, `order` is the observed order minus ~0.3.
    dt, T = 1e-3, 20.0
    z = Road().sample(int(T / dt), dt, np.random.default_rng(3))
    hist = []
    for level in range(3):
        res = engine.simulate(name, None, law, [0], T, dt / 2**level, road_paths=z[None],
                              record_every=2**level, update=update)
        hist.append(res.history[0, 0, :3])
        z = _fine_from_coarse(z)
    d = [np.sqrt(np.mean((hist[i] - hist[i + 1]) ** 2, axis=1) / np.mean(hist[2] ** 2, axis=1))
         for i in range(2)]
    assert np.all(d[0] < tol)
    assert np.all(np.log2(d[0] / d[1]) > order)


def test_s2_rms_grows_with_duration():
    # Table 2's S2 at c = 1000 has a 3.59 Hz mode with damping ratio 6.8e-7 (time
    # constant ~6.5e4 s): J1 keeps growing with the run length, far from its
    # Lyapunov value, and the second half of each run is rougher than the first.
    car = quartercar.build("S2")
    exact = linear.stationary_rms(car, 1000.0, Road())["J1"]
    J1 = [engine.simulate("S2", None, "passive", range(8), T).J[0, :, 0].mean()
          for T in (25.0, 100.0, 400.0)]
    assert J1[0] < J1[1] < J1[2] < exact / 5
    res = engine.simulate("S2", None, "passive", range(8), 400.0)
    assert res.growth.mean() > 1.2


def test_unstable_step_is_refused_before_the_run():
    # an absurd dt makes explicit RK4 unstable (wheel hop at 10.9 Hz): refused with
    # the bound, before any step is taken (see test_guards for the bounds)
    with pytest.raises(NumericalError, match="stability bound"):
        engine.simulate("S0", None, "passive", [0], 50.0, dt=0.05)


@pytest.mark.parametrize("kwargs", [dict(duration=-1.0), dict(dt=float("nan")),
                                    dict(warmup=200.0), dict(seeds=[]),
                                    dict(road_paths=np.zeros((1, 5)))])
def test_bad_run_arguments(kwargs):
    args = dict(structure="S0", law="passive", seeds=[0], duration=100.0) | kwargs
    with pytest.raises(IsdrefError):
        engine.simulate(**args)


def test_controller_statistics():
    res = engine.simulate("S4", None, "pdd", [0, 1], 20.0)
    total = res.frac_min + res.frac_mid + res.frac_max
    np.testing.assert_allclose(total, 1.0, rtol=1e-12)
    assert np.all(res.switches_per_s > 0) and np.all(res.jerk_rms > 0)
    passive = engine.simulate("S4", {"cmin": 1000.0, "cmax": 1000.0}, "passive", [0], 20.0)
    assert passive.switches_per_s[0, 0] == 0.0


def _simulate_into(queue):
    queue.put(engine.simulate("S4", None, "pdd", [3, 4], 2.0).J)


def test_a_forked_process_simulates_like_its_parent():
    # The engine's thread pool is per process: a pool inherited through fork has no
    # threads, and a child that used it waited forever (found by the mutation run,
    # whose mutants are forked). The child must finish and give the parent's bits.
    import multiprocessing
    parent = engine.simulate("S4", None, "pdd", [3, 4], 2.0).J
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_simulate_into, args=(queue,))
    child.start()
    try:
        J = queue.get(timeout=60)      # a 2 s run takes well under a second once compiled
    finally:
        child.join(5)
        child.kill()
    np.testing.assert_array_equal(J, parent)
