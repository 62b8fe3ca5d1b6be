"""Tests that bite: each one fails with a bug a mutation audit planted and no other test
caught (or only the golden file did), and checks its quantity against an independent
oracle. The bug each guards against is named in its comment.
"""
import json
from pathlib import Path

import numpy as np
import pytest

from isdref import engine, figures, linear, optimize, quartercar, table2
from isdref.road import Road

GOLDEN = Path(__file__).resolve().parents[1] / "validation" / "golden" / "table2.json"


@pytest.fixture(scope="module")
def t2(table2_result):
    return table2_result


def test_table2_bands_are_the_5_95_percentiles_of_single_runs(t2):
    # bug: bands from the 10-90 % percentiles. Oracle: the per-seed RMS of the runs,
    # checked against the engine for two seeds (a run's numbers do not depend on the
    # batch around it, bit for bit), percentiles taken here; and the golden file's bands.
    golden = json.loads(GOLDEN.read_text())
    for name in ("S0", "S4"):
        law = "passive" if name == "S0" else "pdd"
        J = engine.simulate(name, None, law, [3, 6], 50.0).J[0]
        for i, k in enumerate(("J1", "J2", "J3")):
            assert [t2[name]["cells"][k]["samples"][s] for s in (3, 6)] == J[:, i].tolist()
    for name in table2.STRUCTURES:
        for k in ("J1", "J2", "J3"):
            samples = t2[name]["cells"][k]["samples"]
            assert len(samples) == 8
            lo, hi = np.percentile(samples, [5, 95])
            assert t2[name]["band"][k] == pytest.approx([lo, hi], rel=1e-12)
            assert t2[name]["band"][k] == pytest.approx(golden[name]["band"][k], rel=1e-9)


def test_damper_regime_fractions_match_the_recorded_command():
    # bug: cmin and cmax swapped in the regime statistics. Oracle: the damper command
    # the kernel records at the same samples, classified here.
    res = engine.simulate("S4", None, "pdd", [0, 1], 10.0, record_every=1)
    p = quartercar.build("S4").params
    c = res.history[0, :, 3]
    tol = 1e-9 * p["cmax"]
    np.testing.assert_allclose(res.frac_min[0], (c <= p["cmin"] + tol).mean(axis=1), atol=1e-12)
    np.testing.assert_allclose(res.frac_max[0], (c >= p["cmax"] - tol).mean(axis=1), atol=1e-12)
    assert np.all(res.frac_min[0] > 0.05) and np.all(res.frac_max[0] > 0.01)


def test_stationary_start_has_the_road_variance():
    # bug: the road's first sample drawn with the variance instead of the standard
    # deviation. Oracle: the variance g^2 / (2 omega_c) of eq. 14; 4000 seeds give a
    # relative standard error of sqrt(2 / 4000) = 2.2 %, so 10 % is 4.5 s.e.
    road = Road()
    z0 = np.array([road.sample(0, 1e-3, np.random.default_rng(s))[0] for s in range(4000)])
    assert np.var(z0) == pytest.approx(road.variance, rel=0.10)


def test_pdd_in_range_makes_the_damper_power_zero_for_s1():
    # bug: the sign of the inerter term in S1's exact algebraic-loop slope. Oracle: at an
    # in-range command the total suspension power W = v (F_rest + c v) is zero, with
    # F_rest evaluated at the accelerations that command produces (eq. 12).
    car = quartercar.build("S1")
    pk = engine.pack([car])
    ctrl = engine.controllers.for_car("pdd", car)
    cp = ctrl.as_array()[None]
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(200):
        x = rng.standard_normal(car.n_states) * np.r_[0.01, 0.01, 0.3, 0.3]
        zr = 0.005 * rng.standard_normal()
        c = engine.damping_command(pk.Cm, pk.dr, pk.du, x, zr, 0.0, 1, cp, False, np.inf,
                                   np.inf, 0.0)
        if not (ctrl.cmin < c < ctrl.cmax):
            continue
        Cm, Dm = car.measure()
        v = Cm[3] @ x
        u = c * v
        f_rest = Cm[6] @ x + Dm[6, 0] * zr + Dm[6, 1] * u
        assert v * (f_rest + u) == pytest.approx(0.0, abs=1e-9 * abs(v * f_rest))
        checked += 1
    assert checked > 20


def test_spectra_study_uses_common_random_numbers():
    # bug: one system's road drawn from seed s + 1. Oracle: S0 is linear, so the H1
    # estimate of its body-acceleration gain equals the exact linear gain and its
    # coherence with the road velocity is ~1 (measured 0.99); a different road drops
    # the coherence to ~0.02.
    d = figures.spectra_data(seeds=2, duration=100.0, nperseg=4096)
    f = d["f"]
    band = (f > 0.5) & (f < 12)
    assert np.median(d["coherence"]["S0"][band]) > 0.95
    exact = linear.body_acceleration_gain(quartercar.build("S0"), 1000.0, f[band])
    # H1 from 2 x 100 s (~96 Welch segments): a few per cent per bin; the median of the
    # ratio over the band is within 2 %
    assert np.median(d["gain_sim"]["S0"][band] / exact) == pytest.approx(1.0, abs=0.02)


def test_pio_landmark_centre_is_the_fitness_weighted_mean():
    # bug: eq. 20 weighted by f instead of 1/f. Oracle: the weighted mean written out,
    # and the centre lying nearer the best pigeon than the plain mean.
    U = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    f = np.array([0.1, 1.0, 4.0])
    w = 1 / (f + 1e-12)
    expected = (w[:, None] * U).sum(axis=0) / w.sum()
    centre = optimize.landmark_centre(U, f)
    np.testing.assert_allclose(centre, expected, rtol=1e-14)
    assert np.linalg.norm(centre - U[0]) < np.linalg.norm(U.mean(axis=0) - U[0])


# --- claim verdicts C4-C7 check their numbers --------------------------------------------

def _spectra(f, gain_s0, gain_s4, psd_s0, psd_s4):
    return {"f": f, "gain_sim": {"S0": gain_s0, "S4": gain_s4},
            "psd": {"S0": psd_s0, "S4": psd_s4}, "seeds": 1, "duration": 1.0}


def test_c4_fraction_is_the_share_of_the_band_below_s0():
    # S4's gain below S0's exactly on 0.2-10 Hz of the 0.2-15 Hz band
    f = np.linspace(0, 20, 2001)
    s0 = np.ones_like(f)
    s4 = np.where(f < 10.0, 0.5, 2.0)
    v = figures.verdict_c4(_spectra(f, s0, s4, np.ones((3, f.size)), np.ones((3, f.size))))
    band = (f >= 0.2) & (f <= 15)
    assert v["ours"]["fraction of 0.2-15 Hz where S4 (PDD) < S0"] == pytest.approx(
        np.mean(f[band] < 10.0), abs=1e-12)
    assert v["verdict"] == "partly reproduced"
    assert figures.verdict_c4(_spectra(f, s0, 0.5 * s0, s0[None], s0[None]))["verdict"] == \
        "reproduced"


def test_c6_ratios_are_band_power_ratios():
    # PSD of S4 = 0.5 x S0 for the acceleration, 2 x for working space below 1 Hz and
    # 0.5 x above, 0.25 x tire load: every ratio is known in closed form
    f = np.linspace(0, 20, 4001)
    base = 1.0 + f
    psd0 = np.vstack([base, base, base])
    psd4 = np.vstack([0.5 * base, np.where(f <= 1.0, 2.0, 0.5) * base, 0.25 * base])
    v = figures.verdict_c6(_spectra(f, base, base, psd0, psd4))
    r = v["ours"]["S4/S0 band power"]
    assert r["acc 0-15 Hz"] == pytest.approx(0.5, rel=1e-12)
    assert r["travel 0-1 Hz"] == pytest.approx(2.0, rel=1e-12)
    assert r["travel 1-2 Hz"] == pytest.approx(0.5, rel=1e-12)
    assert r["tire 2-4 Hz"] == pytest.approx(0.25, rel=1e-12)
    assert v["verdict"] == "partly reproduced"          # "most below 5 Hz" fails: equal ratios
    assert not v["checks"]["acc: most improvement below 5 Hz"]


def test_c5_trends_from_a_known_grid():
    # J1 = (cmin - 200)^2 + (1e4 - cmax): minimal at cmin = 200 with cmax at its limit;
    # J2 and J3 fall with both
    cmin, cmax = np.linspace(0, 2000, 11), np.linspace(0, 1e4, 21)
    CM, CX = np.meshgrid(cmin, cmax, indexing="ij")
    J = np.array([(CM - 200) ** 2 + (1e4 - CX), 1 / (1 + CM + CX), 1 / (1 + CM + 0.1 * CX)])
    v = figures.verdict_c5({"cmin": cmin, "cmax": cmax, "J": J, "star": (9961.0, 788.0)})
    assert v["ours"]["J1 argmin cmin at cmax max (N s/m)"] == 200.0
    assert all(v["checks"].values()) and v["verdict"] == "reproduced"
    J[1] = -J[1]                                          # J2 now rises with cmin, cmax
    v = figures.verdict_c5({"cmin": cmin, "cmax": cmax, "J": J, "star": (9961.0, 788.0)})
    assert not v["checks"]["J2 falls as cmin grows"] and v["verdict"] == "partly reproduced"


def test_c7_compares_the_jerk_numbers():
    rows = [{"structure": "S0", "law": "passive", "jerk_rms": 100.0, "switches_per_s": 0.0}]
    jerks = {"passive": 90.0, "pdd": 130.0, "skyhook": 500.0, "groundhook": 400.0, "add": 568.0,
             "sh-add": 848.0}
    rows += [{"structure": "S4", "law": k, "jerk_rms": j, "switches_per_s": 1.0}
             for k, j in jerks.items()]
    v = figures.verdict_c7(rows)
    assert v["ours"]["RMS jerk (m/s^3)"]["pdd"] == 130.0 and v["verdict"] == "reproduced"
    rows[2]["jerk_rms"] = 160.0                           # PDD 1.6x passive: only partly
    assert figures.verdict_c7(rows)["verdict"] == "partly reproduced"
    rows[2]["jerk_rms"] = 600.0                           # above ADD: not reproduced
    assert figures.verdict_c7(rows)["verdict"] == "not reproduced"
