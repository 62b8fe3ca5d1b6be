"""Numerical guards: refuse a computation whose number would be meaningless, and say why.

Every engine integrates with classical RK4 (fixed step h). For a linear mode
x' = lambda x one step multiplies x by the stability polynomial

    R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24,    z = lambda h,

so a step is *stable* for that mode when abs(R(z)) <= 1, and its *relative eigenvalue
error* is eps(z) = abs(log R(z) - z) / abs(z) (~ abs(z)^4 / 120 for small z): the numerical
mode decays and turns at rate log(R(z)) / h instead of lambda. The guards use the
modes of the linearized model at every damper setting the law can use:

* abs(R(z)) > 1 for some mode: refused (:class:`~isdref.errors.NumericalError`);
* eps(z) > ``ACCURACY_REFUSE`` (1 %): refused -- the fastest mode's frequency and
  damping are off by more than 1 %, and the RMS values with them;
* eps(z) > ``ACCURACY_WARN`` (0.01 %): allowed, with a warning.

Before any solve: a mass (inertance) matrix with a condition number above
``COND_LIMIT`` (1e12: fewer than 4 significant digits survive its inverse) and
a model whose modes span more than ``SPREAD_LIMIT`` (1e9) in magnitude are
refused, with the parameters that cause it.

Every guard is written so that NaN fails it: :func:`exceeds` (``not (x <= limit)``)
instead of ``x > limit``, which is false for NaN and would let a failed computation
through as a number.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import NumericalError

ACCURACY_REFUSE = 1e-2       # relative eigenvalue error of one RK4 step: refuse above
ACCURACY_WARN = 1e-4         # ... warn above
COND_LIMIT = 1e12            # condition number of the mass matrix
SPREAD_LIMIT = 1e9           # fastest / slowest nonzero mode magnitude


def exceeds(value, limit):
    """True unless every element of `value` is <= `limit`: NaN exceeds every limit.

    Examples
    --------
    >>> exceeds(2.0, 1.0), exceeds(float("nan"), 1.0), exceeds([0.5, 1.0], 1.0)
    (True, True, False)
    """
    return not bool(np.all(np.asarray(value) <= limit))


def rk4_factor(z):
    """RK4's stability polynomial R(z) (one step's amplification of a linear mode)."""
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))


def rk4_error(z):
    """Relative eigenvalue error abs(log R(z) - z) / abs(z) of one RK4 step (inf if R = 0)."""
    z = np.asarray(z, dtype=complex)
    R = rk4_factor(z)
    with np.errstate(divide="ignore", invalid="ignore"):
        err = np.abs(np.log(R) - z) / np.abs(z)
    return np.where(np.abs(R) > 0, err, np.inf)


def _largest_step(lam, ok):
    """Largest h with ok(lam h) true, by bisection along the ray (ok(0) holds)."""
    hi = 1.0 / abs(lam)
    while ok(lam * hi) and hi < 1e6 / abs(lam):
        hi *= 2.0
    lo = 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(lam * mid) else (lo, mid)
    return lo


def step_bounds(lam):
    """RK4 step bounds in s for one eigenvalue `lam` (1/s).

    Returns
    -------
    dict
        ``stable`` (largest h with abs(R(lam h)) <= 1), ``accurate`` (largest h with
        eps <= ACCURACY_REFUSE) and ``warn`` (eps <= ACCURACY_WARN).
    """
    return {"stable": _largest_step(lam, lambda z: abs(rk4_factor(z)) <= 1.0),
            "accurate": _largest_step(lam, lambda z: rk4_error(z) <= ACCURACY_REFUSE),
            "warn": _largest_step(lam, lambda z: rk4_error(z) <= ACCURACY_WARN)}


def check_rk4_step(dt, modes):
    """Refuse an RK4 step beyond the stability or accuracy bound of any mode.

    Parameters
    ----------
    dt : float
        Step in s.
    modes : sequence of (str, ndarray)
        A label (e.g. ``'c = 1000 N s/m'``) and the eigenvalues (1/s) of the
        linearized model at that damper setting.

    Returns
    -------
    list of str
        Warnings (step beyond the 0.01 % accuracy bound but within 1 %).

    Raises
    ------
    NumericalError
        With the offending mode, its frequency and the step bounds.
    """
    labels = [label for label, lam in modes for _ in np.atleast_1d(lam)]
    lam = np.concatenate([np.atleast_1d(np.asarray(v, dtype=complex)) for _, v in modes]) \
        if modes else np.zeros(0, complex)
    if not np.all(np.isfinite(lam)):
        bad = labels[int(np.flatnonzero(~np.isfinite(lam))[0])]
        raise NumericalError(f"the linearized model at {bad} has non-finite eigenvalues: no "
                             "step size can be judged")
    keep = (np.abs(lam) >= 1e-12) & (lam.real <= 0)     # rigid or unstable modes: judged elsewhere
    if not keep.any():
        return []
    z = lam * dt
    # |R(z)| = 1 - |z|^6 / 72 + ... on the imaginary axis: a slow undamped mode (an open
    # damper, cmin = 0) rounds to 1 + eps; growth below 1e-12 per step is no instability
    # (1e-7 over 1e5 steps), a true one has |R| - 1 of order |z|^5 or more.
    unstable_all, err_all = np.abs(rk4_factor(z)) > 1.0 + 1e-12, rk4_error(z)
    order = np.lexsort((np.where(keep, err_all, -np.inf), np.where(keep, unstable_all, False)))
    i = int(order[-1])                                   # the worst: unstable first, then error
    unstable, err, label, lam = bool(unstable_all[i]), float(err_all[i]), labels[i], lam[i]
    b = step_bounds(lam)
    what = (f"the fastest mode ({abs(lam) / (2 * math.pi):.4g} Hz, damping ratio "
            f"{-lam.real / abs(lam):.3g}, at {label})")
    bounds = (f"stable for dt < {b['stable']:.3g} s, accurate to 1 % for dt <= {b['accurate']:.3g} s, "
              f"to 0.01 % for dt <= {b['warn']:.3g} s")
    if unstable:
        raise NumericalError(f"dt = {dt:g} s is beyond RK4's stability bound for {what}: {bounds}")
    if exceeds(err, ACCURACY_REFUSE):
        raise NumericalError(f"dt = {dt:g} s is beyond RK4's accuracy bound for {what}: one step "
                             f"misplaces its eigenvalue by {100 * err:.2g} %; {bounds}")
    if exceeds(err, ACCURACY_WARN):
        return [f"dt = {dt:g} s misplaces {what} by {100 * err:.2g} % per step ({bounds})"]
    return []


def check_mass_matrix(M, names=None):
    """Refuse a singular or ill-conditioned inertance matrix (kg).

    Parameters
    ----------
    M : ndarray
        Symmetric mass (inertance) matrix of the dynamic coordinates.
    names : sequence of str, optional
        Coordinate names for the message.
    """
    if not np.all(np.isfinite(M)):
        raise NumericalError("the mass matrix is not finite: no inertance can be judged")
    cond = np.linalg.cond(M) if M.size else 1.0
    if exceeds(cond, COND_LIMIT):
        diag = np.diag(M)
        parts = ", ".join(f"{n} {d:.3g} kg" for n, d in zip(names or range(len(diag)), diag))
        raise NumericalError(f"the mass matrix is ill-conditioned (condition number {cond:.3g} > "
                             f"{COND_LIMIT:g}; diagonal {parts}): masses and inertances this far "
                             "apart leave no significant digits")


def check_spread(lam, context=""):
    """Refuse a model whose nonzero modes span more than SPREAD_LIMIT in magnitude.

    Parameters
    ----------
    lam : ndarray
        Eigenvalues in 1/s.
    context : str
        What the eigenvalues belong to, for the message.
    """
    mag = np.abs(np.asarray(lam, dtype=complex))
    if not np.all(np.isfinite(mag)):
        raise NumericalError(f"{context}: the model's eigenvalues are not finite")
    mag = mag[mag > 0]
    if mag.size and exceeds(mag.max() / mag.min(), SPREAD_LIMIT):
        raise NumericalError(f"{context}: the modes span {mag.min():.3g} to {mag.max():.3g} rad/s "
                             f"(ratio {mag.max() / mag.min():.2g} > {SPREAD_LIMIT:g}); no double-"
                             "precision solve resolves both ends")


def check_finite(values, what):
    """Raise NumericalError if any of `values` is NaN or infinite.

    Parameters
    ----------
    values : dict or array_like
    what : str
        The quantity, for the message.
    """
    if isinstance(values, dict):
        bad = [str(k) for k, v in values.items() if not np.all(np.isfinite(v))]
    else:
        bad = [str(i) for i in np.flatnonzero(~np.isfinite(np.ravel(values)))]
    if bad:
        raise NumericalError(f"{what} is not finite ({', '.join(bad[:6])})")
