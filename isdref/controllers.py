"""Damping laws of the controlled damper c_p, written once for every engine.

Each law maps measurements of the suspension to a damping coefficient in
[cmin, cmax] (N s/m). The scalar law :func:`command` is compiled with numba: the
fast engine calls it inside its kernel, the MuJoCo engine calls the very same
function from its control callback.

Measurements (all SI)::

    x      suspension deflection z_s - z_u (m)
    v      relative velocity z_s' - z_u' (m/s)
    vs     sprung-mass velocity z_s' (m/s)
    vu     unsprung-mass velocity z_u' (m/s)
    f0     suspension force without the damper, K x + F_T (N), eq. 1 and 12
    slope  dF_susp/dc per unit v: F_susp(c) = f0 + c v slope; 1 unless the
           network force depends on the accelerations (S1, solved exactly)
    acc    measured body acceleration z_s'' (m/s^2), held from the last step

Laws:

* passive: c = c_fixed.
* pdd (power-driven damper, eqs. 9-12): the damper makes the total power
  W_d = v (K x + F_T) + c v^2 as close to zero as its range allows; the
  transition case v ~ 0 (abs(v) <= v_tol) with x != 0 gives (cmax + cmin)/2 and is
  checked first (DIGEST section 3).
* skyhook, two-state (Karnopp, Crosby & Harwood 1974, J. Eng. Ind. 96(2)):
  cmax if vs v > 0 else cmin.

  The on-off laws (skyhook, groundhook, ADD, SH-ADD) take cmin while a velocity their sign
  test multiplies is within v_tol of zero (abs(v) <= v_tol, and abs(vs) or abs(vu) for
  skyhook and groundhook): the sign of a product of nearly-zero numbers is round-off (at
  rest the body's velocity is 1e-20, and two engines that differ by round-off would switch
  differently), and the force at stake is at most cmax v_tol.
* groundhook, two-state (Valasek et al. 1997, Vehicle System Dynamics 27 suppl.):
  cmax if -vu v > 0 else cmin.
* add, acceleration-driven damper (Savaresi, Silani & Bittanti 2005, ASME J. Dyn.
  Syst. Meas. Control 127(2)): cmax if acc v > 0 else cmin, acc measured.
* sh-add, mixed skyhook-ADD (Savaresi & Spelta 2007, ASME J. Dyn. Syst. Meas.
  Control 129(4)): cmax if (acc^2 - alpha^2 vs^2 <= 0 and vs v > 0) or
  (acc^2 - alpha^2 vs^2 > 0 and acc v > 0), else cmin; alpha is the cross-over
  frequency between the two laws in rad/s (isdref's default: 2 pi 1.5 Hz).

Damper dynamics (:class:`Controller` ``tau``, ``f_max``; both engines): a law gives the
*command*; a real damper follows it with a first-order lag of its coefficient,
c' = (c_cmd - c) / tau (valve and fluid dynamics; tau of 5-40 ms is typical of
magnetorheological and valve dampers, e.g. Koo et al. 2004, J. Vib. Acoust. 126(4)), and
its force saturates, abs(c v) <= f_max. The fast engine integrates c with the strut's states
(one RK4 state more); MuJoCo's damper actuator does the same with ``dyntype="filter"`` and
``forcerange``. The measurements a law reads (ADD's acceleration, S1's lagged force) see
the realized damper force; the statistics and histories record the realized coefficient.
tau = 0 and f_max = inf are the ideal damper: today's arithmetic, bit for bit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from ._jit import njit
from .errors import IsdrefError

class Slot(IntEnum):
    """Slots of :meth:`Controller.as_array`, the law's parameters in compiled code."""

    CMIN = 0            # N s/m
    CMAX = 1            # N s/m
    C_FIXED = 2         # N s/m, the passive law's
    V_TOL = 3           # m/s, PDD's transition band
    ALPHA = 4           # rad/s, SH-ADD's cross-over
    TAU = 5             # s, the damper's first-order lag (0: none)
    F_MAX = 6           # N, the damper's force limit (inf: none)


N_SLOTS = len(Slot)
CMIN, CMAX, C_FIXED, V_TOL, ALPHA, TAU, F_MAX = (int(s) for s in Slot)
LAWS = ("passive", "pdd", "skyhook", "groundhook", "add", "sh-add")
PASSIVE, PDD, SKYHOOK, GROUNDHOOK, ADD, SH_ADD = range(len(LAWS))
S1_LOOP = ("exact", "lagged")       # S1 algebraic loop: solved exactly / last-step acceleration
UPDATES = ("stage", "step")         # law evaluated at every RK4 stage / once per step
TAU_MIN = 1e-6                      # s: a shorter damper lag is no damper (and overflows)


@njit(cache=True, inline="always")
def pdd_cases(x, v, f0, slope, cmin, cmax, v_tol):
    """PDD law of eq. 12 in its case form (transition case checked first).

    Returns
    -------
    float
        Damping coefficient in N s/m.
    """
    if abs(v) <= v_tol:
        return 0.5 * (cmax + cmin) if x != 0.0 else cmin
    if v * f0 + cmax * v * v * slope < 0.0:          # W_d(cmax) < 0
        return cmax
    if v * f0 + cmin * v * v * slope >= 0.0:         # W_d(cmin) >= 0
        return cmin
    return -f0 / (v * slope)                          # W_d = 0


@njit(cache=True, inline="always")
def pdd_clip(v, f0, slope, cmin, cmax):
    """PDD law as clip(-(K x + F_T) / v, cmin, cmax), equivalent for v != 0."""
    return min(max(-f0 / (v * slope), cmin), cmax)


@njit(cache=True, inline="always")
def command(law, cmin, cmax, c_fixed, v_tol, alpha, x, v, vs, vu, f0, slope, acc):
    """Damping coefficient in N s/m commanded by `law` (an index into LAWS).

    See the module docstring for the measurements and the laws.
    """
    if law == PASSIVE:
        return c_fixed
    if law == PDD:
        return pdd_cases(x, v, f0, slope, cmin, cmax, v_tol)
    if abs(v) <= v_tol:                               # the on-off laws' dead band
        return cmin
    if law == SKYHOOK:
        on = abs(vs) > v_tol and vs * v > 0.0
    elif law == GROUNDHOOK:
        on = abs(vu) > v_tol and -vu * v > 0.0
    elif law == ADD:
        on = acc * v > 0.0
    else:
        if acc * acc - alpha * alpha * vs * vs <= 0.0:
            on = abs(vs) > v_tol and vs * v > 0.0
        else:
            on = acc * v > 0.0
    return cmax if on else cmin


@dataclass(frozen=True)
class Controller:
    """A damping law with its parameters and its PDD interpretation options.

    Parameters
    ----------
    law : str
        One of :data:`LAWS`.
    cmin, cmax : float
        Damping range in N s/m (used by every law but passive).
    c_fixed : float
        Damping in N s/m of the passive law.
    v_tol : float
        |v| below which PDD takes the transition case, m/s (default 1e-6).
    alpha : float
        SH-ADD cross-over frequency in rad/s.
    s1_loop : {'exact', 'lagged'}
        How the PDD law resolves F_T's dependence on the accelerations (S1).
    update : {'stage', 'step'}
        Evaluate the law at every integrator stage or hold it over each step.
    tau : float
        Time constant of the damper's first-order lag, s (0: it follows its command).
    f_max : float
        Largest force of the controlled damper, N (inf: no limit).
    """

    law: str = "pdd"
    cmin: float = 0.0
    cmax: float = 0.0
    c_fixed: float = 1000.0
    v_tol: float = 1e-6
    alpha: float = 2.0 * math.pi * 1.5
    s1_loop: str = "exact"
    update: str = "stage"
    tau: float = 0.0
    f_max: float = math.inf

    def __post_init__(self):
        if self.law not in LAWS:
            raise IsdrefError(f"unknown controller {self.law!r}; choose one of {', '.join(LAWS)}")
        if self.s1_loop not in S1_LOOP:
            raise IsdrefError(f"s1_loop must be one of {S1_LOOP}, got {self.s1_loop!r}")
        if self.update not in UPDATES:
            raise IsdrefError(f"update must be one of {UPDATES}, got {self.update!r}")
        for name in ("cmin", "cmax", "c_fixed", "v_tol", "alpha"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise IsdrefError(f"controller {name} must be a finite number >= 0, got {value!r}")
        if not (isinstance(self.tau, (int, float)) and math.isfinite(self.tau)
                and (self.tau == 0 or self.tau >= TAU_MIN)):
            raise IsdrefError(f"the damper lag tau must be 0 (none) or a finite number >= "
                              f"{TAU_MIN:g} s, got {self.tau!r}")
        if not (isinstance(self.f_max, (int, float)) and self.f_max > 0):   # inf allowed
            raise IsdrefError(f"the damper force limit f_max must be > 0 N, got {self.f_max!r}")
        if self.cmin > self.cmax:
            raise IsdrefError(f"cmin ({self.cmin:g}) must not exceed cmax ({self.cmax:g})")

    @property
    def ideal(self):
        """True for a damper without lag and force limit."""
        return self.tau == 0.0 and self.f_max == math.inf

    @property
    def index(self):
        """Index of the law in :data:`LAWS`."""
        return LAWS.index(self.law)

    def as_array(self):
        """The parameters in the order of :class:`Slot`, for the compiled kernels."""
        out = np.empty(N_SLOTS)
        out[[CMIN, CMAX, C_FIXED, V_TOL, ALPHA, TAU, F_MAX]] = (
            self.cmin, self.cmax, self.c_fixed, self.v_tol, self.alpha, self.tau, self.f_max)
        return out

    def __call__(self, x, v, vs, vu, f0, slope, acc):
        """Damping coefficient in N s/m for one set of measurements."""
        return command(self.index, self.cmin, self.cmax, self.c_fixed, self.v_tol, self.alpha,
                       x, v, vs, vu, f0, slope, acc)


OPTIONS = ("v_tol", "alpha", "s1_loop", "update", "tau", "f_max")   # besides law and range


def check_options(options):
    """Refuse controller options that :class:`Controller` does not have (one line, not a
    TypeError from deep inside an engine)."""
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise IsdrefError(f"unknown controller option{'s' if len(unknown) > 1 else ''} "
                          f"{', '.join(map(repr, unknown))}; known: {', '.join(OPTIONS)}")


def for_car(law, car, **options):
    """A controller with the damping range and fixed value of a car's controlled damper.

    Parameters
    ----------
    law : str
    car : quartercar.QuarterCar
    **options
        Other :class:`Controller` fields.

    Raises
    ------
    IsdrefError
        For a law other than passive on a strut without a controlled damper.
    """
    check_options(options)
    name = car.layout.controlled
    if name is None:
        if law != "passive":
            raise IsdrefError(f"{law!r} needs a controlled damper, a direct damper branch "
                              f"between the masses; {car.layout.expression!r} has none (use "
                              "law passive, or add one: 'c | ...')", param="law")
        ctrl = Controller(law, 0.0, 0.0, 0.0, **options)
        if not ctrl.ideal:
            raise IsdrefError(f"a damper lag or force limit needs a controlled damper; "
                              f"{car.layout.expression!r} has none")
        return ctrl
    p = car.params
    return Controller(law, p["cmin"], p["cmax"], p[name], **options)
