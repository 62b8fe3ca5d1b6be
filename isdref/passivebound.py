"""The passive limit: the least J1 that any strut ``k1 | c | T`` can reach when the
admittance of T has McMillan degree <= n, whatever network realizes it.

The quarter car of eq. 1 with the strut force F = k1 (z_s - z_u) + c v + F_T on the
masses, v = z_s' - z_u' and F_T = Y_T(s) v: Y_T is the admittance of T (force per
relative velocity, N s/m; a spring k has k / s, a damper c, an inerter b s). A network
of springs, dampers and inerters is passive, so its admittance is positive real (PR),
and its McMillan degree is at most its number of springs and inerters. The least J1
over every PR Y_T of degree <= n is therefore a bound that no network T with at most n
springs and inerters can beat -- series-parallel, bridge or any other -- under the same
J2 and J3 constraints (eq. 23). T's values are unbounded (no element bounds in the
bound); k1 and c keep the topology search's bounds (eq. 24).

Two parametrizations of the PR functions of degree <= n:

* spectral (any n): a proper PR Y = N / D without poles on the imaginary axis has D
  Hurwitz and Re Y(j w) abs(D(j w))^2 = E(w^2) >= 0, an even polynomial of degree <= 2 n;
  by the Fejer-Riesz theorem E = F(j w) F(-j w) for a real polynomial F of degree <= n,
  and N follows from N(s) D(-s) + N(-s) D(s) = 2 F(s) F(-s), a linear system with one
  solution (the kernel would be a lossless part, which a Hurwitz D excludes).
  Conversely every Hurwitz D and real F give a PR Y. D is searched as a product of
  factors s^2 + p s + q (and s + r for odd n), p, q, r > 0: 2 n + 1 parameters, the
  degrees of freedom of a degree-n function. Poles on the imaginary axis, a spring's
  k / s among them, are limits p -> 0 or q -> 0. The functions with a pole at infinity
  are b s + Y_p, b >= 0 and Y_p PR of degree n - 1 (a PR function's pole at infinity is
  simple with a positive residue, and removing it leaves a PR function: Foster's
  preamble);
* biquadratic coefficients (n = 2): Y = (a2 s^2 + a1 s + a0) / (d2 s^2 + d1 s + d0)
  with nonnegative coefficients is PR if and only if a1 d1 >= (sqrt(a0 d2) -
  sqrt(a2 d0))^2, because Re Y(j w) abs(D(j w))^2 = a2 d2 w^4 + (a1 d1 - a0 d2 - a2 d0) w^2
  + a0 d0 is a quadratic in w^2 that is nonnegative for w^2 >= 0 exactly then (the test
  of Chen & Smith 2009, IEEE TAC 54(2) 390-393, used by Jiang & Smith 2011); searched
  with that inequality as a constraint.

Both are searched at degree 2 and must agree (a test). The search is a multi-start
SLSQP in each family, every start seeded, the best feasible point it evaluated kept;
it is not a certificate of global optimality: the result reports how many starts
reached the best value, and the bound of degree n + 1 starts from that of degree n
(so the bounds never increase with n).

Every RMS comes from the Lyapunov equation of the closed loop driven by the road of
eq. 14, in coordinates relative to the road (as :mod:`isdref.linear`); the code shares
nothing with the network realization of :mod:`isdref.realize`, so that its agreement
with :func:`isdref.linear.stationary_rms` on realized networks is a check of both.
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import solve_continuous_lyapunov
from scipy.optimize import minimize
from scipy.signal import ss2tf

from . import linear, paper, registry
from .design import eq23_bounds
from .errors import IsdrefError, NumericalError
from .road import Road

Y_SCALE = 1e3          # N s/m: the admittances are searched in these units ...
W_SCALE = 10.0         # rad/s: ... and this frequency, so that every parameter is O(1)
MAX_DEGREE = 6
LOG_SPAN = (-12.0, 12.0)   # biquadratic coefficients searched in e^-12 .. e^12 of the scales
F_SPAN = (-1e4, 1e4)       # spectral factor F's coefficients (scaled units)
MAX_SPREAD = 1e10          # closed-loop modes spanning more: no double-precision answer
LYAP_RESIDUAL = 1e-9       # relative residual a Lyapunov solution must meet
FAMILIES = ("spectral", "spectral+inerter", "biquadratic", "biquadratic+inerter")
HIT_RTOL = 1e-6        # a start "reached the bound" within this relative distance
FEASIBLE_RTOL = 1e-9   # a constraint holds to this relative tolerance


@dataclass(frozen=True)
class Admittance:
    """Y_T(s) = k0 / s + b s + D + C (sI - A)^-1 B in N s/m (s in rad/s).

    Attributes
    ----------
    A : ndarray, (n, n)
    B, C : ndarray, (n,)
    D : float
        N s/m.
    b : float
        The pole at infinity: an inerter in parallel, kg.
    k0 : float
        The pole at zero: a spring in parallel, N/m (it adds to k1's static stiffness).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    b: float = 0.0
    k0: float = 0.0

    @property
    def n(self):
        """States of the proper part."""
        return self.A.shape[0]

    def __call__(self, s):
        """Y_T at complex frequencies s (rad/s)."""
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        eye = np.eye(self.n)
        proper = [self.C @ np.linalg.solve(si * eye - self.A, self.B) for si in s] \
            if self.n else np.zeros(len(s))
        return self.k0 / s + self.b * s + self.D + np.asarray(proper)

    def polynomials(self):
        """(numerator, denominator) coefficients in s, highest power first, the
        denominator monic: Y_T = num / den."""
        if self.n == 0:
            num, den = np.array([self.b, self.D]), np.array([1.0])
        else:
            num, den = ss2tf(self.A, self.B[:, None], self.C[None, :], np.array([[self.D]]))
            num = np.polyadd(num[0], self.b * np.polymul([1.0, 0.0], den))
        if self.k0:                              # k0 / s: over s den
            num = np.polyadd(np.polymul(num, [1.0, 0.0]), self.k0 * den)
            den = np.polymul(den, [1.0, 0.0])
        num = np.trim_zeros(num, "f")
        return (num if num.size else np.zeros(1)) / den[0], den / den[0]

    def degree(self, rtol=1e-9):
        """McMillan degree: the proper part's minimal order (poles not cancelled by
        zeros), plus one for the pole at infinity."""
        if self.n == 0:
            return int(self.b > 0) + int(self.k0 > 0)
        num, den = ss2tf(self.A, self.B[:, None], self.C[None, :], np.array([[self.D]]))
        num, den = np.trim_zeros(num[0], "f"), den
        zeros, poles = np.roots(num) if len(num) > 1 else np.array([]), np.roots(den)
        scale = max(1.0, np.abs(poles).max(initial=0.0))
        left = list(poles)
        for z in zeros:                       # a common root of both: cancelled
            if left:
                k = int(np.argmin(np.abs(np.array(left) - z)))
                if abs(left[k] - z) <= rtol * scale * 1e3:
                    left.pop(k)
        return len(left) + int(self.b > 0) + int(self.k0 > 0)


# --- the closed loop ------------------------------------------------------------------

def noise_system(car, k1, c, adm, road, gain=None):
    """(A, B, C) from unit-intensity white noise w to body acceleration (m/s^2), travel
    (m) and dynamic tire load (N), eqs. 1 and 14.

    States [y_s, y_u, v_s, v_u, xi, z_r]: displacements relative to the road, y = z -
    z_r, the velocities, the states xi of Y_T's proper part (xi' = A xi + B v) and, for a
    filtered road, z_r itself (y' = v - z_r' = v + omega_c z_r - g w). The inerter b
    couples the masses: [[ms + b, -b], [-b, mu + b]] [v_s', v_u'] = [-F, F - kt y_u],
    F = k1 (y_s - y_u) + (c + D) v + C xi. `gain` replaces the road's noise gain (every RMS
    is linear in it, so the searches solve at gain 1 and scale: no road overflows).
    """
    ms, mu, kt = car["ms"], car["mu"], car["kt"]
    n, w0, g = adm.n, road.omega_c, road.gain if gain is None else gain
    N = 4 + n + (w0 > 0)
    F = np.zeros(N)
    F[:4] = k1 + adm.k0, -(k1 + adm.k0), c + adm.D, -(c + adm.D)
    F[4:4 + n] = adm.C
    tire = np.zeros(N)
    tire[1] = kt
    b = adm.b                    # [[ms + b, -b], [-b, mu + b]]^-1, by its 2 x 2 inverse
    det = ms * mu + b * (ms + mu)
    acc = np.vstack([(-(mu + b) * F + b * (F - tire)) / det,
                     (-b * F + (ms + b) * (F - tire)) / det])         # eq. 1
    A = np.zeros((N, N))
    A[0, 2] = A[1, 3] = 1.0
    A[2:4] = acc
    A[4:4 + n, 4:4 + n] = adm.A
    A[4:4 + n, 2] += adm.B
    A[4:4 + n, 3] -= adm.B
    Bw = np.zeros(N)
    Bw[:2] = -g
    if w0 > 0:                                                          # eq. 14
        A[:2, -1] = w0
        A[-1, -1] = -w0
        Bw[-1] = g
    travel = np.zeros(N)
    travel[:2] = 1.0, -1.0
    return A, Bw, np.vstack([acc[0], travel, tire])


def rms(car, k1, c, adm, road):
    """Exact stationary RMS J1 (m/s^2), J2 (m), J3 (N) of the strut ``k1 | c | T``.

    Returns
    -------
    ndarray, (3,) or None
        None when the closed loop has no stationary state (a mode on or right of the
        imaginary axis) or its Lyapunov solution fails its residual check.
    """
    J = _lyapunov_rms(*noise_system(car, k1, c, adm, road, gain=1.0))
    return None if J is None else J * road.gain


def fit(s, values, degree):
    """The admittance of degree <= `degree` through samples Y(s_k) (a network's, from
    :func:`network_admittance`): num and den of that degree with
    num(s_k) = Y_k den(s_k), the least-squares null vector (SVD).

    Returns
    -------
    Admittance
    """
    s, values = np.asarray(s, dtype=complex), np.asarray(values, dtype=complex)
    V = np.vander(s, degree + 1)                                    # highest power first
    M = np.hstack([V, -values[:, None] * V])
    M = np.vstack([M.real, M.imag])
    M /= np.linalg.norm(M, axis=1, keepdims=True)
    coef = np.linalg.svd(M)[2][-1]
    num, den = np.trim_zeros(coef[:degree + 1], "f"), np.trim_zeros(coef[degree + 1:], "f")
    return from_polynomials(num, den)


def from_polynomials(num, den, tol=1e-12):
    """An :class:`Admittance` from num / den coefficients (highest power first): the
    pole at infinity of a numerator one degree above the denominator split off as b s,
    the rest in controllable canonical form.

    Raises
    ------
    IsdrefError
        A numerator more than one degree above the denominator (not PR).
    """
    num, den = np.atleast_1d(np.asarray(num, float)), np.atleast_1d(np.asarray(den, float))
    scale = np.abs(np.concatenate([num, den])).max()
    num = num[np.argmax(np.abs(num) > tol * scale):] if np.any(np.abs(num) > tol * scale) \
        else np.array([0.0])
    den = den[np.argmax(np.abs(den) > tol * scale):]
    num, den = num / den[0], den / den[0]
    k0 = 0.0
    if len(den) > 1 and abs(den[-1]) <= tol * np.abs(den).max():     # a pole at s = 0
        den = den[:-1]
        k0 = num[-1] / den[-1]
        num = np.polysub(num, k0 * den)[:-1] if len(num) > 1 else np.array([0.0])
    q, r = np.polydiv(num, den) if len(num) >= len(den) else (np.array([0.0]), num)
    if len(q) > 2:
        raise IsdrefError("an admittance whose numerator is more than one degree above its "
                          "denominator is not positive real")
    b, D = (q[0], q[1]) if len(q) == 2 else (0.0, q[0])
    n = len(den) - 1
    r = np.concatenate([np.zeros(max(0, n - len(r))), r])[-n:] if n else np.zeros(0)
    A = np.zeros((n, n))
    if n:
        A[:-1, 1:] = np.eye(n - 1)
        A[-1] = -den[1:][::-1]
    B = np.zeros(n)
    if n:
        B[-1] = 1.0
    return Admittance(A, B, r[::-1].copy(), float(D), float(b), float(k0))


def network_admittance(net, degree=None):
    """The admittance of a network with values (:mod:`isdref.networks` elements), fitted
    from its response at frequencies around W_SCALE.

    Parameters
    ----------
    net : Element, Series or Parallel
    degree : int, optional
        Upper bound of the McMillan degree (default: its springs and inerters).
    """
    from .networks import elements
    from .spnets import _response
    parts = elements(net)
    if degree is None:
        degree = sum(1 for e in parts if e.kind != "damper")
    s = 1j * W_SCALE * np.logspace(-1.5, 1.5, 4 * (degree + 2))
    values = np.array([[e.value for e in parts]])
    return fit(s, _response(net, s, values)[0][0], degree)


# --- the families of PR admittances -----------------------------------------------------

@dataclass(frozen=True)
class Family:
    """PR admittances of degree <= `degree` as a function of a parameter vector theta.

    Attributes
    ----------
    name : str
        One of :data:`FAMILIES`.
    degree : int
    """

    name: str
    degree: int

    @property
    def inerter(self):
        """Whether the family has a pole at infinity (b s)."""
        return self.name.endswith("+inerter")

    @property
    def order(self):
        """States of the proper part."""
        return self.degree - self.inerter

    @property
    def size(self):
        """Length of theta."""
        if self.name.startswith("biquadratic"):
            return 5 - self.inerter
        return 2 * self.order + 1 + self.inerter

    def bounds(self):
        """Bounds of theta: log coefficients (biquadratic; the spectral form's
        denominator factors), the spectral factor's coefficients, the inerter's root."""
        if self.name.startswith("biquadratic"):
            return [LOG_SPAN] * self.size
        n = self.order
        return [LOG_SPAN] * n + [F_SPAN] * (n + 1) + [(0.0, math.sqrt(math.exp(LOG_SPAN[1])))
                                                       ] * self.inerter

    def admittance(self, theta):
        """The admittance of theta (module docstring)."""
        if self.name.startswith("biquadratic"):
            return _biquadratic(np.exp(theta), self.inerter)
        return _spectral(theta, self.order, self.inerter)

    def pr_margin(self, theta):
        """A constraint >= 0 exactly on the PR functions (biquadratic families; the PR
        lemma's are PR by construction): 1 - (sqrt(a0 d2) - sqrt(a2 d0))^2 / (a1 d1)."""
        if not self.name.startswith("biquadratic"):
            return 1.0
        a2, a1, a0, d2, d1, d0 = _coefficients(np.exp(theta), self.inerter)
        return 1.0 - (math.sqrt(a0 * d2) - math.sqrt(a2 * d0)) ** 2 / (a1 * d1)

    def random(self, rng):
        """A random theta: log coefficients in [-3, 3], normal F coefficients, an inerter
        root in [0, 3]."""
        if self.name.startswith("biquadratic"):
            return rng.uniform(-3.0, 3.0, self.size)
        n = self.order
        return np.concatenate([rng.uniform(-3.0, 3.0, n), rng.standard_normal(n + 1),
                               rng.uniform(0.0, 3.0, int(self.inerter))])


def families(degree):
    """The families searched at a degree: the spectral form, proper and with an inerter, and
    for degree 2 the biquadratic forms too."""
    if not (isinstance(degree, int) and 0 <= degree <= MAX_DEGREE):
        raise IsdrefError(f"the degree must be an integer 0 .. {MAX_DEGREE}, got {degree!r}")
    out = [Family("spectral", degree)] + ([Family("spectral+inerter", degree)] if degree else [])
    if degree == 2:
        out += [Family("biquadratic", 2), Family("biquadratic+inerter", 2)]
    return out


def _coefficients(x, inerter):
    """(a2, a1, a0, d2, d1, d0) in the scaled units: d2 = 1, or d2 = 0 and d1 = 1 with an
    inerter (a pole at infinity)."""
    if inerter:
        a2, a1, a0, d0 = x
        return a2, a1, a0, 0.0, 1.0, d0
    a2, a1, a0, d1, d0 = x
    return a2, a1, a0, 1.0, d1, d0


def _biquadratic(x, inerter):
    """Y = (a2 s^2 + a1 s + a0) / (d2 s^2 + d1 s + d0) in Y_SCALE and s / W_SCALE."""
    a2, a1, a0, d2, d1, d0 = _coefficients(x, inerter)
    w = W_SCALE
    num = Y_SCALE * np.array([a2 / w**2, a1 / w, a0])
    den = np.array([d2 / w**2, d1 / w, d0])
    return from_polynomials(num, den, tol=0.0)


def _spectral(theta, n, inerter):
    """Y = b s + N / D in Y_SCALE and s / W_SCALE: D the product of s^2 + p s + q (and s + r
    for odd n), F's coefficients, N from N(s) D(-s) + N(-s) D(s) = 2 F(s) F(-s)
    (module docstring); b = theta_b^2 Y_SCALE / W_SCALE."""
    x = np.exp(theta[:n])
    den = np.array([1.0])
    for i in range(0, n - 1, 2):
        den = np.polymul(den, [1.0, x[i], x[i + 1]])
    if n % 2:
        den = np.polymul(den, [1.0, x[-1]])
    f = theta[n:2 * n + 1]
    num = _numerator(den[::-1], f[::-1], n)[::-1]                  # highest power first
    w = W_SCALE
    powers = w ** -np.arange(n, -1, -1.0)
    out = from_polynomials(Y_SCALE * num * powers, den * powers, tol=0.0)
    if inerter:
        b = theta[2 * n + 1] ** 2 * Y_SCALE / W_SCALE
        out = Admittance(out.A, out.B, out.C, out.D, b, out.k0)
    return out


def _numerator(d, f, n):
    """N (ascending powers, degree <= n) with N(s) D(-s) + N(-s) D(s) = 2 F(s) F(-s), for
    D and F in ascending powers: the coefficients of s^2l, l = 0 .. n, give
    sum_{i+j=2l} n_i d_j (-1)^j = sum_{i+j=2l} f_i f_j (-1)^j."""
    sign = (-1.0) ** np.arange(n + 1)
    M = np.zeros((n + 1, n + 1))
    rhs = np.zeros(n + 1)
    for l in range(n + 1):
        for i in range(n + 1):
            j = 2 * l - i
            if 0 <= j <= n:
                M[l, i] = d[j] * sign[j]
                rhs[l] += f[i] * f[j] * sign[j]
    return np.linalg.solve(M, rhs)


# --- the search ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Problem:
    """The quarter car, road, constraints and bounds of k1 and c.

    Attributes
    ----------
    vehicle : str
        Registry name of the quarter car.
    road : road.Road
    limits : dict
        ``{'J2': m, 'J3': N}`` (either may be absent; {} for J1 alone).
    k1_bounds, c_bounds : (float, float)
        N/m and N s/m.
    """

    vehicle: str = registry.DEFAULT_VEHICLE
    road: Road = field(default_factory=Road)
    limits: dict = field(default_factory=dict)
    k1_bounds: tuple = (1e4, 2.5e4)
    c_bounds: tuple = (0.0, 1e4)

    def __post_init__(self):
        for name, (lo, hi) in (("k1", self.k1_bounds), ("c", self.c_bounds)):
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
                raise IsdrefError(f"bounds of {name} must satisfy 0 <= low <= high, got "
                                  f"{lo!r}:{hi!r}")
        for name, lim in self.limits.items():
            if name not in ("J2", "J3") or not (math.isfinite(lim) and lim > 0):
                raise IsdrefError(f"constraint {name} <= {lim!r}: the bound takes J2 and J3 "
                                  "limits with positive finite values")

    @property
    def car(self):
        """``{'ms', 'mu', 'kt'}`` of the vehicle (kg, kg, N/m)."""
        return registry.vehicle(self.vehicle)

    def split(self, x):
        """(k1, c, theta) of a search vector: k1 and c from their [0, 1] coordinates."""
        (k_lo, k_hi), (c_lo, c_hi) = self.k1_bounds, self.c_bounds
        return k_lo + x[0] * (k_hi - k_lo), c_lo + x[1] * (c_hi - c_lo), x[2:]


def default_problem(vehicle=None, road=None, reading=paper.DEFAULT_READING):
    """The topology search's problem: eq. 23's bounds (:func:`eq23_bounds`), k1 and c in
    eq. 24's bounds."""
    road = road or Road()
    b = paper.bounds()
    vehicle = vehicle or registry.DEFAULT_VEHICLE
    return Problem(vehicle, road, eq23_bounds(reading, road, vehicle), b["k1"], b["cmax"])


class _Evaluator:
    """J1-J3 and their gradients over a family's search vector, every point kept.

    The gradient is the adjoint of the Lyapunov equation: with A P + P A^T + B B^T = 0
    and A^T Q_i + Q_i A + c_i^T c_i = 0, d(c_i P c_i^T) = 2 c_i P dc_i^T + 2 tr(Q_i dA P)
    (B, the road's noise input, does not depend on the strut); dA and dc_i are central
    differences of the matrices alone, which are cheap and smooth.
    """

    def __init__(self, problem, fam):
        self.problem, self.fam, self.car = problem, fam, problem.car
        self.seen = {}

    def matrices(self, x):
        k1, c, theta = self.problem.split(x)
        return noise_system(self.car, k1, c, self.fam.admittance(theta), self.problem.road,
                            gain=1.0)

    def __call__(self, x, gradient=False):
        """(J (3,), dJ/dx (3, len(x)) or None), or None where there is no stationary
        state; the gradient computed when asked for (line searches need J only)."""
        key = x.tobytes()
        if key not in self.seen:
            self.seen[key] = (x.copy(), self._guarded(self._value, x))
        x0, got = self.seen[key]
        if gradient and got is not None and got[1] is None:
            dJ = self._guarded(self._gradient, x0, got[0])
            if dJ is not None:
                got = (got[0], dJ)
                self.seen[key] = (x0, got)
        return got

    @staticmethod
    def _guarded(fn, *args):
        try:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")       # near-lossless trial points: checked
                return fn(*args)
        except (np.linalg.LinAlgError, ValueError, ZeroDivisionError):
            return None

    def _value(self, x):
        J = _lyapunov_rms(*self.matrices(x))
        return None if J is None else (J * self.problem.road.gain, None)

    def _gradient(self, x, J):
        g = self.problem.road.gain
        J = J / g                                    # at unit gain, as the matrices are
        A, Bw, C = self.matrices(x)
        P = solve_continuous_lyapunov(A, -np.outer(Bw, Bw))
        Qs = [solve_continuous_lyapunov(A.T, -np.outer(ci, ci)) for ci in C]
        dJ = np.empty((3, len(x)))
        for k in range(len(x)):
            h = 1e-6 * max(1.0, abs(x[k]))
            xp, xm = x.copy(), x.copy()
            xp[k] += h
            xm[k] -= h
            (Ap, _, Cp), (Am, _, Cmn) = self.matrices(xp), self.matrices(xm)
            dA, dC = (Ap - Am) / (2 * h), (Cp - Cmn) / (2 * h)
            dAP = dA @ P
            for i in range(3):
                dvar = 2 * C[i] @ P @ dC[i] + 2 * np.sum(Qs[i] * dAP.T)
                dJ[i, k] = dvar / (2 * J[i])
        return dJ * g

    def objective(self, x):
        got = self(x)
        return 1e3 if got is None else got[0][0]

    def objective_grad(self, x):
        got = self(x, gradient=True)
        return np.zeros_like(x) if got is None or got[1] is None else \
            np.ascontiguousarray(got[1][0])

    def _limits(self):
        return [(i, self.problem.limits[n]) for i, n in ((1, "J2"), (2, "J3"))
                if n in self.problem.limits]

    def constraints(self, x):
        got = self(x)
        out = [self.fam.pr_margin(x[2:])]
        out += [-1.0 if got is None else 1.0 - got[0][i] / lim for i, lim in self._limits()]
        return np.array(out)

    def constraints_grad(self, x):
        got = self(x, gradient=True)
        rows = [self._margin_grad(x)]
        rows += [np.zeros_like(x) if got is None or got[1] is None else -got[1][i] / lim
                 for i, lim in self._limits()]
        return np.ascontiguousarray(np.array(rows))

    def _margin_grad(self, x):
        g = np.zeros_like(x)
        if self.fam.name.startswith("biquadratic"):
            for k in range(2, len(x)):
                h = 1e-7
                xp, xm = x.copy(), x.copy()
                xp[k] += h
                xm[k] -= h
                g[k] = (self.fam.pr_margin(xp[2:]) - self.fam.pr_margin(xm[2:])) / (2 * h)
        return g

    def feasible(self, x, J):
        ok = J is not None and self.fam.pr_margin(x[2:]) >= -FEASIBLE_RTOL
        return ok and all(J[i] <= lim * (1 + FEASIBLE_RTOL) for i, lim in self._limits())

    def best(self, since=0):
        """(J1, x, J) of the best feasible point evaluated (after the first `since`)."""
        pts = [(got[0][0], x, got[0]) for x, got in list(self.seen.values())[since:]
               if got is not None and self.feasible(x, got[0])]
        return min(pts, key=lambda p: p[0]) if pts else None


def _lyapunov_rms(A, Bw, C):
    """sqrt(diag(C P C^T)), A P + P A^T + Bw Bw^T = 0, or None (no stationary state, or a
    solution that fails its residual check)."""
    lam = np.linalg.eigvals(A)
    size = np.abs(lam)
    if not np.all(np.isfinite(lam)) or not lam.real.max() < -1e-9 * size.max() or \
            not size.max() <= MAX_SPREAD * size.min():
        return None
    Q = np.outer(Bw, Bw)
    P = solve_continuous_lyapunov(A, -Q)
    res = np.linalg.norm(A @ P + P @ A.T + Q) / (
        2 * np.linalg.norm(A) * np.linalg.norm(P) + np.linalg.norm(Q))
    var = np.einsum("ij,jk,ik->i", C, P, C)
    if not (res <= LYAP_RESIDUAL) or not np.all(var > 0):
        return None
    return np.sqrt(var)


def _search(problem, fam, starts, rng):
    """Multi-start SLSQP in one family, each start polished (restarted from its best
    point until it gains less than POLISH_RTOL): the best feasible point and each start's
    value."""
    ev = _Evaluator(problem, fam)
    values = []
    for _ in range(starts):
        x = np.concatenate([rng.uniform(0, 1, 2), fam.random(rng)])
        since, last = len(ev.seen), math.inf
        for _ in range(POLISH_ROUNDS):
            _slsqp(ev, x)
            got = ev.best(since)
            if got is None or not got[0] < last * (1 - POLISH_RTOL):
                break
            last, x = got[0], got[1]
        values.append(float(last))
    return ev.best(), values


POLISH_ROUNDS = 6
POLISH_RTOL = 1e-10


def _slsqp(ev, x0):
    minimize(ev.objective, x0, method="SLSQP", jac=ev.objective_grad,
             bounds=[(0.0, 1.0), (0.0, 1.0)] + ev.fam.bounds(),
             constraints=[{"type": "ineq", "fun": ev.constraints, "jac": ev.constraints_grad}],
             options={"maxiter": 300, "ftol": 1e-12})


@dataclass(frozen=True)
class Bound:
    """The passive limit of one degree (see the module docstring).

    Attributes
    ----------
    degree : int
    J1, J2, J3 : float
        At the optimum: m/s^2, m, N.
    k1, c : float
        N/m and N s/m.
    admittance : Admittance
        Y_T at the optimum.
    family : str
        The family whose search found it (or 'degree n - 1' when no family of this
        degree improved on the lower degree's bound).
    problem : Problem
    values : dict
        ``{family: [each start's best J1]}`` (inf: the start found no feasible point).
    hits : int
        Starts within HIT_RTOL of the bound.
    seconds : float
    """

    degree: int
    J1: float
    J2: float
    J3: float
    k1: float
    c: float
    admittance: Admittance = field(repr=False)
    family: str
    problem: Problem = field(repr=False)
    values: dict = field(repr=False)
    hits: int
    seconds: float

    def to_dict(self):
        """Plain types for JSON: every value used and the optimum's admittance."""
        num, den = self.admittance.polynomials()
        p = self.problem
        return {"degree": self.degree, "J1": self.J1, "J2": self.J2, "J3": self.J3,
                "k1": self.k1, "c": self.c,
                "admittance": {"num": num.tolist(), "den": den.tolist(),
                               "mcmillan_degree": self.admittance.degree(),
                               "inerter_b": self.admittance.b, "spring_k0": self.admittance.k0},
                "family": self.family, "hits": self.hits,
                "starts": {k: len(v) for k, v in self.values.items()},
                "start_values": {k: [v if math.isfinite(v) else None for v in vals]
                                 for k, vals in self.values.items()},
                "seconds": self.seconds,
                "vehicle": p.vehicle, "car": p.car, "road": p.road.to_dict(),
                "limits": dict(p.limits), "k1_bounds": list(p.k1_bounds),
                "c_bounds": list(p.c_bounds), "element_bounds_on_T": False}

    def to_frame(self):
        """One row: the limit, k1, c and the admittance (a pandas DataFrame)."""
        import pandas as pd
        d = self.to_dict()
        return pd.DataFrame([{"degree": d["degree"], "J1": d["J1"], "J2": d["J2"],
                              "J3": d["J3"], "k1": d["k1"], "c": d["c"],
                              "num": d["admittance"]["num"], "den": d["admittance"]["den"],
                              "vehicle": d["vehicle"], "family": d["family"]}])

    def to_text(self):
        """Lines for a terminal."""
        num, den = self.admittance.polynomials()
        p = self.problem
        lim = ", ".join(f"{k} <= {v:.5g}" for k, v in p.limits.items()) or "none"
        starts = sum(len(v) for v in self.values.values())
        return [f"passive limit of k1 | c | T, T of McMillan degree <= {self.degree} "
                f"(any network with <= {self.degree} springs and inerters; T unbounded)",
                f"car: {p.vehicle} ({', '.join(f'{k} {v:g}' for k, v in p.car.items())}); "
                f"road: {p.road.describe()}; constraints: {lim}; k1 in "
                f"[{p.k1_bounds[0]:g}, {p.k1_bounds[1]:g}] N/m, c in [{p.c_bounds[0]:g}, "
                f"{p.c_bounds[1]:g}] N s/m",
                f"  J1 >= {self.J1:.7g} m/s^2   (J2 {self.J2:.5g} m, J3 {self.J3:.5g} N)",
                f"  at k1 = {self.k1:.6g} N/m, c = {self.c:.6g} N s/m, Y_T(s) = "
                f"({_poly(num)}) / ({_poly(den)}) N s/m",
                f"  found by {self.family}; {self.hits} of {starts} starts within "
                f"{HIT_RTOL:g} of it (multi-start, not a certificate); {self.seconds:.1f} s"]


def _poly(c):
    n = len(c) - 1
    return " + ".join(f"{v:.5g}" + (f" s^{n - i}" if n - i > 1 else " s" if n - i == 1 else "")
                      for i, v in enumerate(c))


def bound(degree=2, problem=None, starts=12, seed=0, below=None):
    """The least J1 of ``k1 | c | T`` over every PR admittance Y_T of McMillan degree <=
    `degree` (module docstring).

    Parameters
    ----------
    degree : int
        0 .. MAX_DEGREE (0: ``k1 | c`` alone, T a constant that merges with c).
    problem : Problem, optional
        Car, road, constraints and bounds of k1 and c (default :func:`default_problem`).
    starts : int
        Random starts per family.
    seed : int
        ``numpy.random.default_rng(seed)`` draws every start, family after family.
    below : Bound, optional
        A bound of lower degree; the result is never above it.

    Returns
    -------
    Bound

    Raises
    ------
    IsdrefError
        A bad degree or start count.
    NumericalError
        No start found a feasible point.

    Examples
    --------
    >>> from isdref import passivebound
    >>> b = passivebound.bound(0, starts=2)       # k1 | c: T a constant, merged with c
    >>> round(b.J1, 4)
    1.425
    """
    if not (isinstance(starts, int) and starts >= 1):
        raise IsdrefError(f"starts must be an integer >= 1, got {starts!r}")
    problem = problem or default_problem()
    fams = families(degree)
    rng = np.random.default_rng(seed)
    t = time.perf_counter()
    found, values = [], {}
    for fam in fams:
        best, values[fam.name] = _search(problem, fam, starts, rng)
        if best is not None:
            found.append((best[0], fam.name, best, fam))
    if below is not None and below.degree < degree:
        found.append((below.J1, f"degree {below.degree}", below, None))
    if not found:
        raise NumericalError(f"no start of degree {degree} found a design within the "
                             f"constraints {problem.limits}")
    J1, name, best, fam = min(found, key=lambda f: f[0])
    if fam is None:
        k1, c, adm, J = best.k1, best.c, best.admittance, (best.J1, best.J2, best.J3)
    else:
        _, x, J = best
        k1, c, theta = problem.split(x)
        adm = fam.admittance(theta)
    hits = sum(1 for v in values.values() for j in v if j <= J1 * (1 + HIT_RTOL))
    return Bound(degree, float(J[0]), float(J[1]), float(J[2]), float(k1), float(c), adm, name,
                 problem, values, hits, time.perf_counter() - t)


# --- realizing a limit as a network ----------------------------------------------------------

REALIZE_RTOL = 1e-6       # a network realizes an admittance when it matches it this closely
_FIT_FREQS = np.logspace(-1, 3, 40)      # rad/s: the frequencies the fit matches


@dataclass(frozen=True)
class Synthesis:
    """A limit realized as the strut ``k1 | N``, N a network of springs, dampers and inerters.

    Attributes
    ----------
    strut : str
        The strut's expression (N absorbs c and T; a spring at zero frequency joins k1).
    values : dict
        Its element values, SI units.
    max_rel_error : float
        Largest relative difference between N's admittance and c + Y_T at the fitted
        frequencies (0.1-1000 rad/s).
    J : dict
        J1-J3 of the realized strut by :func:`isdref.linear.stationary_rms`.
    tried : int
        Networks fitted before this one (fewest elements first).
    method : {'fit', 'bott-duffin'}
        A fitted network of at most ``max_elements`` elements, or, where none matches, the
        Bott-Duffin synthesis (:mod:`isdref._bottduffin`), which realizes any
        positive-real admittance but with many more elements.
    """

    strut: str
    values: dict
    max_rel_error: float
    J: dict
    tried: int
    method: str = "fit"

    def to_dict(self):
        """Plain types for JSON."""
        return {"strut": self.strut, "values": dict(self.values),
                "max_rel_error": self.max_rel_error, "J": dict(self.J), "tried": self.tried,
                "method": self.method, "elements": len(self.values)}


def synthesize(limit, max_elements=4, starts=6, seed=0, bott_duffin=True):
    """The smallest network N, series-parallel or a bridge (at most `max_elements`
    elements, at most `limit.degree` springs and inerters; else, with `bott_duffin`, the
    Bott-Duffin network) with N(s) = c + Y_T(s) of a limit to
    :data:`REALIZE_RTOL`, fitted by least squares in log values from seeded starts; the
    strut ``k1 | N`` is then evaluated by :mod:`isdref.linear`.

    Parameters
    ----------
    limit : Bound
    max_elements : int
        1 .. 5 (the enumeration of :func:`isdref.spnets.enumerate_networks`).
    starts : int
    seed : int

    bott_duffin : bool
        Where no such network matches, realize the limit by Bott-Duffin synthesis.

    Returns
    -------
    Synthesis or None
        None when no such network matches and `bott_duffin` is False (or its network
        misses the admittance by more than :data:`REALIZE_RTOL`).
    """
    from . import spnets
    from .networks import elements
    if not (isinstance(max_elements, int) and 1 <= max_elements <= 5):
        raise IsdrefError(f"max_elements must be an integer 1 .. 5, got {max_elements!r}")
    if not isinstance(bott_duffin, bool):
        raise IsdrefError(f"bott_duffin must be True or False, got {bott_duffin!r}",
                          param="bott_duffin")
    adm = limit.admittance
    s = 1j * _FIT_FREQS
    target = limit.c + Admittance(adm.A, adm.B, adm.C, adm.D, adm.b)(s)
    rng = np.random.default_rng(seed)
    tried = 0
    for cand in spnets.enumerate_networks(max_elements, unique=True, bridges=True):
        springs, _, inerters = cand.counts
        if springs + inerters > limit.degree:
            continue
        tried += 1
        fit = _fit_network(cand.net, s, target, starts, rng)
        if fit is not None and fit[0] <= REALIZE_RTOL:
            named = spnets.name_elements(cand.net)
            values = {e.name: float(v) for e, v in zip(elements(named), fit[1])}
            return _synthesis(limit, named, values, fit[0], tried - 1)
    return _bott_duffin(limit, s, target, tried) if bott_duffin else None


def _bott_duffin(limit, s, target, tried):
    """The Bott-Duffin network of c + Y_T, checked against it at `s` (or None)."""
    from . import _bottduffin, spnets
    from .networks import elements, impedance
    num, den = limit.admittance.polynomials()
    if limit.admittance.k0:                  # its spring at zero frequency joins k1
        num = np.polysub(num, limit.admittance.k0 * np.polydiv(den, [1.0, 0.0])[0])
    num = np.polyadd(num, limit.c * den)
    try:
        net = spnets.name_elements(_bottduffin.realize(num, den))
    except IsdrefError:               # round-off made a step's function not positive real
        return None
    n, d = impedance(net)
    err = float(np.max(np.abs(np.polyval(n, s) / np.polyval(d, s) / target - 1.0)))
    if not err <= REALIZE_RTOL:
        return None
    values = {e.name: e.value for e in elements(net)}
    return _synthesis(limit, net, values, err, tried, "bott-duffin")


def _fit_network(net, s, target, starts, rng):
    """(largest relative error, values) of the best least-squares fit of a network's
    admittance to `target` at s, or None."""
    from scipy.optimize import least_squares
    from .networks import elements
    from .spnets import _response
    unit = {"spring": Y_SCALE * W_SCALE, "damper": Y_SCALE, "inerter": Y_SCALE / W_SCALE}
    base = np.log([unit[e.kind] for e in elements(net)])
    scale = np.abs(target)

    def parts(u):
        T, G = _response(net, s, np.exp(u)[None, :])
        return (T[0] - target) / scale, G[0] / scale[:, None]

    def res(u):
        r = parts(u)[0]
        return np.concatenate([r.real, r.imag])

    def jac(u):
        J = parts(u)[1]
        return np.vstack([J.real, J.imag])

    best = None
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(starts):
            u0 = base + rng.uniform(-4.0, 4.0, len(base))
            try:
                r = least_squares(res, u0, jac=jac, bounds=(base - 25.0, base + 25.0),
                                  xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=400)
            except ValueError:                   # a start that overflows: the next one
                continue
            err = float(np.abs(r.fun).max())
            if np.isfinite(err) and (best is None or err < best[0]):
                best = (err, np.exp(r.x))
    return best


def _synthesis(limit, net, values, err, tried, method="fit"):
    from . import expr, linear, quartercar
    from .road import Road as _Road
    strut = expr.format(expr.parse(f"k1 | ({expr.format(net)})"))
    values = {"k1": limit.k1 + limit.admittance.k0, **values}
    car = quartercar.build(strut, values, limit.problem.vehicle)
    J = linear.stationary_rms(car, car.c, limit.problem.road or _Road())
    return Synthesis(strut, values, err, J, tried, method)
