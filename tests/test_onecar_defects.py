"""Where the quarter car and the vehicles meet: the six defects of the one-car issue, each
against an independent reference (the other engine, the Python model built by hand, an
equivalent network), each failing on the code before its fix."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from isdref import engine, linear, mjengine, quartercar, vehicle, vehiclelinear
from isdref.road import Road
from test_cli import run

ROADS = Path(__file__).resolve().parents[1] / "isdref" / "data" / "roads"

ROAD = Road(grade="C", speed=20.0)


# --- 1. MuJoCo takes the vehicle it is given ------------------------------------------------

def test_mujoco_simulate_runs_on_the_named_vehicle():
    # the fast engine is the reference (the two agree to round-off on one car: 1e-9 of the
    # signal over a 2 s run); on the wrong car J1 differs by ~12 %
    args = ("S0", None, "passive", [0], 2.0, 1e-3)
    fast = engine.simulate(*args, vehicle="smith_wang2004")
    mj = mjengine.simulate(*args, vehicle="smith_wang2004")
    np.testing.assert_allclose(mj.J[0], fast.J[0], rtol=1e-9)
    other = engine.simulate(*args)
    assert not np.allclose(other.J[0], fast.J[0], rtol=1e-3)


# --- 2. --set on a vehicle: every name applies or is refused ------------------------------

def test_vehicle_set_changes_the_body_and_the_wheels():
    base = vehicle.load("wang2024_half")
    v = base.with_strut(None, {"ms": 900.0, "mu": 50.0, "kt": 2.0e5})
    assert v.ms == 900.0 and all((c.mu, c.kt) == (50.0, 2.0e5) for c in v.corners)
    out = run("vehicle", "half", "--set", "ms=900", "--set", "mu=50", "--set", "kt=200000",
              "--duration", "2", "--warmup", "0", "--json")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    model = vehicle.build(v)
    ref = vehiclelinear.rms(model, model.fixed_dampers(), ROAD)
    assert res["linear_fixed_dampers"]["rms"] == ref
    default = vehicle.build(base)
    heave = vehiclelinear.rms(default, default.fixed_dampers(), ROAD)["heave_acc"]
    assert abs(ref["heave_acc"] / heave - 1) > 0.05
    assert res["parameters"]["ms"] == 900.0
    assert res["parameters"]["corners"]["F"]["kt"] == 2.0e5


@pytest.mark.parametrize("args, words", [
    (("vehicle", "half", "--set", "zz=1"), "unknown parameter 'zz' for the half car"),
    (("vehicle", "half", "--set", "Ix=100"), "unknown parameter 'Ix'"),
    (("vehicle", "half", "--set", "ms=0"), "ms must be > 0"),
    (("vehicle", "half", "S4", "--controlled", "k1"), "--controlled k1"),
    (("vehicle", "half", "--controlled", "k1"), "--controlled k1"),
    # --tracks only where there are two random tracks to relate
    (("vehicle", "half", "--tracks", "independent"), "has one wheel track; --tracks"),
    (("vehicle", "quarter", "--tracks", "identical"), "has one wheel track; --tracks"),
    (("vehicle", "full", "--bump", "0.05", "--tracks", "independent"), "--tracks: for a random"),
    (("vehicle", "full", "--road-file", str(ROADS / "iso8608_class_c.csv"), "--tracks", "identical"),
     "--road-file gives the tracks"),
])
def test_vehicle_refuses_what_it_cannot_apply(args, words):
    out = run(*args, "--duration", "1")
    assert out.returncode == 2 and words in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


# --- 3. a vehicle's own values stay its own -------------------------------------------------

def test_network_on_a_vehicle_keeps_the_vehicles_values():
    v = vehicle.load("bmw320i_full")
    same = v.with_strut("k1 | c")
    for old, new in zip(v.corners, same.corners):
        assert new.values == old.values                  # 24453 / 19636 N/m, not S0's 22000
    args = ("vehicle", "full", "--vehicle", "bmw320i_full", "--duration", "2", "--warmup", "0",
            "--json")
    a = json.loads(run(*args).stdout)
    b = json.loads(run(*args, "--network", "k1 | c").stdout)
    assert a["linear_fixed_dampers"] == b["linear_fixed_dampers"]
    assert b["parameters"]["corners"]["FL"]["k1"] == 24453.0
    assert b["parameters"]["corners"]["RR"]["c"] == 1649.1
    text = run(*args[:-1], "--network", "k1 | c").stdout
    assert "k1 24453" in text and "k1 19636" in text and "ms 965.71" in text


# --- 4. compiled code keyed by its sources: see tests/test_jit.py ---------------------------

# --- 5. the car is never implied by the spelling of a network -------------------------------

def test_spelling_of_a_network_does_not_choose_the_car():
    a = json.loads(run("linear", "--network", "k | c", "--set", "k=22000", "--set", "c=1000",
                       "--json").stdout)
    b = json.loads(run("linear", "--network", "k1 | c", "--set", "k1=22000", "--set",
                       "c=1000", "--json").stdout)
    assert a["vehicle"] == b["vehicle"] == "wang2024"
    assert a["J1"] == b["J1"]
    named = json.loads(run("linear", "conventional", "--json").stdout)
    assert named["vehicle"] == "smith_wang2004" and named["parameters"]["ms"] == 250.0
    text = run("linear", "--network", "k | c", "--set", "k=22000", "--set", "c=1000").stdout
    assert "car: wang2024 (ms 320 kg, mu 45 kg, kt 190000 N/m)" in text
    sim = run("simulate", "S0", "--duration", "1", "--vehicle", "smith_wang2004")
    assert "car: smith_wang2004 (ms 250 kg" in sim.stdout


# --- 6. one treatment of hidden modes -------------------------------------------------------

def test_full_car_with_two_identical_branches_is_the_doubled_branch():
    # (k2 + b) | (k2 + b) has the admittance of one branch (2 k2 + 2 b); its antisymmetric
    # mode is hidden (nothing excites or sees it), on the quarter car as on the full car
    vals = {"k1": 22000.0, "c": 1000.0, "k2": 5000.0, "b": 300.0, "k3": 5000.0, "b2": 300.0}
    two = vehicle.load("wang2024_full").with_strut("k1 | c | (k2 + b) | (k3 + b2)", vals)
    one = vehicle.load("wang2024_full").with_strut(
        "k1 | c | (k2 + b)", {"k1": 22000.0, "c": 1000.0, "k2": 10000.0, "b": 600.0})
    m2, m1 = vehicle.build(two), vehicle.build(one)
    r2 = vehiclelinear.rms(m2, m2.fixed_dampers(), ROAD, "identical")
    r1 = vehiclelinear.rms(m1, m1.fixed_dampers(), ROAD, "identical")
    for k in r1:
        # the reduction by SVD rounds to ~1e-9 of the variance, 1e-8 of an RMS; roll is 0
        # by symmetry and its RMS the square root of a round-off variance: a Lyapunov
        # solve of ~30 states leaves variances of up to ~n^2 eps of the largest angular
        # one, so roll's RMS is at most sqrt(1e3 eps) = 4.7e-7 of pitch (an excited roll,
        # with different tracks, is ~1e-1 of it)
        # (both cars also drop a 0.64 Hz left-right mode that identical tracks cannot
        # excite: in Schur coordinates roll is then round-off, not an exact 0)
        round_off = math.sqrt(1e3 * np.finfo(float).eps) * r1["pitch_acc"]
        tol = round_off if k.startswith("roll") else 1e-8 * r1[k]
        assert abs(r2[k] - r1[k]) <= tol, k
    # on identical tracks each corner of wang2024_full is the paper's quarter car
    car = quartercar.build("k1 | c | (k2 + b) | (k3 + b2)", vals)
    J = linear.stationary_rms(car, car.c, ROAD)
    assert r2["body_acc_FL"] == pytest.approx(J["J1"], rel=1e-8)
    assert r2["tire_load_RR"] == pytest.approx(J["J3"], rel=1e-8)
