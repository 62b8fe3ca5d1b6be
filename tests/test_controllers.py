"""Damping laws (eq. 12 and the baselines)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isdref import controllers as K
from isdref import cli, quartercar
from isdref.errors import IsdrefError

# no subnormal numbers: a force or damping of 5e-324 is no physics, and their round-off
# (1.5e-323 vs 1e-323) is not the law's
finite = st.floats(-1e4, 1e4, allow_nan=False, allow_subnormal=False)


@settings(max_examples=2000, deadline=None)
@given(x=st.floats(-0.1, 0.1), v=st.floats(-2, 2).filter(lambda v: abs(v) > 1e-6),
       f0=finite, slope=st.floats(0.5, 1.0), cmin=st.floats(0, 1e4, allow_subnormal=False),
       width=st.floats(0, 1e4, allow_subnormal=False))
def test_clip_form_equals_case_form(x, v, f0, slope, cmin, width):
    # W_d(c) = v f0 + c v^2 slope grows with c, so eq. 12's cases are a clip of the
    # root -f0/(v slope); the two computations round differently only at a tie,
    # hence 1e-12 relative.
    cmax = cmin + width
    a = K.pdd_cases(x, v, f0, slope, cmin, cmax, 1e-6)
    b = K.pdd_clip(v, f0, slope, cmin, cmax)
    assert a == pytest.approx(b, rel=1e-12, abs=1e-9)
    assert cmin <= a <= cmax


def test_pdd_makes_power_zero_inside_range():
    x, v, f0 = 0.01, 0.2, -300.0              # root c = 1500 N s/m
    c = K.pdd_cases(x, v, f0, 1.0, 500.0, 5000.0, 1e-6)
    assert c == pytest.approx(1500.0)
    assert v * f0 + c * v * v == pytest.approx(0.0, abs=1e-9)


def test_pdd_transition_case_first():
    # v = 0 satisfies the literal cmin case too; the transition case wins (DIGEST 3)
    assert K.pdd_cases(0.01, 0.0, 100.0, 1.0, 500.0, 5000.0, 1e-6) == 2750.0
    assert K.pdd_cases(0.0, 0.0, 0.0, 1.0, 500.0, 5000.0, 1e-6) == 500.0
    assert K.pdd_cases(0.01, 5e-7, 100.0, 1.0, 500.0, 5000.0, 1e-6) == 2750.0


@pytest.mark.parametrize("law, meas, expected", [
    ("skyhook", dict(vs=1.0, v=0.5), "cmax"), ("skyhook", dict(vs=-1.0, v=0.5), "cmin"),
    ("groundhook", dict(vu=-1.0, v=0.5), "cmax"), ("groundhook", dict(vu=1.0, v=0.5), "cmin"),
    ("add", dict(acc=2.0, v=0.5), "cmax"), ("add", dict(acc=-2.0, v=0.5), "cmin"),
    # SH-ADD: |acc| <= alpha |vs| -> skyhook branch, else ADD branch
    ("sh-add", dict(acc=0.1, vs=1.0, v=0.5), "cmax"),
    ("sh-add", dict(acc=-100.0, vs=1.0, v=0.5), "cmin"),
    ("sh-add", dict(acc=100.0, vs=-1.0, v=0.5), "cmax"),
])
def test_switching_laws(law, meas, expected):
    ctrl = K.Controller(law, cmin=300.0, cmax=4000.0)
    m = dict(x=0.0, v=0.0, vs=0.0, vu=0.0, f0=0.0, slope=1.0, acc=0.0) | meas
    assert ctrl(**m) == {"cmin": 300.0, "cmax": 4000.0}[expected]


def test_passive_law():
    assert K.Controller("passive", c_fixed=1234.0)(0.1, 0.2, 0.3, 0.4, 5.0, 1.0, 6.0) == 1234.0


@pytest.mark.parametrize("kwargs", [dict(law="lqr"), dict(cmin=5.0, cmax=1.0),
                                    dict(cmin=-1.0), dict(cmax=math.nan),
                                    dict(s1_loop="guess"), dict(update="never")])
def test_bad_controller(kwargs):
    with pytest.raises(IsdrefError):
        K.Controller(**({"cmin": 0.0, "cmax": 10.0} | kwargs))


def test_every_law_stays_in_range(rng):
    for law in K.LAWS[1:]:
        ctrl = K.Controller(law, cmin=200.0, cmax=3000.0)
        for m in rng.standard_normal((500, 7)) * (0.02, 0.3, 0.3, 0.3, 500, 0.2, 3):
            m[5] = 1.0 + abs(m[5])
            assert 200.0 <= ctrl(*m) <= 3000.0


def test_pdd_controller_passes_the_deflection():
    # At v = 0 the PDD law's transition case depends on x alone: (cmax + cmin) / 2 for a
    # deflected suspension, cmin at x = 0 (eq. 12, DIGEST section 3).
    ctrl = K.Controller("pdd", cmin=500.0, cmax=5000.0)
    assert ctrl(0.01, 0.0, 0.3, 0.1, 100.0, 1.0, 2.0) == 2750.0
    assert ctrl(0.0, 0.0, 0.3, 0.1, 100.0, 1.0, 2.0) == 500.0


@pytest.mark.parametrize("kwargs, message", [
    (dict(law="lqr"),
     "unknown controller 'lqr'; choose one of passive, pdd, skyhook, groundhook, add, sh-add"),
    (dict(s1_loop="guess"), "s1_loop must be one of ('exact', 'lagged'), got 'guess'"),
    (dict(update="never"), "update must be one of ('stage', 'step'), got 'never'"),
    (dict(cmin=-1.0), "controller cmin must be a finite number >= 0, got -1.0"),
    (dict(cmax=math.inf), "controller cmax must be a finite number >= 0, got inf"),
    (dict(c_fixed=-0.5), "controller c_fixed must be a finite number >= 0, got -0.5"),
    (dict(v_tol=math.nan), "controller v_tol must be a finite number >= 0, got nan"),
    (dict(alpha="9.4"), "controller alpha must be a finite number >= 0, got '9.4'"),
    (dict(cmin=5.0, cmax=1.5), "cmin (5) must not exceed cmax (1.5)"),
])
def test_bad_controller_messages(kwargs, message):
    with pytest.raises(IsdrefError) as err:
        K.Controller(**({"cmin": 0.0, "cmax": 10.0} | kwargs))
    assert str(err.value) == message


def test_controller_accepts_the_boundaries():
    # every coefficient may be 0 and the range may be a single value
    zero = K.Controller("pdd", cmin=0, cmax=0, c_fixed=0, v_tol=0, alpha=0)
    assert zero.as_array().tolist() == [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, math.inf]
    assert K.Controller("skyhook", cmin=3.0, cmax=3.0).cmax == 3.0


def test_controller_arrays_and_index():
    ctrl = K.Controller("sh-add", cmin=1.0, cmax=2.0, c_fixed=3.0, v_tol=4.0, alpha=5.0,
                        tau=6.0, f_max=7.0)
    assert ctrl.as_array().tolist() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    assert K.Controller().ideal and not ctrl.ideal
    assert [K.Controller(law).index for law in K.LAWS] == list(range(6))
    assert (K.PASSIVE, K.PDD, K.SH_ADD) == (0, 1, 5)


def test_for_car_takes_the_controlled_damper():
    # S4's controlled damper is c (Table 2 row: c = 1000, cmin = 788, cmax = 9961 N s/m);
    # the other options pass through
    car = quartercar.build("S4", {"c": 1234.0})
    ctrl = K.for_car("skyhook", car, v_tol=1e-3, update="step")
    assert ctrl == K.Controller("skyhook", 788.0, 9961.0, 1234.0, v_tol=1e-3, update="step")


def test_for_car_without_a_controlled_damper():
    # the series layout k | (c + b) has no direct damper branch: passive only, with a
    # zero range (no damper to command), and a clear refusal for any other law
    car = quartercar.build("series")
    assert K.for_car("passive", car, s1_loop="lagged") == K.Controller(
        "passive", 0.0, 0.0, 0.0, s1_loop="lagged")
    with pytest.raises(IsdrefError) as err:
        K.for_car("skyhook", car)
    assert str(err.value) == (
        "'skyhook' needs a controlled damper, a direct damper branch between the "
        "masses; 'k | (c + b)' has none (use law passive, or add one: 'c | ...')")
    assert cli.message(err.value).endswith("(use --controller passive, or add one: 'c | ...')")


def test_unknown_controller_options_are_one_line_everywhere():
    import dataclasses
    from isdref import engine, vehiclesim
    # the list the check uses is the Controller's own fields (a new field cannot be missed)
    assert set(K.OPTIONS) == {f.name for f in dataclasses.fields(K.Controller)} - {
        "law", "cmin", "cmax", "c_fixed"}
    with pytest.raises(IsdrefError, match="unknown controller option 'vtol'"):
        engine.simulate("S4", duration=0.5, vtol=1e-3)
    with pytest.raises(IsdrefError, match="unknown controller option 'stops'"):
        vehiclesim.setup("wang2024_half", "pdd", stops=(0.1, 1e5))


def test_the_controller_comparison_gives_paired_intervals_against_s0():
    # J1's change vs S0 is paired on common roads: its mean is the mean of per-seed ratios,
    # and its interval is Student's t over those (checked against scipy here)
    from scipy import stats
    from isdref import engine, figures
    rows = {(r["structure"], r["law"]): r for r in figures.controllers_data(seeds=3,
                                                                            duration=2.0)}
    s0 = engine.simulate("S0", None, "passive", range(3), 2.0).J[0][:, 0]
    sky = engine.simulate("S4", None, "skyhook", range(3), 2.0).J[0][:, 0]
    d = 100 * (sky / s0 - 1)
    half = stats.t.ppf(0.975, 2) * d.std(ddof=1) / np.sqrt(3)
    r = rows[("S4", "skyhook")]
    assert r["J1_vs_S0_pct"] == pytest.approx(d.mean(), rel=1e-12)
    assert r["J1_vs_S0_ci95_low"] == pytest.approx(d.mean() - half, rel=1e-12)
    assert r["J1_vs_S0_ci95_high"] == pytest.approx(d.mean() + half, rel=1e-12)
    assert r["J1"] == pytest.approx(sky.mean(), rel=1e-12)
    p = rows[("S0", "passive")]
    assert p["J1_vs_S0_pct"] == 0 and p["J1_vs_S0_ci95_low"] == p["J1_vs_S0_ci95_high"] == 0
