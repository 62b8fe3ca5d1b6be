"""The car with one, two or four corners -- quarter, half and full cars with an ISD strut
at every corner: description, the one mechanism, realization, roads, and the linear
reference with the wheelbase delay treated exactly.

A vehicle (``isdref/data/multibody.toml``) is a rigid body -- heave z and pitch theta
(half car, pitch plane), plus roll phi (full car); the sprung mass z_s alone for a
quarter car (:func:`isdref.quartercar.as_vehicle`) -- on wheels at its corners, each
with an unsprung mass, a tire spring and a strut: any network expression
(:mod:`isdref.expr`) between the body point above the wheel and the wheel, its
controlled damper driven by a law as on the quarter car. Small-angle kinematics, ISO
8855 axes (x forward, y left, z up; pitch positive nose down, roll positive right
side down): the body point above a corner at (x, y) from the centre of gravity moves

    z_i = z - x_i theta + y_i phi.

The equations of motion are those of eq. 1 at every corner, coupled through the
body's mass matrix diag(ms, Iy, Ix); :mod:`isdref.realize` reduces them exactly, as
for the quarter car (one mechanism: body coordinates, wheels, every corner's
junctions). The controlled damper of corner i pushes body point and wheel apart with
u_i = c_i v_i; f_rest_i, the force of the rest of its strut, follows from the
wheel's equation, mu_i z_ui'' = f_rest_i + u_i - kt_i (z_ui - z_ri).

Roads: two wheel tracks (left, right; one for the half car), each the road of
:mod:`isdref.road`, either identical, independent, or correlated with the coherence
gamma(Omega) = Omega_c^2 / (Omega^2 + Omega_c^2) between tracks, Omega the spatial
angular frequency (rad/m) and Omega_c = OMEGA_P / track (Ammon's form with w = 2,
a = 1, p = 1; OMEGA_P = 2.516 rad gives gamma = 1/2 where Ammon's fit for ISO class C,
p = 1.3, Omega_p = 3.0, has it: Ammon 1997 as implemented in Project Chrono, after Loehe
& Zehelein 2005). The rear wheels see exactly the front track delayed by
tau = (a + b) / u. The linear reference integrates the output spectra with the delay
as e^{-j omega tau} and the coherence as given: no Pade approximation.
"""
from __future__ import annotations

import functools
import math
import tomllib
from dataclasses import dataclass, field
from enum import IntEnum
from importlib import resources
from pathlib import Path

import numpy as np

from . import networks, realize, registry
from ._jit import njit
from .errors import IsdrefError

G = 9.80665                  # m/s^2, standard gravity (the static tyre load of lift-off)
OUTPUTS = ("body_acc", "travel", "tire_load")


class Row(IntEnum):
    """A corner's measurement rows (:meth:`isdref.quartercar.QuarterCar.measure`, every
    corner of :func:`mechanism`): the three outputs of J1-J3 and what the damping laws
    read. Compiled code uses the module-level integers below, which numba folds to
    constants."""

    BODY_ACC = 0        # z_s'' (m/s^2)
    TRAVEL = 1          # z_s - z_u (m)
    TIRE_LOAD = 2       # kt (z_u - z_r) (N)
    V = 3               # z_s' - z_u' (m/s)
    VS = 4              # z_s' (m/s)
    VU = 5              # z_u' (m/s)
    F_REST = 6          # force of the strut without the controlled damper (N)


MEASURES = tuple(r.name.lower() for r in Row)
N_ROWS = len(Row)
BODY_ACC, TRAVEL, TIRE_LOAD, V, VS, VU, F_REST = (int(r) for r in Row)


CORNERS = {"quarter": ("Q",), "half": ("F", "R"), "full": ("FL", "FR", "RL", "RR")}
COORDS = {"quarter": ("zs",), "half": ("z", "theta"), "full": ("z", "theta", "phi")}
TRACKS = ("identical", "independent", "correlated")
OMEGA_P = 2.516            # rad: Omega_c = OMEGA_P / track in the coherence (module docstring)
_AXLE = {"F": "front", "R": "rear", "FL": "front", "FR": "front", "RL": "rear", "RR": "rear"}


@dataclass(frozen=True)
class Corner:
    """One wheel station: position, unsprung mass, tire, strut.

    Attributes
    ----------
    name : str
        'Q' (a quarter car), 'F', 'R' or 'FL', 'FR', 'RL', 'RR'.
    x, y : float
        Position from the centre of gravity, m (x forward, y left).
    mu : float
        Unsprung mass, kg.
    kt : float
        Tire stiffness, N/m.
    layout : registry.Layout
        The strut and its controlled damper.
    values : dict
        The strut's parameter values (SI).
    track : int
        Wheel track: 0 left (or the only one), 1 right.
    rear : bool
    """

    name: str
    x: float
    y: float
    mu: float
    kt: float
    layout: registry.Layout
    values: dict
    track: int
    rear: bool


@dataclass(frozen=True)
class Vehicle:
    """A quarter, half or full car (see the module docstring).

    Attributes
    ----------
    name, kind : str
        Registry name; 'quarter', 'half' or 'full'.
    ms, Ix, Iy : float
        Sprung mass (kg), roll and pitch inertia (kg m^2; Ix unused for a half car).
    a, b : float
        Centre of gravity to front and rear axle, m.
    track_front, track_rear : float
        Track widths, m (0 for a half car).
    seat : (float, float)
        Seat point (x, y) from the centre of gravity, m.
    corners : tuple of Corner
    source : str
    provenance : dict
    """

    name: str
    kind: str
    ms: float
    Ix: float
    Iy: float
    a: float
    b: float
    track_front: float
    track_rear: float
    seat: tuple
    corners: tuple
    source: str = ""
    provenance: dict = field(default_factory=dict)

    @property
    def wheelbase(self):
        """a + b, m."""
        return self.a + self.b

    @property
    def mean_track(self):
        """Mean of the front and rear track widths, m (the coherence's width)."""
        return 0.5 * (self.track_front + self.track_rear)

    @property
    def n_tracks(self):
        """Wheel tracks under the car: two for a full car, one otherwise."""
        return 2 if self.kind == "full" else 1

    @property
    def coords(self):
        """Body coordinates: z (m), theta (rad) and, for a full car, phi (rad); a quarter
        car's z_s (m)."""
        return COORDS[self.kind]

    def with_strut(self, expression=None, values=None, controlled=None):
        """This vehicle with every corner's strut replaced or re-valued, and its body and
        wheel constants changed.

        Parameters
        ----------
        expression : str, optional
            A registry name (its own defaults) or a network expression for every corner
            (default: keep each corner's strut). An expression takes each corner's own
            values for the elements it shares with the corner's strut, the defaults of
            the registry entry it matches for the rest.
        values : dict, optional
            ``{name: value}`` in SI units over those: the body's ``ms``, ``Iy`` (and
            ``Ix`` for a full car), every wheel's ``mu`` and ``kt``, and the strut's
            parameters, for every corner.
        controlled : str, optional
            The damper a semi-active law drives (a direct damper branch).

        Raises
        ------
        IsdrefError
            A name that is none of these (the known ones listed), a bad value.
        """
        values = dict(values or {})
        body = {k: values.pop(k) for k in list(values) if k in _BODY_PARAMS[self.kind]}
        wheel = {k: values.pop(k) for k in list(values) if k in _WHEEL_PARAMS}
        out = []
        for c in self.corners:
            if expression is None:
                lay = registry.lookup(c.layout, controlled)
                base = c.values
            else:
                lay = registry.lookup(expression, controlled)
                own = {k: v for k, v in c.values.items() if k in lay.params}
                base = {**lay.defaults, **own} if lay.name == "custom" else lay.defaults
            unknown = sorted(set(values) - set(lay.params))
            if unknown:
                known = _BODY_PARAMS[self.kind] + _WHEEL_PARAMS + lay.params
                raise IsdrefError(f"unknown parameter {unknown[0]!r} for the {self.kind} car "
                                  f"{self.name} with {lay.expression!r}; known: "
                                  f"{', '.join(known)}")
            vals = strut_values(lay, base, values, f"corner {c.name}")
            mu, kt = (_checked(k, wheel[k], f"corner {c.name}") if k in wheel
                      else getattr(c, k) for k in _WHEEL_PARAMS)
            out.append(Corner(c.name, c.x, c.y, mu, kt, lay, vals, c.track, c.rear))
        ms, Ix, Iy = (_checked(k, body[k], f"vehicle {self.name}") if k in body
                      else getattr(self, k) for k in ("ms", "Ix", "Iy"))
        return Vehicle(self.name, self.kind, ms, Ix, Iy, self.a, self.b,
                       self.track_front, self.track_rear, self.seat, tuple(out), self.source,
                       self.provenance)

    def parameters(self):
        """Every value the car uses: body constants and, per corner, the wheel's and the
        strut's (SI units), as a dict for outputs."""
        body = {k: getattr(self, k) for k in _BODY_PARAMS[self.kind]}
        return {**body, **({"a": self.a, "b": self.b} if self.kind != "quarter" else {}),
                **({"track_front": self.track_front, "track_rear": self.track_rear}
                   if self.kind == "full" else {}),
                "corners": {c.name: {"mu": c.mu, "kt": c.kt, "strut": c.layout.expression,
                                     "controlled": c.layout.controlled, **c.values}
                            for c in self.corners}}


_BODY_PARAMS = {"quarter": ("ms",), "half": ("ms", "Iy"), "full": ("ms", "Ix", "Iy")}
_WHEEL_PARAMS = ("mu", "kt")


def _checked(name, value, where):
    """A body or wheel constant: a finite number > 0."""
    v = registry.check_value(name, value)
    if not v > 0:
        raise IsdrefError(f"{where}: {name} must be > 0, got {value!r}")
    return v


def strut_values(layout, defaults, given, where=""):
    """A strut's parameter values, checked: the one rule of every car's corners.

    Parameters
    ----------
    layout : registry.Layout
    defaults : dict
        Values of the parameters not given (the layout's, or a corner's own).
    given : dict
        ``{name: value}`` in SI units over `defaults`, names among ``layout.params``.
    where : str
        What the values belong to, for messages ('' or e.g. 'corner FL').

    Returns
    -------
    dict
        Every parameter of the layout, as floats, in ``layout.params`` order. A controlled
        damper given without its range: the range stays when `defaults` hold a semi-active
        one (cmin < cmax: the law's range, the value being the fixed damper of passive and
        linear runs), and follows the value otherwise (a passive corner); a layout without
        a range gets cmin = cmax = its controlled damper.

    Raises
    ------
    IsdrefError
        A missing or bad value (:func:`isdref.registry.check_value`), cmin > cmax.
    """
    at = f"{where}: " if where else ""
    vals = {**defaults, **{k: registry.check_value(k, v) for k, v in given.items()}}
    c = layout.controlled
    if c and c in given and "cmin" not in given and "cmax" not in given and \
            not defaults.get("cmin", math.inf) < defaults.get("cmax", -math.inf):
        vals["cmin"] = vals["cmax"] = vals[c]
    if c and c in vals:
        vals.setdefault("cmin", vals[c])
        vals.setdefault("cmax", vals[c])
    missing = [n for n in layout.params if n not in vals]
    if missing:
        raise IsdrefError(f"{at}no value for {', '.join(missing)} in {layout.expression!r}; "
                          f"give {'them' if len(missing) > 1 else 'it'} with values",
                          param="values")
    out = {k: registry.check_value(k, vals[k]) for k in layout.params}
    if c and not out["cmin"] <= out["cmax"]:
        raise IsdrefError(f"{at}cmin ({out['cmin']:g}) must not exceed cmax "
                          f"({out['cmax']:g})")
    return out


@functools.cache
def _registry():
    return tomllib.loads(resources.files("isdref.data").joinpath("multibody.toml")
                         .read_text(encoding="utf-8"))


def names():
    """Registered half and full cars."""
    return list(_registry())


def load(name):
    """A registered vehicle, or one from a TOML file path of the same form.

    Raises
    ------
    IsdrefError
        Unknown name, unreadable file, missing fields, non-positive masses,
        inertias or lengths, unknown corners.
    """
    data = _registry()
    if name in data:
        return _parse(name, data[name])
    path = Path(name)
    if path.suffix == ".toml" or path.exists():
        try:
            raw = tomllib.loads(path.read_text(encoding="utf-8"))
        except OSError as exc:
            raise IsdrefError(f"{name}: cannot read the vehicle file ({exc.strerror})") from None
        except UnicodeDecodeError as exc:
            raise IsdrefError(f"{name}: not a UTF-8 text file (byte {exc.start}); a vehicle "
                              "file is TOML") from None
        except tomllib.TOMLDecodeError as exc:
            raise IsdrefError(f"{name}: not a TOML file ({exc})") from None
        if len(raw) != 1:
            raise IsdrefError(f"{name}: a vehicle file holds one table, got {len(raw)}")
        (key, entry), = raw.items()
        return _parse(key, entry)
    raise IsdrefError(f"unknown vehicle {name!r}; choose one of {', '.join(data)} or give a "
                      "TOML file")


def _positive(entry, key, where, allow_zero=False):
    if key not in entry:
        raise IsdrefError(f"{where}: missing field {key!r}")
    value = _number(entry[key], f"{where}: {key}")
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise IsdrefError(f"{where}: {key} must be {'>= 0' if allow_zero else '> 0'}, "
                          f"got {entry[key]!r}")
    return value


def _number(value, where):
    """A TOML number (integer or float; not a boolean, not a string of digits)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise IsdrefError(f"{where} must be a number, got {value!r}")
    return float(value)


_KEYS = {"kind", "description", "source", "provenance", "ms", "Ix", "Iy", "a", "b",
         "track_front", "track_rear", "seat", "axles", "corners"}
_CORNER_KEYS = {"mu", "kt", "strut", "values", "provenance"}


def _table(entry, key, where):
    value = entry.get(key, {})
    if not isinstance(value, dict):
        raise IsdrefError(f"{where}: {key} must be a table")
    return value


def _corner(name, kind, c, ax, where):
    """One corner from its axle's table merged with the corner's own."""
    unknown = sorted(set(ax) - _CORNER_KEYS)
    if unknown:
        raise IsdrefError(f"{where}: unknown field {unknown[0]!r} "
                          f"(known: {', '.join(sorted(_CORNER_KEYS))})")
    mu, kt = _positive(ax, "mu", where), _positive(ax, "kt", where)
    if "strut" not in ax:
        raise IsdrefError(f"{where}: missing field 'strut'")
    try:
        lay = registry.lookup(str(ax["strut"]))
    except IsdrefError as exc:
        raise IsdrefError(f"{where}: {exc}") from None
    given = _table(ax, "values", where)
    unknown = sorted(set(given) - set(lay.params))
    if unknown:
        raise IsdrefError(f"{where}: unknown parameter {unknown[0]!r} for "
                          f"{lay.expression!r} (known: {', '.join(lay.params)})")
    vals = strut_values(lay, lay.defaults, {k: _number(v, f"{where}, {k}")
                                            for k, v in given.items()}, where)
    return mu, kt, lay, vals


def _parse(name, e):
    if not isinstance(e, dict):
        raise IsdrefError(f"vehicle {name}: not a table")
    kind = e.get("kind")
    if kind not in CORNERS:
        raise IsdrefError(f"vehicle {name}: kind must be 'half' or 'full', got {kind!r}")
    unknown = sorted(set(e) - _KEYS)
    if unknown:
        raise IsdrefError(f"vehicle {name}: unknown field {unknown[0]!r} "
                          f"(known: {', '.join(sorted(_KEYS))})")
    top = f"vehicle {name}"
    ms, Iy = _positive(e, "ms", top), _positive(e, "Iy", top)
    Ix = _positive(e, "Ix", top) if kind == "full" else 0.0
    a, b = _positive(e, "a", top), _positive(e, "b", top)
    tf = _positive(e, "track_front", top) if kind == "full" else 0.0
    tr = _positive(e, "track_rear", top) if kind == "full" else 0.0
    seat = e.get("seat", [0.0, 0.0])
    if not (isinstance(seat, list) and len(seat) == 2):
        raise IsdrefError(f"vehicle {name}: seat must be [x, y] in m, got {seat!r}")
    seat = tuple(_number(v, f"vehicle {name}: seat") for v in seat)
    axles, own = _table(e, "axles", name), _table(e, "corners", name)
    unknown = sorted(set(axles) - {"front", "rear"})
    if unknown:
        raise IsdrefError(f"vehicle {name}: unknown axle {unknown[0]!r} (front, rear)")
    unknown = sorted(set(own) - set(CORNERS[kind]))
    if unknown:
        raise IsdrefError(f"vehicle {name}: unknown corner {unknown[0]!r} for a {kind} car "
                          f"({', '.join(CORNERS[kind])})")
    corners = []
    for c in CORNERS[kind]:
        axle = _AXLE[c]
        if axle not in axles and c not in own:
            raise IsdrefError(f"vehicle {name}: missing axle {axle!r} (or corner {c!r})")
        where = f"vehicle {name}, corner {c}"
        mu, kt, lay, vals = _corner(name, kind, c, {**_table(axles, axle, name),
                                                    **_table(own, c, name)}, where)
        rear = axle == "rear"
        half_track = 0.5 * (tr if rear else tf)
        y = 0.0 if kind == "half" else (half_track if c.endswith("L") else -half_track)
        track = 1 if kind == "full" and c.endswith("R") else 0
        corners.append(Corner(c, -b if rear else a, y, mu, kt, lay, vals, track, rear))
    return Vehicle(name, kind, ms, Ix, Iy, a, b, tf, tr, seat, tuple(corners),
                   str(e.get("source", "")), e.get("provenance", {}))


# --- the model ----------------------------------------------------------------------------

@dataclass(frozen=True)
class VehicleModel:
    """A realized vehicle (inputs: the road under each corner, then each corner's damper
    force).

    Attributes
    ----------
    vehicle : Vehicle
    mech : realize.Mechanism
    real : realize.Realization
    edges : list of networks.Edge
    """

    vehicle: Vehicle
    mech: realize.Mechanism = field(repr=False)
    real: realize.Realization = field(repr=False)
    edges: list = field(repr=False)

    @property
    def nc(self):
        """Number of corners."""
        return len(self.vehicle.corners)

    def body_row(self, x, y):
        """A body point's vertical displacement as a row over the body coordinates."""
        return body_row(self.vehicle.kind, x, y)

    def corner_rows(self):
        """Per corner, the rows of isdref.vehicle.MEASURES over [state; z_r; u].

        Returns
        -------
        Cm : ndarray, (nc, N_ROWS, n)
        Dm : ndarray, (nc, N_ROWS, 2 nc)
            body_acc (of the body point), travel, tire_load, v, vs, vu and f_rest.
        """
        r, nc, nb = self.real, self.nc, len(self.vehicle.coords)
        Cm = np.zeros((nc, N_ROWS, r.n))
        Dm = np.zeros((nc, N_ROWS, 2 * nc))
        for i, c in enumerate(self.vehicle.corners):
            row = self.body_row(c.x, c.y)
            w = nb + i                                           # the wheel's coordinate
            Cm[i, Row.BODY_ACC], Dm[i, Row.BODY_ACC] = row @ r.acc[:nb], row @ r.acc_u[:nb]
            Cm[i, Row.TRAVEL] = r.node_pos[i] - r.node_pos[nc + i]
            Cm[i, Row.TIRE_LOAD], Dm[i, Row.TIRE_LOAD, i] = c.kt * r.node_pos[nc + i], -c.kt
            Cm[i, Row.V] = r.node_vel[i] - r.node_vel[nc + i]
            Cm[i, Row.VS], Cm[i, Row.VU] = r.node_vel[i], r.node_vel[nc + i]
            Cm[i, Row.F_REST] = c.mu * r.acc[w] + c.kt * r.node_pos[nc + i]
            Dm[i, Row.F_REST] = c.mu * r.acc_u[w]
            Dm[i, Row.F_REST, i] -= c.kt
            Dm[i, Row.F_REST, nc + i] -= 1.0
        return Cm, Dm

    def body_rows(self):
        """Rows over [state; z_r; u] of the heave, pitch, roll (full car) and seat
        accelerations (m/s^2, rad/s^2)."""
        r, nb = self.real, len(self.vehicle.coords)
        rows = [(r.acc[k], r.acc_u[k]) for k in range(nb)]
        sx, sy = self.vehicle.seat
        seat = self.body_row(sx, sy)
        rows.append((seat @ r.acc[:nb], seat @ r.acc_u[:nb]))
        return np.array([a for a, _ in rows]), np.array([d for _, d in rows])

    def output_matrices(self):
        """y = C x + D_r z_r + D_u u for the outputs of :meth:`output_names`: per corner
        body_acc, travel, tire_load, then heave, pitch, (roll) and seat acceleration.

        Returns
        -------
        C : ndarray, (n_out, n)
        Dr, Du : ndarray, (n_out, nc)
        """
        Cm, Dm = self.corner_rows()
        Cb, Db = self.body_rows()
        nc, n = self.nc, self.real.n
        outputs = slice(Row.BODY_ACC, Row.TIRE_LOAD + 1)         # per corner: J1-J3's rows
        C = np.vstack([Cm[:, outputs].reshape(-1, n), Cb])
        D = np.vstack([Dm[:, outputs].reshape(-1, 2 * nc), Db])
        return C, D[:, :nc], D[:, nc:]

    def closed(self, c):
        """(A, B_r, C, D_r) with every controlled damper fixed: c (nc,) in N s/m, u_i =
        c_i v_i; outputs as :meth:`output_matrices`."""
        Cm, _ = self.corner_rows()
        nc = self.nc
        K = np.asarray(c, dtype=float)[:, None] * Cm[:, Row.V]        # u = diag(c) v
        C, Dr, Du = self.output_matrices()
        return self.real.A + self.real.B[:, nc:] @ K, self.real.B[:, :nc], C + Du @ K, Dr

    def energy(self, c):
        """:func:`realize.energy` of the vehicle with every controlled damper fixed, c (nc,)
        in N s/m (their rows last): Q (n, n), G (n_dampers, n), cd (n_dampers,)."""
        Q, G, cd = realize.energy(self.mech, self.real)
        Cm, _ = self.corner_rows()
        return Q, np.vstack([G, Cm[:, Row.V]]), np.concatenate([cd, np.asarray(c, dtype=float)])

    def output_names(self):
        """Names of the rows of :meth:`closed`."""
        out = [f"{q}_{c.name}" for c in self.vehicle.corners for q in OUTPUTS]
        return out + [f"{q}_acc" for q in ("heave", "pitch", "roll")[:len(self.vehicle.coords)]
                      ] + ["seat_acc"]

    def fixed_dampers(self):
        """Each corner's controlled damper at its fixed value (0 without one), N s/m."""
        return np.array([c.values[c.layout.controlled] if c.layout.controlled else 0.0
                         for c in self.vehicle.corners])


def body_row(kind, x, y):
    """The vertical displacement of the body point (x, y) (m from the centre of gravity)
    over the body coordinates of a `kind` car: z_i = z - x theta + y phi (module
    docstring); a quarter car's body is its sprung mass alone."""
    return np.array([1.0, -x, y][:len(COORDS[kind])])


def _names(v):
    """Suffixes of each corner's names: none on a one-corner car (the quarter car's own
    names: zs, zu, kt, its elements), the corner's name otherwise."""
    return [""] if len(v.corners) == 1 else [f"_{c.name}" for c in v.corners]


def mechanism(vehicle):
    """The mechanism of a car with any number of corners (eq. 1 at every corner, coupled
    through the body's mass matrix diag(ms, Iy, Ix)): masses, tires, the road input under
    each corner and each controlled damper's force, every strut's network placed between
    its body point and its wheel.

    Parameters
    ----------
    vehicle : Vehicle

    Returns
    -------
    mech : realize.Mechanism
    edges : list of networks.Edge
        Every corner's strut without its controlled damper; a corner's element names
        end in ``_<corner>`` on a car of more than one corner.
    """
    v = vehicle
    nb, nc = len(v.coords), len(v.corners)
    ng = nb + nc
    Mg = np.diag([v.ms, v.Iy, v.Ix][:nb] + [c.mu for c in v.corners])
    Kg = np.zeros((ng, ng))
    attach = np.zeros((2 * nc, ng))
    Br, Bu = np.zeros((ng, nc)), np.zeros((ng, nc))
    edges, n_nodes = [], 2 * nc
    for i, (c, sfx) in enumerate(zip(v.corners, _names(v))):
        row = body_row(v.kind, c.x, c.y)
        attach[i, :nb] = row
        attach[nc + i, nb + i] = 1.0
        Kg[nb + i, nb + i] = c.kt
        Br[nb + i, i] = c.kt
        Bu[:nb, i], Bu[nb + i, i] = -row, 1.0
        new, n_nodes = networks.node_graph(c.layout.passive_part(c.values), i, nc + i, n_nodes)
        edges += [networks.Edge(networks.Element(e.element.kind, e.element.value,
                                                 e.element.name + sfx), e.i, e.j)
                  for e in new]
    names = v.coords + tuple(f"zu{sfx}" for sfx in _names(v))
    mech = realize.Mechanism(Mg, Kg, attach, edges, n_nodes, Br, Bu, names,
                             tuple((f"kt{sfx}", c.kt) for c, sfx in zip(v.corners, _names(v))),
                             tuple([1.0] + [0.0] * (nb - 1) + [1.0] * nc))
    return mech, edges


def build(vehicle):
    """Realize a vehicle (see the module docstring).

    Parameters
    ----------
    vehicle : Vehicle or str

    Returns
    -------
    VehicleModel
    """
    v = load(vehicle) if isinstance(vehicle, str) else vehicle
    mech, edges = mechanism(v)
    return VehicleModel(v, mech, realize.realize(mech), edges)


# --- roads ------------------------------------------------------------------------------

def coherence(road, track, f_hz):
    """Coherence gamma between the two tracks at frequency f (Hz), for speed u (module
    docstring): Omega = 2 pi f / u, gamma = Omega_c^2 / (Omega^2 + Omega_c^2)."""
    omega = 2 * np.pi * np.asarray(f_hz, dtype=float) / road.speed
    oc = OMEGA_P / track
    return oc**2 / (omega**2 + oc**2)


def track_filters(road, track):
    """(A, B, C) of the correlated two-track road: states of z_m and z_d (2 each), outputs
    z_L = z_m + z_d and z_R = z_m - z_d (module docstring; the exact spectral factors of
    the mean and difference parts)."""
    w0, wc = road.omega_c, road.speed * OMEGA_P / track
    g = road.gain / math.sqrt(2.0)
    # z_m = g (s + sqrt2 wc) / ((s + w0)(s + wc)) w1;  z_d = g s / ((s + w0)(s + wc)) w2
    den = np.array([[0.0, 1.0], [-w0 * wc, -(w0 + wc)]])              # companion form
    A = np.zeros((4, 4))
    A[:2, :2], A[2:, 2:] = den, den
    B = np.zeros((4, 2))
    B[1, 0], B[3, 1] = g, g
    cm = np.array([math.sqrt(2.0) * wc, 1.0])                          # numerator of z_m
    cd = np.array([0.0, 1.0])                                          # numerator of z_d
    C = np.vstack([np.r_[cm, cd], np.r_[cm, -cd]])
    return A, B, C


def track_paths(road, n_steps, dt, rng, kind, tracks=1, track=1.5, pre=0):
    """Sample paths of the wheel tracks at t_k = (k - pre) dt, k = 0 .. n_steps + pre, m.

    Parameters
    ----------
    road : road.Road
    n_steps : int
    dt : float
    rng : numpy.random.Generator
    kind : {'identical', 'independent', 'correlated'}
        How the two tracks of a full car relate (module docstring); one track for a
        half car.
    tracks : {1, 2}
    track : float
        Track width, m (for the coherence).
    pre : int
        Samples before t = 0 (the rear wheels' delayed road).

    Returns
    -------
    ndarray, (tracks, n_steps + pre + 1)
    """
    from .road import RoadStream
    if kind not in TRACKS:
        raise IsdrefError(f"unknown track model {kind!r}; choose one of {', '.join(TRACKS)}")
    n = n_steps + pre
    if tracks == 1 or kind == "identical":
        z = RoadStream(road, dt, rng).take(n, include_start=True)
        return np.tile(z, (tracks, 1))
    if kind == "independent":
        return np.array([RoadStream(road, dt, rng).take(n, include_start=True)
                         for _ in range(2)])
    if road.omega_c <= 0:
        raise IsdrefError("correlated tracks need the filtered road of eq. 14")
    A, B, C = track_filters(road, track)
    from scipy.linalg import expm, solve_continuous_lyapunov
    F = expm(A * dt)                                               # exact discretization
    P = solve_continuous_lyapunov(A, -B @ B.T)                     # stationary covariance
    Qd = P - F @ P @ F.T
    Lq = np.linalg.cholesky(Qd + 1e-30 * np.eye(4))
    x = np.linalg.cholesky(P) @ rng.standard_normal(4)
    out = np.empty((2, n + 1))
    noise = rng.standard_normal((n, 4)) @ Lq.T
    _track_recursion(F, C, x, noise, out)
    return out


@njit(cache=True)
def _track_recursion(F, C, x, noise, out):
    """out[:, k] = C x_k and x_(k+1) = F x_k + noise[k], k = 0 .. n (track_paths' exact
    discretization), the sums in index order."""
    n, m = noise.shape
    x = x.copy()
    y = np.empty(m)
    for k in range(n + 1):
        for i in range(C.shape[0]):
            acc = 0.0
            for j in range(m):
                acc += C[i, j] * x[j]
            out[i, k] = acc
        if k < n:
            for i in range(m):
                acc = 0.0
                for j in range(m):
                    acc += F[i, j] * x[j]
                y[i] = acc + noise[k, i]
            x[:] = y


def bump(n_steps, dt, speed, tracks=1, pre=0, height=0.1, length=5.0, start=1.0):
    """A half-cosine bump z = (h/2)(1 - cos(2 pi u t' / L)) for 0 <= t' <= L/u under
    both tracks, t' = t - start (the classic discrete-event input of vehicle ride
    studies, e.g. Agostinacchio et al. 2014).

    Returns
    -------
    ndarray, (tracks, n_steps + pre + 1)
    """
    t = (np.arange(n_steps + pre + 1) - pre) * dt - start
    on = (t >= 0) & (t <= length / speed)
    z = np.where(on, 0.5 * height * (1 - np.cos(2 * np.pi * speed * t / length)), 0.0)
    return np.tile(z, (tracks, 1))


MAX_DELAY_SAMPLES = 10_000_000       # road samples before t = 0 (80 MB a track)


def delay_samples(vehicle, speed, dt):
    """The rear wheels' delay tau = (a + b) / u in steps (a float) and the number of
    samples a path needs before t = 0 (none for a car without rear wheels).

    Raises
    ------
    IsdrefError
        When the delay needs more than :data:`MAX_DELAY_SAMPLES` samples (checked before
        anything is allocated).
    """
    tau = vehicle.wheelbase / speed
    steps = tau / dt
    if not steps <= MAX_DELAY_SAMPLES:
        raise IsdrefError(f"at {speed:g} m/s the rear wheels see the road {tau:.3g} s after the "
                          f"front ones: {steps:.3g} steps of {dt:g} s before the run, more than "
                          f"{MAX_DELAY_SAMPLES:.0e}; raise the speed or the step")
    if not any(c.rear for c in vehicle.corners):
        return steps, 0                       # no rear wheel (a quarter car): no delay
    return steps, int(math.ceil(steps)) + 1
