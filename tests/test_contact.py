"""Where the wheel meets its limits: a tyre that can leave the road (it pushes, never pulls,
so its dynamic load stops at the static load (ms + mu) g) and bump stops (a spring beyond the
stroke). In the fast engine's generated kernel and natively in MuJoCo (the tyre actuator's
``forcerange``, a deadband tendon spring), checked against each other, against free fall and
against eq. 1 with the stop force."""
import numpy as np
import pytest

from isdref import engine, mjengine, quartercar, vehicle
from isdref.errors import IsdrefError
from isdref.road import Road
from test_cli import run

CASES = [("S0", "passive", "H"), ("S4", "pdd", "G"), ("S1", "add", "H"),
         ("S3", "pdd", "F")]


@pytest.mark.parametrize("structure, law, grade", CASES)
def test_both_engines_lift_the_wheel_alike(structure, law, grade):
    road = Road(grade=grade)
    fast = engine.simulate(structure, law=law, duration=3.0, road=road, tire_liftoff=True)
    mj = mjengine.simulate(structure, law=law, duration=3.0, road=road, tire_liftoff=True)
    assert fast.frac_liftoff[0, 0] > 0.01                     # the wheel does leave the road
    # RK4 in both, the same clamp at the same stages: measured <= 2e-12
    np.testing.assert_allclose(mj.J, fast.J, rtol=1e-9)
    assert abs(mj.frac_liftoff[0, 0] - fast.frac_liftoff[0, 0]) <= 1 / 3000  # one sample
    linear = engine.simulate(structure, law=law, duration=3.0, road=road)
    assert np.all(fast.J[0, 0] < linear.J[0, 0])      # the linear tyre's pull is not there


def test_a_wheel_that_never_lifts_is_the_linear_tyre_bit_for_bit():
    road = Road(grade="A")
    lift = engine.simulate("S4", law="pdd", seeds=[0, 1], duration=3.0, road=road,
                           tire_liftoff=True)
    assert np.all(lift.frac_liftoff == 0)
    assert np.array_equal(lift.J, engine.simulate("S4", law="pdd", seeds=[0, 1], duration=3.0,
                                                  road=road).J)


def test_a_falling_car_falls_at_g():
    # the road drops 0.3 m at t = 0.2 s: the linear tyre would pull the wheel down with
    # kt 0.3 = 57 kN; a real one lets the car fall, its centre of mass at exactly -g
    dt, n = 1e-3, 1000
    z = np.where(np.arange(n + 1) * dt >= 0.2, -0.3, 0.0)
    res = engine.simulate("S0", law="passive", duration=n * dt, road_paths=z[None],
                          record_every=1, tire_liftoff=True)
    car = quartercar.build("S0")
    acc, travel, tire = res.history[0, 0, :3]
    assert tire.max() == car.static_tire_load                 # never a pull beyond it
    flying = tire == car.static_tire_load
    assert res.frac_liftoff[0, 0] == flying.mean() > 0.1
    ms, mu = car.params["ms"], car.params["mu"]
    travel_dd = (travel[2:] - 2 * travel[1:-1] + travel[:-2]) / dt**2
    com = acc[1:-1] - mu / (ms + mu) * travel_dd             # (ms z_s'' + mu z_u'') / (ms + mu)
    inside = flying[1:-1] & flying[:-2] & flying[2:]
    # the second difference of the recorded travel is O(dt^2): measured 2.7e-5
    assert inside.sum() > 100 and np.max(np.abs(com[inside] / -vehicle.G - 1)) < 1e-4


def test_a_batch_of_lifting_cars_is_each_car_alone():
    z = Road(grade="G").sample(1500, 1e-3, np.random.default_rng(2))
    batch = mjengine.BatchModel("S4", [{}, {"k2": 8000.0}], 1e-3, tire_liftoff=True)
    out = batch.run(np.stack([z, z]), "pdd")
    one = mjengine.simulate_path("S4", z, 1e-3, "pdd", {"k2": 8000.0}, tire_liftoff=True)
    np.testing.assert_allclose(out[1], one, rtol=1e-12, atol=1e-12 * np.abs(one).max())
    native = mjengine.simulate_path("S4", z, 1e-3, "add", native=True, tire_liftoff=True)
    python = mjengine.simulate_path("S4", z, 1e-3, "add", native=False, tire_liftoff=True)
    assert np.array_equal(native, python)


def test_the_command_line_reports_the_time_off_the_road():
    out = run("simulate", "S4", "--duration", "2", "--grade", "F", "--tire-liftoff")
    assert out.returncode == 0, out.stderr
    assert "off the road" in out.stdout and "3579.4 N, its static load" in out.stdout
    assert "off the road" not in run("simulate", "S4", "--duration", "2").stdout


STOPS = [("S0", "passive", "D", (0.03, 2e5)), ("S4", "pdd", "D", (0.03, 2e5)),
         ("S1", "add", "E", (0.04, 5e5)), ("S4", "skyhook", "C", (0.02, 1e5))]


@pytest.mark.parametrize("structure, law, grade, stops", STOPS)
def test_both_engines_hit_the_stops_alike(structure, law, grade, stops):
    road = Road(grade=grade)
    fast = engine.simulate(structure, law=law, duration=3.0, road=road, stops=stops)
    mj = mjengine.simulate(structure, law=law, duration=3.0, road=road, stops=stops)
    assert fast.frac_on_stops[0, 0] > 0.05
    # RK4 in both; MuJoCo's deadband tendon spring against the kernel's: measured <= 2e-12
    np.testing.assert_allclose(mj.J, fast.J, rtol=1e-9)
    np.testing.assert_allclose(mj.beyond_stroke, fast.beyond_stroke, rtol=1e-9)
    assert abs(mj.frac_on_stops[0, 0] - fast.frac_on_stops[0, 0]) <= 1 / 3000


def test_stops_never_reached_change_nothing():
    road = Road(grade="A")
    free = engine.simulate("S4", law="pdd", duration=3.0, road=road)
    stops = engine.simulate("S4", law="pdd", duration=3.0, road=road, stops=(0.1, 1e5))
    assert np.array_equal(free.J, stops.J) and stops.frac_on_stops[0, 0] == 0


def test_the_stop_force_enters_eq_1():
    # S0 passive: ms z_s'' + k1 x + c x' + f_stop(x) = 0 at every sample (x the travel)
    dt, s, k = 1e-3, 0.03, 2e5
    res = engine.simulate("S0", law="passive", duration=3.0, road=Road(grade="D"),
                          stops=(s, k), record_every=1)
    p = quartercar.build("S0").params
    acc, x = res.history[0, 0, 0], res.history[0, 0, 1]
    xd = (x[2:] - x[:-2]) / (2 * dt)
    xm = x[1:-1]
    force = p["ms"] * acc[1:-1] + p["k1"] * xm + p["c"] * xd
    stop = k * (xm - np.clip(xm, -s, s))
    scale = np.abs(p["ms"] * acc).max()
    assert np.mean(np.abs(xm) > s) > 0.1
    # central differences of the recorded travel: O(dt^2), largest where a stop engages
    # (measured 5e-4); without the stop force the residual is 0.8
    assert np.max(np.abs(force + stop)) / scale < 2e-3
    assert np.max(np.abs(force)) / scale > 0.5
    assert res.beyond_stroke[0, 0] == pytest.approx(np.max(np.abs(x)) - s, rel=1e-12)


@pytest.mark.parametrize("bad", [(0.0, 1e5), (0.05, -1.0), (np.nan, 1e5), (0.05,), "x"])
def test_bad_stops_are_refused(bad):
    with pytest.raises(IsdrefError):
        engine.simulate("S0", law="passive", duration=0.5, stops=bad)


def test_the_command_line_reports_the_stops():
    out = run("simulate", "S4", "--duration", "3", "--grade", "D", "--stops", "0.03:2e5")
    assert out.returncode == 0, out.stderr
    assert "bump stops (stroke 0.03 m, 200000 N/m): on them" in out.stdout
    assert run("simulate", "S4", "--duration", "2", "--stops", "0.03").returncode == 2
