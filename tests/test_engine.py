"""Time-domain engine against the linear reference and its own invariants."""
import numpy as np
import pytest

from isdref import controllers, engine, kernelgen, linear, quartercar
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
        J = queue.get()                # a hang is the per-test timeout's to catch
    finally:
        child.join(5)
        child.kill()
    np.testing.assert_array_equal(J, parent)


def _history(acc, travel, tire, command):
    return np.array([acc, travel, tire, command], dtype=float)


def test_result_from_histories_by_hand():
    # Histories built by hand so that every metric is known in closed form. dt = 0.25 s
    # and warmup = 1 s leave out the first 4 samples (values far off, which would show);
    # the 8 measured samples split 4 + 4 at the half. Seed 7: body acceleration 1 then 2
    # (J1 = sqrt((4 + 16) / 8), growth = 2 / 1, one jump of 1 / dt over 7 differences),
    # travel 0.01, tire load +-300 N, damper at cmin 3, between 3, at cmax 2 of 8 samples
    # with 4 regime changes over 7 intervals. Seed 9: a constant run (growth 1, no jerk).
    dt, cmin, cmax = 0.25, 500.0, 3000.0
    mid = 0.5 * (cmin + cmax)
    h7 = _history([100.0] * 4 + [1.0] * 4 + [2.0] * 4, [5.0] * 4 + [0.01] * 8,
                  [1e4] * 4 + [300.0, -300.0] * 4,
                  [cmax] * 4 + [cmin, cmin, mid, cmax, cmax, cmin, mid, mid])
    h9 = _history([-7.0] * 4 + [3.0] * 8, [0.0] * 4 + [-0.02] * 8, [0.0] * 4 + [50.0] * 8,
                  [cmin] * 12)
    res = engine.result_from_histories([h7, h9], dt, cmin, cmax, (7, 9), warmup=1.0)
    # exact up to the rounding of a few sums and square roots: 1e-14 relative
    close = dict(rtol=1e-14, atol=0.0)
    np.testing.assert_allclose(res.J, [[[np.sqrt(2.5), 0.01, 300.0], [3.0, 0.02, 50.0]]],
                               **close)
    np.testing.assert_allclose(res.growth, [[2.0, 1.0]], **close)
    np.testing.assert_allclose(res.jerk_rms, [[np.sqrt((1.0 / dt) ** 2 / 7), 0.0]], **close)
    np.testing.assert_allclose(res.frac_min, [[3 / 8, 1.0]], **close)
    np.testing.assert_allclose(res.frac_mid, [[3 / 8, 0.0]], **close)
    np.testing.assert_allclose(res.frac_max, [[2 / 8, 0.0]], **close)
    np.testing.assert_allclose(res.switches_per_s, [[4 / (7 * dt), 0.0]], **close)
    assert res.seeds == [7, 9] and isinstance(res.seeds, list)
    assert res.failed == [] and res.warnings == []
    assert res.t is None and res.history is None


def test_result_from_histories_default_warmup_is_zero():
    # Without a warmup every sample counts: 12 samples, 6 + 6 at the half, so
    # J1^2 = (4 * 100^2 + 4 * 1 + 4 * 4) / 12 and growth^2 = (2 * 1 + 4 * 4) / (4 * 100^2 + 2)
    # (first half: four 100s and two 1s).
    h = _history([100.0] * 4 + [1.0] * 4 + [2.0] * 4, [0.01] * 12, [300.0] * 12, [0.0] * 12)
    res = engine.result_from_histories([h], 0.25, 0.0, 1000.0, [0])
    np.testing.assert_allclose(res.J[0, 0], [np.sqrt(40020 / 12), 0.01, 300.0], rtol=1e-14)
    assert res.growth[0, 0] == pytest.approx(np.sqrt(18 / 40002), rel=1e-14)
    assert res.frac_min[0, 0] == 1.0


def _hand_result(J, growth, warnings=()):
    """A Result for P = 1 with given J (S, 3) and growth (S,); damper statistics are set
    per seed to distinct values whose means are known."""
    S = len(J)
    ramp = np.arange(1.0, S + 1)[None]                   # 1, 2, ..., S: mean (S + 1) / 2
    return engine.Result(np.asarray(J, dtype=float)[None], 0.1 * ramp, 0.2 * ramp,
                         0.3 * ramp, 4.0 * ramp, 5.0 * ramp, np.asarray(growth)[None],
                         [], list(range(S)), warnings=list(warnings),
                         frac_liftoff=0.6 * ramp, frac_on_stops=0.2 * ramp,
                         beyond_stroke=0.01 * ramp)


def test_summarize_two_runs_by_hand():
    # Two seeds: percentiles interpolate linearly between the two values
    # (p-th percentile = a + p (b - a)), the sample standard deviation (ddof = 1) of
    # two values is |b - a| / sqrt(2). Growth exactly at GROWTH_FLAG is not flagged.
    res = _hand_result([[1.0, 0.01, 100.0], [3.0, 0.03, 300.0]], [1.5, 1.5], ["step note"])
    out = engine.summarize(res)
    assert set(out) == {"J1", "J2", "J3", "band", "std", "controller_stats", "growth",
                        "warnings", "frac_liftoff", "frac_on_stops", "beyond_stroke"}
    assert out["frac_liftoff"] == pytest.approx(0.9, rel=1e-12)
    assert out["frac_on_stops"] == pytest.approx(0.3, rel=1e-12)
    assert out["beyond_stroke"] == pytest.approx(0.02, rel=1e-12)     # the deeper seed
    # means, percentiles and std of two values: exact but for rounding, 1e-12 relative
    for key, (a, b) in {"J1": (1.0, 3.0), "J2": (0.01, 0.03), "J3": (100.0, 300.0)}.items():
        assert out[key] == pytest.approx((a + b) / 2, rel=1e-12)
        assert out["band"][key] == pytest.approx([a + 0.05 * (b - a), a + 0.95 * (b - a)],
                                                 rel=1e-12)
        assert out["std"][key] == pytest.approx((b - a) / np.sqrt(2), rel=1e-12)
    assert set(out["band"]) == set(out["std"]) == {"J1", "J2", "J3"}
    assert out["controller_stats"] == pytest.approx(
        {"frac_at_cmin": 0.15, "frac_between": 0.3, "frac_at_cmax": 0.45,
         "switches_per_s": 6.0, "jerk_rms": 7.5}, rel=1e-12)
    assert engine.GROWTH_FLAG == 1.5
    assert out["growth"] == 1.5
    assert out["warnings"] == ["step note"]


def test_summarize_single_run_and_growth_warning():
    # One seed: no spread (std 0, band collapsed to the value); growth 2 > GROWTH_FLAG adds
    # the note after the step-size warnings, without touching the result's own list.
    res = _hand_result([[2.0, 0.02, 200.0]], [2.0], ["step note"])
    out = engine.summarize(res)
    assert out["std"] == {"J1": 0.0, "J2": 0.0, "J3": 0.0}
    assert out["band"] == {"J1": [2.0, 2.0], "J2": [0.02, 0.02], "J3": [200.0, 200.0]}
    assert out["J1"] == 2.0 and out["growth"] == 2.0
    assert out["warnings"] == [
        "step note",
        ("the RMS body acceleration of the run's second half is 2.00x its first half's: the "
         "response is still building up (a weakly damped mode), so the RMS depends on the "
         "run length")]
    assert res.warnings == ["step note"]


def test_summarize_picks_the_parameter_set():
    # index selects the parameter set: set 1's values, not set 0's
    J = np.array([[[1.0, 1.0, 1.0]], [[2.0, 3.0, 4.0]]])
    ones = np.ones((2, 1))
    res = engine.Result(J, 0.5 * ones, 0.25 * ones, 0.25 * ones, ones, ones,
                        np.array([[1.0], [1.6]]), [], [0])
    out = engine.summarize(res, 1)
    assert (out["J1"], out["J2"], out["J3"], out["growth"]) == (2.0, 3.0, 4.0, 1.6)
    assert len(out["warnings"]) == 1 and "1.60x" in out["warnings"][0]


def test_path_stream_serves_the_path_like_a_road_stream():
    # Like RoadStream.take: the next n samples, or n + 1 with the current one first;
    # .z is always the current (last served) sample.
    path = 10.0 + np.arange(12.0)
    st = engine._PathStream(path)
    assert st.z == 10.0
    np.testing.assert_array_equal(st.take(3), path[1:4])
    assert st.z == path[3]
    np.testing.assert_array_equal(st.take(2, include_start=True), path[3:6])
    assert st.z == path[5]
    out = np.empty(3)
    assert st.take(2, True, out) is out
    np.testing.assert_array_equal(out, path[5:8])
    assert st.z == path[7]
    piece = st.take(1)
    piece[0] = -1.0                                        # a copy, not a view of the path
    assert path[8] == 18.0 and st.z == 18.0


def test_result_from_histories_shapes_and_silent_zero_first_half():
    # A run at rest through its first half has growth +inf (motion only later), one at
    # rest throughout has growth nan (0 / 0): both without a numpy warning. Every field
    # has its documented (P, S) or (P, S, 3) shape for P = 1.
    import warnings
    quiet = _history([0.0] * 4, [0.0] * 4, [0.0] * 4, [0.0] * 4)
    late = _history([0.0, 0.0, 1.0, 1.0], [0.0] * 4, [0.0] * 4, [0.0] * 4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = engine.result_from_histories([late, quiet], 0.1, 0.0, 1.0, [1, 2])
    assert res.growth[0, 0] == np.inf and np.isnan(res.growth[0, 1])
    assert res.J.shape == (1, 2, 3)
    for name in ("frac_min", "frac_mid", "frac_max", "switches_per_s", "jerk_rms", "growth"):
        assert getattr(res, name).shape == (1, 2), name


def test_road_chunk_serves_every_stream_in_order():
    # 5 streams (filled in this thread) and 64 (filled by the pool in two halves): each
    # row is the stream's current sample and its next m, and the streams advance by m.
    for count in (5, 64):
        paths = [100.0 * i + np.arange(20.0) for i in range(count)]
        streams = [engine._PathStream(p) for p in paths]
        z = engine._road_chunk(streams, 3)
        np.testing.assert_array_equal(z, [p[0:4] for p in paths])
        z = engine._road_chunk(streams, 5)
        np.testing.assert_array_equal(z, [p[3:9] for p in paths])
        assert [st.z for st in streams] == [p[8] for p in paths]


@pytest.mark.parametrize("args, message", [
    ((-1.0, 1e-3, 0.0), "duration must be a positive finite number, got -1.0"),
    ((np.inf, 1e-3, 0.0), "duration must be a positive finite number, got inf"),
    ((10.0, 0.0, 0.0), "dt must be a positive finite number, got 0.0"),
    ((10.0, np.nan, 0.0), "dt must be a positive finite number, got nan"),
    ((10.0, 1e-3, 10.0), "warmup must be in [0, duration), got 10.0"),
    ((10.0, 1e-3, 20.0), "warmup must be in [0, duration), got 20.0"),
    ((10.0, 1e-3, -1.0), "warmup must be in [0, duration), got -1.0"),
    ((10.0, 1e-3, np.nan), "warmup must be in [0, duration), got nan"),
    ((1.0, 0.1, 0.9), ("the run must cover at least 2 steps after the warm-up "
                       "(duration 1 s, warmup 0.9 s, dt 0.1 s)")),
    ((1e-3, 1e-3, 0.0), ("the run must cover at least 2 steps after the warm-up "
                         "(duration 0.001 s, warmup 0 s, dt 0.001 s)")),
])
def test_check_run_messages(args, message):
    with pytest.raises(IsdrefError) as err:
        engine.check_run(*args)
    assert str(err.value) == message


def test_check_run_accepts_the_boundaries():
    # exactly 2 steps after the warm-up, a zero warm-up, a warm-up below 1 s
    engine.check_run(2e-3, 1e-3, 0.0)
    engine.check_run(1.0, 0.1, 0.8)
    engine.check_run(10.0, 1e-3, 0.5)


def _J_result(J):
    J = np.asarray(J, dtype=float)
    z = np.zeros(J.shape[:2])
    return engine.Result(J, z, z, z, z, z, z + 1.0, [], list(range(J.shape[1])))


def test_check_result_refuses_still_runs_under_a_road():
    still = _J_result([[[0.0, 0.0, 5.0], [1.0, 1.0, 1.0]]])    # seed 0: J1 = J2 = 0
    with pytest.raises(NumericalError) as err:
        engine.check_result(still, Road())
    assert str(err.value) == ("a run shows no motion (J1 = J2 = 0) under a nonzero road: the "
                              "model is numerically degenerate")
    engine.check_result(still, None)                            # a given path: not judged
    # a road whose variance underflows to 0 excites nothing: stillness is right there
    flat = Road(gq=5e-324, gain_coeff=1e-10)
    assert flat.variance == 0.0
    engine.check_result(still, flat)
    # J1 = 0 alone, or J2 = 0 alone, is motion
    engine.check_result(_J_result([[[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]]), Road())
    with pytest.raises(NumericalError) as err:
        engine.check_result(_J_result([[[1.0, np.nan, 1.0]]]), Road())
    assert str(err.value) == "the simulated RMS is not finite (1)"


def test_damper_settings():
    assert engine.damper_settings(controllers.Controller("passive", 100.0, 300.0, 1234.0)) \
        == [1234.0]
    assert engine.damper_settings(controllers.Controller("pdd", 100.0, 300.0)) \
        == [100.0, 200.0, 300.0]
    assert engine.damper_settings(controllers.Controller("add", 250.0, 250.0)) == [250.0]


def test_check_step_names_the_setting_and_the_parameter_set():
    # S4's fastest mode is the unsprung mass on the damper, |lambda| ~ c / mu (real, at
    # the largest c the law can command): cmax = 9961 N s/m gives 37 Hz, cmax = 15000
    # about 55 Hz. At dt = 2 ms both are past the 0.01 % accuracy bound, within 1 %: one
    # warning, naming the faster one (set 1 at its cmax); a single car has no set label.
    cars = [quartercar.build("S4"), quartercar.build("S4", {"cmax": 15000.0})]
    ctrls = [controllers.for_car("pdd", car) for car in cars]
    warnings = engine.check_step(cars, ctrls, 2e-3)
    assert len(warnings) == 1
    assert "at c = 15000 N s/m, parameter set 1)" in warnings[0]
    warnings = engine.check_step(cars[:1], ctrls[:1], 2e-3)
    assert len(warnings) == 1 and "at c = 9961 N s/m)" in warnings[0]
    assert engine.check_step(cars, ctrls, 5e-4) == []


class _Clock:
    def __init__(self, t):
        self.t = t

    def __call__(self):
        return self.t


class _Terminal:
    """stderr as a terminal, recording what is written."""

    def __init__(self, tty=True):
        self.text, self.tty = "", tty

    def isatty(self):
        return self.tty

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def test_progress_bar(monkeypatch):
    # Shown on a terminal once 1 s has passed: 30 columns of '#' for the fraction done
    # (150 of 200 -> 22), the percentage and the elapsed time; a final newline.
    clock, term = _Clock(100.0), _Terminal()
    monkeypatch.setattr(engine.time, "monotonic", clock)
    monkeypatch.setattr(engine.sys, "stderr", term)
    bar = engine._Progress(200, enabled=True)
    clock.t = 100.5
    bar.update(100)
    assert term.text == ""                                    # before 1 s: nothing
    clock.t = 101.0
    bar.update(50)
    assert term.text == "\r  [" + "#" * 22 + " " * 8 + "]  75.0 %    1.0 s"
    bar.close()
    assert term.text.endswith(" s\n")


@pytest.mark.parametrize("enabled, tty", [(False, True), (True, False)])
def test_progress_bar_hidden(monkeypatch, enabled, tty):
    # not asked for, or not on a terminal: nothing is written, not even the newline
    clock, term = _Clock(0.0), _Terminal(tty)
    monkeypatch.setattr(engine.time, "monotonic", clock)
    monkeypatch.setattr(engine.sys, "stderr", term)
    bar = engine._Progress(10, enabled=enabled)
    clock.t = 5.0
    bar.update(10)
    bar.close()
    assert term.text == ""


def test_result_from_histories_odd_split():
    # 5 samples split 2 + 3 at the half (integer division): body acceleration 1, 1, 2, 2, 2
    # gives growth sqrt((3 * 4 / 3) / (2 * 1 / 2)) = 2
    h = _history([1.0, 1.0, 2.0, 2.0, 2.0], [0.0] * 5, [0.0] * 5, [0.0] * 5)
    res = engine.result_from_histories([h], 0.1, 0.0, 1.0, [0])
    assert res.growth[0, 0] == pytest.approx(2.0, rel=1e-14)


def test_simulate_metrics_match_the_recorded_history():
    # Every streamed metric recomputed with numpy from the recorded samples (body
    # acceleration, working space, tire load, damper command at t_k): RMS after the
    # warm-up, growth over the two halves (split at warm + (N - warm) // 2), jerk from
    # differences, damper regimes with the kernel's tolerance 1e-9 cmax, switches per
    # second over (N - 1) dt. Two parameter sets x two seeds, so the (P, S) layout shows.
    # The sums are taken in a different order: 1e-12 relative.
    dt, n, warm = 1e-3, 600, 100
    sets = [{}, {"b": 1000.0}]
    res = engine.simulate("S4", sets, "pdd", [3, 8], n * dt, dt, warmup=warm * dt,
                          record_every=1)
    h = res.history
    assert h.shape == (2, 2, 4, n) and res.seeds == [3, 8]
    np.testing.assert_allclose(res.t, np.arange(n) * dt, rtol=1e-15)
    x, acc, half = h[..., warm:], h[:, :, 0], warm + (n - warm) // 2
    close = dict(rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(res.J, np.sqrt(np.mean(x[:, :, :3] ** 2, axis=-1)), **close)
    growth = np.sqrt(np.mean(acc[..., half:] ** 2, -1) / np.mean(acc[..., warm:half] ** 2, -1))
    np.testing.assert_allclose(res.growth, growth, **close)
    jerk = np.sqrt(np.mean((np.diff(acc[..., warm:], axis=-1) / dt) ** 2, axis=-1))
    np.testing.assert_allclose(res.jerk_rms, jerk, **close)
    for p, values in enumerate(sets):
        params = quartercar.build("S4", values).params
        c, tol = h[p, :, 3, warm:], 1e-9 * params["cmax"]
        regime = np.where(c <= params["cmin"] + tol, 0, np.where(c >= params["cmax"] - tol, 2, 1))
        for name, g in (("frac_min", 0), ("frac_mid", 1), ("frac_max", 2)):
            np.testing.assert_allclose(getattr(res, name)[p], (regime == g).mean(-1), **close)
        switches = (np.diff(regime, axis=-1) != 0).sum(-1) / ((n - warm - 1) * dt)
        np.testing.assert_allclose(res.switches_per_s[p], switches, **close)
    assert np.all(res.frac_mid > 0) and np.all(res.switches_per_s > 0)   # not a trivial case


def test_simulate_defaults_and_decimated_records():
    # By default: no warm-up (the RMS covers every sample of the full record), nothing
    # recorded, no warnings. record_every = 3 keeps every third sample of the full record.
    full = engine.simulate("S0", None, "passive", [1], 0.01, record_every=1)
    plain = engine.simulate("S0", None, "passive", [1], 0.01)
    assert plain.t is None and plain.history is None and plain.warnings == []
    assert plain.failed == [] and plain.seeds == [1]
    # the same samples summed in another order: 1e-12 relative
    np.testing.assert_allclose(plain.J[0, 0], np.sqrt(np.mean(full.history[0, 0, :3] ** 2, -1)),
                               rtol=1e-12)
    every3 = engine.simulate("S0", None, "passive", [1], 0.01, record_every=3)
    assert every3.history.shape == (1, 1, 4, 4)                 # samples 0, 3, 6, 9 of 10
    np.testing.assert_allclose(every3.t, [0.0, 0.003, 0.006, 0.009], rtol=1e-12)
    np.testing.assert_array_equal(every3.history, full.history[..., ::3])


def test_simulate_takes_the_vehicle():
    # vehicle sets the quarter car's ms, mu, kt: the same as giving them as parameters
    kw = dict(law="passive", seeds=[2], duration=0.5)
    a = engine.simulate("S0", vehicle="smith_wang2004", **kw)
    b = engine.simulate("S0", {"ms": 250.0, "mu": 35.0, "kt": 150000.0}, **kw)
    c = engine.simulate("S0", **kw)
    np.testing.assert_array_equal(a.J, b.J)
    assert not np.array_equal(a.J, c.J)


def test_simulate_passes_the_step_warnings():
    # dt = 2 ms is past the 0.01 % accuracy bound of S4's fastest mode at cmax (see
    # test_check_step_names_the_setting_and_the_parameter_set), within 1 %
    res = engine.simulate("S4", None, "pdd", [0], 0.1, dt=2e-3)
    assert len(res.warnings) == 1
    assert res.warnings[0].startswith("dt = 0.002 s misplaces the fastest mode")
    assert "at c = 9961 N s/m)" in res.warnings[0]


@pytest.mark.parametrize("kwargs, message", [
    (dict(seeds=[]), "at least one seed is needed"),
    (dict(road_paths=np.zeros((1, 10))), "road_paths must be finite with shape (1, 6)"),
    (dict(road_paths=np.zeros((1, 6)) + [[0, 0, np.nan, 0, 0, 0]]),
     "road_paths must be finite with shape (1, 6)"),
])
def test_simulate_argument_messages(kwargs, message):
    args = dict(structure="S0", law="passive", seeds=[0], duration=5e-3) | kwargs
    with pytest.raises(IsdrefError) as err:
        engine.simulate(**args)
    assert str(err.value) == message


def test_blown_up_runs_are_named():
    # A road that jumps by 2 km within one step drives the unsprung mass past 1e3 m/s in
    # that step (tire force ~ kt * 1 km / mu ~ 4e6 m/s^2 over 1 ms): the run is reported
    # at the start time of the step. 2 sets x 3 seeds blow up; the first 5 are named.
    paths = np.zeros((3, 201))
    paths[0, 1:] = 2000.0                    # during step 0
    paths[1, 121:] = 2000.0                  # during step 120
    paths[2, 51:] = -2000.0                  # during step 50
    with pytest.raises(NumericalError) as err:
        engine.simulate("S0", [{}, {"c": 2000.0}], "passive", [4, 5, 6], 0.2, 1e-3,
                        road_paths=paths)
    assert str(err.value) == (
        "6 run(s) blew up (|state| > 1000): set 0 seed 4 at t = 0.000 s, set 0 seed 5 at "
        "t = 0.120 s, set 0 seed 6 at t = 0.050 s, set 1 seed 4 at t = 0.000 s, set 1 seed 5 "
        "at t = 0.120 s")


def test_stillness_is_judged_only_on_a_drawn_road(monkeypatch):
    # A given road path that stays at 0 leaves the car at rest: J = 0 is the right answer,
    # not a degenerate model. Under a drawn road, check_result sees that road.
    res = engine.simulate("S0", None, "passive", [0], 0.01, road_paths=np.zeros((1, 11)))
    assert np.all(res.J == 0.0)
    seen = []
    monkeypatch.setattr(engine, "check_result", lambda r, road: seen.append(road))
    road = Road(speed=15.0)
    engine.simulate("S0", None, "passive", [0], 0.01, road=road)
    engine.simulate("S0", None, "passive", [0], 0.01, road_paths=np.zeros((1, 11)))
    assert seen[0] is road and seen[1] is None


def test_simulate_draws_its_progress_bar(monkeypatch):
    # On a terminal with progress=True: the bar at the half-way split and at the end
    # (2 seeds x 10 steps, the half after 5), then a newline; nothing without progress.
    clock, term = _Clock(0.0), _Terminal()

    def tick():
        clock.t += 10.0
        return clock.t

    monkeypatch.setattr(engine.time, "monotonic", tick)
    monkeypatch.setattr(engine.sys, "stderr", term)
    engine.simulate("S0", None, "passive", [0, 1], 0.01)
    assert term.text == ""
    engine.simulate("S0", None, "passive", [0, 1], 0.01, progress=True)
    parts = term.text.split("\r")
    assert parts[0] == "" and len(parts) == 3
    assert parts[1].startswith("  [" + "#" * 15 + " " * 15 + "]  50.0 %  ")
    assert parts[2].startswith("  [" + "#" * 30 + "] 100.0 %  ") and parts[2].endswith(" s\n")


def _pdd_law(x, v, f0, cmin, cmax, slope=1.0, v_tol=1e-6):
    """Eq. 12 by hand (transition case first): W_d(c) = v f0 + c v^2 slope."""
    if abs(v) <= v_tol:
        return 0.5 * (cmax + cmin) if x != 0.0 else cmin
    if v * f0 + cmax * v * v * slope < 0.0:
        return cmax
    if v * f0 + cmin * v * v * slope >= 0.0:
        return cmin
    return -f0 / (v * slope)


def _hand_rk4(rhs, z, dt):
    """The quarter car (zs, zu, vs, vu) from rest on road path z (linear within a step) by
    a hand-written RK4. rhs(s, zr, stage) -> (ds/dt, damper command, body acceleration,
    tire load), stage 0-3 within the step. Rows: body acceleration, travel, tire load,
    damper command at t_k."""
    s, out = np.array([z[0], z[0], 0.0, 0.0]), []
    for k in range(len(z) - 1):
        zm = 0.5 * (z[k] + z[k + 1])
        a, c, acc, tire = rhs(s, z[k], 0)
        out.append((acc, s[0] - s[1], tire, c))
        b = rhs(s + 0.5 * dt * a, zm, 1)[0]
        e = rhs(s + 0.5 * dt * b, zm, 2)[0]
        f = rhs(s + dt * e, z[k + 1], 3)[0]
        s = s + dt / 6.0 * (a + 2.0 * b + 2.0 * e + f)
    return np.array(out).T


def _s0_pdd_reference(z, dt, cmin, cmax, per_step, ms=320.0, mu=45.0, kt=190000.0,
                      k1=22000.0):
    """S0 (k1 | c) under PDD by :func:`_hand_rk4`, the law at every stage or held from the
    first. Defaults: Table 2's S0 on the wang2004 car; cmin = cmax makes it passive."""
    held = [None]

    def rhs(s, zr, stage):
        zs, zu, vs, vu = s
        f0 = k1 * (zs - zu)                                    # K x + F_T (eq. 12)
        if stage == 0 or not per_step:
            held[0] = _pdd_law(zs - zu, vs - vu, f0, cmin, cmax)
        f = f0 + held[0] * (vs - vu)
        return (np.array([vs, vu, -f / ms, (f - kt * (zu - zr)) / mu]), held[0], -f / ms,
                kt * (zu - zr))

    return _hand_rk4(rhs, z, dt)


@pytest.mark.parametrize("update", ["stage", "step"])
def test_pdd_updates_match_a_hand_written_rk4(update):
    # The engine's S0 under PDD (cmin 300, cmax 4000 N s/m: the damper in range 37 % of
    # the time) against the RK4 above on the same road path: agreement to round-off
    # (measured 1e-14 relative over 400 steps; 1e-10 leaves a wide margin), while the other
    # update rule is 1.5-9 % away, so the test tells the two apart.
    dt, n = 1e-3, 400
    z = Road().sample(n, dt, np.random.default_rng(5))
    res = engine.simulate("S0", {"cmin": 300.0, "cmax": 4000.0}, "pdd", [0], n * dt, dt,
                          road_paths=z[None], record_every=1, update=update)
    h = res.history[0, 0]
    for per_step in (False, True):
        ref = _s0_pdd_reference(z, dt, 300.0, 4000.0, per_step)
        err = np.max(np.abs(h - ref), axis=1) / np.max(np.abs(ref), axis=1)
        if per_step == (update == "step"):
            assert np.all(err < 1e-10), err
        else:
            assert np.all(err[:3] > 1e-2), err


def test_result_from_histories_two_samples():
    # The shortest run: 2 samples, one difference. Body acceleration 1 then 3 over
    # dt = 0.5 s: jerk (3 - 1) / 0.5 = 4 m/s^3, RMS over the one difference; the damper
    # goes from cmin to cmax: one switch in (2 - 1) dt = 0.5 s.
    h = _history([1.0, 3.0], [0.0, 0.0], [0.0, 0.0], [0.0, 10.0])
    res = engine.result_from_histories([h], 0.5, 0.0, 10.0, [0])
    assert res.jerk_rms[0, 0] == pytest.approx(4.0, rel=1e-14)
    assert res.switches_per_s[0, 0] == pytest.approx(2.0, rel=1e-14)
    assert res.growth[0, 0] == pytest.approx(3.0, rel=1e-14)


def test_unit_coefficients_are_kept():
    # mu = 1 kg and kt = 1 N/m put coefficients of exactly 1 into the road and damper
    # input columns (kt / mu and 1 / mu); the kernel's pattern must keep them. Passive
    # c = 1000 N s/m against the hand-written RK4 (cmin = cmax = c); dt = 0.1 ms for the
    # fast damper mode c / mu = 1000 1/s. The soft tire leaves the masses near the road's
    # start elevation, so the deflections cancel digits: measured 1.2e-11 relative on the
    # body acceleration; 1e-8 keeps a margin and is far below a lost coefficient (100 %).
    dt, n = 1e-4, 400
    z = Road().sample(n, dt, np.random.default_rng(6))
    res = engine.simulate("S0", {"mu": 1.0, "kt": 1.0, "c": 1000.0}, "passive", [0], n * dt,
                          dt, road_paths=z[None], record_every=1)
    ref = _s0_pdd_reference(z, dt, 1000.0, 1000.0, False, mu=1.0, kt=1.0)
    err = np.max(np.abs(res.history[0, 0] - ref), axis=1) / np.max(np.abs(ref), axis=1)
    assert np.all(err < 1e-8), err


def _s1_pdd_reference(z, dt, p, lagged):
    """S1 (k1 | c | b) under PDD, law at every stage, by a hand-written RK4. The strut
    force F = k1 x + c v + b (zs'' - zu'') with ms zs'' = -F, mu zu'' = F - kt (zu - zr)
    solves to F = (k1 x + b F_t / mu + c v) / D, D = 1 + b / ms + b / mu: f0 = F(c = 0)
    and slope 1 / D (exact), or slope 1 with the c-term of F - c v taken at the last
    command (lagged)."""
    ms, mu, kt, k1, b, cmin, cmax = (p[k] for k in ("ms", "mu", "kt", "k1", "b", "cmin", "cmax"))
    D = 1.0 + b / ms + b / mu

    last = [cmin]

    def rhs(s, zr, stage):
        zs, zu, vs, vu = s
        x, v, ft = zs - zu, vs - vu, kt * (zu - zr)
        f0 = (k1 * x + b * ft / mu) / D
        if lagged:
            c = _pdd_law(x, v, f0 + (1.0 / D - 1.0) * last[0] * v, cmin, cmax)
        else:
            c = _pdd_law(x, v, f0, cmin, cmax, slope=1.0 / D)
        last[0] = c
        F = f0 + c * v / D
        return np.array([vs, vu, -F / ms, (F - ft) / mu]), c, -F / ms, ft

    return _hand_rk4(rhs, z, dt)


@pytest.mark.parametrize("s1_loop", ["exact", "lagged"])
def test_s1_loop_options_match_a_hand_written_rk4(s1_loop):
    # S1 with its Table 2 values under PDD (damper in range 13 % of the time): each loop
    # option agrees with its hand-written RK4 to round-off (measured 2e-14 relative over
    # 400 steps; 1e-10 leaves a margin) and differs from the other by 0.25-8 %.
    dt, n = 1e-3, 400
    z = Road().sample(n, dt, np.random.default_rng(7))
    res = engine.simulate("S1", None, "pdd", [0], n * dt, dt, road_paths=z[None],
                          record_every=1, s1_loop=s1_loop)
    p = quartercar.build("S1").params
    for lagged in (False, True):
        ref = _s1_pdd_reference(z, dt, p, lagged)
        err = np.max(np.abs(res.history[0, 0] - ref), axis=1) / np.max(np.abs(ref), axis=1)
        if lagged == (s1_loop == "lagged"):
            assert np.all(err < 1e-10), err
        else:
            assert np.all(err > 1e-3), err


def test_a_state_passed_as_one_tuple_gives_the_same_bits(monkeypatch):
    # above 20 states the generated kernel hands its state to _rhs as one tuple (CPython
    # calls a function of more than 30 arguments through *args, which numba cannot inline:
    # 22 first-order junctions failed to compile); forced on S4 here, the arithmetic and so
    # every bit must be the same as the argument-by-argument kernel
    args = ("S4", None, "pdd", [0, 1], 2.0)
    plain = engine.simulate(*args, record_every=1)
    monkeypatch.setattr(kernelgen, "_MAX_STATE_ARGS", 2)
    tupled = engine.simulate(*args, record_every=1)
    assert np.array_equal(tupled.history, plain.history)
    assert np.array_equal(tupled.J, plain.J)
