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


WHITE = dict(kind="white-velocity", speed=25.0, gq=5e-5)


def test_describe():
    # the docstring's example, and a road given by Gq on the white-velocity input
    assert Road().describe() == "grade C road at 20 m/s (eq. 14, omega_c 2.22 rad/s)"
    assert Road(grade="e", speed=12.5).describe() == \
        "grade E road at 12.5 m/s (eq. 14, omega_c 1.39 rad/s)"
    assert Road(**WHITE).describe() == "Gq 5e-05 m^3 road at 25 m/s (road velocity white noise)"


def test_to_dict():
    # settings and the derived coefficients of eq. 14, by hand
    assert Road().to_dict() == {
        "kind": "filtered", "grade": "C", "speed": 20.0, "gq": 2.56e-4,
        "omega_c": pytest.approx(0.111 * 20.0, rel=1e-15),
        "gain": pytest.approx(2 * math.pi * 0.1 * math.sqrt(2.56e-4 * 20.0), rel=1e-15)}
    assert Road(**WHITE).to_dict() == {
        "kind": "white-velocity", "grade": "C", "speed": 25.0, "gq": 5e-5, "omega_c": 0.0,
        "gain": pytest.approx(2 * math.pi * 0.1 * math.sqrt(5e-5 * 25.0), rel=1e-15)}


def test_sampled_psd_closed_form():
    # AR(1) spectrum 2 dt sd^2 / (1 - 2 phi cos(w dt) + phi^2), written with the cosine;
    # float32 frequencies are evaluated in double (1e-12 relative: round-off; single
    # precision would be ~1e-7 off)
    road, dt = Road(), 0.01
    f32 = np.array([0.013, 0.37, 2.9, 11.1, 31.7, 49.3], dtype=np.float32)
    phi, sd = math.exp(-road.omega_c * dt), road.ou_step(dt)[1]
    wdt = 2 * np.pi * f32.astype(float) * dt
    exact = 2 * dt * sd**2 / (1 - 2 * phi * np.cos(wdt) + phi**2)
    np.testing.assert_allclose(road.sampled_psd(f32, dt), exact, rtol=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    ({"grade": "Z"}, "unknown road grade 'Z'; choose one of A..H"),
    ({"kind": "pink"}, "unknown road 'pink'; choose one of filtered, white-velocity"),
    ({"speed": -1.0}, "road speed must be a positive finite number, got -1.0"),
    ({"speed": 0.0}, "road speed must be a positive finite number, got 0.0"),
    ({"speed": "20"}, "road speed must be a positive finite number, got '20'"),
    ({"cutoff_coeff": float("inf")}, "road cutoff_coeff must be a positive finite number, got inf"),
    ({"gain_coeff": 0.0}, "road gain_coeff must be a positive finite number, got 0.0"),
    ({"gq": float("nan")}, "road gq must be a positive finite number, got nan"),
])
def test_bad_road_messages(kwargs, message):
    with pytest.raises(IsdrefError) as err:
        Road(**kwargs)
    assert str(err.value) == message


def test_road_checks():
    # cutoff_coeff is unused (and unchecked) on the white-velocity road; a grade is
    # read case-insensitively; the step must be positive
    assert Road(kind="white-velocity", cutoff_coeff=-1.0).omega_c == 0.0
    assert Road(grade="h").roughness == GRADES["H"]
    with pytest.raises(IsdrefError) as err:
        Road().ou_step(0.0)
    assert str(err.value) == "road dt must be a positive finite number, got 0.0"


def test_ou_step_and_psd_closed_forms():
    # phi = exp(-omega_c dt), sd^2 = g^2 (1 - phi^2) / (2 omega_c); Wiener step
    # g sqrt(dt) on the white-velocity road; G(f) = 2 g^2 / (omega_c^2 + (2 pi f)^2).
    # 1e-14 relative: round-off of the two forms (expm1 against 1 - exp)
    road, dt = Road(grade="D", speed=15.0), 0.02
    g, wc = road.gain, road.omega_c
    phi, sd = road.ou_step(dt)
    assert phi == pytest.approx(math.exp(-wc * dt), rel=1e-15)
    assert sd == pytest.approx(g * math.sqrt((1 - math.exp(-2 * wc * dt)) / (2 * wc)), rel=1e-14)
    white = Road(**WHITE)
    assert white.ou_step(dt) == (1.0, pytest.approx(white.gain * math.sqrt(dt), rel=1e-15))
    f32 = np.array([0.0, 0.13, 1.7, 23.0], dtype=np.float32)
    w = 2 * np.pi * f32.astype(float)
    np.testing.assert_allclose(road.psd(f32), 2 * g**2 / (wc**2 + w**2), rtol=1e-14)
    assert white.variance == math.inf
    assert road.variance == pytest.approx(g**2 / (2 * wc), rel=1e-15)


@pytest.mark.parametrize("kwargs", [{}, WHITE])
def test_sample_is_the_exact_recursion(kwargs):
    # one stationary start sqrt(var) xi_0 (0 for the random walk), then
    # z[k+1] = phi z[k] + sd xi[k+1], the normals drawn in that order from the seed;
    # 1e-14: the same operations in compiled and Python arithmetic
    road, dt, n = Road(**kwargs), 0.01, 50
    phi, sd = road.ou_step(dt)
    r = np.random.default_rng(11)
    z0 = math.sqrt(road.variance) * r.standard_normal() if kwargs == {} else 0.0
    xi = r.standard_normal(n)
    expected = [z0]
    for x in xi:
        expected.append(phi * expected[-1] + sd * x)
    z = road.sample(n, dt, np.random.default_rng(11))
    assert z.shape == (n + 1,)
    np.testing.assert_allclose(z, expected, rtol=1e-14, atol=1e-300)
    if kwargs:
        assert z[0] == 0.0
    # take() without the start, into a given array, continues the same path
    s = RoadStream(road, dt, np.random.default_rng(11))
    assert s.z == z[0]
    buf = np.empty(20)
    got = s.take(20, out=buf)
    assert got is buf
    np.testing.assert_array_equal(buf, z[1:21])
    assert s.z == z[20]
    head = s.take(5, include_start=True)
    np.testing.assert_array_equal(head, z[20:26])
