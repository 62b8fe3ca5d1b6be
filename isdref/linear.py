"""Linear reference with python-control: transfer functions, frequency responses,
exact stationary RMS (Lyapunov) and modal damping of a quarter car with a fixed
damper, for any strut and either road input.

Road inputs (:mod:`isdref.road`): filtered white noise (eq. 14,
z_r' = -omega_c z_r + g w) or road velocity white noise (omega_c = 0, the input
of the inerter literature). The car is written in coordinates relative to the
road, x~ = x - t z_r with t the state of a rigid translation by 1 m (the strut
and the tire feel only differences, so A t + B_r = 0):

    x~' = A x~ + omega_c t z_r - t g w,    z_r' = -omega_c z_r + g w,    y = C x~,

which is stationary for both inputs (for omega_c = 0 the z_r state decouples and
is dropped: the road elevation is a random walk, the outputs are not). The
stationary covariance solves A_w P + P A_w^T + B_w B_w^T = 0 and
J_i = sqrt(C_i P C_i^T) (eqs. 22-23), exactly.

Stability and stationarity are judged on the modes that reach the outputs. Free
integrators of the network (junction positions no spring holds) are already out
of the realization (:mod:`isdref.realize`). A lightly damped mode (damping ratio
below ``STATIONARY_DAMPING``) whose share of every output's variance is at most
``HIDDEN_TOL`` is dropped, and a kept one gets the decay rate of the car's energy
balance where the eigen-solver cannot resolve it (:func:`light_modes`). If the
remaining system still has modes with non-negative real part, it is reduced to its
controllable-from-the-road and observable-from-the-outputs part (orthogonal
staircase with rank tolerance ``HIDDEN_TOL`` relative), and only that part must be
stable. Modes dropped either way are reported as hidden (for example the
antisymmetric mode of two identical parallel branches, which nothing excites and
nothing sees).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from scipy.linalg import expm, schur, solve_sylvester

from . import guards
from .errors import IsdrefError, NumericalError
from .networks import describe
from .quartercar import build
from .vehicle import OUTPUTS
from .road import Road

STATIONARY_DAMPING = 1e-3     # below this smallest modal damping ratio: not meaningfully stationary
LYAP_RESIDUAL = 1e-9          # relative residual of an accepted Lyapunov solution
HIDDEN_TOL = 1e-9             # relative rank tolerance of the staircase, and the variance share of a
                              # lightly damped mode below which it is hidden


def road_to_outputs(car, c):
    """State space from road elevation z_r (m) to the three outputs.

    Parameters
    ----------
    car : quartercar.QuarterCar
    c : float
        Fixed damper coefficient in N s/m.

    Returns
    -------
    control.StateSpace
        Outputs body acceleration (m/s^2), working space (m), dynamic tire load (N).
    """
    A, B = car.dynamics(c)
    Cy, Dy = car.output_matrices(c)
    return control.ss(A, B, Cy, Dy, inputs=["z_r"], outputs=list(OUTPUTS))


def noise_system(car, c, road, check=True):
    """Matrices (A_w, B_w, C_w) from unit-intensity white noise w to the outputs (eqs. 1
    and 14), in coordinates relative to the road (see the module docstring); states
    x~ (and z_r, last, for a filtered road). Complex-step safe (no check)."""
    A, B = car.dynamics(c)
    Cy, Dy = car.output_matrices(c)
    if check:
        _check_invariance(A, B, Cy, Dy, car.real.translation)
    return noise_form(A, Cy, car.real.translation, road.omega_c, road.gain)


def noise_form(A, Cy, t, omega_c, gain):
    """(A_w, B_w, C_w) of the car (A, Cy) driven by white noise through the road filter
    (eq. 14), in coordinates relative to the road (module docstring). Plain numpy that
    numba also compiles (:mod:`isdref._exact`).

    Parameters
    ----------
    A : ndarray, (n, n)
    Cy : ndarray, (3, n)
    t : ndarray, (n,)
        The state of a rigid translation by 1 m (``Realization.translation``).
    omega_c : float
        The road filter's corner (rad/s; 0: road velocity white noise).
    gain : float
        The noise gain (``Road.gain``).
    """
    n = A.shape[0]
    if omega_c > 0:
        Aw = np.zeros((n + 1, n + 1), dtype=A.dtype)
        Aw[:n, :n] = A
        Aw[:n, n] = omega_c * t                                 # eq. 14 in relative form
        Aw[n, n] = -omega_c
        Bw = np.zeros((n + 1, 1), dtype=t.dtype)
        Bw[:n, 0] = -t * gain
        Bw[n, 0] = gain
        Cw = np.zeros((3, n + 1), dtype=Cy.dtype)
        Cw[:, :n] = Cy
        return Aw, Bw, Cw
    Bw = np.zeros((n, 1), dtype=t.dtype)
    Bw[:, 0] = -t * gain
    return A.copy(), Bw, Cy.copy()


def noise_to_outputs(car, c, road):
    """State space from unit-intensity white noise w to the outputs (eqs. 1 and 14), in
    coordinates relative to the road (see the module docstring).

    Returns
    -------
    control.StateSpace
        States x~ (and z_r, last, for a filtered road).
    """
    Aw, Bw, Cw = noise_system(car, c, road)
    return control.ss(Aw, Bw, Cw, np.zeros((3, 1)), inputs=["w"], outputs=list(OUTPUTS))


def _check_invariance(A, B, Cy, Dy, t):
    """A rigid translation of car and road must produce no force and no output; where
    round-off breaks that, the model's numbers are too far apart to trust."""
    scale = np.abs(A).max() * np.abs(t).max() + np.abs(B).max()
    err = max(np.abs(A @ t + B[:, 0]).max() / scale,
              np.abs(Cy @ t + Dy[:, 0]).max() / (np.abs(Cy).max() + np.abs(Dy).max()))
    if not err <= 1e-9:
        raise NumericalError(f"the realization keeps rigid translations force-free only to "
                             f"{err:.2g} (relative): element values too far apart for double "
                             "precision")


def _orth(X, tol):
    """Orthonormal basis of the range of X (singular values above tol * the largest)."""
    if X.size == 0:
        return np.zeros((X.shape[0], 0))
    U, s, _ = np.linalg.svd(X, full_matrices=False)
    return U[:, s > tol * s.max()] if s.size and s.max() > 0 else np.zeros((X.shape[0], 0))


def _reachable(A, B, tol):
    """Orthonormal basis of the controllable subspace of (A, B) (staircase)."""
    V = _orth(B, tol)
    while True:
        W = _orth(np.hstack([V, A @ V / max(np.linalg.norm(A, 2), 1e-300)]), tol)
        if W.shape[1] == V.shape[1]:
            return V
        V = W


def minimal_part(A, B, C):
    """The controllable and observable part of (A, B, C) (orthogonal projections).

    Returns
    -------
    A, B, C : ndarray
        The reduced system.
    hidden : ndarray
        Eigenvalues of A that the reduction dropped (1/s).
    """
    V = _reachable(A, B, HIDDEN_TOL)
    Ac, Bc, Cc = V.T @ A @ V, V.T @ B, C @ V
    O = _reachable(Ac.T, Cc.T, HIDDEN_TOL)
    Am, Bm, Cm = O.T @ Ac @ O, O.T @ Bc, Cc @ O
    lam_all = list(np.linalg.eigvals(A))
    for lam in np.linalg.eigvals(Am):                       # remove the kept ones
        i = int(np.argmin([abs(x - lam) for x in lam_all]))
        lam_all.pop(i)
    return Am, Bm, Cm, np.array(lam_all)


@dataclass(frozen=True)
class LightModes:
    """The car's lightly damped modes (damping ratio below ``STATIONARY_DAMPING``), their
    decay rates from the energy balance and what the outputs carry of them.

    Attributes
    ----------
    lam : ndarray of complex
        Their eigenvalues from the eigen-solver (1/s), both of each pair.
    sigma : ndarray
        Decay rates -Re lambda from the energy balance (1/s; 0 for a lossless mode).
    hidden : ndarray of bool
        Dropped: its share of every output's stationary variance is at most
        ``HIDDEN_TOL``.
    """

    lam: np.ndarray
    sigma: np.ndarray
    hidden: np.ndarray

    def corrected(self):
        """Kept modes whose eigen-solver real part is off the energy balance's by more
        than 1e-6 relative (a damping below the solver's round-off)."""
        off = ~self.hidden & (self.sigma > 0) & ~(np.abs(self.lam.real + self.sigma)
                                                  <= 1e-6 * self.sigma)
        return self.lam[off], self.sigma[off]


def light_modes(energy, A, B, C, spectrum=None, reference=None):
    """Find the lightly damped modes and decide which of them no output feels.

    A mode with damping ratio below ``STATIONARY_DAMPING`` is hidden when its share of
    every output's stationary variance is at most ``HIDDEN_TOL``, so that dropping it
    changes every RMS by about 1e-9 relative or less (the accuracy the Lyapunov check
    accepts). A mode's share is the area of its resonance: for eigenvectors v, w
    (w v = 1), input power p = (w B) S(omega) (w B)^H at its frequency and decay rate
    sigma, abs(C v)^2 p / (2 sigma) per pole, so the decision is continuous in the
    element values, unlike a rank test. sigma comes from the energy balance
    (:func:`isdref.realize.energy`), which resolves damping ratios far below the
    eigen-solver's round-off: a ladder of springs ending in an inerter couples its
    mode to the car by a factor that shrinks geometrically with its length, and its
    damping ratio is 3e-11 at 20 stages.

    Parameters
    ----------
    energy : tuple or callable
        (Q, G, cd) of the car with its dampers fixed (:meth:`QuarterCar.energy`), over
        the first states of A, or a function that returns them (called only when there
        is a lightly damped mode).
    A, B, C : ndarray
        The system; inputs of B with two-sided power spectral density `spectrum`.
    spectrum : callable, optional
        S(omega) (rad/s) -> (n_in, n_in) Hermitian matrix; None: unit white noise.
    reference : callable, optional
        (A, B, C) -> the stationary variance of each output of C (default: the
        Lyapunov solution for unit white noise).

    Returns
    -------
    LightModes or None
        None when there is no lightly damped mode, no other mode to compare it with, or
        the eigenvectors are too ill-conditioned to trust (a defective matrix: the rank
        staircase of :func:`minimal_part` decides).
    """
    lam, V = np.linalg.eig(A)
    mag = np.abs(lam)
    light = ~(-lam.real >= STATIONARY_DAMPING * mag)
    if not light.any() or light.all() or not np.linalg.cond(V) < 1e10:
        return None
    Wl = np.linalg.inv(V)
    Q, G, cd = energy() if callable(energy) else energy
    n = Q.shape[0]
    idx = np.flatnonzero(light)
    sigma = np.zeros(idx.size)
    share = np.zeros((idx.size, C.shape[0]))
    for m, i in enumerate(idx):
        v = V[:n, i]
        sigma[m] = float(cd @ np.abs(G @ v) ** 2) / float(np.real(v.conj() @ Q @ v))
        b = Wl[i] @ B
        S = np.eye(B.shape[1]) if spectrum is None else spectrum(abs(lam[i].imag))
        if lam[i].imag < 0 and spectrum is not None:
            S = S.conj()
        p = float(np.real(b @ S @ b.conj()))
        share[m] = np.abs(C @ V[:, i]) ** 2 * p / (2 * sigma[m]) if sigma[m] > 0 else np.inf
    finite = np.all(np.isfinite(share), axis=1)
    hidden = np.zeros(idx.size, dtype=bool)
    if finite.any():
        try:
            An, Bn, Cn = _drop(A, B, C, lam[idx])
        except NumericalError:                              # inseparable: nothing is hidden
            return LightModes(lam[idx], sigma, hidden)
        var = (reference or _white_variance)(An, Bn, Cn)
        total = var + share[finite].sum(axis=0)             # what the outputs carry
        # an output that carries nothing (roll on identical tracks) is judged against
        # its round-off: eps times its row's norm^2 times the largest state variance
        rows = np.sum(np.abs(C) ** 2, axis=1)
        scale = np.max(np.where(rows > 0, total / np.where(rows > 0, rows, 1.0), 0.0))
        floor = np.finfo(float).eps * rows * scale
        hidden = finite & np.all(share <= HIDDEN_TOL * total + floor, axis=1)
        for m in np.flatnonzero(hidden):                    # a pair goes together
            if not hidden[np.argmin(np.abs(lam[idx] - lam[idx[m]].conjugate()))]:
                hidden[m] = False
    return LightModes(lam[idx], sigma, hidden)


def _white_variance(A, B, C):
    """Stationary variance of each output of (A, B, C) under unit white noise."""
    return np.einsum("ij,jk,ik->i", C, control.lyap(A, B @ B.T), C)


def _drop(A, B, C, lam):
    """(A, B, C) without the modes `lam`: ordered real Schur form, then the coupling block
    removed by a Sylvester equation (a similarity), so the kept part is exact."""
    rest = list(np.linalg.eigvals(A))
    for x in lam:                                           # the kept eigenvalues
        rest.pop(int(np.argmin(np.abs(np.array(rest) - x))))
    rest = np.array(rest)
    n, k = A.shape[0], rest.size

    def kept(re, im):
        x = complex(re, im)
        return bool(k) and np.min(np.abs(rest - x)) < np.min(np.abs(lam - x))

    T, Z, sdim = schur(A, output="real", sort=kept)
    if sdim != k:
        raise NumericalError(f"separating {lam.size} lightly damped modes from the car failed "
                             f"(kept {sdim} of {k} states)")
    X = solve_sylvester(T[:k, :k], -T[k:, k:], -T[:k, k:])
    ZB = Z.T @ B
    return T[:k, :k], ZB[:k] - X @ ZB[k:], C @ Z[:, :k]


def _redamp(A, B, C, lam, sigma):
    """(A, B, C) in real Schur coordinates with the real part of each mode `lam` set to
    -sigma: a shift of its diagonal block, a change of A within the eigen-solver's
    round-off that gives the mode the damping the energy balance finds."""
    T, Z = schur(A, output="real")
    T = T.copy()
    i = 0
    while i < T.shape[0]:
        w = 2 if i + 1 < T.shape[0] and T[i + 1, i] != 0.0 else 1
        mu = np.linalg.eigvals(T[i:i + w, i:i + w])[0]
        for l, s in zip(lam, sigma):
            if abs(l - mu) <= 1e-9 * abs(mu) or abs(l.conjugate() - mu) <= 1e-9 * abs(mu):
                T[range(i, i + w), range(i, i + w)] += -s - mu.real
                break
        i += w
    return T, Z.T @ B, C @ Z


def settle(energy, A, B, C, spectrum=None, reference=None):
    """The system a car's stationary statistics come from: lightly damped modes that no
    output feels dropped, dampings the eigen-solver cannot resolve set from the energy
    balance (arguments as :func:`light_modes`).

    Returns
    -------
    A, B, C : ndarray
    hidden : ndarray of complex
        The dropped eigenvalues (1/s).
    damped : bool or None
        True when every kept lightly damped mode decays by the energy balance (the
        system is stable), None when that balance did not decide (use the eigenvalues).
    light : LightModes or None
    """
    light = light_modes(energy, A, B, C, spectrum, reference)
    if light is None:
        return A, B, C, np.zeros(0, dtype=complex), None, None
    if light.hidden.any():
        A, B, C = _drop(A, B, C, light.lam[light.hidden])
    lam, sigma = light.corrected()
    if lam.size:
        A, B, C = _redamp(A, B, C, lam, sigma)
    kept = light.sigma[~light.hidden]
    return A, B, C, light.lam[light.hidden], (True if np.all(kept > 0) else None), light


def _context(car, c, road):
    """The case named in error messages."""
    return f"{car.name} with c = {c:g} N s/m on a {road.describe()}"


def _stationary_system(car, c, road):
    """(A, B, C, hidden modes) of the noise-driven system, refused unless it is stable."""
    sys = noise_to_outputs(car, c, road)
    A, B, C = sys.A, sys.B, sys.C
    guards.check_spread(np.linalg.eigvals(A), _context(car, c, road))
    A, B, C, quiet, damped, _ = settle(lambda: car.energy(c), A, B, C)
    if damped or _is_stable(A):
        return A, B, C, quiet
    A, B, C, hidden = minimal_part(A, B, C)
    if not _is_stable(A):
        raise NumericalError(f"{_context(car, c, road)} has no stationary state: "
                             + _unstable_modes(np.linalg.eigvals(A), A))
    return A, B, C, np.concatenate((quiet, hidden))


def stationary_rms(car, c, road):
    """Exact stationary RMS J1, J2, J3 from the Lyapunov equation.

    Parameters
    ----------
    car : quartercar.QuarterCar
    c : float
        Fixed damper in N s/m.
    road : road.Road

    Returns
    -------
    dict
        ``J1`` (m/s^2), ``J2`` (m), ``J3`` (N).

    Raises
    ------
    NumericalError
        When no stationary state exists (a mode that reaches the outputs has a
        non-negative real part; named with its frequency), when the modes span too
        many decades for a double-precision solve, or when the solution fails its
        residual check.

    Examples
    --------
    >>> from isdref import linear, quartercar
    >>> from isdref.road import Road
    >>> J = linear.stationary_rms(quartercar.build("S0"), 1000.0, Road())
    >>> round(J["J1"], 4)
    1.8692
    """
    context = _context(car, c, road)
    A, B, C, _ = _stationary_system(car, c, road)
    # every RMS is linear in the noise gain (so in sqrt(Gq)): solve for B / 2^e and scale
    # back by 2^e, exact in binary floating point, so that no road intensity overflows
    e = power_of_two(B)
    Bn = np.ldexp(B, -e)
    Q = Bn @ Bn.T
    P = control.lyap(A, Q)
    residual = np.linalg.norm(A @ P + P @ A.T + Q) / (
        2 * np.linalg.norm(A) * np.linalg.norm(P) + np.linalg.norm(Q))
    var = np.einsum("ij,jk,ik->i", C, P, C)
    guards.check_finite(var, f"{context}: the stationary variance")
    if guards.exceeds(residual, LYAP_RESIDUAL) or guards.exceeds(-var, LYAP_RESIDUAL
                                                                  * np.abs(var).max()):
        raise NumericalError(f"{context}: the Lyapunov solution fails its check (relative "
                             f"residual {residual:.2g}, variances per (2^{e})^2 "
                             f"{var.tolist()})")
    rms = np.ldexp(np.sqrt(np.maximum(var, 0.0)), e)
    guards.check_finite(rms, f"{context}: the stationary RMS")
    return dict(zip(("J1", "J2", "J3"), rms.tolist()))


def power_of_two(B):
    """The exponent e with max(abs(B)) / 2^e in [0.5, 1) (0 for B = 0): scaling by 2^-e is
    exact and keeps a covariance solve away from overflow and underflow."""
    peak = float(np.max(np.abs(B))) if np.size(B) else 0.0
    return int(np.frexp(peak)[1]) if peak > 0 and math.isfinite(peak) else 0


def _unstable_modes(lam, A):
    """The modes that prevent a stationary state, for a message."""
    tol = 1e-14 * np.linalg.norm(A, 1)
    bad = sorted({(round(abs(l.imag) / (2 * np.pi), 4), round(float(l.real), 6) + 0.0)
                  for l in lam if l.real >= -tol})
    return ", ".join(f"a mode at {f:g} Hz with real part {r:g} 1/s "
                     f"({'undamped' if abs(r) <= tol else 'growing'})" for f, r in bad)


def _is_stable(A):
    """All eigenvalues left of -1e-14 ||A||_1: round-off of the eigen-solver (~eps ||A||)
    cannot make a marginal system (for example c = 0) look stable."""
    lam = np.linalg.eigvals(A)
    return bool(np.all(lam.real < -1e-14 * np.linalg.norm(A, 1)))


@dataclass(frozen=True)
class Modes:
    """Modal summary of the quarter car with a fixed damper, over the modes that reach
    the outputs.

    Attributes
    ----------
    stable : bool
        Every mode that reaches the outputs is in the open left half-plane.
    min_damping_ratio : float
        Smallest zeta = -Re(lambda) / |lambda| over those modes.
    min_damping_freq_hz : float
        Undamped natural frequency |lambda| / (2 pi) of that mode, in Hz.
    stationary : bool
        False when ``min_damping_ratio < STATIONARY_DAMPING``: the Lyapunov RMS
        exists but a finite simulation approaches it only after ~1/(zeta omega) s.
    hidden_hz : list of float
        Frequencies of modes that neither the road excites nor the outputs see, or that
        carry at most ``HIDDEN_TOL`` of every output's variance (:func:`light_modes`).
    slowest_decay_s : float
        The longest decay time 1 / (-Re lambda) over those modes, s (inf when not
        stable): a run approaches its stationary statistics only when it is several of
        these long.
    """

    stable: bool
    min_damping_ratio: float
    min_damping_freq_hz: float
    stationary: bool
    hidden_hz: list
    slowest_decay_s: float


def modes(car, c, road=None):
    """Eigen-analysis of the quarter car with a fixed damper `c` in N s/m over the modes
    that reach its outputs on `road` (the default :class:`Road` when None), decided as
    :func:`stationary_rms` decides them (:func:`light_modes`)."""
    A, B = car.dynamics(c)
    Cy, _ = car.output_matrices(c)
    *_, damped, light = settle(lambda: car.energy(c),
                               *noise_system(car, c, road or Road(), check=False))
    hidden = np.zeros(0, dtype=complex)
    if light is not None and light.hidden.any():
        hidden = light.lam[light.hidden]
        A, B, Cy = _drop(A, B, Cy, hidden)
    if not (damped or _is_stable(A)):
        A, B, Cy, staircase = minimal_part(A, B, Cy)
        hidden = np.concatenate((hidden, staircase))
    lam = np.linalg.eigvals(A)
    if lam.size == 0:
        raise NumericalError(f"with the damper at c = {c:g} N s/m no mode of the car reaches its "
                             "outputs at the rank tolerance of the hidden-mode test: element "
                             "values too far apart for double precision")
    if light is not None:                                   # dampings the solver cannot resolve
        for l, sg in zip(*light.corrected()):
            i = int(np.argmin(np.abs(lam - l)))
            lam[i] = complex(-sg, lam[i].imag)
    mag = np.abs(lam)
    zeta = np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0)
    k = int(np.argmin(zeta))
    stable = bool(damped) or _is_stable(A)
    return Modes(stable, float(zeta[k]), float(mag[k] / (2 * np.pi)),
                 bool(stable and zeta[k] >= STATIONARY_DAMPING),
                 sorted({round(float(abs(x)) / (2 * np.pi), 6) for x in hidden}),
                 float(1.0 / -lam.real.max()) if stable else math.inf)


def frequency_response(car, c, freqs_hz):
    """Complex frequency response from z_r to the outputs.

    Parameters
    ----------
    car : quartercar.QuarterCar
    c : float
        Fixed damper in N s/m.
    freqs_hz : array_like
        Frequencies in Hz.

    Returns
    -------
    ndarray, shape (3, len(freqs_hz))
        H(j 2 pi f): rows body acceleration (1/s^2), working space (1),
        tire load (N/m) per metre of road elevation.
    """
    sys = road_to_outputs(car, c)
    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)
    return sys(1j * w)[:, 0, :]


def body_acceleration_gain(car, c, freqs_hz):
    """Body-acceleration gain of Fig. 5: |Z_s''(jw) / Z_r'(jw)| in 1/s.

    The gain is taken with respect to the road *velocity* input, as is usual for
    this figure in the ISD literature (the velocity of a filtered-white-noise road
    is nearly white above the cut-off).
    """
    w = 2 * np.pi * np.asarray(freqs_hz, dtype=float)
    return np.abs(frequency_response(car, c, freqs_hz)[0]) / w


def summary(layout, values, damping, road, vehicle=None):
    """Exact linear results for one strut (what ``isdref linear`` prints).

    Parameters
    ----------
    layout : str or registry.Layout
        A registry name, a network expression or a Layout.
    values : dict
        Parameter overrides.
    damping : float or None
        Fixed value in N s/m of the controlled damper; None keeps its parameter.
    road : road.Road
    vehicle : str, optional
        Quarter car of the defaults.

    Returns
    -------
    dict
        J1 (m/s^2), J2 (m), J3 (N), stability, modal damping, parameters, road.
    """
    car = build(layout, values, vehicle)
    if damping is not None:
        if not car.layout.controlled:
            raise IsdrefError(f"damping: {car.layout.expression!r} has no controlled damper "
                              "(set its dampers with values)", param=("damping", "values"))
        car = build(car.layout, {**values, car.layout.controlled: damping}, vehicle)
    c = car.c
    rms = stationary_rms(car, c, road)
    m = modes(car, c, road)
    return {
        "structure": car.name,
        "expression": car.layout.expression,
        "vehicle": car.vehicle,
        **rms,
        "stable": m.stable,
        "min_damping_ratio": m.min_damping_ratio,
        "min_damping_freq_hz": m.min_damping_freq_hz,
        "stationary": m.stationary,
        "slowest_decay_s": m.slowest_decay_s,
        "hidden_modes_hz": m.hidden_hz,
        "damping": c,
        "controlled": car.layout.controlled,
        "network": describe(car.network()),
        "realization": car.real.coords,
        "parameters": car.params,
        "road": road.to_dict(),
    }


def path_response(car, c, z, dt):
    """Exact response of the linear model to a piecewise-linear road path.

    The road is z[k] at t_k = k dt, linear in between (the input the engines see);
    the state is propagated with the exact first-order-hold discretization
    x[k+1] = Phi x[k] + G0 z[k] + G1 (z[k+1] - z[k]) / dt. The car starts at rest
    translated to z[0] (springs unstretched), as in the engines.

    Parameters
    ----------
    car : quartercar.QuarterCar
    c : float
        Fixed damper in N s/m.
    z : ndarray, (N + 1,)
        Road samples in m.
    dt : float
        Sample interval in s.

    Returns
    -------
    ndarray, (3, N)
        Body acceleration, working space and tire load at t_0 .. t_{N-1}.
    """
    A, B = car.dynamics(c)
    Cy, Dy = car.output_matrices(c)
    n = A.shape[0]
    E = np.zeros((n + 2, n + 2))
    E[:n, :n], E[:n, n], E[n, n + 1] = A, B[:, 0], 1.0
    F = expm(E * dt)
    Phi, G0, G1 = F[:n, :n], F[:n, n], F[:n, n + 1]
    x = car.real.translation * z[0]
    X = np.empty((len(z) - 1, n))
    slope = np.diff(z) / dt
    for k in range(len(z) - 1):
        X[k] = x
        x = Phi @ x + G0 * z[k] + G1 * slope[k]
    return Cy @ X.T + Dy @ z[None, :-1]


def rms_standard_error(car, c, road, duration):
    """Standard error of J1-J3 estimated from one stationary run of `duration` s.

    For a Gaussian stationary output y with autocovariance R, the time average of
    y^2 over T has variance ~ (4/T) int_0^inf R(tau)^2 dtau (T >> correlation
    time). With R(tau) = C e^{A tau} P C^T the integral is exact in closed form
    (Kronecker sum), and s.e.(J) = s.e.(J^2) / (2 J).

    Returns
    -------
    dict
        Standard errors of ``J1`` (m/s^2), ``J2`` (m), ``J3`` (N).
    """
    A, B, C, _ = _stationary_system(car, c, road)
    P = control.lyap(A, B @ B.T)
    n = A.shape[0]
    AA = np.kron(A, np.eye(n)) + np.kron(np.eye(n), A)
    out = {}
    for i, key in enumerate(("J1", "J2", "J3")):
        g = P @ C[i]
        integral = -np.kron(C[i], C[i]) @ np.linalg.solve(AA, np.kron(g, g))
        var_j2 = 4.0 * integral / duration
        out[key] = float(np.sqrt(var_j2) / (2.0 * np.sqrt(C[i] @ g)))
    return out


def s0_exact(road, vehicle=None):
    """Exact stationary J1-J3 of the paper's S0 (Table 2 values) on a road (and a quarter
    car: default the paper's): [m/s^2, m, N]."""
    car = build("S0", vehicle=vehicle)
    J = stationary_rms(car, car.c, road)
    return [float(J[k]) for k in ("J1", "J2", "J3")]
