"""The controlled damper's dynamics: a first-order lag of its coefficient and a force limit,
in the fast engine's generated kernel and in MuJoCo's damper actuator (``dyntype="filter"``,
``forcerange``): two implementations that share only the law."""
import math

import numpy as np
import pytest

from isdref import controllers, engine, mjcf, mjengine, quartercar, vehiclesim
from isdref.errors import IsdrefError, NumericalError
from test_cli import run

CASES = [("S4", "pdd", {"tau": 0.01}), ("S4", "pdd", {"f_max": 300.0}),
         ("S4", "skyhook", {"tau": 0.02, "f_max": 400.0}), ("S4", "add", {"tau": 0.015}),
         ("S1", "pdd", {"tau": 0.01, "s1_loop": "lagged"}), ("S0", "passive", {"f_max": 200.0})]


@pytest.mark.parametrize("structure, law, damper", CASES)
def test_both_engines_model_the_damper_alike(structure, law, damper):
    fast = engine.simulate(structure, law=law, seeds=[0], duration=3.0, **damper)
    mj = mjengine.simulate(structure, law=law, seeds=[0], duration=3.0, **damper)
    # RK4 in both at the same step, the lag integrated as a state by each: measured <= 3e-12
    np.testing.assert_allclose(mj.J, fast.J, rtol=1e-9)
    np.testing.assert_allclose(mj.frac_mid, fast.frac_mid, atol=2e-3)
    ideal = engine.simulate(structure, law=law, seeds=[0], duration=3.0,
                            **{k: v for k, v in damper.items() if k == "s1_loop"})
    assert not np.allclose(fast.J, ideal.J, rtol=1e-3)        # the damper model acts


def test_the_lag_of_a_constant_command_is_nothing():
    ideal = engine.simulate("S0", law="passive", seeds=[0, 1], duration=5.0)
    lagged = engine.simulate("S0", law="passive", seeds=[0, 1], duration=5.0, tau=0.02)
    assert np.array_equal(ideal.J, lagged.J) and np.array_equal(ideal.jerk_rms, lagged.jerk_rms)


def test_a_limit_no_force_reaches_changes_nothing_but_round_off():
    ideal = engine.simulate("S4", law="add", seeds=[0], duration=3.0)
    wide = engine.simulate("S4", law="add", seeds=[0], duration=3.0, f_max=1e12)
    np.testing.assert_allclose(wide.J, ideal.J, rtol=1e-12)   # the clamp's own rounding


def test_the_realized_coefficient_moves_no_faster_than_its_lag():
    tau, dt = 0.02, 1e-3
    res = engine.simulate("S4", law="pdd", seeds=[0], duration=3.0, record_every=1, tau=tau)
    c = res.history[0, 0, 3]
    ctrl = controllers.for_car("pdd", quartercar.build("S4"))
    # |dc| <= (cmax - cmin)(1 - exp(-dt / tau)) per step (RK4 of c' = (c_cmd - c) / tau)
    bound = (ctrl.cmax - ctrl.cmin) * -math.expm1(-dt / tau) * (1 + 1e-3)
    assert np.max(np.abs(np.diff(c))) <= bound
    ideal = engine.simulate("S4", law="pdd", seeds=[0], duration=3.0, record_every=1)
    assert np.max(np.abs(np.diff(ideal.history[0, 0, 3]))) > 5 * bound   # the ideal jumps


def test_native_and_python_callbacks_agree_bit_for_bit_with_damper_dynamics():
    z = np.random.default_rng(0).standard_normal(2001).cumsum() * 1e-4
    opts = dict(tau=0.01, f_max=300.0)
    native = mjengine.simulate_path("S4", z, 1e-3, "pdd", native=True, **opts)
    python = mjengine.simulate_path("S4", z, 1e-3, "pdd", native=False, **opts)
    assert np.array_equal(native, python)
    batch = mjengine.BatchModel("S4", [{}, {"k2": 8000.0}], 1e-3, **opts)
    out = batch.run(np.stack([z, z]), "pdd")
    one = mjengine.simulate_path("S4", z, 1e-3, "pdd", {"k2": 8000.0}, **opts)
    np.testing.assert_allclose(out[1], one, rtol=1e-12, atol=1e-12 * np.abs(one).max())
    with pytest.raises(IsdrefError, match="property of the model"):
        batch.run(np.stack([z, z]), "pdd", tau=0.02)


def test_the_generated_models_carry_the_damper_dynamics():
    text = mjcf.generate("S4", tau=0.01, f_max=300.0)
    assert 'dyntype="filter" dynprm="0.01"' in text and 'forcerange="-300.0 300.0"' in text
    assert "dyntype" not in mjcf.generate("S4") and "forcerange" not in mjcf.generate("S4")


@pytest.mark.parametrize("bad", [{"tau": -1e-3}, {"tau": math.nan}, {"tau": math.inf},
                                 {"f_max": 0.0}, {"f_max": -5.0}, {"f_max": math.nan}])
def test_bad_damper_dynamics_are_refused(bad):
    with pytest.raises(IsdrefError):
        controllers.Controller("pdd", 100.0, 1000.0, **bad)


def test_a_lag_too_fast_for_the_step_is_a_meaningless_run():
    with pytest.raises(NumericalError, match="damper's lag"):
        engine.simulate("S4", law="pdd", duration=1.0, tau=1e-4)


def test_the_vehicles_refuse_damper_dynamics_they_do_not_model():
    with pytest.raises(IsdrefError, match="quarter car only"):
        vehiclesim.setup("wang2024_half", "pdd", tau=0.01)


def test_the_command_line_names_the_damper_dynamics():
    out = run("simulate", "S4", "--duration", "2", "--damper-lag", "0.015", "--force-limit",
              "2000")
    assert out.returncode == 0, out.stderr
    assert "lag tau = 0.015 s, force limit 2000 N" in out.stdout
    assert run("simulate", "S4", "--duration", "2", "--damper-lag", "1e-4").returncode == 3
    assert run("simulate", "S4", "--duration", "2", "--force-limit", "0").returncode == 2


@pytest.mark.parametrize("law, damper", [("skyhook", {}), ("skyhook", {"tau": 0.02}),
                                         ("groundhook", {"tau": 0.01}), ("sh-add", {})])
def test_on_off_laws_agree_from_rest_on_a_measured_road(law, damper):
    # found by an audit: at rest the body's velocity is round-off (1e-20) whose sign
    # decided skyhook's switch, differently in each engine (J1 apart by up to 3e-2)
    from importlib import resources
    from isdref import roadprofile
    road = roadprofile.MeasuredRoad(roadprofile.read_profile(str(
        resources.files("isdref.data").joinpath("roads", "iso8608_class_c.csv"))), 20.0)
    fast = engine.simulate("S4", law=law, duration=2.0, road=road, **damper)
    mj = mjengine.simulate("S4", law=law, duration=2.0, road=road, **damper)
    np.testing.assert_allclose(mj.J, fast.J, rtol=1e-9)


def test_the_on_off_laws_have_a_dead_band():
    for law in (controllers.SKYHOOK, controllers.GROUNDHOOK, controllers.ADD,
                controllers.SH_ADD):
        args = (law, 100.0, 1000.0, 500.0, 1e-6, 9.42)
        assert controllers.command(*args, 0.0, 1e-7, 1.0, -1.0, 0.0, 1.0, 1.0) == 100.0
    sky = (controllers.SKYHOOK, 100.0, 1000.0, 500.0, 1e-6, 9.42)
    assert controllers.command(*sky, 0.0, 0.1, 1e-20, 0.0, 0.0, 1.0, 0.0) == 100.0
    assert controllers.command(*sky, 0.0, 0.1, 0.2, 0.0, 0.0, 1.0, 0.0) == 1000.0


def test_stops_too_stiff_for_the_step_are_exit_3_in_both_engines():
    for run_ in (engine.simulate, mjengine.simulate):
        with pytest.raises(NumericalError, match="bump stops"):
            run_("S0", law="passive", duration=0.5, stops=(0.001, 1e9))


def test_a_strut_without_a_controlled_damper_refuses_damper_dynamics():
    with pytest.raises(IsdrefError, match="needs a controlled damper"):
        engine.simulate("k | b", {"k": 2e4, "b": 100.0}, law="passive", duration=0.5, tau=0.01)
