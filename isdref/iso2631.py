"""ISO 2631-1:1997 whole-body vibration: frequency weightings and comfort metrics.

Each weighting is the exact analog transfer function of ISO 2631-1:1997
Annex A, a product of four factors in the Laplace variable s (omega_i = 2 pi f_i):

* band-limiting high pass  H_h = s^2 / (s^2 + omega_1 s / Q_1 + omega_1^2)
* band-limiting low pass   H_l = omega_2^2 / (s^2 + omega_2 s / Q_2 + omega_2^2)
* a-v transition           H_t = (1 + s/omega_3) / (1 + s/(Q_4 omega_4) + s^2/omega_4^2)
* upward step              H_s = (s^2 + omega_5 s/Q_5 + omega_5^2)
                                 / (s^2 + omega_6 s/Q_6 + omega_6^2)

with Q_1 = Q_2 = 1/sqrt(2) (second-order Butterworth band limits). The upward
step goes from (f_5/f_6)^2 at low frequency (0.5 for W_k) up to 1. An infinite
parameter removes its term (f_3 = inf: H_t without its zero; f_3 = f_4 = inf:
no a-v transition; f_5 = f_6 = inf: no upward step). There is no further
normalisation: ISO 2631-1 Tables 3 and 4 list 1000 abs(H_h H_l H_t H_s) at the
nominal one-third-octave centre frequencies.

Weightings (ISO 2631-1:1997 clause 6.4, Tables 1-4): W_k (z axis on the seat,
feet, lying; health, comfort, perception), W_d (x, y axes), W_f (motion
sickness, z), W_c (seat back, x), W_e (rotational, all axes), W_j (head of a
recumbent person, x). W_e weights *rotational* acceleration: input in rad/s^2,
weighted value in rad/s^2 (VDV in rad/s^1.75). The translational weightings
map m/s^2 to m/s^2 (VDV in m/s^1.75). The axis multiplying factors k of
clause 7-8 (e.g. 1.4 for seated x, y in the health evaluation; 0.63, 0.4,
0.2 m/rad for seat rotations in the comfort evaluation) are *not* applied:
every function returns the frequency-weighted value of eq. (1), before k.

Time histories are filtered by the trapezoidal (impulse-invariant)
discretization of the exact W(s) with an end correction that keeps W's double
zero at 0 Hz, see :func:`weighted_signal`.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from scipy import signal

from .errors import IsdrefError

if TYPE_CHECKING:
    import control

# Parameters of the transfer functions: ISO 2631-1:1997 Annex A, Table A.2
# (table number as cited by secondary sources; the values are cross-checked
# against the parameter table of ISO 8041:2005, where K = 1 for all of these,
# and, through the weighting factors they produce, against Tables 3 and 4).
# Frequencies in Hz, Q dimensionless; Q1 = Q2 = 1/sqrt(2) for every weighting.
# _INF = math.inf: "term absent" (the standard's infinity).
_Q_BUTTER = 1.0 / math.sqrt(2.0)
_INF = math.inf
WEIGHTINGS: dict[str, dict[str, float]] = {
    "Wk": dict(f1=0.4, f2=100.0, f3=12.5, f4=12.5, Q4=0.63, f5=2.37, Q5=0.91, f6=3.35, Q6=0.91),
    "Wd": dict(f1=0.4, f2=100.0, f3=2.0, f4=2.0, Q4=0.63, f5=_INF, Q5=1.0, f6=_INF, Q6=1.0),
    "Wf": dict(f1=0.08, f2=0.63, f3=_INF, f4=0.25, Q4=0.86, f5=0.0625, Q5=0.80, f6=0.1, Q6=0.80),
    "Wc": dict(f1=0.4, f2=100.0, f3=8.0, f4=8.0, Q4=0.63, f5=_INF, Q5=1.0, f6=_INF, Q6=1.0),
    "We": dict(f1=0.4, f2=100.0, f3=1.0, f4=1.0, Q4=0.63, f5=_INF, Q5=1.0, f6=_INF, Q6=1.0),
    "Wj": dict(f1=0.4, f2=100.0, f3=_INF, f4=_INF, Q4=1.0, f5=3.75, Q5=0.91, f6=5.32, Q6=0.91),
}
for _p in WEIGHTINGS.values():
    _p.update(Q1=_Q_BUTTER, Q2=_Q_BUTTER)
del _p

#: Physical quantity weighted by each weighting: input and output unit.
UNITS = {name: ("rad/s^2" if name == "We" else "m/s^2") for name in WEIGHTINGS}


def _canonical(name: str) -> str:
    """'Wk', 'wk', 'W_k' or 'k' -> 'Wk'; anything else raises IsdrefError."""
    if isinstance(name, str):
        key = name.strip().replace("_", "").lower()
        key = key[1:] if len(key) == 2 and key[0] == "w" else key
        for canon in WEIGHTINGS:
            if canon[1].lower() == key:
                return canon
    raise IsdrefError(
        f"unknown ISO 2631-1 frequency weighting {name!r}; known: {', '.join(WEIGHTINGS)}")


def factors(name: str) -> list[tuple[np.ndarray, np.ndarray]]:
    """The four factors (num, den) in s, highest power first; absent factors omitted."""
    p = WEIGHTINGS[_canonical(name)]
    w = {k: 2.0 * math.pi * p[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6")}
    out = [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w["f1"] / p["Q1"], w["f1"] ** 2])),
        (np.array([w["f2"] ** 2]), np.array([1.0, w["f2"] / p["Q2"], w["f2"] ** 2])),
    ]
    if math.isfinite(w["f4"]):
        # (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2), times w4^2/w4^2
        num = np.array([w["f4"] ** 2 / w["f3"], w["f4"] ** 2]) if math.isfinite(w["f3"]) \
            else np.array([w["f4"] ** 2])
        out.append((num, np.array([1.0, w["f4"] / p["Q4"], w["f4"] ** 2])))
    if math.isfinite(w["f5"]):
        out.append((np.array([1.0, w["f5"] / p["Q5"], w["f5"] ** 2]),
                    np.array([1.0, w["f6"] / p["Q6"], w["f6"] ** 2])))
    return out


def weighting_polynomials(name: str) -> tuple[np.ndarray, np.ndarray]:
    """The weighting W(s) as numerator and denominator polynomials in s.

    Parameters
    ----------
    name : str
        Weighting: ``'Wk'``, ``'Wd'``, ``'Wf'``, ``'Wc'``, ``'We'`` or ``'Wj'``
        (also accepted: ``'W_k'``, ``'k'``, any case).

    Returns
    -------
    num, den : numpy.ndarray
        Coefficients of s in rad/s units, highest power first, such that
        W(j 2 pi f) = polyval(num, j 2 pi f) / polyval(den, j 2 pi f). W is
        dimensionless (m/s^2 per m/s^2; rad/s^2 per rad/s^2 for ``'We'``).

    Examples
    --------
    >>> num, den = weighting_polynomials("Wk")
    >>> len(num) - 1, len(den) - 1          # zeros: s^2 (high pass), 1 (a-v), 2 (step)
    (5, 8)
    >>> s = 2j * np.pi * 1.0                    # 1 Hz
    >>> round(float(abs(np.polyval(num, s) / np.polyval(den, s))), 3)
    0.482
    """
    num, den = np.array([1.0]), np.array([1.0])
    for n, d in factors(name):
        num, den = np.polymul(num, n), np.polymul(den, d)
    return num, den


def weighting_tf(name: str) -> control.TransferFunction:
    """The weighting W(s) as a python-control transfer function.

    Parameters
    ----------
    name : str
        Weighting name, see :func:`weighting_polynomials`.

    Returns
    -------
    control.TransferFunction
        SISO W(s), input and output acceleration in the same unit (m/s^2;
        rad/s^2 for ``'We'``).

    Examples
    --------
    >>> W = weighting_tf("Wd")
    >>> round(float(abs(W(2j * np.pi * 1.0))), 3)
    1.011
    """
    import control

    num, den = weighting_polynomials(name)
    canon = _canonical(name)
    return control.tf(num, den, name=canon, inputs=["a"], outputs=[f"a_{canon[1]}"])


def weighting_response(name: str, f_hz: ArrayLike) -> np.ndarray | complex:
    """Complex frequency response W(j 2 pi f), evaluated factor by factor.

    Parameters
    ----------
    name : str
        Weighting name, see :func:`weighting_polynomials`.
    f_hz : float or array_like
        Frequencies in Hz (finite, >= 0).

    Returns
    -------
    complex or numpy.ndarray of complex
        W at each frequency (dimensionless), same shape as `f_hz`.

    Examples
    --------
    >>> w = weighting_response("Wk", [1.0, 8.0])
    >>> np.round(np.abs(w), 3).tolist()
    [0.482, 1.036]
    """
    f = _frequencies(f_hz)
    s = 2j * np.pi * f
    out = np.ones_like(s)
    for n, d in factors(name):
        out = out * np.polyval(n, s) / np.polyval(d, s)
    return out[()] if out.ndim == 0 else out


def weighting_gain(name: str, f_hz: ArrayLike) -> np.ndarray | float:
    """Weighting factor abs(W(j 2 pi f)) of ISO 2631-1 Annex A.

    Parameters
    ----------
    name : str
        Weighting name, see :func:`weighting_polynomials`.
    f_hz : float or array_like
        Frequencies in Hz (finite, >= 0).

    Returns
    -------
    float or numpy.ndarray
        The dimensionless gain; ISO 2631-1 Tables 3 and 4 list 1000 times it.

    Examples
    --------
    >>> round(weighting_gain("Wk", 1.0) * 1000)
    482
    >>> round(weighting_gain("We", 1.0) * 1000)
    880
    """
    g = np.abs(weighting_response(name, f_hz))
    return float(g) if np.ndim(g) == 0 else g


# --------------------------------------------------------------------- time domain

def _frequencies(f_hz) -> np.ndarray:
    try:
        f = np.asarray(f_hz, dtype=float)
    except (TypeError, ValueError):
        raise IsdrefError("frequencies must be numbers in Hz") from None
    if not np.all(np.isfinite(f)) or np.any(f < 0):
        raise IsdrefError("frequencies must be finite and >= 0 Hz")
    return f


def _samples(a, dt) -> tuple[np.ndarray, float]:
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise IsdrefError(f"time step dt must be a number of seconds, got {dt!r}") from None
    if not (math.isfinite(dt) and dt > 0):
        raise IsdrefError(f"time step dt must be finite and > 0 s, got {dt!r}")
    try:
        x = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise IsdrefError("acceleration history must be a 1-D array of numbers") from None
    if x.ndim != 1 or x.size == 0:
        raise IsdrefError(
            f"acceleration history must be a non-empty 1-D array, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise IsdrefError("acceleration history has non-finite samples (nan or inf)")
    return x, dt


def _poles_residues(name: str) -> tuple[np.ndarray, np.ndarray]:
    """Poles p_i and residues r_i of W(s) = sum r_i / (s - p_i).

    All poles of the standard's weightings are simple and W has relative
    degree >= 2, so the impulse response w(t) = sum r_i exp(p_i t) has w(0+) = 0.
    """
    parts = factors(name)
    poles = np.concatenate([np.roots(d) for _, d in parts])
    zeros = np.concatenate([np.roots(n) for n, _ in parts if len(n) > 1] or [np.zeros(0)])
    gain = float(np.prod([n[0] / d[0] for n, d in parts]))
    if len(poles) - len(zeros) < 2:
        raise AssertionError("the discretization needs relative degree >= 2")
    sep = np.abs(poles[:, None] - poles[None, :])
    np.fill_diagonal(sep, np.inf)
    if not np.min(sep) >= 1e-6 * np.max(np.abs(poles)):
        raise AssertionError("repeated poles: partial fractions need simple poles")
    res = np.array([gain * np.prod(p - zeros) / np.prod(np.delete(p - poles, i))
                    for i, p in enumerate(poles)])
    return poles, res


def discrete_sections(name: str, dt: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Parallel sections of the discretized weighting W_d(z), see :func:`weighted_signal`.

    Parameters
    ----------
    name : str
        Weighting name, see :func:`weighting_polynomials`.
    dt : float
        Sampling interval in s, > 0.

    Returns
    -------
    list of (b, a)
        Sections in z^-1 (``scipy.signal.lfilter`` convention) whose *sum* is

        W_d(z) = dt * sum_i r_i / (1 - exp(p_i dt) z^-1) + d_0 + d_1 z^-1:

        one second-order section per complex pole pair of W(s) (residues r_i,
        poles p_i), then the two-tap end correction [d_0, d_1] / [1] that
        makes W_d(1) = dW_d/dz(1) = 0, the double zero of W(s) at s = 0
        (exactly for the exact r_i, p_i; the rounded section coefficients
        leave a DC gain below 1e-9 at 1 kHz).

    Examples
    --------
    >>> len(discrete_sections("Wk", 1e-3))      # four complex pole pairs + correction
    5
    >>> b, a = discrete_sections("Wk", 1e-3)[-1]
    >>> a.tolist()                              # the end correction is FIR
    [1.0]
    >>> dc = sum(np.sum(b) / np.sum(a) for b, a in discrete_sections("Wk", 1e-3))
    >>> bool(abs(dc) < 1e-10)                   # double zero at 0 Hz kept
    True
    """
    _, dt = _samples([0.0], dt)
    poles, res = _poles_residues(name)
    sections = []
    for p, r in zip(poles, res):
        if p.imag < 0:
            continue                                 # taken with its conjugate
        q = np.exp(p * dt)
        if p.imag == 0:
            sections.append((np.array([dt * r.real]), np.array([1.0, -q.real])))
        else:
            sections.append((dt * np.array([2 * r.real, -2 * (r * np.conj(q)).real]),
                             np.array([1.0, -2 * q.real, abs(q) ** 2])))
    q = np.exp(poles * dt)
    s1 = float(np.real(dt * np.sum(res / (1 - q))))              # sum of sections at z = 1
    ds1 = float(np.real(dt * np.sum(res * q / (1 - q) ** 2)))    # d/d(z^-1) at z = 1
    sections.append((np.array([ds1 - s1, -ds1]), np.array([1.0])))
    return sections


def weighted_signal(name: str, a: ArrayLike, dt: float) -> np.ndarray:
    """Frequency-weighted acceleration history a_w(t) (ISO 2631-1 clause 6).

    Discretization (exact kernel, stated quadrature): a_w(t) = int_0^inf
    w(tau) a(t - tau) dtau, with w(t) the exact impulse response of W(s), is
    evaluated by the trapezoidal rule on the sample grid, i.e. the impulse-
    invariant filter dt * w(n dt) (w(0+) = 0 for all weightings, relative
    degree >= 2), plus a two-tap end correction d_0 + d_1 z^-1 fixed so that
    the discrete filter keeps the double zero of W at s = 0 (W_d(1) = W_d'(1)
    = 0); see :func:`discrete_sections`. For a signal band-limited below
    1/(2 dt) the only error is the aliasing of W beyond the Nyquist frequency,
    minus its part removed by the end correction; there is no frequency
    warping (bilinear transform: gain error 3.4 % at 80 Hz for W_k at 1 kHz),
    no hold droop or half-sample delay (zero-order hold: 1.1 %). Measured at
    1 kHz sampling, 0.1-80 Hz: complex error abs(W_d/W - 1) <= 1.1e-4 for W_k,
    W_d, W_c, W_e; <= 7e-4 for W_j; W_f (0.02-4 Hz) <= 4e-7
    (``tests/test_iso2631.py``); at 512 Hz sampling 2.5e-3 (W_j 1.3e-2). The
    filter starts from rest (zero state); the transient of the 0.4 Hz band
    limit decays as exp(-1.78 t), so leave a few seconds (``t_settle``).

    Parameters
    ----------
    name : str
        Weighting name, see :func:`weighting_polynomials`.
    a : array_like
        Acceleration samples, uniformly spaced, in m/s^2 (rad/s^2 for ``'We'``).
    dt : float
        Sampling interval in s, > 0.

    Returns
    -------
    numpy.ndarray
        Weighted acceleration a_w, same length and unit as `a`.

    Examples
    --------
    >>> t = np.arange(0, 20, 1e-3)
    >>> aw = weighted_signal("Wk", np.sin(2*np.pi*8*t), 1e-3)
    >>> round(float(np.max(np.abs(aw[10000:]))), 3)    # |Wk(8 Hz)| = 1.036
    1.036
    """
    x, dt = _samples(a, dt)
    y = np.zeros_like(x)
    for b, den in discrete_sections(name, dt):
        y += signal.lfilter(b, den, x)
    return y


def _weighted_or_raw(name: str | None, a, dt, t_settle) -> tuple[np.ndarray, float]:
    """Weighted (or, for name None, raw) samples after the settling time, and dt."""
    x, dt = _samples(a, dt)
    try:
        t_settle = float(t_settle)
    except (TypeError, ValueError):
        raise IsdrefError(f"t_settle must be a number of seconds, got {t_settle!r}") from None
    if not (math.isfinite(t_settle) and t_settle >= 0):
        raise IsdrefError(f"t_settle must be finite and >= 0 s, got {t_settle!r}")
    skip = int(round(t_settle / dt))
    if skip >= len(x):
        raise IsdrefError(
            f"t_settle = {t_settle} s leaves no samples of a {len(x) * dt:g} s record")
    y = x if name is None else weighted_signal(name, x, dt)
    return y[skip:], dt


def weighted_rms(name: str | None, a: ArrayLike, dt: float, *, t_settle: float = 0.0) -> float:
    """Frequency-weighted r.m.s. acceleration a_w, ISO 2631-1 eq. (1).

    a_w = sqrt(mean(a_w(t)^2)) over the record (after `t_settle`).

    Parameters
    ----------
    name : str or None
        Weighting name (see :func:`weighting_polynomials`); None: unweighted.
    a : array_like
        Acceleration samples in m/s^2 (rad/s^2 for ``'We'``).
    dt : float
        Sampling interval in s, > 0.
    t_settle : float, optional
        Initial duration in s left out of the average (filter transient).

    Returns
    -------
    float
        a_w in m/s^2 (rad/s^2 for ``'We'``), before any axis factor k.

    Examples
    --------
    >>> t = np.arange(0, 30, 1e-3)
    >>> a = 2.0 * np.sin(2 * np.pi * 5.0 * t)
    >>> round(weighted_rms("Wk", a, 1e-3, t_settle=10.0), 4)   # 2/sqrt(2) * 1.0388
    1.4691
    """
    y, _ = _weighted_or_raw(name, a, dt, t_settle)
    return float(np.sqrt(np.mean(y * y)))


def vdv(name: str | None, a: ArrayLike, dt: float, *, t_settle: float = 0.0) -> float:
    """Fourth-power vibration dose value VDV, ISO 2631-1 clause 6.3.2.

    VDV = (int a_w(t)^4 dt)^(1/4), the integral by the rectangle rule over the
    samples (after `t_settle`).

    Parameters
    ----------
    name : str or None
        Weighting name (see :func:`weighting_polynomials`); None: unweighted.
    a : array_like
        Acceleration samples in m/s^2 (rad/s^2 for ``'We'``).
    dt : float
        Sampling interval in s, > 0.
    t_settle : float, optional
        Initial duration in s left out of the integral.

    Returns
    -------
    float
        VDV in m/s^1.75 (rad/s^1.75 for ``'We'``).

    Examples
    --------
    >>> t = np.arange(0, 16, 1e-3)
    >>> round(vdv(None, np.sin(2 * np.pi * 4.0 * t), 1e-3), 4)   # (3/8 * 16)^(1/4)
    1.5651
    """
    y, dt = _weighted_or_raw(name, a, dt, t_settle)
    return float(np.sum(y ** 4) * dt) ** 0.25


def crest_factor(name: str | None, a: ArrayLike, dt: float, *, t_settle: float = 0.0) -> float:
    """Crest factor of the weighted acceleration, ISO 2631-1 clause 6.2.1.

    max |a_w(t)| / a_w,rms over the record (after `t_settle`); the peak is
    the largest sample, low by at most 1 - cos(pi f dt) for a component at
    f. ISO 2631-1 considers the basic r.m.s. method normally sufficient for
    crest factors up to 9.

    Parameters
    ----------
    name : str or None
        Weighting name (see :func:`weighting_polynomials`); None: unweighted.
    a : array_like
        Acceleration samples in m/s^2 (rad/s^2 for ``'We'``).
    dt : float
        Sampling interval in s, > 0.
    t_settle : float, optional
        Initial duration in s left out.

    Returns
    -------
    float
        Dimensionless crest factor (sqrt(2) for a sinusoid).

    Examples
    --------
    >>> t = np.arange(0, 10, 1e-3)
    >>> round(crest_factor(None, np.sin(2 * np.pi * 2.0 * t), 1e-3), 4)
    1.4142
    """
    y, _ = _weighted_or_raw(name, a, dt, t_settle)
    rms = float(np.sqrt(np.mean(y * y)))
    if rms == 0.0:
        raise IsdrefError("crest factor of a zero signal is undefined")
    return float(np.max(np.abs(y))) / rms


def weighted_rms_from_psd(name: str | None, f_hz: ArrayLike, psd: ArrayLike) -> float:
    """Weighted r.m.s. from a one-sided power spectral density.

    a_w = sqrt(int |W(j 2 pi f)|^2 G(f) df), the integral by the trapezoidal
    rule on the given grid.

    Parameters
    ----------
    name : str or None
        Weighting name (see :func:`weighting_polynomials`); None: unweighted.
    f_hz : array_like
        Frequencies in Hz, strictly increasing, >= 0.
    psd : array_like
        One-sided PSD G(f) >= 0 at `f_hz`, in m^2/s^4/Hz ((rad/s^2)^2/Hz for
        ``'We'``); its integral over f is the mean square.

    Returns
    -------
    float
        a_w in m/s^2 (rad/s^2 for ``'We'``).

    Examples
    --------
    >>> f = np.linspace(0.0, 500.0, 50001)
    >>> round(weighted_rms_from_psd(None, f, np.full_like(f, 2e-3)), 4)   # sqrt(2e-3 * 500)
    1.0
    >>> round(weighted_rms_from_psd("Wk", f, np.full_like(f, 2e-3)), 4)
    0.2046
    """
    f = _frequencies(f_hz)
    try:
        g = np.asarray(psd, dtype=float)
    except (TypeError, ValueError):
        raise IsdrefError("psd must be an array of numbers") from None
    if f.ndim != 1 or f.shape != g.shape or f.size < 2:
        raise IsdrefError(
            f"f_hz and psd must be 1-D of equal length >= 2, got {f.shape} and {g.shape}")
    if np.any(np.diff(f) <= 0):
        raise IsdrefError("f_hz must be strictly increasing")
    if not np.all(np.isfinite(g)) or np.any(g < 0):
        raise IsdrefError("psd must be finite and >= 0")
    w2 = 1.0 if name is None else weighting_gain(name, f) ** 2
    return float(np.sqrt(np.trapezoid(w2 * g, f)))


__all__ = [
    "WEIGHTINGS", "UNITS", "weighting_polynomials", "weighting_tf", "weighting_response",
    "weighting_gain", "discrete_sections", "weighted_signal", "weighted_rms", "vdv",
    "crest_factor", "weighted_rms_from_psd",
]
