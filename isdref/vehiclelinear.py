"""Linear reference of half and full cars with fixed dampers: frequency responses and
exact stationary RMS with the wheelbase delay and the tracks' coherence, plain and
ISO 2631-1 weighted.

Inputs: the road under each corner (:mod:`isdref.vehicle`), the front wheels on the
tracks, the rear wheels on the same tracks tau = (a + b) / u later. With H(f) the
frequency response from the corner inputs to the outputs, G(f) the one-sided road
PSD (m^2/Hz, :meth:`isdref.road.Road.psd`) and E(f) the corners' cross-spectral
matrix per unit road PSD,

    E_ij = e^{-j 2 pi f (tau_i - tau_j)} Gamma_{t_i t_j}(f),

(tau_i = tau at a rear wheel, 0 at a front one; t_i the corner's track; Gamma = 1 on
the diagonal and the coherence between the tracks off it), the variance of output k is

    sigma_k^2 = int_0^inf G(f) [W H E H^H W^H]_kk df                          (1)

with W(f) the ISO 2631-1 weighting of a weighted output (1 otherwise). Two exact
evaluations:

* :func:`rms_spectral` integrates (1) by adaptive vector quadrature over
  [0, inf), the delay as the exponential itself (no Pade approximation);
* :func:`rms` evaluates (1) in closed form: the output is y(t) = y_F(t) +
  y_R(t - tau), where y_F and y_R answer the front and the rear wheels' inputs of
  one undelayed road; with X the stationary joint state of road, both responses
  and the weighting filters (covariance P from a Lyapunov equation),
  sigma^2 = C_F P C_F^T + C_R P C_R^T + 2 C_F e^{A tau} P C_R^T, exactly, since
  E[X(t) X(t - tau)^T] = e^{A tau} P.

The two agree to the quadrature's tolerance (tests). The road must be the filtered
road of eq. 14. With road-velocity white noise the outputs of a half car, and of a
full car on identical or correlated tracks, are stationary too (only independent
tracks drift apart), but the elevation is a random walk and the closed form above
needs a stationary road state: that road is not offered for vehicles.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal
from scipy.integrate import quad_vec
from scipy.linalg import expm, matrix_balance, solve_continuous_lyapunov

from . import guards, iso2631
from .errors import IsdrefError, NumericalError
from .linear import power_of_two
from .vehicle import coherence, track_filters

# weighted outputs: (name, ISO 2631-1 weighting, the body row it weights)
WEIGHTED = (("seat_wk", "Wk", "seat_acc"), ("pitch_we", "We", "pitch_acc"),
            ("roll_we", "We", "roll_acc"))
LYAP_RESIDUAL = 1e-9         # relative residual of an accepted Lyapunov solution
QUAD_EPSREL = 1e-8           # relative tolerance of rms_spectral's quadrature


def check_road(road):
    """A vehicle needs the filtered road of eq. 14 (module docstring)."""
    if road.omega_c <= 0:
        raise IsdrefError("a car of the vehicle path takes the filtered road of eq. 14 only "
                          "(the quarter car's own linear reference and engines take both): "
                          "with "
                          "road-velocity white noise the elevation is a "
                          "random walk, and their exact reference, which sums the front and "
                          "the delayed rear wheels' responses, needs a stationary road state")


def weighted_outputs(model):
    """The weighted outputs this model has: (name, weighting, index of the row)."""
    names = model.output_names()
    return [(w, iso, names.index(row)) for w, iso, row in WEIGHTED if row in names]


def frequency_response(model, c, f_hz):
    """H(j 2 pi f) from the road under each corner (m) to the outputs of
    :meth:`isdref.vehicle.VehicleModel.closed`, dampers fixed at c (nc,), N s/m.

    Returns
    -------
    ndarray, (len(f_hz), n_out, nc), complex
    """
    A, B, C, D = model.closed(np.asarray(c, dtype=float))
    n = A.shape[0]
    s = 2j * np.pi * np.atleast_1d(np.asarray(f_hz, dtype=float))
    X = np.linalg.solve(s[:, None, None] * np.eye(n) - A, np.broadcast_to(B, (len(s),) +
                                                                           B.shape))
    return C @ X + D


def _coherence_matrix(model, road, tracks, f):
    """Gamma between the corners' tracks at frequencies f: (len(f), nc, nc)."""
    v = model.vehicle
    t = np.array([c.track for c in v.corners])
    if v.n_tracks == 1 or tracks == "identical":
        gam = np.ones_like(f)
    elif tracks == "independent":
        gam = np.zeros_like(f)
    else:
        gam = coherence(road, v.mean_track, f)
    return np.where(t[:, None] == t[None, :], 1.0, gam[:, None, None])


def rms_spectral(model, c, road, tracks="correlated"):
    """Stationary RMS of every output by quadrature of eq. (1) (module docstring).

    The integrand splits into a smooth part (pairs of corners on one axle, the
    diagonal included) and the front-rear pairs, Re[B(f) e^{j 2 pi f tau}]. Up to
    f_hi (four times the highest natural frequency, at least 200 Hz) both are
    integrated by adaptive vector quadrature; beyond it the smooth part is integrated
    to infinity and the oscillating one by its integration-by-parts term
    -B(f_hi) e^{j 2 pi f_hi tau} / (j 2 pi tau), whose remainder is bounded by
    |B(f_hi)| / (2 pi tau): f_hi doubles until that bound is below the quadrature's
    tolerance for every output.

    Returns
    -------
    dict
        ``{output: RMS}``: :meth:`~isdref.vehicle.VehicleModel.output_names` (m/s^2, m,
        N, rad/s^2) and the weighted outputs of :data:`WEIGHTED`.
    """
    check_road(road)
    c = np.asarray(c, dtype=float)
    A_min = stationary_closed(model, c)[0]
    v = model.vehicle
    names = model.output_names()
    weighted = weighted_outputs(model)
    rear = np.array([k.rear for k in v.corners])
    omega = 2 * np.pi * v.wheelbase / road.speed              # rad per Hz of the delay

    def parts(f):
        """The smooth density and B(f) of every output at f (Hz)."""
        fa = np.array([f])
        H = frequency_response(model, c, fa)[0]
        H = np.vstack([H] + [iso2631.weighting_response(iso, f) * H[i] for _, iso, i in
                             weighted])
        gam = _coherence_matrix(model, road, tracks, fa)[0]
        same = rear[:, None] == rear[None, :]
        smooth = np.real(np.einsum("ij,jk,ik->i", H, np.where(same, gam, 0.0), H.conj()))
        front_rear = (~rear)[:, None] & rear[None, :]
        B = 2.0 * np.einsum("ij,jk,ik->i", H, np.where(front_rear, gam, 0.0), H.conj())
        return road.psd(f) * smooth, road.psd(f) * B

    def density(f):
        smooth, B = parts(f)
        return smooth + np.real(B * np.exp(1j * omega * f))

    lam = np.linalg.eigvals(A_min)
    peaks = sorted({abs(l.imag) / (2 * np.pi) for l in lam if l.imag > 0})
    f_hi = max(200.0, 4.0 * max(peaks, default=1.0))
    # outputs in different units: scale each to O(1) (a coarse log-grid estimate) so that
    # the vector quadrature's tolerance holds for every component, not just the largest
    grid = np.geomspace(1e-3, f_hi, 400)
    scale = np.trapezoid(np.array([density(f) for f in grid]), grid, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    if rear.any():                           # without rear wheels B = 0: no tail
        f_hi = _tail_start(parts, f_hi, omega, scale)
    pts = sorted({p * k for p in peaks for k in (0.7, 1.0, 1.4)} | {0.3, 3.0, 30.0})
    pts = [p for p in pts if 0.0 < p < f_hi]
    lo = quad_vec(lambda f: density(f) / scale, 0.0, f_hi, epsrel=QUAD_EPSREL, epsabs=0.0,
                  points=pts, limit=2000)[0]
    hi = quad_vec(lambda f: parts(f)[0] / scale, f_hi, np.inf, epsrel=QUAD_EPSREL,
                  epsabs=0.0, limit=2000)[0]
    tail = np.real(-parts(f_hi)[1] * np.exp(1j * omega * f_hi) / (1j * omega)) \
        if rear.any() else 0.0
    total = (lo + hi) * scale + tail
    return dict(zip(names + [w for w, _, _ in weighted],
                    np.sqrt(np.maximum(total, 0.0)).tolist()))


def _tail_start(parts, f_hi, omega, scale):
    """Where the front-rear part's integration-by-parts tail is within the quadrature's
    tolerance of every output (:func:`rms_spectral`): f_hi doubled until
    |B(f_hi)| / (2 pi tau) <= QUAD_EPSREL scale."""
    for _ in range(8):
        if np.all(np.abs(parts(f_hi)[1]) / omega <= QUAD_EPSREL * scale):
            return f_hi
        f_hi *= 2.0
    raise NumericalError("the front-rear part of the RMS integral does not decay: no "
                         "stationary RMS by quadrature")


def stationary_closed(model, c, road=None, tracks="correlated"):
    """(A, B, C, D) of the car with fixed dampers (:meth:`~isdref.vehicle.VehicleModel.closed`)
    over the modes the roads reach and the outputs see, refused unless those are stable.

    As for the quarter car (:func:`isdref.linear.light_modes`, then
    :func:`isdref.linear.minimal_part`): given the road, a lightly damped mode that
    carries at most ``linear.HIDDEN_TOL`` of every output's variance on it (from the
    corners' cross-spectrum, delay and coherence included) is hidden, and a kept one
    gets the energy balance's decay rate where the eigen-solver cannot resolve it; a
    mode that no road input excites and no output sees (the antisymmetric mode of two
    identical parallel branches of a strut) is hidden; only the rest must be stable.

    Raises
    ------
    NumericalError
        A mode the outputs see is undamped or growing: no stationary RMS.
    """
    from .linear import minimal_part, settle
    A, B, C, D = model.closed(np.asarray(c, dtype=float))
    damped = None
    if road is not None:
        A, B, C, _, damped, _ = settle(
            lambda: model.energy(c), A, B, C, _corner_spectrum(model, road, tracks),
            lambda An, Bn, Cn: _variance(model, An, Bn, Cn, D, road, tracks)[:C.shape[0]])
    lam = np.linalg.eigvals(A)
    if not (damped or np.all(lam.real < 0)):
        A, B, C, _ = minimal_part(A, B, C)
        lam = np.linalg.eigvals(A)
        if not np.all(lam.real < 0):
            worst = lam[np.argmax(lam.real)]
            raise NumericalError(f"the vehicle with dampers {np.round(c, 3).tolist()} N s/m "
                                 f"has an undamped or unstable mode (eigenvalue {worst:.4g}): "
                                 "no stationary RMS")
    return A, B, C, D


def _corner_spectrum(model, road, tracks):
    """S(omega): the corners' two-sided cross-spectral density (m^2 s/rad per 2 pi; G/2 of
    eq. (1) with the delays), for :func:`isdref.linear.light_modes`."""
    rear = np.array([k.rear for k in model.vehicle.corners], dtype=float)
    tau = rear * model.vehicle.wheelbase / road.speed

    def spectrum(omega):
        f = omega / (2 * np.pi)
        gam = _coherence_matrix(model, road, tracks, np.array([f]))[0]
        return 0.5 * road.psd(f) * np.exp(-1j * omega * (tau[:, None] - tau[None, :])) * gam

    return spectrum


def _road_states(model, road, tracks):
    """(A, B, C) of the tracks' road: states driven by unit white noise, C giving the
    elevation of each track (rows: left or only, right)."""
    g, w0 = road.gain, road.omega_c
    if model.vehicle.n_tracks == 1 or tracks == "identical":
        return np.array([[-w0]]), np.array([[g]]), np.array([[1.0], [1.0]])
    if tracks == "independent":
        return -w0 * np.eye(2), g * np.eye(2), np.eye(2)
    return track_filters(road, model.vehicle.mean_track)


def _filter(iso):
    """State space (A, B, C) of an ISO 2631-1 weighting: its factors in series, each
    balanced (the companion form of the whole W(s) is too badly scaled for a Lyapunov
    solve); W is strictly proper (the low pass), so D = 0."""
    A, B, C, D = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
    for num, den in iso2631.factors(iso):
        a, b, c, d = signal.tf2ss(num, den)
        _, (scale, _) = matrix_balance(a, permute=False, separate=True)
        a, b, c = a * scale[None, :] / scale[:, None], b / scale[:, None], c * scale[None, :]
        n0, q = A.shape[0], a.shape[0]                  # series: the factor reads y so far
        An = np.zeros((n0 + q, n0 + q))
        An[:n0, :n0], An[n0:, n0:], An[n0:, :n0] = A, a, b @ C
        A, B = An, np.vstack([B, b @ D])
        C, D = np.hstack([d @ C, c]), d @ D
    if np.any(D):
        raise NumericalError(f"the {iso} weighting is not strictly proper")
    return A, B, C


def rms(model, c, road, tracks="correlated"):
    """Exact stationary RMS of every output (closed form of eq. (1), module docstring).

    Parameters
    ----------
    model : vehicle.VehicleModel
    c : array_like, (nc,)
        Every corner's controlled damper, N s/m.
    road : road.Road
        The filtered road of eq. 14.
    tracks : {'identical', 'independent', 'correlated'}

    Returns
    -------
    dict
        As :func:`rms_spectral`.
    """
    check_road(road)
    c = np.asarray(c, dtype=float)
    A, B, C, D = stationary_closed(model, c, road, tracks)
    var, e = _variance(model, A, B, C, D, road, tracks, scaled=True)
    names = model.output_names() + [w for w, _, _ in weighted_outputs(model)]
    rms = np.ldexp(np.sqrt(np.maximum(var, 0.0)), e)
    guards.check_finite(rms, "the vehicle's stationary RMS")
    return dict(zip(names, rms.tolist()))


def _variance(model, A, B, C, D, road, tracks, scaled=False):
    """Stationary variance of every output of the closed car (A, B, C, D) and of the
    weighted outputs (closed form of eq. (1), module docstring); with `scaled`, the
    variance per (2^e)^2 and e (an exact scaling that keeps the solve in range)."""
    v = model.vehicle
    Ar, Br, Cr = _road_states(model, road, tracks)
    n, nr, nc = A.shape[0], Ar.shape[0], len(v.corners)
    weighted = weighted_outputs(model)
    filters = [_filter(iso) for _, iso, _ in weighted]
    nw = sum(f[0].shape[0] for f in filters)
    ny = C.shape[0]
    # one copy of car + filters per axle: the front wheels' and the rear wheels' response
    blocks = []
    for rear in (False, True):
        G = np.zeros((nc, Cr.shape[0]))             # corner input = G @ track elevations
        for i, corner in enumerate(v.corners):
            if corner.rear == rear:
                G[i, corner.track] = 1.0
        blocks.append(G @ Cr)                       # corner inputs over the road states
    m = n + nw                                      # one copy's states
    N = nr + 2 * m
    Aa, Ba = np.zeros((N, N)), np.zeros((N, Br.shape[1]))
    Aa[:nr, :nr], Ba[:nr] = Ar, Br
    Cout = []
    for k, Gr in enumerate(blocks):
        o = nr + k * m
        Aa[o:o + n, o:o + n] = A
        Aa[o:o + n, :nr] = B @ Gr
        Y = np.zeros((ny, N))                       # the copy's outputs over X
        Y[:, o:o + n], Y[:, :nr] = C, D @ Gr
        rows, p = [Y], o + n
        for (Af, Bf, Cf), (_, _, i) in zip(filters, weighted):
            q = Af.shape[0]
            Aa[p:p + q, p:p + q] = Af
            Aa[p:p + q] += Bf @ Y[i:i + 1]          # the filter reads the copy's output i
            Yw = np.zeros((1, N))
            Yw[0, p:p + q] = Cf[0]
            rows.append(Yw)
            p += q
        Cout.append(np.vstack(rows))
    e = power_of_two(Ba)                        # exact scaling, as linear.stationary_rms
    Ba = np.ldexp(Ba, -e)
    Q = Ba @ Ba.T
    P = solve_continuous_lyapunov(Aa, -Q)
    residual = np.linalg.norm(Aa @ P + P @ Aa.T + Q) / (
        2 * np.linalg.norm(Aa) * np.linalg.norm(P) + np.linalg.norm(Q))
    if guards.exceeds(residual, LYAP_RESIDUAL):
        raise NumericalError(f"the vehicle's Lyapunov equation is ill-conditioned "
                             f"(relative residual {residual:.2g})")
    CF, CR = Cout
    tau = v.wheelbase / road.speed
    cross = CF @ expm(Aa * tau) @ P @ CR.T
    var = (np.einsum("ij,jk,ik->i", CF, P, CF) + np.einsum("ij,jk,ik->i", CR, P, CR)
           + 2.0 * np.diag(cross))
    if guards.exceeds(-var, 1e-12 * np.max(np.abs(var))):
        raise NumericalError("negative variance from the vehicle's covariance: ill-conditioned")
    return (var, e) if scaled else np.ldexp(var, 2 * e)


def modes(model, c):
    """Natural frequencies (Hz) and damping ratios of the vehicle with fixed dampers,
    sorted by frequency (oscillatory modes only)."""
    lam = np.linalg.eigvals(model.closed(np.asarray(c, dtype=float))[0])
    lam = lam[lam.imag > 0]
    wn = np.abs(lam)
    order = np.argsort(wn)
    return [(float(wn[i] / (2 * math.pi)), float(-lam[i].real / wn[i])) for i in order]
