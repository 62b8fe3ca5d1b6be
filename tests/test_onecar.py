"""A quarter car is a car of one corner (issue 19, step 1): one mechanism for one, two and
four corners, and the vehicle path's linear reference, compiled kernel and MuJoCo model on
the one-corner car equal the quarter car's own, which are independent code paths."""
import json

import numpy as np
import pytest
from scipy.integrate import quad

from isdref import (crosscheck, engine, iso2631, linear, mjengine, quartercar, vehicle,
                    vehiclelinear, vehiclesim)
from isdref.errors import IsdrefError
from isdref.road import Road
from test_vehicle import _cli

ROAD = Road()
LAYOUTS = ("S0", "S1", "S2", "S3", "S4", "tid", "k | (c + b)")


def _one_corner(structure, values=None, car=None):
    qc = quartercar.build(structure, values, car)
    return qc, vehicle.build(quartercar.as_vehicle(qc.layout, qc.params, qc.vehicle))


@pytest.mark.parametrize("structure", LAYOUTS)
def test_the_quarter_cars_mechanism_is_eq_1(structure):
    # eq. 1 written out: masses ms, mu; the tire kt from the wheel to the road; the
    # controlled damper's force -u on the body, +u on the wheel; the strut between them
    qc = quartercar.build(structure)
    p, m = qc.params, qc.mech
    assert np.array_equal(m.Mg, np.diag([p["ms"], p["mu"]]))
    assert np.array_equal(m.Kg, np.diag([0.0, p["kt"]]))
    assert np.array_equal(m.attach, np.eye(2))
    assert np.array_equal(m.Br, [[0.0], [p["kt"]]]) and np.array_equal(m.Bu, [[-1.0], [1.0]])
    assert m.names == ("zs", "zu") and m.extra_springs == (("kt", p["kt"]),)
    strut = {e.element.name for e in qc.edges}
    assert strut == {n for n in qc.layout.params if n in p and n not in ("cmin", "cmax")} - \
        {qc.layout.controlled}
    assert all({e.i, e.j} & {0, 1} or min(e.i, e.j) >= 2 for e in qc.edges)


def test_every_corner_of_a_vehicle_has_the_quarter_cars_strut_names_suffixed():
    full = vehicle.build(vehicle.load("wang2024_full").with_strut("S4"))
    qc = quartercar.build("S4")
    names = sorted(e.element.name for e in qc.edges)
    for c in ("FL", "FR", "RL", "RR"):
        assert sorted(e.element.name[:-len(c) - 1] for e in full.edges
                      if e.element.name.endswith("_" + c)) == names
    assert full.mech.names[:3] == ("z", "theta", "phi")


@pytest.mark.parametrize("structure", LAYOUTS)
def test_the_two_linear_references_agree_on_a_one_corner_car(structure):
    # isdref.linear (the quarter car's Lyapunov solve, road-relative coordinates) and
    # isdref.vehiclelinear (the vehicles' front/rear-copy solve, absolute coordinates)
    # share no solver code. S2 has a mode of damping ratio 7e-7 whose stationary
    # variance is conditioned as 1 / zeta: the two agree to 1e-8 there, 1e-10 elsewhere
    qc, one = _one_corner(structure)
    J = linear.stationary_rms(qc, qc.c, ROAD)
    v = vehiclelinear.rms(one, one.fixed_dampers(), ROAD)
    rel = 1e-8 if structure == "S2" else 1e-10
    for q, j in (("body_acc", "J1"), ("travel", "J2"), ("tire_load", "J3")):
        assert v[f"{q}_Q"] == pytest.approx(J[j], rel=rel)
    assert v["heave_acc"] == v["seat_acc"] == v["body_acc_Q"]
    assert set(v) == {"body_acc_Q", "travel_Q", "tire_load_Q", "heave_acc", "seat_acc",
                      "seat_wk"}


@pytest.mark.parametrize("structure", ["S0", "S4"])
def test_the_one_corner_cars_w_k_is_the_weighted_spectral_integral(structure):
    # a_w^2 = int |W_k(j 2 pi f)|^2 |H(j 2 pi f)|^2 G(f) df over the quarter car's own
    # frequency response (isdref.linear) and the ISO 2631-1 W_k gain: adaptive quadrature,
    # sharing nothing with the vehicles' state-space filters
    qc, one = _one_corner(structure)
    v = vehiclelinear.rms(one, one.fixed_dampers(), ROAD)

    def density(logf):
        f = np.exp(logf)
        h = linear.frequency_response(qc, qc.c, [f])[0, 0]
        return f * iso2631.weighting_gain("Wk", f) ** 2 * abs(h) ** 2 * ROAD.psd(f)

    parts = np.log([1e-4, 0.5, 2.0, 8.0, 30.0, 1e4])
    ms = sum(quad(density, a, b, epsabs=0, epsrel=1e-11, limit=400)[0]
             for a, b in zip(parts[:-1], parts[1:]))
    assert v["seat_wk"] == pytest.approx(np.sqrt(ms), rel=1e-7)


@pytest.mark.parametrize("structure, law", [("S0", "passive"), ("S4", "pdd"), ("S1", "pdd"),
                                            ("S4", "sh-add")])
def test_the_vehicle_kernel_on_one_corner_is_the_quarter_cars_engine(structure, law):
    # two generated kernels (isdref.kernelgen: the vehicles' records the state, the
    # quarter car's streams its metrics) on the same road samples: the same J1-J3 to
    # round-off, the law's switching included (measured: 3e-15)
    qc, one = _one_corner(structure)
    mine = vehiclesim.evaluate(one, law, ROAD, seeds=(3,), duration=4.0, warmup=1.0)
    ref = engine.summarize(engine.simulate(structure, None, law, seeds=(3,), duration=4.0,
                                           warmup=1.0))
    for j in ("J1", "J2", "J3"):
        assert mine["corners"]["Q"][j]["mean"] == pytest.approx(ref[j], rel=1e-12)


def test_the_vehicle_mujoco_model_on_one_corner_is_the_quarter_cars():
    # the vehicles' MJCF generator and callback on one corner against the quarter car's
    # MJCF model (isdref.mjcf) in MuJoCo: measured 3e-12
    qc, one = _one_corner("S4")
    mine = vehiclesim.evaluate(one, "pdd", ROAD, seeds=(0,), duration=2.0, warmup=0.5,
                               engine="mujoco")
    ref = engine.summarize(mjengine.simulate("S4", None, "pdd", seeds=(0,), duration=2.0,
                                             warmup=0.5))
    for j in ("J1", "J2", "J3"):
        assert mine["corners"]["Q"][j]["mean"] == pytest.approx(ref[j], rel=1e-10)


def test_the_vehicle_crosscheck_passes_on_one_corner():
    _, one = _one_corner("S4")
    res = crosscheck.check_vehicle(one, law="pdd", duration=3.0)
    assert not {k: v["error"] for k, v in res.items() if not v.get("pass", True)}


def test_a_car_without_rear_wheels_needs_no_road_before_the_run():
    _, one = _one_corner("S0")
    assert vehicle.delay_samples(one.vehicle, 20.0, 1e-3) == (0.0, 0)
    assert vehicle.delay_samples(vehicle.load("wang2024_half"), 20.0, 1e-3)[1] > 0


def test_cli_vehicle_quarter_is_isdref_simulate():
    opts = ("--duration", "6", "--warmup", "1", "--seeds", "2")
    out = _cli("vehicle", "quarter", "S4", *opts, "--json")
    ref = _cli("simulate", "S4", *opts, "--json")
    assert out.returncode == 0 and ref.returncode == 0, out.stderr + ref.stderr
    mine, theirs = json.loads(out.stdout), json.loads(ref.stdout)
    assert mine["vehicle"] == theirs["vehicle"] == "wang2024" and mine["kind"] == "quarter"
    for j in ("J1", "J2", "J3"):
        assert mine["corners"]["Q"][j]["mean"] == pytest.approx(theirs[j], rel=1e-12)
    p = mine["parameters"]
    assert p["ms"] == 320.0 and p["corners"]["Q"]["b"] == 3665.0
    assert set(mine["iso2631"]) == {"seat_wk"}


def test_cli_vehicle_quarter_takes_a_quarter_car_its_values_and_refuses_the_rest():
    out = _cli("vehicle", "quarter", "--network", "k1 | c", "--vehicle", "smith_wang2004",
               "--set", "k1=20000", "--set", "ms=300", "--duration", "2", "--warmup", "0",
               "--json")
    assert out.returncode == 0, out.stderr
    p = json.loads(out.stdout)["parameters"]
    assert p["ms"] == 300.0 and p["corners"]["Q"]["kt"] == 150000.0   # smith_wang2004's
    assert p["corners"]["Q"]["k1"] == 20000.0
    for bad, message in ((("--vehicle", "wang2024_half"), "is a half car, not a quarter car"),
                         (("--set", "zz=1"), "unknown parameter 'zz'"),
                         (("S4", "--network", "k | c"), "not both")):
        out = _cli("vehicle", "quarter", *bad)
        assert out.returncode == 2 and message in out.stderr
        assert len(out.stderr.strip().splitlines()) == 1


def test_a_one_corner_car_refuses_what_the_vehicle_path_cannot_do():
    _, one = _one_corner("S0")
    with pytest.raises(IsdrefError, match="filtered road"):
        vehiclelinear.rms(one, one.fixed_dampers(), Road(kind="white-velocity"))


@pytest.mark.parametrize("layout, kept", [("S4", True), ("S0", False)])
def test_one_rule_for_a_controlled_dampers_range_on_every_car(layout, kept):
    # --set c alone keeps a semi-active layout's law range (S4: 788-9961 N s/m) and makes a
    # passive one's follow it (S0), on the quarter car and at every corner of a vehicle alike
    qc = quartercar.build(layout, {"c": 1500.0})
    rng = (qc.params["cmin"], qc.params["cmax"])
    assert (rng == (788.0, 9961.0)) if kept else (rng == (1500.0, 1500.0))
    for name in ("wang2024_half", "wang2024_full"):
        v = vehicle.load(name).with_strut(layout, {"c": 1500.0})
        for c in v.corners:
            assert c.values == {k: qc.params[k] for k in qc.layout.params}
    with pytest.raises(IsdrefError, match=r"corner F: cmin \(2000\) must not exceed"):
        vehicle.load("wang2024_half").with_strut(layout, {"cmin": 2000.0, "cmax": 1000.0})


def test_the_vehicles_mujoco_model_refuses_an_inerter_straight_across_a_strut():
    # body and wheels are separate kinematic trees, and MuJoCo drops a tendon armature's
    # coupling between trees (tests/test_mjcf.py): refused, not run (it ran 4 % off in J2
    # and J3 on S1); the compiled engine runs it
    from isdref import vehiclemjcf
    for structure in ("S1", "k1 | c | (b | c2)"):
        values = {"k1": 22000.0, "c": 1000.0, "b": 300.0, "c2": 500.0} \
            if structure != "S1" else None
        _, one = _one_corner(structure, values)
        with pytest.raises(IsdrefError, match=r"cannot carry inerter b .*spans two branches"):
            vehiclemjcf.layout(one)
    _, s3 = _one_corner("S3")                      # its inerter sits behind a junction
    assert vehiclemjcf.layout(s3).joints
