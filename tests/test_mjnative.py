"""MuJoCo's control callback in compiled code: bit for bit the Python callback's numbers,
for one car, N cars in one model and several rollouts on several threads."""
import mujoco
import numpy as np
import pytest

from isdref import controllers, mjengine
from isdref.errors import IsdrefError
from isdref.road import Road

DT = 1e-3


def _road(n, seed):
    return Road().sample(n, DT, np.random.default_rng(seed))


def test_this_mujoco_build_runs_the_native_callback():
    assert mjengine.native_available()
    # the offsets read a live mjData of another model too
    model = mjengine.load("S4", damper=controllers.Controller(tau=0.01))[0]   # act: na = 1
    d = mujoco.MjData(model)
    d.time = 3.25
    assert mjengine._read_fields(d._address) == (3.25, d.qpos.ctypes.data, d.qvel.ctypes.data,
                                                 d.ctrl.ctypes.data, d.act.ctypes.data,
                                                 d.userdata.ctypes.data)


def test_offsets_that_do_not_match_the_compiled_ones_fall_back(monkeypatch):
    shifted = tuple(o + 1 for o in mjengine._OFFSETS)
    monkeypatch.setattr(mjengine, "_field_offsets", lambda: shifted)
    assert not mjengine.native_available.__wrapped__()


@pytest.mark.parametrize("name, law, options", [
    ("S0", "passive", {}), ("S1", "pdd", {}), ("S2", "pdd", {"update": "step"}),
    ("S3", "pdd", {"s1_loop": "lagged"}), ("S4", "pdd", {}), ("S4", "skyhook", {}),
    ("S4", "sh-add", {}), ("S4", "groundhook", {}), ("series", "passive", {})])
def test_native_equals_python_bit_for_bit(name, law, options):
    z = _road(1500, 3)
    native = mjengine.simulate_path(name, z, DT, law, native=True, **options)
    python = mjengine.simulate_path(name, z, DT, law, native=False, **options)
    assert np.array_equal(native, python)
    assert np.ptp(native[3]) > 0 or law == "passive"       # the law acted


def test_batch_and_threaded_rollouts_equal_one_car_at_a_time():
    sets = [{"b": 3665.0 - 200 * i} for i in range(3)]
    zs = np.array([_road(800, s) for s in range(3)])
    batch = mjengine.BatchModel("S4", sets, DT)
    python = batch.run(zs, "pdd", native=False)
    assert np.array_equal(batch.run(zs, "pdd", native=True), python)
    for i, values in enumerate(sets):        # N cars in one model = each car alone
        alone = mjengine.simulate_path("S4", zs[i], DT, "pdd", values, native=False)
        np.testing.assert_allclose(python[i], alone, rtol=0, atol=1e-12 * np.abs(alone).max())
    seeds = np.array([zs, zs[::-1], zs[[1, 2, 0]]])          # three rollouts, two threads
    threaded = batch.run(seeds, "pdd", threads=2)
    for r in range(3):
        assert np.array_equal(threaded[r], batch.run(seeds[r], "pdd", native=False))


def test_several_rollouts_need_the_native_callback():
    batch = mjengine.BatchModel("S0", [{}], DT)
    z = np.array([_road(20, 0)[None]] * 2)
    with pytest.raises(IsdrefError, match="native"):
        batch.run(z, native=False)


@pytest.mark.parametrize("z, threads, words", [
    (np.zeros((2, 10)), 1, "shape"), (np.zeros(10), 1, "shape"), (np.zeros((1, 1)), 1, "n >= 1"),
    (np.full((1, 10), np.nan), 1, "finite"), (np.zeros((1, 10)), 0, "threads"),
    (np.zeros((1, 10)), 1.5, "threads")])
def test_batch_runs_refuse_bad_roads_and_thread_counts(z, threads, words):
    batch = mjengine.BatchModel("S0", [{}], DT)
    with pytest.raises(IsdrefError, match=words):
        batch.run(z, threads=threads)


@pytest.mark.parametrize("name, law, options", [
    ("S4", "pdd", {}), ("S1", "pdd", {"tau": 0.01}),
    ("S3", "skyhook", {"tire_liftoff": True, "stops": (0.02, 2e5), "inerter_friction": 20.0})])
def test_simulate_runs_its_seeds_on_threads_as_one_at_a_time(monkeypatch, name, law, options):
    # mjengine.simulate rolls every seed out of one model over the threads (native
    # callback); without the native callback it runs one seed at a time in Python: the
    # same numbers, bit for bit, lift-off, stops, a lagged damper and friction included
    road = Road(grade="E")
    args = dict(seeds=(0, 1, 2), duration=2.0, road=road, warmup=0.5, **options)
    threaded = mjengine.simulate(name, None, law, **args)
    monkeypatch.setattr(mjengine, "native_available", lambda: False)
    alone = mjengine.simulate(name, None, law, **args)
    for field in ("J", "jerk_rms"):
        assert np.array_equal(getattr(threaded, field), getattr(alone, field))
    assert np.array_equal(threaded.history, alone.history)
