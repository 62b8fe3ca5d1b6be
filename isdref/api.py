"""The Python API: the suite in a notebook, with typed results.

Every function takes a layout as a registry name (``'S4'``, ``'series'``), a network
expression (``'k | (c + b)'``) or a :class:`~isdref.registry.Layout`, and returns a
dataclass with ``to_dict()`` (plain data, strict-JSON safe) and ``to_frame()``
(a pandas DataFrame). The command line calls the same functions.

Examples
--------
>>> import isdref
>>> r = isdref.linear_rms("k | (c + b)", road=isdref.Road(kind="white-velocity",
...                        speed=25.0, gq=5e-5), vehicle="smith_wang2004")
>>> round(r.J1, 3), r.stable
(1.585, True)
>>> r.to_frame().loc["J1", "unit"]
'm/s^2'
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from . import engine, linear, paper, quartercar, registry
from .errors import IsdrefError
from .registry import Layout
from .road import Road
from .roadprofile import MeasuredRoad

if TYPE_CHECKING:
    from .design import DesignResult
    from .passivebound import Bound

UNITS = {"J1": "m/s^2", "J2": "m", "J3": "N"}


def _frame(values: dict, extra: dict | None = None) -> pd.DataFrame:
    rows = [{"quantity": k, "value": v, "unit": UNITS[k], **(extra or {}).get(k, {})}
            for k, v in values.items()]
    return pd.DataFrame(rows).set_index("quantity")


@dataclass
class LinearResult:
    """Exact stationary RMS and modes of a strut (see :func:`linear_rms`).

    Parameters
    ----------
    layout : str
        Registry name, or the expression of a user's strut.
    expression : str
        The strut's network expression.
    vehicle : str
        The quarter car (registry name) whose ms, mu, kt were used.
    J1 : float
        RMS body acceleration, m/s^2.
    J2 : float
        RMS working space, m.
    J3 : float
        RMS dynamic tire load, N.
    stable : bool
        Every mode that reaches the outputs is in the open left half-plane.
    stationary : bool
        The least-damped such mode has a damping ratio of at least
        :data:`isdref.linear.STATIONARY_DAMPING`.
    min_damping_ratio : float
        Smallest modal damping ratio of the modes that reach the outputs.
    min_damping_freq_hz : float
        Frequency of that mode, Hz.
    hidden_modes_hz : list of float
        Frequencies of the modes that nothing excites and nothing sees, or that carry at
        most ``linear.HIDDEN_TOL`` of every output's variance, Hz.
    parameters : dict
        Every value used, SI units.
    road : dict
        The road's settings.
    realization : dict
        Coordinate classes of the reduction (dynamic, first_order, static, free).
    """

    layout: str
    expression: str
    vehicle: str
    J1: float
    J2: float
    J3: float
    stable: bool
    stationary: bool
    min_damping_ratio: float
    min_damping_freq_hz: float
    hidden_modes_hz: list
    parameters: dict
    road: dict
    realization: dict

    def to_dict(self) -> dict:
        """Plain data."""
        return asdict(self)

    def to_frame(self) -> pd.DataFrame:
        """J1-J3 with units, one row each."""
        return _frame({k: getattr(self, k) for k in ("J1", "J2", "J3")})


@dataclass
class SimulationResult:
    """Monte Carlo results of a time-domain simulation (see :func:`simulate`).

    Parameters
    ----------
    layout : str
        Registry name, or the expression of a user's strut.
    expression : str
        The strut's network expression.
    law : str
        The damping law.
    engine : str
        'fast' or 'mujoco'.
    vehicle : str
        The quarter car (registry name) whose ms, mu, kt were used.
    parameters : dict
        Every value used, SI units.
    seeds : list of int
        The road seeds.
    J : ndarray, (seeds, 3)
        Per-seed RMS values J1-J3 (m/s^2, m, N).
    mean : dict
        Means of J1-J3 over the seeds.
    band : dict
        The 5-95 % percentiles of single runs.
    controller_stats : dict
        Damper time fractions, switches per second, RMS jerk.
    growth : float
        RMS body acceleration of the second half of a run over the first.
    warnings : list of str
        Step-size and stationarity warnings.
    settings : dict
        Duration, dt, warm-up and road.
    """

    layout: str
    expression: str
    law: str
    engine: str
    vehicle: str
    parameters: dict
    seeds: list
    J: np.ndarray
    mean: dict
    band: dict
    controller_stats: dict
    growth: float
    warnings: list = field(default_factory=list)
    settings: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Plain data (per-seed values as lists)."""
        out = asdict(self)
        out["J"] = self.J.tolist()
        return out

    def to_frame(self) -> pd.DataFrame:
        """One row per seed with J1-J3."""
        return pd.DataFrame(self.J, columns=["J1", "J2", "J3"],
                            index=pd.Index(self.seeds, name="seed"))


def layout(name_or_expression: str | Layout, controlled: str | None = None) -> Layout:
    """A registered layout by name, or a layout for a network expression.

    Parameters
    ----------
    name_or_expression : str or Layout
        A registry name ('S4', 'series') or a network expression ('k | (c + b)').
    controlled : str, optional
        The damper a semi-active law drives (a direct damper branch between the masses;
        default: ``c`` when it is one).

    Returns
    -------
    Layout
        The registry entry, or a layout named 'custom' with the element defaults of the
        entry whose network the expression is.

    Examples
    --------
    >>> import isdref
    >>> isdref.layout("S4").expression
    'k1 | c | (k4 + (k2 | (k3 + b)))'
    >>> isdref.layout("k | (c + b)").defaults["b"]       # the registry entry it matches
    333.0
    """
    return registry.lookup(name_or_expression, controlled)


def _checked_layout(layout):
    if not isinstance(layout, (str, Layout)):
        raise IsdrefError(f"layout must be a registry name, a network expression or a Layout, "
                          f"got {type(layout).__name__} {layout!r}")
    return layout


def _checked_road(road, measured=False):
    """The road (default: grade C at 20 m/s); a MeasuredRoad where `measured` allows one."""
    if measured and isinstance(road, MeasuredRoad):
        return road
    if road is None:
        return Road()
    if not isinstance(road, Road):
        raise IsdrefError(f"road must be an isdref.Road (e.g. Road(kind='filtered')), got "
                          f"{road!r}")
    return road


def _checked_values(values):
    if values is None:
        return {}
    if not isinstance(values, dict):
        raise IsdrefError(f"values must be a dict {{name: value in SI units}}, got {values!r}")
    return values


def _checked_seeds(seeds):
    try:
        seeds = list(seeds)
    except TypeError:
        raise IsdrefError(f"seeds must be a sequence of whole numbers >= 0, got {seeds!r}") \
            from None
    bad = [s for s in seeds if isinstance(s, (bool, np.bool_))
           or not isinstance(s, (int, np.integer)) or s < 0]
    if bad or not seeds:
        raise IsdrefError(f"seeds must be a non-empty sequence of whole numbers >= 0, got "
                          f"{bad[0] if bad else seeds!r}")
    return [int(s) for s in seeds]


def quarter_car(layout: str | Layout, values: dict | None = None,
                vehicle: str | None = None) -> quartercar.QuarterCar:
    """The realized quarter car of a strut (:func:`isdref.quartercar.build`).

    Parameters
    ----------
    layout : str or Layout
        A registry name, a network expression or a Layout.
    values : dict, optional
        Parameter values in SI units (elements, cmin, cmax, ms, mu, kt).
    vehicle : str, optional
        The quarter car of the defaults (default: the layout's).

    Returns
    -------
    quartercar.QuarterCar
        The car, realized: its matrices feed every engine.
    """
    return quartercar.build(_checked_layout(layout), _checked_values(values), vehicle)


def linear_rms(layout: str | Layout, values: dict | None = None, road: Road | None = None,
               damping: float | None = None, vehicle: str | None = None) -> LinearResult:
    """Exact stationary RMS (Lyapunov) of a strut with its controlled damper fixed.

    Parameters
    ----------
    layout : str or Layout
        A registry name, a network expression or a Layout.
    values : dict, optional
        Parameter values in SI units.
    road : Road, optional
        Default: grade C at 20 m/s (eq. 14).
    damping : float, optional
        Fixed value of the controlled damper, N s/m (default: its parameter).
    vehicle : str, optional
        The quarter car of the defaults (default: the layout's).

    Returns
    -------
    LinearResult
        J1-J3, modes, every value used.
    """
    res = linear.summary(_checked_layout(layout), _checked_values(values), damping,
                         _checked_road(road), vehicle)
    return LinearResult(res["structure"], res["expression"], res["vehicle"], res["J1"],
                        res["J2"], res["J3"],
                        res["stable"], res["stationary"], res["min_damping_ratio"],
                        res["min_damping_freq_hz"], res["hidden_modes_hz"], res["parameters"],
                        res["road"], res["realization"])


def simulate(layout: str | Layout, values: dict | None = None, law: str | None = None,
             seeds: Iterable[int] = (0,), duration: float = 100.0, dt: float = 1e-3,
             road: Road | MeasuredRoad | None = None, engine_name: str = "fast",
             warmup: float = 0.0, vehicle: str | None = None,
             **options: object) -> SimulationResult:
    """Simulate a strut with a damping law in the fast engine or in MuJoCo.

    Parameters
    ----------
    layout : str or Layout
        A registry name, a network expression or a Layout.
    values : dict, optional
        Parameter values in SI units.
    law : str, optional
        One of :data:`isdref.controllers.LAWS` (default: the layout's).
    seeds : sequence of int
        Road seeds (common random numbers).
    duration : float
        Simulated time, s.
    dt : float
        RK4 step, s.
    road : Road or MeasuredRoad, optional
        Default: grade C at 20 m/s (eq. 14). A measured road is one path: give one seed.
    engine_name : {'fast', 'mujoco'}
        The batched compiled RK4 engine or MuJoCo with control callbacks.
    warmup : float
        Initial seconds left out of the RMS.
    vehicle : str, optional
        The quarter car of the defaults (default: the layout's).
    **options : object
        Controller options (v_tol, alpha, s1_loop, update).

    Returns
    -------
    SimulationResult
        Per-seed J1-J3, means, bands, damper statistics.

    Examples
    --------
    >>> import isdref
    >>> r = isdref.simulate("S4", seeds=range(2), duration=5.0)
    >>> r.law, r.to_frame().shape
    ('pdd', (2, 3))
    """
    from . import mjengine
    lay = registry.lookup(_checked_layout(layout))
    law = law or lay.law
    road = _checked_road(road, measured=True)
    seeds = _checked_seeds(seeds)
    values = _checked_values(values)
    if engine_name == "mujoco":
        res = mjengine.simulate(lay, values, law, seeds, duration, dt, road, warmup,
                                vehicle=vehicle, **options)
    elif engine_name == "fast":
        res = engine.simulate(lay, values, law, seeds, duration, dt, road, warmup,
                              vehicle=vehicle, **options)
    else:
        raise IsdrefError(f"unknown engine {engine_name!r}; choose fast or mujoco")
    s = engine.summarize(res)
    car = quartercar.build(lay, values, vehicle)
    return SimulationResult(lay.name, lay.expression, law, engine_name, car.vehicle,
                            car.params, seeds, res.J[0],
                            {k: s[k] for k in ("J1", "J2", "J3")}, s["band"],
                            s["controller_stats"], s["growth"], s["warnings"],
                            {"duration": duration, "dt": dt, "warmup": warmup,
                             "road": road.to_dict()})


def optimize_h2(layout: str | Layout, free: list[str], **kwargs: object) -> DesignResult:
    """Exact linear (H2) design of a strut (:func:`isdref.design.optimize_h2`).

    Parameters
    ----------
    layout : str or Layout
        A registry name, a network expression or a Layout.
    free : list of str
        The element values to optimize.
    **kwargs : object
        Bounds, objective, values, road, constraints, vehicle, starts, seed (see
        :func:`isdref.design.optimize_h2`).

    Returns
    -------
    design.DesignResult
        The optimum's values, J1-J3, feasibility, stationarity.

    Examples
    --------
    >>> import isdref
    >>> road = isdref.Road(kind="white-velocity", speed=25.0, gq=5e-5)
    >>> r = isdref.optimize_h2("series", ["c", "b"], road=road)
    >>> round(r.J1, 4)
    1.5851
    """
    from . import design
    return design.optimize_h2(layout, free, **kwargs)


def passive_limit(degree: int = 2, vehicle: str | None = None, road: Road | None = None,
                  constraints: str = "paper", starts: int = 12, seed: int = 0,
                  reading: str | None = None) -> Bound:
    """The least J1 that any passive strut ``k1 | c | T`` can reach when T has at most
    `degree` springs and inerters (:func:`isdref.passivebound.bound`).

    Parameters
    ----------
    degree : int
        Largest McMillan degree of T's admittance, 0-6.
    vehicle : str, optional
        Quarter car (default: the paper's, wang2024).
    road : Road, optional
        Default: the paper's grade C road at 20 m/s (eq. 14).
    constraints : {'paper', 'none'}
        Eq. 23's J2 <= fd/3 and J3 <= G/3 (under :data:`isdref.paper.DEFAULT_READING`), or
        J1 alone.
    starts, seed : int
        Random starts per family of admittances and their seed.
    reading : {'relative', 'absolute'}, optional
        Eq. 23's reading (default :data:`isdref.paper.DEFAULT_READING`); only with
        ``constraints='paper'``.

    Returns
    -------
    passivebound.Bound
        The limit, its admittance, k1 and c, and every value used.

    Examples
    --------
    >>> import isdref
    >>> b = isdref.passive_limit(1, starts=2)
    >>> round(b.J1, 4)                        # the series damper-inerter c2 + b1
    1.4003
    """
    from . import passivebound
    if constraints not in ("paper", "none"):
        raise IsdrefError(f"constraints must be 'paper' or 'none', got {constraints!r}")
    if reading is not None and constraints == "none":
        raise IsdrefError("reading reads eq. 23's bounds, which constraints='none' drops",
                          param="reading")
    problem = passivebound.default_problem(vehicle, road, reading or paper.DEFAULT_READING)
    if constraints == "none":
        problem = passivebound.Problem(problem.vehicle, problem.road, {}, problem.k1_bounds,
                                       problem.c_bounds)
    return passivebound.bound(degree, problem, starts, seed)


def optimize_pdd(name: str, algorithm: str = "pio", budget: int = 1500, seed: int = 0,
                 **problem: object) -> dict:
    """The paper's design problem (eqs. 22-24) with PIO or DE on simulated PDD runs.

    Parameters
    ----------
    name : str
        One of the paper's semi-active layouts, S1-S4.
    algorithm : {'pio', 'de'}
        Pigeon-inspired optimization (eqs. 15-21) or differential evolution.
    budget : int
        Objective evaluations.
    seed : int
        The optimizer's seed.
    **problem : object
        Further :class:`isdref.optimize.DesignProblem` settings (seeds, duration, dt,
        k1_reading, and eq. 23's reading, default :data:`isdref.paper.DEFAULT_READING`).

    Returns
    -------
    dict
        ``params``, ``J1``-``J3``, ``feasible``, ``active_constraints``, ``limits``,
        ``n_evals``, ``seconds``, ``evals_per_s``.
    """
    from . import optimize
    return optimize.optimize(optimize.DesignProblem(name, **problem), algorithm, budget, seed)


def write_report(out: str | Path = "report", profile: str = "quick") -> Path:
    """Write the validation report (see :mod:`isdref.report`).

    Parameters
    ----------
    out : str or Path
        The output folder (written atomically; never a folder isdref did not write).
    profile : {'quick', 'full', 'smoke'}
        Statistics of minutes, of half an hour, or a seconds-long check of the machinery.

    Returns
    -------
    Path
        The report's folder.
    """
    from . import report as rep
    return rep.write(out, profile)
