"""The quarter car of eq. 1: parameter checks, the assembled mechanism, and the state-space
matrices against the two-mass model written out by hand."""
import numpy as np
import pytest

from isdref import networks as N
from isdref import quartercar, registry, vehicle
from isdref.errors import IsdrefError, NumericalError

# smith_wang2004 (vehicles.toml): ms 250 kg, mu 35 kg, kt 150 kN/m
MS, MU, KT = 250.0, 35.0, 150000.0


def hand_built(k, c, ms=MS, mu=MU, kt=KT):
    """The conventional strut k | c in eq. 1, state [zs, zu, zs', zu'], input z_r:

        ms zs'' = -k (zs - zu) - c (zs' - zu')
        mu zu'' =  k (zs - zu) + c (zs' - zu') - kt (zu - z_r)
    """
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [-k / ms, k / ms, -c / ms, c / ms],
                  [k / mu, -(k + kt) / mu, c / mu, -c / mu]])
    B = np.array([[0.0], [0.0], [0.0], [kt / mu]])
    return A, B


# --- check_params ----------------------------------------------------------------------

def test_check_params_completes_every_parameter_in_order():
    conv = registry.get("conventional")                      # k | c, c controlled
    p = quartercar.check_params(conv, {})
    assert list(p) == ["k", "c", "cmin", "cmax", "ms", "mu", "kt"]
    assert p == {"k": 60000.0, "c": 2615.0, "cmin": 2615.0, "cmax": 2615.0,
                 "ms": MS, "mu": MU, "kt": KT}
    series = registry.get("series")                          # k | (c + b), nothing controlled
    p = quartercar.check_params(series, {"b": 100})
    assert list(p) == ["k", "c", "b", "ms", "mu", "kt"]
    assert p == {"k": 60000.0, "c": 3224.0, "b": 100.0, "ms": MS, "mu": MU, "kt": KT}
    assert all(type(v) is float for v in p.values())


def test_check_params_overrides_vehicle_and_damping_range():
    conv = registry.get("conventional")
    # another quarter car's constants (wang2024: 320 kg, 45 kg, 190 kN/m), one overridden
    p = quartercar.check_params(conv, {"mu": 40}, vehicle="wang2024")
    assert (p["ms"], p["mu"], p["kt"]) == (320.0, 40.0, 190000.0)
    with pytest.raises(IsdrefError, match="mu must be a number, got '40'"):
        quartercar.check_params(conv, {"mu": "40"})         # no silent coercion of text
    # the damping range defaults to the (overridden) controlled damper; given, it is kept
    p = quartercar.check_params(conv, {"c": 3000, "k": 7e4})
    assert (p["k"], p["c"], p["cmin"], p["cmax"]) == (70000.0, 3000.0, 3000.0, 3000.0)
    p = quartercar.check_params(conv, {"cmin": 500, "cmax": 5000})
    assert (p["c"], p["cmin"], p["cmax"]) == (2615.0, 500.0, 5000.0)
    # boundaries: cmin == cmax is a passive range; a light (but positive) mass is a mass
    p = quartercar.check_params(conv, {"cmin": 1000, "cmax": 1000, "mu": 0.5})
    assert (p["cmin"], p["cmax"], p["mu"]) == (1000.0, 1000.0, 0.5)


@pytest.mark.parametrize("text, values, message", [
    ("conventional", {"zeta": 1.0},
     "unknown parameter 'zeta' for 'k | c'; known: k, c, cmin, cmax, ms, mu, kt"),
    ("series", {"cmin": 1.0}, "unknown parameter 'cmin' for 'k | (c + b)'; known: k, c, b, ms, "
                              "mu, kt"),
    ("conventional", {"ms": 0}, "parameter ms must be > 0, got 0.0"),
    ("conventional", {"kt": 0.0}, "parameter kt must be > 0, got 0.0"),
    ("conventional", {"mu": 0.0}, "parameter mu must be > 0, got 0.0"),
    ("conventional", {"mu": -1}, "parameter mu must be >= 0, got -1.0"),
    ("conventional", {"k": "soft"}, "parameter k must be a number, got 'soft'"),
    ("conventional", {"cmin": 3000, "cmax": 2000}, "cmin (3000) must not exceed cmax (2000)"),
    ("k2 | c", {"k2": 1e4}, "no value for c, cmin, cmax in 'k2 | c'; give them with values"),
    ("k2 | c", {"c": 1e3}, "no value for k2 in 'k2 | c'; give it with values"),
    ("k2 | k3 | c", {"c": 1e3}, "no value for k2, k3 in 'k2 | k3 | c'; give them with values"),
])
def test_check_params_refusals_name_the_parameter(text, values, message):
    layout = registry.lookup(text)
    with pytest.raises(IsdrefError) as err:
        quartercar.check_params(layout, values)
    assert str(err.value) == message


def test_check_params_checks_a_layouts_own_defaults():
    # a Layout built in code is not validated on construction: a bad default is refused
    # when the car is assembled, by the parameter's name
    lay = registry.Layout("mine", "k | c2", {"k": -5.0, "c2": 1000.0})
    with pytest.raises(IsdrefError) as err:
        quartercar.check_params(lay, {})
    assert str(err.value) == "parameter k must be >= 0, got -5.0"
    lay = registry.Layout("mine", "k | c2", {"k": 6e4, "c2": float("nan")})
    with pytest.raises(IsdrefError) as err:
        quartercar.check_params(lay, {})
    assert str(err.value) == "parameter c2 must be finite, got nan"


# --- resolve and build -------------------------------------------------------------------

def test_resolve_names_expressions_and_layouts():
    s4 = registry.get("S4")
    assert registry.lookup("S4") is s4 and registry.lookup(s4) is s4
    lay = registry.lookup("(b + c) | k")                  # an expression opening with '('
    assert lay.name == "custom" and lay.defaults == registry.get("series").defaults
    assert registry.lookup("k2").expression == "k2"       # a single element, no operator
    assert registry.lookup("k | c | c2", "c2").controlled == "c2"
    assert registry.lookup("k | c | c2").controlled == "c"
    for name in ("S9", "X1"):                                # neither a name nor a network
        with pytest.raises(IsdrefError, match=f"unknown layout '{name}'; choose one of S0"):
            registry.lookup(name)


def test_build_takes_values_and_vehicle():
    car = quartercar.build("conventional", {"k": 5e4, "c": 2000})
    assert car.params["k"] == 5e4 and car.c == 2000.0 and car.params["ms"] == MS
    assert car.edges == [N.Edge(N.spring(5e4, "k"), 0, 1)] and car.n_nodes == 2
    assert car.network() == N.spring(5e4, "k")
    car = quartercar.build("S1", vehicle="smith_wang2004")   # the paper's strut, another car
    assert (car.params["ms"], car.params["mu"], car.params["kt"]) == (MS, MU, KT)
    car = quartercar.build("k | c | b", {"k": 6e4, "c": 2e3, "b": 30.0}, "smith_wang2004")
    assert car.network() == N.parallel(N.spring(6e4, "k"), N.inerter(30.0, "b"))


def test_mechanism_is_the_two_mass_model():
    # eq. 1: masses on zs, zu, the tire stiffness on zu only, the road through the tire,
    # the controlled force pushing the masses apart; terminals 0, 1 are the two masses
    car = quartercar.build("conventional")
    m = car.mech
    np.testing.assert_array_equal(m.Mg, [[MS, 0], [0, MU]])
    np.testing.assert_array_equal(m.Kg, [[0, 0], [0, KT]])
    np.testing.assert_array_equal(m.attach, np.eye(2))
    np.testing.assert_array_equal(m.Br, [[0.0], [KT]])
    np.testing.assert_array_equal(m.Bu, [[-1.0], [1.0]])
    assert m.edges == car.edges and m.n_nodes == 2
    assert m.names == ("zs", "zu") and m.extra_springs == (("kt", KT),)
    assert m.translating == (1.0, 1.0)
    assert car.real.states == ("pos:zs", "pos:zu", "vel:zs", "vel:zu")
    # a rigid lift by 1 m of both masses, at rest
    np.testing.assert_array_equal(car.real.translation, [1.0, 1.0, 0.0, 0.0])


def test_refusal_of_an_unheld_body_lists_the_tire_spring():
    # the stiffness message lists the strut's springs and the tire (the mechanism's extra
    # spring); a body held by 1e-9 N/m against a 150 kN/m tire: condition 1.5e14 > 1e12
    with pytest.raises(NumericalError, match="springs k = 1e-09, kt = 150000 N/m"):
        quartercar.build("k | c", {"k": 1e-9, "c": 1000.0}, "smith_wang2004")
    with pytest.raises(NumericalError, match="no spring holds zs"):
        quartercar.build("k | c", {"k": 0.0, "c": 1000.0}, "smith_wang2004")


# --- the matrices ------------------------------------------------------------------------

# the realization divides by the masses in its own order: 1e-12 relative (plus 1e-9
# absolute on entries of size up to 5e3) is round-off, far below any modelling change
TOL = dict(rtol=1e-12, atol=1e-9)


def test_dynamics_and_outputs_equal_the_hand_built_model():
    k, c = 60000.0, 2615.0
    car = quartercar.build("conventional")
    A_ref, B_ref = hand_built(k, c)
    for cc in (c, 0.0, 4000.0):
        A, B = car.dynamics(cc)
        np.testing.assert_allclose(A, hand_built(k, cc)[0], **TOL)
        assert B.shape == (4, 1)
        np.testing.assert_allclose(B, B_ref, **TOL)
    # outputs: body acceleration zs'' (row 3 of A), working space zs - zu, tire load
    # kt (zu - z_r)
    Cy, Dy = car.output_matrices(c)
    np.testing.assert_allclose(Cy, [A_ref[2], [1, -1, 0, 0], [0, KT, 0, 0]], **TOL)
    assert Dy.shape == (3, 1)
    np.testing.assert_allclose(Dy, [[0.0], [0.0], [-KT]], **TOL)


def test_measure_rows_are_the_outputs_and_the_laws_inputs():
    # u is the controlled damper's force (pushing the masses apart): ms zs'' = -k x - u
    k = 60000.0
    car = quartercar.build("conventional")
    Cm, Dm = car.measure()
    assert Cm.shape == (7, 4) and Dm.shape == (7, 2) and Cm.dtype == Dm.dtype == float
    np.testing.assert_allclose(Cm, [[-k / MS, k / MS, 0, 0],      # body_acc
                                    [1, -1, 0, 0],                # travel
                                    [0, KT, 0, 0],                # tire_load
                                    [0, 0, 1, -1],                # v
                                    [0, 0, 1, 0],                 # vs
                                    [0, 0, 0, 1],                 # vu
                                    [k, -k, 0, 0]], **TOL)        # f_rest
    np.testing.assert_allclose(Dm, [[0, -1 / MS], [0, 0], [-KT, 0], [0, 0], [0, 0], [0, 0],
                                    [0, 0]], **TOL)


def test_perturbed_equals_a_rebuilt_car():
    # a design step (no checks) against building the changed car from scratch: spring,
    # inerter and damper inside the strut, each changed alone (same arithmetic: 1e-13)
    text = "k | c | (k2 + b) | (c2 + k3)"
    base = dict(k=6e4, c=2e3, k2=1e4, b=30.0, c2=500.0, k3=2e4)
    car = quartercar.build(text, base, "smith_wang2004")
    for name, value in (("k2", 1.5e4), ("b", 45.0), ("c2", 800.0), ("k", 5e4)):
        moved = car.perturbed({name: value})
        ref = quartercar.build(text, {**base, name: value}, "smith_wang2004")
        assert moved.params == ref.params and moved.edges == car.edges
        np.testing.assert_allclose(moved.real.A, ref.real.A, rtol=1e-13, atol=1e-9)
        np.testing.assert_allclose(moved.real.B, ref.real.B, rtol=1e-13, atol=1e-9)
    # unchecked: a step may leave the body unheld, which build refuses
    A = quartercar.build("conventional").perturbed({"k": 0.0}).dynamics(1000.0)[0]
    np.testing.assert_allclose(A, hand_built(0.0, 1000.0)[0], **TOL)


def test_complex_step_through_perturbed_measure_and_dynamics():
    # d/dk of the hand-built model by a complex step of 1e-20 (exact to round-off: no
    # subtraction): f_rest = k (zs - zu) gives [1, -1, 0, 0]; A's spring columns 1/ms, 1/mu
    h = 1e-20
    car = quartercar.build("conventional").perturbed({"k": 60000.0 + 1j * h})
    Cm, Dm = car.measure()
    assert Cm.dtype == Dm.dtype == complex
    np.testing.assert_allclose(Cm[6].imag / h, [1, -1, 0, 0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Cm[6].real, [60000.0, -60000.0, 0, 0], **TOL)
    A, _ = car.dynamics(2615.0)
    np.testing.assert_allclose(A.imag / h, [[0, 0, 0, 0], [0, 0, 0, 0],
                                            [-1 / MS, 1 / MS, 0, 0], [1 / MU, -1 / MU, 0, 0]],
                               rtol=1e-12, atol=1e-15)


def test_rows_and_slots_are_named_not_counted():
    # measurement rows and controller slots by name (vehicle.Row, controllers.Slot);
    # compiled contexts sliced by the offsets their headers name, never by hand-counted sums
    import re
    from pathlib import Path

    from isdref import controllers
    assert vehicle.MEASURES == ("body_acc", "travel", "tire_load", "v", "vs", "vu", "f_rest")
    assert [int(r) for r in vehicle.Row] == list(range(vehicle.N_ROWS))
    ctrl = controllers.Controller("pdd", 500.0, 8000.0, 1000.0, 1e-6, 9.4)
    assert ctrl.as_array()[controllers.Slot.CMAX] == 8000.0
    assert ctrl.as_array()[controllers.Slot.ALPHA] == 9.4
    package = Path(quartercar.__file__).parent
    counted = re.compile(r"Cm\[[^]]*\b[0-6]\b|\bo \+= ")
    offenders = [f"{p.name}:{i}" for p in package.glob("*.py")
                 for i, line in enumerate(p.read_text().splitlines(), 1) if counted.search(line)]
    assert not offenders
