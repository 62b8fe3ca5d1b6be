"""Linear reference: Lyapunov RMS, frequency responses, modes, power balance."""
import re
import types

import control
import numpy as np
import pytest
from scipy.integrate import quad

from isdref import cli, linear, networks, paper, quartercar
from isdref.errors import IsdrefError, NumericalError
from isdref.road import Road

NAMES = ["S0", "S1", "S2", "S3", "S4"]


def closed_form_response(car, s):
    """Z_s/Z_r, Z_u/Z_r from eq. 1 in the Laplace domain with Y = s (Z(s) + c), Z the
    rational impedance of the strut without the controlled damper (k1/s + T(s))."""
    p = car.params
    num, den = networks.impedance(car.network())
    Y = s * (np.polyval(num, s) / np.polyval(den, s) + car.c)
    ms, mu, kt = p["ms"], p["mu"], p["kt"]
    # [ms s^2 + Y, -Y; -Y, mu s^2 + Y + kt] [Zs; Zu] = [0; kt Zr]
    det = (ms * s**2 + Y) * (mu * s**2 + Y + kt) - Y**2
    return Y * kt / det, (ms * s**2 + Y) * kt / det


INSIDE = [("k | (c + b)", dict(k=6e4, c=3000.0, b=300.0)),
          ("k | c | (k2 + c2)", dict(k=6e4, c=1500.0, k2=2e4, c2=2000.0)),
          ("k | c | (c2 + k2 + b)", dict(k=6e4, c=1500.0, k2=2e4, c2=2000.0, b=200.0))]


def _car(case):
    return quartercar.build(case) if isinstance(case, str) else \
        quartercar.build(case[0], case[1], "smith_wang2004")


@pytest.mark.parametrize("case", NAMES + INSIDE, ids=lambda c: c if isinstance(c, str) else c[0])
def test_frequency_response_equals_closed_form(case):
    # Assembly + reduction vs the rational algebra of eq. 13 inserted in eq. 1:
    # two independent computations; 1e-9 relative is round-off in matrices of
    # condition ~1e6 (masses vs stiffnesses).
    car = _car(case)
    p = car.params
    f = np.logspace(-1, np.log10(30), 300)
    s = 2j * np.pi * f
    H = linear.frequency_response(car, car.c, f)
    zs, zu = closed_form_response(car, s)
    np.testing.assert_allclose(H[0], s**2 * zs, rtol=1e-9)
    np.testing.assert_allclose(H[1], zs - zu, rtol=1e-9)
    np.testing.assert_allclose(H[2], p["kt"] * (zu - 1), rtol=1e-9)


def _breakpoints(car, c):
    """Resonances and their half-power widths at several scales (for quadrature)."""
    lam = np.linalg.eigvals(car.dynamics(c)[0])
    pts = []
    for l in lam[lam.imag > 0]:
        w, width = abs(l.imag), max(-l.real, 1e-12)
        pts += [w + k * width for k in (-100, -10, -3, -1, 0, 1, 3, 10, 100)]
    return sorted(p for p in pts if p > 0)


WHITE = Road(kind="white-velocity", speed=25.0, gq=5e-5)


# S4's 0.17 Hz mode has damping ratio 5e-9: its resonance is narrower than quad can
# resolve to 1e-8 and quad says so; the 1e-4 comparison with Lyapunov still decides.
@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("case, road", [(n, Road()) for n in NAMES] + [(c, WHITE) for c in INSIDE],
                         ids=lambda c: c if isinstance(c, str) else getattr(c, "kind", None)
                         or c[0])
def test_lyapunov_equals_spectral_integral(case, road):
    # sigma^2 = (1/pi) int_0^inf |H(jw)|^2 S_r(w) dw, S_r = g^2 / (omega_c^2 + w^2)
    # (omega_c = 0 for road velocity white noise: the road-relative Lyapunov form
    # against the absolute-coordinate frequency response, two independent routes).
    # Adaptive quadrature split at every resonance (down to its half-power width)
    # reaches 1e-7 relative, so 1e-4 is a loose but honest bound.
    car = _car(case)
    c = car.c
    sys = linear.road_to_outputs(car, c)
    lyap = linear.stationary_rms(car, c, road)

    def integrand(w, i):
        return abs(complex(sys(1j * w)[i, 0])) ** 2 * road.gain**2 / (road.omega_c**2 + w**2)

    edges = [0.0] + _breakpoints(car, c) + [2e3]
    for i, key in enumerate(("J1", "J2", "J3")):
        total = sum(quad(integrand, a, b, args=(i,), limit=200, epsabs=0, epsrel=1e-8)[0]
                    for a, b in zip(edges[:-1], edges[1:]))
        total += quad(integrand, 2e3, np.inf, args=(i,), limit=200)[0]
        assert np.sqrt(total / np.pi) == pytest.approx(lyap[key], rel=1e-4)


def _element_energy_rate(car, x, zr, zr_dot, c):
    """dH/dt and dissipation from element definitions (not the assembled matrices)."""
    A, B = car.dynamics(c)
    xdot = A @ x + B[:, 0] * zr
    r = car.real
    q, v, a = r.node_pos @ x, r.node_vel @ x, r.node_vel @ xdot
    p = car.params
    rate = p["ms"] * v[0] * a[0] + p["mu"] * v[1] * a[1]
    for e in car.edges:
        dq, dv, da = q[e.i] - q[e.j], v[e.i] - v[e.j], a[e.i] - a[e.j]
        rate += {"spring": dq * dv, "inerter": dv * da, "damper": 0.0}[e.element.kind] \
            * e.element.value
    rate += p["kt"] * (q[1] - zr) * (v[1] - zr_dot)                  # tire spring
    dissipated = c * (v[0] - v[1]) ** 2
    dissipated += sum(e.element.value * (v[e.i] - v[e.j]) ** 2
                      for e in car.edges if e.element.kind == "damper")
    return rate, dissipated


@pytest.mark.parametrize("case", NAMES + INSIDE, ids=lambda c: c if isinstance(c, str) else c[0])
def test_power_balance(case, rng):
    # stored-energy rate + dissipation = power delivered by the road, on random
    # states, for every element (dampers inside the network included); 1e-9
    # relative to the largest term is round-off of the inverse mass.
    car = _car(case)
    npos = car.real.W.shape[1]
    for _ in range(50):
        x = rng.standard_normal(car.n_states) * np.r_[np.full(npos, 0.01),
                                                       np.full(car.n_states - npos, 0.3)]
        zr, zr_dot = rng.standard_normal(2) * (0.01, 0.3)
        c = rng.uniform(0, 5000) if car.layout.controlled else 0.0
        rate, dissipated = _element_energy_rate(car, x, zr, zr_dot, c)
        q_u = (car.real.node_pos @ x)[1]
        power_in = car.params["kt"] * (zr - q_u) * zr_dot
        scale = max(abs(rate), abs(dissipated), abs(power_in))
        assert rate + dissipated - power_in == pytest.approx(0, abs=1e-9 * scale)


def test_s0_modes_and_stationarity():
    m = linear.modes(quartercar.build("S0"), 1000.0)
    assert m.stable and m.stationary
    assert 1.0 < m.min_damping_freq_hz < 1.5          # body mode of 320 kg on ~20 kN/m


def test_slowest_decay_time_is_the_two_mass_systems_own():
    # S0 is the classical two-mass quarter car: its poles are the roots of
    # det(M s^2 + C s + K), written here from ms, mu, k1, c, kt without the realization;
    # the slowest decay time is 1 / min(-Re s)
    car = quartercar.build("S0")
    p = car.params
    ms, mu, k, c, kt = p["ms"], p["mu"], p["k1"], 1000.0, p["kt"]
    a = np.polymul([ms, c, k], [mu, c, k + kt])
    a = np.polysub(a, np.polymul([c, k], [c, k]))             # det of the 2x2 polynomial matrix
    want = 1.0 / min(-np.roots(a).real)
    m = linear.modes(car, c)
    assert m.slowest_decay_s == pytest.approx(want, rel=1e-9)
    assert 0.1 < m.slowest_decay_s < 2.0
    assert linear.modes(quartercar.build("S3"), 1000.0).slowest_decay_s > 100.0   # 207 s


def test_s2_table2_has_nearly_undamped_mode():
    # b = 5 kg on k2 = 2544 N/m: sqrt(k2/b)/(2 pi) ~ 3.6 Hz, barely coupled to c
    car = quartercar.build("S2")
    m = linear.modes(car, 1000.0)
    assert m.stable and not m.stationary
    assert m.min_damping_ratio < 1e-3
    assert m.min_damping_freq_hz == pytest.approx(np.sqrt(2544 / 5) / (2 * np.pi), rel=0.05)


def test_unstable_without_damping_has_no_rms():
    # S0 with c = 0 has purely imaginary poles: no stationary RMS, an error that
    # names the modes (never a quiet NaN)
    with pytest.raises(NumericalError, match=r"1\.\d+ Hz .*undamped"):
        linear.stationary_rms(quartercar.build("S0"), 0.0, Road())


def test_body_acceleration_gain_units():
    # below the body resonance the body follows the road: |Zs''/Zr'| -> w
    car = quartercar.build("S0")
    g = linear.body_acceleration_gain(car, 1000.0, [0.01])
    assert g[0] == pytest.approx(2 * np.pi * 0.01, rel=1e-3)


def test_s0_rms_against_paper_row_is_reported():
    # Not a pass/fail on the paper: pins our exact value so a regression shows.
    res = linear.stationary_rms(quartercar.build("S0"), 1000.0, Road())
    assert res["J1"] == pytest.approx(1.8692328522976, rel=1e-10)
    assert res["J1"] / paper.table2()["S0"]["J1"] == pytest.approx(1.163, abs=1e-3)


def _two_dof(p, k, c):
    """A of the 2-DOF quarter car (states zs, zu, zs', zu') from its masses, a spring
    k and a damper c in parallel between them, and the tire: written by hand."""
    M = np.diag([p["ms"], p["mu"]])
    K = np.array([[k, -k], [-k, k + p["kt"]]])
    D = c * np.array([[1.0, -1.0], [-1.0, 1.0]])
    Mi = np.linalg.inv(M)
    return np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ D]])


def _min_damping(lam):
    zeta = -lam.real / np.abs(lam)
    k = int(np.argmin(zeta))
    return zeta[k], np.abs(lam[k]) / (2 * np.pi)


def test_s0_modes_equal_hand_built_two_dof():
    # min damping ratio and its frequency against the eigenvalues of the 2-DOF
    # matrices written from ms, mu, k1, c, kt; 1e-9 relative is round-off of two
    # eigen-solves of a matrix with entries up to kt/mu ~ 4e3
    car = quartercar.build("S0")
    p = car.params
    m = linear.modes(car, 1500.0)
    zeta, f = _min_damping(np.linalg.eigvals(_two_dof(p, p["k1"], 1500.0)))
    assert m.min_damping_ratio == pytest.approx(zeta, rel=1e-9)
    assert m.min_damping_freq_hz == pytest.approx(f, rel=1e-9)
    assert m.stable is True and m.stationary is True
    assert m.hidden_hz == []                       # nothing hidden in a stable car


def test_modes_with_a_slow_relaxation_mode():
    # k2 + c2 in series relaxes at ~k2/c2 = 0.01 1/s (|lambda| < 1): a real mode, zeta
    # exactly 1, never the least damped one. Hand-built A, states zs, zu, zj, zs', zu'
    # with k2 (zs - zj) = c2 (zj' - zu'); 1e-9 relative is eigen-solver round-off.
    p = dict(k=6e4, c=1500.0, k2=10.0, c2=1000.0)
    car = quartercar.build("k | c | (k2 + c2)", p, "smith_wang2004")
    ms, mu, kt = (car.params[n] for n in ("ms", "mu", "kt"))
    k, c, k2, c2 = p["k"], p["c"], p["k2"], p["c2"]
    A = np.array([
        [0, 0, 0, 1, 0],
        [0, 0, 0, 0, 1],
        [k2 / c2, 0, -k2 / c2, 0, 1],
        [(-k - k2) / ms, k / ms, k2 / ms, -c / ms, c / ms],
        [(k + k2) / mu, (-k - kt) / mu, -k2 / mu, c / mu, -c / mu]])
    lam = np.linalg.eigvals(A)
    assert np.abs(lam).min() < 0.02                # the slow mode is there
    zeta, f = _min_damping(lam)
    m = linear.modes(car, c)
    assert m.min_damping_ratio == pytest.approx(zeta, rel=1e-9)
    assert m.min_damping_freq_hz == pytest.approx(f, rel=1e-9)
    assert m.stationary and m.hidden_hz == []


def test_hidden_mode_of_two_identical_branches():
    # the antisymmetric motion of two identical (k2 + b) branches: b d'' = -k2 d, at
    # sqrt(k2/b)/(2 pi) Hz, neither excited nor seen; reported once, to 1e-6 Hz (f is
    # 0.17e-6 Hz from a rounding boundary, the eigen-solver's error ~1e-12 relative)
    vals = dict(k=6e4, c=1500.0, k2=2544.0, b=5.0, k3=2544.0, b2=5.0)
    car = quartercar.build("k | c | (k2 + b) | (k3 + b2)", vals, "smith_wang2004")
    f = np.sqrt(2544.0 / 5.0) / (2 * np.pi)
    assert abs((f * 1e6) % 1 - 0.5) > 0.1
    m = linear.modes(car, 1500.0)
    assert m.hidden_hz == [round(f, 6)]
    assert m.stable


class _Matrices:
    """A stand-in for a QuarterCar with given dynamics (for boundary cases no real
    strut hits exactly)."""

    def __init__(self, A):
        self.A = np.asarray(A, dtype=float)
        self.real = types.SimpleNamespace(translation=np.zeros(self.A.shape[0]))

    def energy(self, c):               # no damper the energy balance sees: nothing dropped
        n = self.A.shape[0]
        return np.eye(n), np.zeros((1, n)), np.zeros(1)

    def dynamics(self, c):
        return self.A, np.ones((self.A.shape[0], 1))

    def output_matrices(self, c):
        return np.ones((3, self.A.shape[0])), np.zeros((3, 1))


def test_stationary_at_exactly_the_damping_threshold(monkeypatch):
    # 'stationary' is False only when min_damping_ratio < STATIONARY_DAMPING: at
    # equality it is True. lambda = -3 +- 4i has |lambda| = 5 and zeta = 0.6 exactly in
    # double precision (2x2 standard form, hypot(3, 4) = 5).
    car = _Matrices([[-3.0, 4.0], [-4.0, -3.0]])
    monkeypatch.setattr(linear, "STATIONARY_DAMPING", 0.6)
    m = linear.modes(car, 0.0)
    assert m.min_damping_ratio == 0.6 and m.min_damping_freq_hz == 5 / (2 * np.pi)
    assert m.stationary is True
    monkeypatch.setattr(linear, "STATIONARY_DAMPING", np.nextafter(0.6, 1.0))
    assert linear.modes(car, 0.0).stationary is False


def _block_diag(*blocks):
    n = sum(b.shape[0] for b in blocks)
    A, i = np.zeros((n, n)), 0
    for b in blocks:
        A[i:i + b.shape[0], i:i + b.shape[0]] = b
        i += b.shape[0]
    return A


def _rot(sigma, f_hz):
    w = 2 * np.pi * f_hz
    return np.array([[sigma, w], [-w, sigma]])


def test_unstable_modes_message():
    # A hand-built A with chosen eigenvalues. The stiff block (column sums 1e9, 2-norm
    # and Frobenius norm ~5e8) makes the round-off band 1e-14 ||A||_1 = 1e-5 exactly.
    # Reported: every mode with real part >= -1e-5 (what _is_stable's strict
    # "< -1e-5" rejects), frequency to 1e-4 Hz, real part to 1e-6 1/s, 'undamped'
    # within the band, sorted by frequency.
    a = 2.5e8
    stiff = np.array([[-a, 0, 0, 0], [a, -1, 0, 0], [a, 0, -1, 0], [a, 0, 0, -1]])
    A = _block_diag(_rot(0.0, 1.23456), np.array([[0.0123456789]]), _rot(0.5, 2.5),
                    _rot(-1e-5, 0.75), _rot(-2e-5, 3.0), stiff)
    assert np.linalg.norm(A, 1) == 1e9 and 1e-14 * np.linalg.norm(A, 1) == 1e-5
    w = lambda f: 2j * np.pi * f
    lam = np.array([w(1.23456), -w(1.23456), 0.0123456789, 0.5 + w(2.5), 0.5 - w(2.5),
                    -1e-5 + w(0.75), -1e-5 - w(0.75), -2e-5 + w(3.0), -2e-5 - w(3.0),
                    -a, -1.0, -1.0, -1.0])
    assert linear._unstable_modes(lam, A) == (
        "a mode at 0 Hz with real part 0.012346 1/s (growing), "
        "a mode at 0.75 Hz with real part -1e-05 1/s (undamped), "
        "a mode at 1.2346 Hz with real part 0 1/s (undamped), "
        "a mode at 2.5 Hz with real part 0.5 1/s (growing)")


def test_undamped_s0_message_names_hand_built_frequencies():
    # S0 with c = 0: the two undamped frequencies of the 2-DOF M, K (to 1e-4 Hz; the
    # real parts are round-off, printed as 0 or -0)
    car = quartercar.build("S0")
    lam = np.linalg.eigvals(_two_dof(car.params, car.params["k1"], 0.0))
    f1, f2 = sorted({round(abs(x.imag) / (2 * np.pi), 4) for x in lam})
    with pytest.raises(NumericalError) as err:
        linear.stationary_rms(car, 0.0, Road())
    pattern = (rf"S0 with c = 0 N s/m on a grade C road at 20 m/s \(eq\. 14, omega_c 2\.22 "
               rf"rad/s\) has no stationary state: a mode at {f1:g} Hz with real part -?0 1/s "
               rf"\(undamped\), a mode at {f2:g} Hz with real part -?0 1/s \(undamped\)")
    assert re.fullmatch(pattern, str(err.value))


def test_orth_rank_decision():
    # singular values strictly above tol * the largest count (documented "above")
    assert linear._orth(np.diag([1.0, 1e-9]), 1e-9).shape == (2, 1)    # at tol: out
    assert linear._orth(np.diag([1.0, 2e-9]), 1e-9).shape == (2, 2)
    assert linear._orth(np.diag([1e3, 1e-7]), 1e-9).shape == (2, 1)    # relative: 1e-10
    assert linear._orth(np.diag([1e-3, 1e-11]), 1e-9).shape == (2, 2)  # relative: 1e-8
    one = linear._orth(np.array([[2.0]]), 1e-9)
    assert one.shape == (1, 1) and abs(one[0, 0]) == pytest.approx(1.0, rel=1e-15)
    assert linear._orth(np.zeros((3, 2)), 1e-9).shape == (3, 0)
    assert linear._orth(np.zeros((3, 0)), 1e-9).shape == (3, 0)
    # an orthonormal basis of the range of a rank-2 matrix (round-off tolerances)
    X = np.array([[1.0, 2.0, 3.0], [0.0, 1.0, 1.0], [1.0, 3.0, 4.0]])
    U = linear._orth(X, 1e-9)
    assert U.shape == (3, 2)
    np.testing.assert_allclose(U.T @ U, np.eye(2), atol=1e-14)
    np.testing.assert_allclose(U @ (U.T @ X), X, atol=1e-13)


def _tf(A, B, C, s):
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B)


def test_minimal_part_drops_the_right_modes():
    A = np.diag([-1.0, -2.0])
    # uncontrollable -1: kept part is 1/(s + 2), the hidden mode is -1
    Am, Bm, Cm, hidden = linear.minimal_part(A, np.array([[0.0], [1.0]]), np.array([[1.0, 1.0]]))
    assert Am.shape == (1, 1) and Am[0, 0] == pytest.approx(-2.0, rel=1e-14)
    assert (Cm @ Bm)[0, 0] == pytest.approx(1.0, rel=1e-14)
    np.testing.assert_allclose(hidden, [-1.0], rtol=1e-14)
    # unobservable -2
    Am, Bm, Cm, hidden = linear.minimal_part(A, np.array([[1.0], [1.0]]), np.array([[1.0, 0.0]]))
    assert Am[0, 0] == pytest.approx(-1.0, rel=1e-14)
    np.testing.assert_allclose(hidden, [-2.0], rtol=1e-14)
    # no input, or a zero input: nothing is reachable, every mode hidden
    for B in (np.zeros((2, 0)), np.zeros((2, 1))):
        Am, _, _, hidden = linear.minimal_part(A, B, np.array([[1.0, 1.0]]))
        assert Am.shape == (0, 0)
        np.testing.assert_allclose(np.sort(hidden.real), [-2.0, -1.0], rtol=1e-14)


@pytest.mark.parametrize("scale", [1e-6, 1.0, 1e6])
def test_minimal_part_is_time_scale_invariant(scale):
    # mode -2 reached only through a weak coupling 1e-4 of mode -1 (Krylov matrix
    # [B, A B / ||A||] with singular-value ratio ~5e-5, far above HIDDEN_TOL): kept at
    # every time scale, and the kept part has the full transfer function (1e-9
    # relative: round-off of the projections)
    A = scale * np.array([[-1.0, 0.0], [1e-4, -2.0]])
    B, C = np.array([[1.0], [0.0]]), np.array([[0.0, 1.0]])
    Am, Bm, Cm, hidden = linear.minimal_part(A, B, C)
    assert Am.shape == (2, 2) and hidden.size == 0
    s = 1j * scale
    np.testing.assert_allclose(_tf(Am, Bm, Cm, s), _tf(A, B, C, s), rtol=1e-9)


def test_minimal_part_ignores_added_decoupled_states():
    # the same weakly coupled pair (coupling 5e-9: Krylov ratio 2.5e-9, just above
    # HIDDEN_TOL = 1e-9) with 98 decoupled unexcited states added at the same
    # magnitude: the reachable part must not depend on them (rank decisions relative to
    # ||A||_2, which the extra states leave unchanged)
    n = 100
    A = -np.eye(n)
    A[1, 0] = 5e-9
    B, C = np.eye(n)[:, :1], np.eye(n)[1:2]
    Am, _, _, hidden = linear.minimal_part(A, B, C)
    assert Am.shape == (2, 2) and hidden.size == n - 2
    Am2, _, _, hidden2 = linear.minimal_part(A[:2, :2], B[:2], C[:, :2])
    assert Am2.shape == (2, 2) and hidden2.size == 0


def test_noise_to_outputs_labels():
    sys = linear.noise_to_outputs(quartercar.build("S0"), 1000.0, Road())
    assert sys.input_labels == ["w"]
    assert sys.output_labels == ["body_acc", "travel", "tire_load"]


def test_single_precision_frequencies_are_evaluated_in_double():
    # float32 frequencies are converted to double before 2 pi f: the response equals
    # the closed form at the same (exactly representable) frequencies to the 1e-9 of
    # test_frequency_response_equals_closed_form (float32 arithmetic would be ~1e-7 off)
    car = quartercar.build("S0")
    f32 = np.array([0.37, 1.3, 2.9, 8.7, 11.1, 23.0], dtype=np.float32)
    f = f32.astype(float)
    s = 2j * np.pi * f
    zs, _ = closed_form_response(car, s)
    np.testing.assert_allclose(linear.frequency_response(car, car.c, f32)[0], s**2 * zs,
                               rtol=1e-9)
    np.testing.assert_allclose(linear.body_acceleration_gain(car, car.c, f32),
                               np.abs(s**2 * zs) / (2 * np.pi * f), rtol=1e-9)


def test_summary_fields():
    # every field against its own source: the Lyapunov RMS, the modal analysis, the
    # registry's parameters, the road's settings
    road = Road(grade="B", speed=15.0)
    res = linear.summary("S0", {}, None, road)
    car = quartercar.build("S0")
    assert set(res) == {"structure", "expression", "vehicle", "J1", "J2", "J3", "stable",
                        "min_damping_ratio", "min_damping_freq_hz", "stationary",
                        "slowest_decay_s", "hidden_modes_hz", "damping", "controlled",
                        "network", "realization", "parameters", "road"}
    assert {k: res[k] for k in ("J1", "J2", "J3")} == linear.stationary_rms(car, 1000.0, road)
    m = linear.modes(car, 1000.0)
    assert (res["stable"], res["min_damping_ratio"], res["min_damping_freq_hz"],
            res["stationary"], res["hidden_modes_hz"], res["slowest_decay_s"]) == (
        m.stable, m.min_damping_ratio, m.min_damping_freq_hz, m.stationary, m.hidden_hz,
        m.slowest_decay_s)
    assert res["structure"] == "S0" and res["expression"] == "k1 | c"
    assert res["vehicle"] == "wang2024"
    assert res["damping"] == 1000.0 and res["controlled"] == "c"
    assert res["network"] == "k1"                          # the strut without c
    assert res["realization"] == {"dynamic": 0, "first_order": 0, "static": 0, "free": 0}
    assert res["parameters"] == {"k1": 22000.0, "c": 1000.0, "cmin": 1000.0, "cmax": 1000.0,
                                 "ms": 320.0, "mu": 45.0, "kt": 190000.0}
    assert res["road"] == road.to_dict()
    # the hidden mode of two identical branches shows up in the summary
    vals = dict(k=6e4, c=1500.0, k2=2544.0, b=5.0, k3=2544.0, b2=5.0)
    res = linear.summary("k | c | (k2 + b) | (k3 + b2)", vals, None, road, "smith_wang2004")
    assert res["hidden_modes_hz"] == [round(np.sqrt(2544.0 / 5.0) / (2 * np.pi), 6)]
    assert res["network"] == "k | (k2 + b) | (k3 + b2)"
    assert res["realization"] == {"dynamic": 2, "first_order": 0, "static": 0, "free": 0}


@pytest.mark.parametrize("damping", [None, 1500.0])
def test_summary_uses_the_vehicle(damping):
    # S0 on the inerter literature's quarter car (vehicles.toml: 250 kg, 35 kg,
    # 150 kN/m), with and without a damping override
    road = Road()
    res = linear.summary("S0", {}, damping, road, vehicle="smith_wang2004")
    c = 1000.0 if damping is None else damping
    p = res["parameters"]
    assert (p["ms"], p["mu"], p["kt"], p["c"], res["damping"]) == (250.0, 35.0, 150000.0, c, c)
    car = quartercar.build("S0", {"c": c}, "smith_wang2004")
    assert {k: res[k] for k in ("J1", "J2", "J3")} == linear.stationary_rms(car, c, road)


def test_summary_damping_needs_a_controlled_damper():
    with pytest.raises(IsdrefError) as err:
        linear.summary("series", {}, 1000.0, Road())
    assert str(err.value) == ("damping: 'k | (c + b)' has no controlled damper "
                              "(set its dampers with values)")
    assert cli.message(err.value) == ("--damping: 'k | (c + b)' has no controlled damper "
                                      "(set its dampers with --set NAME=VALUE)")


def test_rms_standard_error_against_spectral_integral():
    # (4/T) int_0^inf R^2 dtau by Parseval: int_0^inf R^2 = (1/2 pi) int_0^inf S_y^2 dw
    # with S_y = |H|^2 g^2 / (omega_c^2 + w^2) two-sided (J^2 = (1/pi) int_0^inf S_y);
    # s.e.(J) = sqrt(var(J^2)) / (2 J). Quadrature split at the resonances reaches
    # ~1e-8; 1e-5 relative is a loose bound.
    # H of S0 from eq. 1 by hand (strut admittance Y = k1 + c s), not the realization.
    car, c, road, T = quartercar.build("S0"), 1000.0, Road(), 200.0
    se = linear.rms_standard_error(car, c, road, T)
    assert set(se) == {"J1", "J2", "J3"}
    ms, mu, kt, k1 = (car.params[n] for n in ("ms", "mu", "kt", "k1"))

    def spectrum(w, i):
        s = 1j * w
        Y = k1 + c * s
        det = (ms * s**2 + Y) * (mu * s**2 + Y + kt) - Y**2
        zs, zu = Y * kt / det, (ms * s**2 + Y) * kt / det
        h = (s**2 * zs, zs - zu, kt * (zu - 1))[i]
        return abs(h) ** 2 * road.gain**2 / (road.omega_c**2 + w**2)

    edges = [0.0] + _breakpoints(car, c) + [2e3, np.inf]
    for i, key in enumerate(("J1", "J2", "J3")):
        j2 = sum(quad(spectrum, a, b, args=(i,), limit=200, epsabs=0, epsrel=1e-10)[0]
                 for a, b in zip(edges[:-1], edges[1:])) / np.pi
        r2 = sum(quad(lambda w, i=i: spectrum(w, i) ** 2, a, b, limit=200, epsabs=0,
                      epsrel=1e-10)[0] for a, b in zip(edges[:-1], edges[1:])) / (2 * np.pi)
        assert se[key] == pytest.approx(np.sqrt(4.0 * r2 / T) / (2 * np.sqrt(j2)), rel=1e-5)


ROAD_C = r"grade C road at 20 m/s \(eq\. 14, omega_c 2\.22 rad/s\)"


def test_mode_spread_error_names_the_case():
    # k2 + c2 relaxing at k2/c2 = 1e-9 1/s next to a 77 rad/s wheel hop: more than the
    # 1e9 decades a double-precision solve resolves; the error says which case it is
    car = quartercar.build("k | c | (k2 + c2)", dict(k=6e4, c=1500.0, k2=1e-6, c2=1e3),
                           "smith_wang2004")
    with pytest.raises(NumericalError) as err:
        linear.stationary_rms(car, 1500.0, Road())
    assert re.match(rf"k \| c \| \(k2 \+ c2\) with c = 1500 N s/m on a {ROAD_C}: the modes "
                    r"span 1e-09 to 77 rad/s", str(err.value))


def _lyapunov_case():
    car, c, road = quartercar.build("S0"), 1000.0, Road()
    A, B, _ = linear.noise_system(car, c, road)
    Q = B @ B.T
    return car, c, road, A, Q, control.lyap(A, Q)


def test_lyapunov_residual_guard(monkeypatch):
    # a solver that returns (1 + eps) P: the residual is eps ||Q||, relative
    # eps ||Q|| / (2 ||A|| (1 + eps) ||P|| + ||Q||) (Frobenius norms), 2e-9 for the eps
    # below (above LYAP_RESIDUAL = 1e-9 although every variance is positive): refused,
    # with the case, the residual and the variances in the message
    car, c, road, A, Q, P = _lyapunov_case()
    nA, nP, nQ = (np.linalg.norm(X) for X in (A, P, Q))
    target = 2e-9
    eps = target * (2 * nA * nP + nQ) / (nQ - 2 * target * nA * nP)
    # the solver is called for the noise scaled by an exact power of two (stationary_rms):
    # answer (1 + eps) times the true solution of whatever Q it is given
    solve = linear.control.lyap
    monkeypatch.setattr(linear.control, "lyap", lambda A_, Q_: (1 + eps) * solve(A_, Q_))
    with pytest.raises(NumericalError) as err:
        linear.stationary_rms(car, c, road)
    assert re.fullmatch(rf"S0 with c = 1000 N s/m on a {ROAD_C}: the Lyapunov solution fails "
                        r"its check \(relative residual 2e-09, variances per \(2\^-?\d+\)\^2 "
                        r"\[[^]]+\]\)",
                        str(err.value))
    # 0.5e-9 is accepted, and the RMS is that of (1 + eps) P (1e-12: round-off)
    target = 0.5e-9
    eps2 = target * (2 * nA * nP + nQ) / (nQ - 2 * target * nA * nP)
    monkeypatch.setattr(linear.control, "lyap", lambda A_, Q_: (1 + eps2) * solve(A_, Q_))
    J = linear.stationary_rms(car, c, road)
    C = linear.noise_system(car, c, road)[2]
    expected = np.sqrt((1 + eps2) * np.einsum("ij,jk,ik->i", C, P, C))
    np.testing.assert_allclose([J["J1"], J["J2"], J["J3"]], expected, rtol=1e-12)
    # just below the limit (1 - 2e-6 of it; the residual itself is exact to ~1e-7
    # relative here, the solver's own residual being ~1e-16 ||A|| ||P||) still passes
    target = 1e-9 * (1 - 2e-6)
    eps3 = target * (2 * nA * nP + nQ) / (nQ - 2 * target * nA * nP)
    monkeypatch.setattr(linear.control, "lyap", lambda A_, Q_: (1 + eps3) * solve(A_, Q_))
    J = linear.stationary_rms(car, c, road)
    expected = np.sqrt((1 + eps3) * np.einsum("ij,jk,ik->i", C, P, C))
    np.testing.assert_allclose([J["J1"], J["J2"], J["J3"]], expected, rtol=1e-12)


def test_non_finite_variance_is_an_error(monkeypatch):
    car, c, road, _, _, P = _lyapunov_case()
    monkeypatch.setattr(linear.control, "lyap", lambda A_, Q_: np.full_like(P, np.nan))
    with pytest.raises(NumericalError) as err:
        linear.stationary_rms(car, c, road)
    assert re.fullmatch(rf"S0 with c = 1000 N s/m on a {ROAD_C}: the stationary variance is "
                        r"not finite \(0, 1, 2\)", str(err.value))


class _FakeCar:
    """A stand-in for a QuarterCar with hand-set matrices: states (q1, q2), the rigid
    translation t = (1, 0) (A t + B = 0, Cy t + Dy = 0 unless `B` breaks it)."""

    name = "fake"

    def __init__(self, Cy, B=(1.0, 0.0), t=(1.0, 0.0), Dy=None):
        self.A = np.diag([-1.0, -2.0])
        self.B = np.array(B, dtype=float)[:, None]
        self.Cy = np.array(Cy, dtype=float)
        self.real = types.SimpleNamespace(translation=np.array(t, dtype=float))
        self.Dy = -self.Cy @ self.real.translation[:, None] if Dy is None else \
            np.array(Dy, dtype=float)[:, None]

    def dynamics(self, c):
        return self.A, self.B

    def output_matrices(self, c):
        return self.Cy, self.Dy


def test_noise_system_checks_translation_invariance_by_default():
    # A t + B = (1, 0) against the scale max|A| max|t| + max|B| = 4: 0.25 relative
    car, road = _FakeCar([[0, 1], [1, 0], [1, 0]], B=(2.0, 0.0)), WHITE
    with pytest.raises(NumericalError) as err:
        linear.noise_system(car, 0.0, road)
    assert str(err.value) == ("the realization keeps rigid translations force-free only to "
                              "0.25 (relative): element values too far apart for double "
                              "precision")
    linear.noise_system(car, 0.0, road, check=False)          # the complex-step path
    # t = (2, 0): A t + B = (1, 0) against 2 * 2 + 3 = 7
    car = _FakeCar([[0, 1], [1, 0], [1, 0]], B=(3.0, 0.0), t=(2.0, 0.0))
    with pytest.raises(NumericalError, match=r"force-free only to 0\.14 \(relative\)"):
        linear.noise_system(car, 0.0, road)
    # outputs: Cy t + Dy = (0, 0, 1) against max|Cy| + max|Dy| = 1 + 2
    car = _FakeCar([[0, 1], [1, 0], [1, 0]], B=(2.0, 0.0), t=(2.0, 0.0), Dy=(0.0, -2.0, -1.0))
    with pytest.raises(NumericalError, match=r"force-free only to 0\.33 \(relative\)"):
        linear.noise_system(car, 0.0, road)
    car = _FakeCar([[0, 1], [1, 0], [1, 0]], B=(2.0, 0.0), t=(2.0, 0.0))
    assert linear.noise_system(car, 0.0, road)[0].shape == (2, 2)   # consistent: accepted


def test_is_stable_boundary():
    # stable only strictly left of -1e-14 ||A||_1; ||A||_1 = 1e9 here (||A||_2 = 5e8),
    # so the band is 1e-5 exactly; triangular A: the eigenvalues are its diagonal, exactly
    a = 2.5e8
    A = np.zeros((5, 5))
    A[0, 0], A[1:4, 0] = -a, a
    A[1, 1] = A[2, 2] = A[3, 3] = -1.0
    A[4, 4] = -1e-5
    assert not linear._is_stable(A)
    A[4, 4] = -1.0000001e-5
    assert linear._is_stable(A)


def test_noise_system_is_complex_step_safe():
    # a complex element value (complex-step derivative) stays complex through the
    # noise system: d A / d k1 = h * (column of the spring) in the imaginary part
    car = quartercar.build("S0")
    h = 1e-20
    pert = car.perturbed({"k1": 22000.0 + 1j * h})
    Aw, Bw, _ = linear.noise_system(pert, 1000.0, Road(), check=False)
    A, _ = pert.dynamics(1000.0)
    n = A.shape[0]
    assert np.iscomplexobj(Aw) and np.iscomplexobj(Bw)
    np.testing.assert_array_equal(Aw[:n, :n], A)
    assert np.abs(Aw.imag).max() == pytest.approx(h / car.params["mu"], rel=1e-12)


def test_road_to_outputs_labels():
    sys = linear.road_to_outputs(quartercar.build("S0"), 1000.0)
    assert sys.input_labels == ["z_r"]
    assert sys.output_labels == ["body_acc", "travel", "tire_load"]



def test_negative_variance_guard(monkeypatch):
    # White-velocity road on the fake car: w drives q1 only (B_w = -t g), so by hand
    # P = diag(g^2 / 2, 0) and output 1 (= q2) has variance 0. A solver that returns
    # diag(g^2 / 2, -s) leaves the relative residual 4 s / ((sqrt(5) + 1) g^2).
    road = WHITE
    g2 = road.gain**2

    def solver(s):                    # scaled with the Q it is given (an exact power of 2)
        return lambda A_, Q_: np.diag([g2 / 2, -s]) * (Q_[0, 0] / g2)

    # s = 6.5e-10 g^2: residual 8.0e-10 passes, but var1 = -s is below -1e-9 times the
    # largest variance (g^2 / 2): refused
    car = _FakeCar([[0, 1], [1, 0], [1, 0]])
    monkeypatch.setattr(linear.control, "lyap", solver(6.5e-10 * g2))
    with pytest.raises(NumericalError, match="the Lyapunov solution fails its check"):
        linear.stationary_rms(car, 0.0, road)
    # s = 1e-12 g^2 next to a variance 1e12 g^2 / 2: round-off, clipped to J1 = 0
    car = _FakeCar([[0, 1], [1, 0], [1e6, 0]])
    monkeypatch.setattr(linear.control, "lyap", solver(1e-12 * g2))
    J = linear.stationary_rms(car, 0.0, road)
    assert J["J1"] == 0.0
    assert J["J2"] == pytest.approx(np.sqrt(g2 / 2), rel=1e-15)


def test_standard_error_of_a_case_without_stationary_state_is_refused():
    # An open damper leaves S0's two modes undamped: no stationary variance exists, so no
    # standard error either. It must be the same refusal as stationary_rms's, naming the
    # case (the standard error used to solve the Lyapunov equation of the unstable
    # system and return numbers).
    car, road = quartercar.build("S0"), Road()
    for fn in (lambda: linear.stationary_rms(car, 0.0, road),
               lambda: linear.rms_standard_error(car, 0.0, road, 100.0)):
        with pytest.raises(NumericalError, match=r"^S0 with c = 0 N s/m on a .* has no "
                                                 r"stationary state: a mode at 1\.2483 Hz "
                                                 r"with real part 0 1/s \(undamped\)"):
            fn()


@pytest.mark.parametrize("case", NAMES + INSIDE, ids=lambda c: c if isinstance(c, str) else c[0])
def test_energy_balance_gives_every_mode_its_decay_rate(case):
    # Re lambda = -sum_e c_e abs(g_e v)^2 / v^H Q v for every eigenmode (power balance);
    # where the eigen-solver resolves the damping both agree to round-off
    car = _car(case)
    c = car.c if car.layout.controlled else 0.0
    A, _ = car.dynamics(c)
    Q, G, cd = car.energy(c)
    lam, V = np.linalg.eig(A)
    for l, v in zip(lam, V.T):
        sigma = float(cd @ np.abs(G @ v) ** 2) / float(np.real(v.conj() @ Q @ v))
        if -l.real > 1e-6 * abs(l):
            assert sigma == pytest.approx(-l.real, rel=1e-8)


def _ladder(n):
    """k1 | c | (k2 + (k3 | (k4 + ... (k_{n+1} | b)))): lossless springs that couple one
    inerter's mode to the car by a factor shrinking geometrically with n."""
    e = "b"
    for i in range(n, 0, -1):
        e = f"(k{i + 1}{' + ' if i % 2 else ' | '}{e})"
    vals = {f"k{i}": 22000.0 for i in range(1, n + 2)}
    return quartercar.build("k1 | c | " + e, {**vals, "b": 100.0, "c": 1000.0})


def test_ladder_verdict_is_continuous_in_its_length():
    # the audit's family (issue 26): 'not stationary' up to 26 stages, exit 3 for 28-34,
    # 'stationary, hidden' from 40, decided by a rank tolerance. Now every length has
    # an answer: the mode's share of the outputs decides (about 1e-9 at 25 stages), its
    # damping comes from the energy balance where the eigen-solver cannot resolve it
    # (damping ratio 5e-12 at 22 stages), and every RMS equals a 40-digit Lyapunov
    # solution of the same matrices to the 1e-9 that dropping a mode may cost
    from test_exact import _reference_rms
    verdicts = []
    for n in (14, 20, 22, 24, 26, 30, 40):
        car = _ladder(n)
        J = linear.stationary_rms(car, car.c, Road())
        ref = _reference_rms(*linear.noise_system(car, car.c, Road()))
        got = np.array([J["J1"], J["J2"], J["J3"]])
        assert np.all(np.abs(got - ref) <= 1e-9 * ref), (n, got / ref - 1)
        m = linear.modes(car, car.c, Road())
        assert m.stable
        verdicts.append((m.stationary, m.hidden_hz))
    assert verdicts[:4] == [(False, [])] * 4
    assert verdicts[4:] == [(True, [3.002792])] * 3


def test_a_mode_the_outputs_barely_feel_is_hidden_and_costs_under_1e_9():
    # S4's 0.17 Hz mode (k4 = 5 N/m all but disconnects its network) carries 6e-10 of
    # the working space's variance: hidden, and S4 settles in a few of its 0.74 s decay
    # times; S2's 3.6 Hz mode (damping ratio 7e-7) carries most of J1: kept, so S2 does
    # not settle. Both against the 40-digit reference of the full matrices (S2's kept
    # mode is solved as before: python-control's Lyapunov solver reaches 1.4e-9 there).
    from test_exact import _reference_rms
    for name, stationary, hidden, tol in (("S4", True, [0.170813], 1e-9),
                                          ("S2", False, [], 1e-8)):
        car = quartercar.build(name)
        m = linear.modes(car, 1000.0, Road())
        assert (m.stationary, m.hidden_hz) == (stationary, hidden)
        J = linear.stationary_rms(car, 1000.0, Road())
        ref = _reference_rms(*linear.noise_system(car, 1000.0, Road()))
        assert np.abs(np.array([J["J1"], J["J2"], J["J3"]]) / ref - 1).max() <= tol
    assert linear.modes(quartercar.build("S4"), 1000.0).slowest_decay_s < 1.0
