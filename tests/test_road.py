"""Road model (eq. 14): exact OU sampling, spectra, grades."""
import math

import numpy as np
import pytest
from scipy.signal import welch

from isdref.errors import IsdrefError
from isdref.road import GRADES, LITERAL_GAIN, Road, RoadStream


def test_iso_grades():
    assert GRADES["A"] == 16e-6
    assert GRADES["C"] == pytest.approx(2.56e-4, rel=1e-15)
    assert GRADES["H"] == pytest.approx(16e-6 * 4**7, rel=1e-15)


def test_default_coefficients():
    r = Road()
    assert r.omega_c == pytest.approx(0.111 * 20)
    assert r.gain == pytest.approx(2 * math.pi * 0.1 * math.sqrt(2.56e-4 * 20))
    assert Road(gain_coeff=LITERAL_GAIN).gain == pytest.approx(4.44 * math.sqrt(2.56e-4 * 20))
    # white-noise integral of the PSD equals the variance g^2 / (2 omega_c)
    f = np.linspace(0, 1e5, 2_000_001)
    assert np.trapezoid(r.psd(f), f) == pytest.approx(r.variance, rel=1e-4)


def test_sample_psd_matches_analytic(rng):
    # 2^20 samples at dt = 0.01 s, Welch with 4096-sample Hann segments (~511
    # segments at 50 % overlap): each bin has ~4.5 % relative standard error;
    # averaged over 64-bin bands ~0.6 %. 3 % is five standard errors.
    road, dt = Road(), 0.01
    z = road.sample(2**20, dt, rng)
    f, G = welch(z, fs=1 / dt, nperseg=4096)
    exact = road.sampled_psd(f, dt)
    bands = slice(8, 8 + 31 * 64)            # skip the lowest bins (window leakage)
    ratio = (G[bands] / exact[bands]).reshape(-1, 64).mean(axis=1)
    assert np.max(np.abs(ratio - 1)) < 0.03
    # below 5 Hz the sampled spectrum is the continuous one to < 1 % (aliasing)
    low = (f > 0.2) & (f < 5)
    np.testing.assert_allclose(road.sampled_psd(f[low], dt), road.psd(f[low]), rtol=0.01)
    # variance: ~1e6 samples with correlation time 1/omega_c = 0.45 s (45 samples):
    # ~2e4 independent samples, relative s.e. of the variance ~1 %; 5 % is 5 s.e.
    assert np.var(z) == pytest.approx(road.variance, rel=0.05)


def test_stream_in_pieces_equals_one_path():
    road, dt = Road(grade="D", speed=15.0), 1e-3
    whole = road.sample(3000, dt, np.random.default_rng(7))
    s = RoadStream(road, dt, np.random.default_rng(7))
    pieces = np.concatenate([[s.z], s.take(1000), s.take(1500), s.take(500)])
    np.testing.assert_array_equal(whole, pieces)


def test_same_seed_same_road():
    a = Road().sample(1000, 1e-3, np.random.default_rng(3))
    b = Road().sample(1000, 1e-3, np.random.default_rng(3))
    assert np.array_equal(a, b)


def test_exact_step_is_exact_for_large_steps(rng):
    # the exact OU step keeps the stationary variance for any dt (Euler would not)
    road, dt = Road(), 2.0
    z = road.sample(200_000, dt, rng)
    # samples 2 s apart are nearly independent (phi = exp(-4.44)); s.e. ~0.3 %
    assert np.var(z) == pytest.approx(road.variance, rel=0.02)


@pytest.mark.parametrize("kwargs", [{"grade": "Z"}, {"speed": -1.0}, {"speed": float("nan")},
                                    {"gq": 0.0}, {"cutoff_coeff": float("inf")}])
def test_bad_road(kwargs):
    with pytest.raises(IsdrefError):
        Road(**kwargs)
