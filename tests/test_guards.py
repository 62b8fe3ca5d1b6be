"""Numerical guards, strict JSON and one-line errors (issue: nothing silently wrong).

Each case here printed a wrong number with exit code 0, emitted NaN tokens, or
ended in a traceback before the guards existed.
"""
import cmath
import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from isdref import cli, engine, guards, linear, quartercar, strictjson
from isdref.errors import IsdrefError, NumericalError
from isdref.road import Road


def run(capsys, *args):
    """Run the command line in-process: (exit code, stdout, stderr)."""
    code = cli.main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def one_error_line(err):
    lines = err.strip().splitlines()
    return len(lines) == 1 and lines[0].startswith("isdref: error:")


# --- RK4 bounds ---------------------------------------------------------------------

def test_rk4_factor_and_bounds_against_known_values():
    # RK4's stability interval on the negative real axis ends at z = -2.7853 and on
    # the imaginary axis at |z| = 2 sqrt(2) (textbook values, e.g. Hairer & Wanner).
    assert guards.step_bounds(-1.0)["stable"] == pytest.approx(2.785293563405, rel=1e-9)
    assert guards.step_bounds(1j * 1.0)["stable"] == pytest.approx(2 * np.sqrt(2), rel=1e-9)
    # the eigenvalue error is ~|z|^4 / 120 for small steps
    z = 0.05 * np.exp(2.5j)
    assert guards.rk4_error(z) == pytest.approx(abs(z) ** 4 / 120, rel=0.05)


def test_default_step_passes_every_structure():
    for name in ("S0", "S1", "S2", "S3", "S4"):
        car = quartercar.build(name)
        ctrl = engine.controllers.for_car("pdd", car)
        assert engine.check_step([car], [ctrl], 1e-3) == []


@pytest.mark.parametrize("dt, message", [(0.0435, "stability bound"), (0.043, "accuracy bound")])
def test_unstable_or_inaccurate_step_is_refused(capsys, dt, message):
    # before: exit 0 with J1 = 208 m/s^2 (dt = 0.0435) and J3 = 96 N (dt = 0.043)
    code, out, err = run(capsys, "simulate", "S0", "--dt", str(dt), "--duration", "8",
                         "--seeds", "4")
    assert code == 3 and out == "" and one_error_line(err) and message in err
    assert "10.86 Hz" in err                          # the wheel-hop mode that limits the step


def test_coarse_but_accurate_step_warns(capsys):
    code, out, err = run(capsys, "simulate", "S0", "--dt", "0.01", "--duration", "3", "--json")
    assert code == 0 and "isdref: warning: dt = 0.01 s misplaces" in err
    assert json.loads(out)["warnings"]


def test_huge_stiffness_is_refused(capsys):
    # before: exit 0 with J1 = J2 = 0 exactly
    code, _, err = run(capsys, "simulate", "S0", "--set", "k1=1e30")
    assert code == 3 and one_error_line(err) and "stiffness matrix" in err


@pytest.mark.parametrize("args, message", [
    (("linear", "S3", "--speed", "1e300", "--json"), "modes span"),       # before: NaN, stable
    (("linear", "S3", "--damping", "0"), "no stationary state"),          # before: nan printed
    (("linear", "S3", "--set", "b=1e20"), "mass matrix is ill-conditioned"),  # before: traceback
    (("simulate", "S0", "--set", "k1=0", "--damping", "0", "--duration", "2"),
     "no static equilibrium: no spring holds zs"),                         # before: ZeroDivision
    (("simulate", "S3", "--engine", "mujoco", "--set", "ms=0.4", "--duration", "1"),
     "stability bound"),                                                   # before: MuJoCo error
])
def test_meaningless_computations_exit_3(capsys, args, message):
    code, out, err = run(capsys, *args)
    assert code == 3 and out == "" and one_error_line(err) and message in err


def test_lyapunov_refuses_undamped_system():
    with pytest.raises(NumericalError, match="undamped"):
        linear.stationary_rms(quartercar.build("S0"), 0.0, Road())


def test_blow_up_is_a_numerical_error():
    # a road 1e6 m high drives the state past the plausibility threshold: reported
    # as a blown-up run, never as a number
    z = np.full((1, 1001), 1e6)
    with pytest.raises(NumericalError, match="blew up"):
        engine.simulate("S0", None, "passive", [0], 1.0, road_paths=z)


def test_growth_is_flagged():
    # S2's 3.6 Hz mode with damping ratio 7e-7 keeps building up over the run
    res = engine.simulate("S2", None, "passive", range(4), 100.0)
    assert any("still building up" in w for w in engine.summarize(res)["warnings"])
    assert not engine.summarize(engine.simulate("S0", None, "passive", [0], 20.0))["warnings"]


def test_check_finite_and_spread():
    with pytest.raises(NumericalError, match="not finite"):
        guards.check_finite({"J1": 1.0, "J2": np.nan}, "x")
    with pytest.raises(NumericalError, match="modes span"):
        guards.check_spread(np.array([-1.0, -1e12]), "x")
    with pytest.raises(NumericalError, match="ill-conditioned"):
        guards.check_mass_matrix(np.diag([1.0, 1e-13]))


# --- strict JSON --------------------------------------------------------------------

def test_strict_json_replaces_non_finite_with_reasons():
    text = strictjson.dumps({"a": float("nan"), "b": [1.0, np.inf], "c": {"d": np.float64(2)}},
                            reasons={"b": "cmin > cmax"})
    data = strictjson.loads(text)
    assert data == {"a": None, "a_reason": "non-finite value (nan)", "b": [1.0, None],
                    "b_reason": "non-finite value (+inf): cmin > cmax", "c": {"d": 2.0}}
    with pytest.raises(ValueError, match="non-standard"):
        strictjson.loads('{"x": NaN}')


@pytest.mark.parametrize("args", [
    ("linear", "S2", "--json"), ("linear", "S4", "--json"),
    ("simulate", "S2", "--duration", "2", "--json"),
    ("simulate", "S1", "--duration", "0.5", "--seeds", "2", "--json"),
    ("table2", "--seeds", "2", "--duration", "1", "--json"),
])
def test_every_json_output_is_strict(capsys, args):
    code, out, _ = run(capsys, *args)
    assert code == 0
    strictjson.loads(out)


# --- the command line never shows a traceback ----------------------------------------

def _clean_exit(code, out, err):
    """Exit 0 with strict JSON, or 2/3 with one error line and nothing on stdout."""
    assert code in (0, 2, 3)
    if code == 0:
        strictjson.loads(out)
    else:
        assert out == "" and one_error_line(err)


_NAMES = st.sampled_from(["k1", "k2", "k3", "k4", "b", "c", "cmin", "cmax", "ms", "mu", "kt",
                          "zeta", ""])
_VALUES = st.one_of(st.floats(0.0, 1e5), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from(["1e30", "-0", "nan", "inf", "1e-300", "abc", "", "0"]))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(structure=st.sampled_from(["S0", "S1", "S2", "S3", "S4", "S9"]),
       sets=st.lists(st.tuples(_NAMES, _VALUES), max_size=3),
       damping=st.one_of(st.none(), _VALUES), speed=st.one_of(st.none(), _VALUES),
       grade=st.sampled_from(["A", "C", "H", "Q"]))
def test_fuzz_linear_options(capsys, structure, sets, damping, speed, grade):
    # random parameter values through the CLI's parsing and the model's checks:
    # only exit codes 0, 2 (bad input) or 3 (numerical failure), never an exception
    args = ["linear", structure, "--grade", grade, "--json"]
    for name, value in sets:
        args += ["--set", f"{name}={value}"]
    if damping is not None:
        args += ["--damping", str(damping)]
    if speed is not None:
        args += ["--speed", str(speed)]
    _clean_exit(*run(capsys, *args))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(structure=st.sampled_from(["S0", "S2", "S4"]),
       sets=st.lists(st.tuples(_NAMES, _VALUES), max_size=2),
       dt=st.sampled_from(["1e-3", "0.02", "0.05", "1e-4", "nan", "-1", "2"]),
       duration=st.sampled_from(["0.2", "0", "1e-4", "inf"]))
def test_fuzz_simulate_options(capsys, structure, sets, dt, duration):
    args = ["simulate", structure, "--dt", dt, "--duration", duration, "--json"]
    for name, value in sets:
        args += ["--set", f"{name}={value}"]
    _clean_exit(*run(capsys, *args))


def test_a_car_whose_modes_all_hide_is_exit_3_not_a_traceback(capsys):
    # found by test_fuzz_linear_options: with k1 = 3.2e10 N/m and c = 0, the hidden-mode
    # test's rank tolerance hides every mode (numpy's argmin of nothing was a traceback)
    code, out, err = run(capsys, "linear", "S0", "--set", "k1=31509678233.0", "--damping", "0",
                         "--json")
    assert code == 3 and out == "" and one_error_line(err) and "no mode" in err


def test_isdref_error_exit_codes():
    assert IsdrefError.exit_code == 2 and NumericalError.exit_code == 3
    assert issubclass(NumericalError, IsdrefError)


def test_a_slow_undamped_mode_is_no_rk4_instability():
    # An open damper (cmin = 0) can leave a slow mode on the imaginary axis: |R(i y)| =
    # 1 - y^6/72 + ... rounds to 1 + 2.2e-16 at y = 1.6487e-4 (found by a sweep), which
    # once read as |R| > 1.
    lam = np.array([-3e-15 + 0.16487j, -3e-15 - 0.16487j])
    assert guards.check_rk4_step(1e-3, [("c = 0 N s/m", lam)]) == []
    # beyond the stability bound (|y| > 2.83) the same mode is still refused
    with pytest.raises(NumericalError, match="stability bound"):
        guards.check_rk4_step(3.4 / 0.16487, [("c = 0 N s/m", lam)])


# --- each guard at its threshold, with its exact message ------------------------------

def _R(z):
    """RK4's amplification written out: the Taylor polynomial of exp to degree 4."""
    return sum(z ** k / math.factorial(k) for k in range(5))


def _eps(z):
    """Relative eigenvalue error of one step, from _R (the definition in guards' docstring)."""
    return abs(cmath.log(_R(z)) - z) / abs(z)


def _real_axis_bound(level):
    """Largest x with eps(-x) <= level on the negative real axis (eps grows with x there)."""
    from scipy.optimize import brentq
    return brentq(lambda x: _eps(-x) - level, 1e-3, 2.7, xtol=1e-15, rtol=1e-15)


def test_rk4_factor_and_error_against_the_taylor_polynomial():
    # 1e-15 relative: the Horner and the power-sum forms differ by a few roundings
    for z in (0.3, -1.7 + 0.4j, 2j, -2.785):
        assert guards.rk4_factor(z) == pytest.approx(_R(z), rel=1e-15, abs=1e-15)
        assert guards.rk4_error(z) == pytest.approx(_eps(z), rel=1e-12)   # log of ~1: 1e-12
    z = np.array([-0.5, 1j, -3.0])
    np.testing.assert_allclose(guards.rk4_error(z), [_eps(v) for v in z], rtol=1e-12)
    with warnings.catch_warnings():                   # z = 0 is 0 / 0: nan, without a warning
        warnings.simplefilter("error")
        assert np.isnan(guards.rk4_error(0.0))


@pytest.mark.parametrize("scale", [1e-4, 1.0, 1e4, 1e7])
def test_step_bounds_on_the_real_axis_scale_with_the_mode(scale):
    # the bounds are |z| bounds divided by |lambda|: stable to -2.785293563405 (RK4's real
    # stability interval), accurate and warn from a root solve of eps(-x) = 1e-2, 1e-4.
    # 1e-12 relative: bisection and brentq both resolve the boundary to a few ulp; the
    # predicates round at ~1e-16 and eps has slope ~4 eps / x there
    b = guards.step_bounds(-scale)
    assert set(b) == {"stable", "accurate", "warn"}
    assert b["stable"] == pytest.approx(2.785293563405 / scale, rel=1e-12)
    assert b["accurate"] == pytest.approx(_real_axis_bound(1e-2) / scale, rel=1e-12)
    assert b["warn"] == pytest.approx(_real_axis_bound(1e-4) / scale, rel=1e-12)
    assert guards.ACCURACY_REFUSE == 1e-2 and guards.ACCURACY_WARN == 1e-4


def _what(lam, label):
    hz, zeta = abs(lam) / (2 * math.pi), -lam.real / abs(lam)
    return f"the fastest mode ({hz:.4g} Hz, damping ratio {zeta:.3g}, at {label})"


def _bounds(scale):
    return (f"stable for dt < {2.785293563405 / scale:.3g} s, accurate to 1 % for dt <= "
            f"{_real_axis_bound(1e-2) / scale:.3g} s, to 0.01 % for dt <= "
            f"{_real_axis_bound(1e-4) / scale:.3g} s")


def test_check_rk4_step_messages():
    # a real mode at -1000 /s (159.2 Hz, damping ratio 1) next to slower ones, under
    # its label and another, as arrays and as a scalar (the worst mode neither first nor
    # last)
    modes = [("c = 1000 N s/m", np.array([-1.0, -1000.0])), ("c = 0 N s/m", -10.0)]
    what, bounds = _what(-1000.0 + 0j, "c = 1000 N s/m"), _bounds(1000.0)
    assert guards.check_rk4_step(1e-4, modes) == []                   # eps(-0.1) = 8e-7
    # z = -0.5: eps = 7.9e-4, within 1 %, beyond 0.01 %
    assert guards.check_rk4_step(5e-4, modes) == [
        f"dt = 0.0005 s misplaces {what} by {100 * _eps(-0.5):.2g} % per step ({bounds})"]
    # z = -2: |R| = 1/3, eps = 45 %
    with pytest.raises(NumericalError) as info:
        guards.check_rk4_step(2e-3, modes)
    assert str(info.value) == (f"dt = 0.002 s is beyond RK4's accuracy bound for {what}: one step "
                               f"misplaces its eigenvalue by {100 * _eps(-2.0):.2g} %; {bounds}")
    # z = -3: |R| = 1.375 (unstable, though below 2)
    with pytest.raises(NumericalError) as info:
        guards.check_rk4_step(3e-3, modes)
    assert str(info.value) == f"dt = 0.003 s is beyond RK4's stability bound for {what}: {bounds}"
    assert guards.check_rk4_step(1e-3, []) == []


def test_check_rk4_step_judges_the_unstable_mode_before_the_larger_error():
    # z = -2.79 is (just) unstable with eps = 1.003; z = +-2.5 j is stable with eps = 2.19:
    # the message is about the unstable one
    assert abs(_R(-2.79)) > 1 > abs(_R(2.5j)) and _eps(2.5j) > _eps(-2.79)
    modes = [("oscillating", np.array([2500j, -2500j])), ("real", np.array([-2790.0]))]
    with pytest.raises(NumericalError, match=r"stability bound for the fastest mode \(444 Hz, "
                                             r"damping ratio 1, at real\)"):
        guards.check_rk4_step(1e-3, modes)


def test_check_rk4_step_leaves_rigid_and_growing_modes_alone():
    # |lambda| < 1e-12 (rigid) and Re lambda > 0 (growing) are judged elsewhere, however
    # large the step; they do not hide the mode that is judged
    assert guards.check_rk4_step(10.0, [("rigid", [0.0, 1e-13j, -9e-13]),
                                        ("growing", [0.5, 2000.0])]) == []
    out = guards.check_rk4_step(5e-4, [("rigid", [0.0]), ("growing", [2000.0 + 0j]),
                                       ("c = 1000 N s/m", [-1000.0]), ("c = 0 N s/m", [-1.0])])
    assert len(out) == 1 and "at c = 1000 N s/m)" in out[0]
    # at the limits: |lambda| = 1e-12 exactly, and Re lambda = 0 exactly, are judged
    with pytest.raises(NumericalError, match="stability bound"):
        guards.check_rk4_step(3e12, [("slow", [-1e-12])])
    with pytest.raises(NumericalError, match="stability bound"):
        guards.check_rk4_step(3e-3, [("undamped", [1000j, -1000j])])  # |z| = 3 > 2 sqrt 2


def test_check_mass_matrix_threshold_and_message():
    guards.check_mass_matrix(np.zeros((0, 0)))                    # no dynamic coordinates
    guards.check_mass_matrix(np.diag([1.0, 1e-12]))               # condition number 1e12
    with pytest.raises(NumericalError) as info:
        guards.check_mass_matrix(np.diag([1e12 + 0.5, 1.0]), ["zs", "junction 2"])
    assert str(info.value) == (
        "the mass matrix is ill-conditioned (condition number 1e+12 > 1e+12; diagonal zs 1e+12 "
        "kg, junction 2 1 kg): masses and inertances this far apart leave no significant digits")
    with pytest.raises(NumericalError) as info:                   # singular, no names
        guards.check_mass_matrix(np.diag([2.0, 0.0]))
    assert str(info.value).startswith("the mass matrix is ill-conditioned (condition number "
                                      "inf > 1e+12; diagonal 0 2 kg, 1 0 kg):")


def test_check_spread_threshold_and_message():
    guards.check_spread(np.array([-1.0, -1e9]), "S3")             # ratio 1e9: at the limit
    guards.check_spread(np.array([0.0, -3 + 4j, -5e9]), "S3")     # zeros left out; |-3+4j| = 5
    guards.check_spread(np.zeros(3))
    with pytest.raises(NumericalError) as info:
        guards.check_spread(np.array([-1.0, -(1e9 + 0.5)]), "S3 at c = 0")
    assert str(info.value) == ("S3 at c = 0: the modes span 1 to 1e+09 rad/s (ratio 1e+09 > "
                               "1e+09); no double-precision solve resolves both ends")
    with pytest.raises(NumericalError) as info:
        guards.check_spread(np.array([-2.0, -3e10]))
    assert str(info.value) == (": the modes span 2 to 3e+10 rad/s (ratio 1.5e+10 > 1e+09); no "
                               "double-precision solve resolves both ends")
    for bad in (np.nan, np.inf):
        with pytest.raises(NumericalError) as info:
            guards.check_spread(np.array([-1.0, bad]), "S1")
        assert str(info.value) == "S1: the model's eigenvalues are not finite"


def test_check_finite_message():
    guards.check_finite({"J1": 1.0, "J2": [1.0, 2.0]}, "x")
    guards.check_finite(np.ones((2, 2)), "x")
    with pytest.raises(NumericalError) as info:
        guards.check_finite({"J1": 1.0, "J2": np.nan, "J3": [1.0, np.inf]}, "the RMS")
    assert str(info.value) == "the RMS is not finite (J2, J3)"
    with pytest.raises(NumericalError) as info:
        guards.check_finite(np.array([[1.0, np.nan], [-np.inf, 1.0]]), "the state")
    assert str(info.value) == "the state is not finite (1, 2)"
    with pytest.raises(NumericalError) as info:                   # the first six only
        guards.check_finite(np.full(8, np.nan), "y")
    assert str(info.value) == "y is not finite (0, 1, 2, 3, 4, 5)"


# --- NaN fails every guard -----------------------------------------------------------------

NAN = float("nan")


def test_exceeds_lets_no_nan_through():
    assert guards.exceeds(NAN, 1.0) and guards.exceeds([0.1, NAN], 1.0)
    assert guards.exceeds(math.inf, 1e300) and not guards.exceeds([0.1, 1.0], 1.0)
    assert not (NAN > 1.0)                      # why: the comparison a guard must not use


@pytest.mark.parametrize("guard", [
    lambda: guards.check_rk4_step(1e-3, [("c = 1000 N s/m", np.array([-1 + 10j, NAN]))]),
    lambda: guards.check_rk4_step(1e-3, [("c = 1000 N s/m", np.array([complex(NAN, 5.0)]))]),
    lambda: guards.check_mass_matrix(np.array([[1.0, 0.0], [0.0, NAN]]), ["zs", "zu"]),
    lambda: guards.check_spread(np.array([-1.0, NAN])),
    lambda: guards.check_finite({"J1": NAN}, "the RMS"),
])
def test_every_guard_refuses_nan(guard):
    with pytest.raises(NumericalError):
        guard()


def test_a_nan_lyapunov_solution_is_refused(monkeypatch):
    car = quartercar.build("S0")
    monkeypatch.setattr(linear.control, "lyap", lambda A, Q: np.full_like(A, NAN))
    with pytest.raises(NumericalError):
        linear.stationary_rms(car, car.c, Road())


@pytest.mark.parametrize("gq", [1e-300, 1e-20, 1e300, 1e308])
def test_rms_scales_with_sqrt_gq_over_every_double(gq):
    # every RMS of the closed loop is linear in the noise gain: J(Gq) = J(Gq0) sqrt(Gq / Gq0)
    # (before: 1e300 gave J1 = 1.8e-150 through a NaN residual, 1e308 a traceback)
    car, ref = quartercar.build("S0"), Road(gq=2.56e-4)
    J0 = linear.stationary_rms(car, car.c, ref)
    J = linear.stationary_rms(car, car.c, Road(gq=gq))
    for k in ("J1", "J2", "J3"):
        assert J[k] == pytest.approx(J0[k] * (math.sqrt(gq) / math.sqrt(2.56e-4)), rel=1e-12)
    out = cli.main(["linear", "S0", "--gq", repr(gq), "--json"])
    assert out == 0


def test_no_guard_is_written_so_that_nan_passes():
    # a guard "if x > LIMIT: raise" is false for NaN; guards use exceeds() or "not (x <= t)"
    import re
    from pathlib import Path
    pattern = re.compile(r"^\s*(el)?if [^#]*\b\w+ > [A-Z_]*(TOL|LIMIT|RESIDUAL|FLAG|REFUSE|WARN)"
                         r"\b")
    package = Path(guards.__file__).parent
    offenders = [f"{p.name}:{i}" for p in package.glob("*.py")
                 for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert not offenders
