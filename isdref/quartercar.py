"""The quarter car (paper eq. 1) with any strut network, assembled from the element level.

Nodes: 0 = sprung mass (z_s), 1 = unsprung mass (z_u), 2.. = internal junctions of
the strut. The strut is a network expression (:mod:`isdref.expr`) between nodes 0
and 1; the damper a semi-active law drives (a direct branch) is taken out of it and
enters as the control force u = c_p v, v = z_s' - z_u' (pushing the masses apart).
The tire spring kt joins node 1 and the road z_r. Gravity is left out: with linear
springs the static deflection separates, and all coordinates are measured from
static equilibrium.

    ms z_s'' = -F_rest - u,    mu z_u'' = F_rest + u - kt (z_u - z_r)          # eq. 1

F_rest is the force of everything in the strut but the controlled damper (the
K x + F_T of eq. 12: springs, the network T(s), dampers inside it). The quarter car is
the car of :mod:`isdref.vehicle` with one corner and one body coordinate
(:func:`as_vehicle`): one mechanism (:func:`isdref.vehicle.mechanism`) for one, two or
four corners, and one realization (:mod:`isdref.realize`) of it feeds the linear
reference, the fast engine and the MJCF generator. This module adds what is the quarter
car's own: its registry defaults and parameter check, and its measurement rows.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from . import realize, registry
from .errors import IsdrefError
from .vehicle import (BODY_ACC, F_REST, G, N_ROWS, TIRE_LOAD, TRAVEL, V, VS, VU, Corner,
                      Vehicle, mechanism, strut_values)

VEHICLE_PARAMS = registry.VEHICLE_PARAMS


def check_params(layout, values, vehicle=None):
    """Validate and complete a parameter set.

    Parameters
    ----------
    layout : registry.Layout
    values : dict
        Overrides of the layout's defaults and of the vehicle constants ``ms``,
        ``mu``, ``kt``.
    vehicle : str, optional
        Quarter car of the defaults (default: the layout's).

    Returns
    -------
    dict
        Every layout parameter and vehicle constant, as floats.

    Raises
    ------
    IsdrefError
        Unknown name, missing value, non-finite or negative value, non-positive
        mass or tire stiffness, or cmin > cmax.
    """
    allowed = layout.params + VEHICLE_PARAMS
    unknown = [name for name in values if name not in allowed]
    if unknown:
        raise IsdrefError(f"unknown parameter {unknown[0]!r} for {layout.expression!r}; "
                          f"known: {', '.join(allowed)}")
    car = {**registry.vehicle(vehicle or layout.vehicle), **values}
    car = {name: registry.check_value(name, car[name]) for name in VEHICLE_PARAMS}
    for name, value in car.items():
        if not value > 0:
            raise IsdrefError(f"parameter {name} must be > 0, got {value!r}")
    strut = strut_values(layout, layout.defaults,
                         {k: v for k, v in values.items() if k in layout.params})
    return {**strut, **car}


@dataclass(frozen=True)
class QuarterCar:
    """One strut on the quarter car, realized (see the module docstring).

    Attributes
    ----------
    layout : registry.Layout
    params : dict
        Parameter values in SI units (see :func:`check_params`).
    edges : list of networks.Edge
        Elements between nodes, the controlled damper excluded.
    n_nodes : int
    mech : realize.Mechanism
    real : realize.Realization
        Inputs [z_r, u]; u the controlled damper's force (N).
    vehicle : str
        The quarter car whose constants ms, mu, kt are the defaults (a registry name).
    """

    layout: registry.Layout
    params: dict
    edges: list = field(repr=False)
    n_nodes: int
    mech: realize.Mechanism = field(repr=False)
    real: realize.Realization = field(repr=False)
    vehicle: str = registry.DEFAULT_VEHICLE

    @property
    def static_tire_load(self):
        """The tyre's static load (ms + mu) g, N: the dynamic load at which a tyre that
        can leave the road loses contact (tire_load = kt (z_u - z_r) >= it)."""
        return (self.params["ms"] + self.params["mu"]) * G

    @property
    def name(self):
        """Registry name, or the expression of a user's strut."""
        return self.layout.name if self.layout.name != "custom" else self.layout.expression

    @property
    def n_states(self):
        """Number of states of the realization."""
        return self.real.n

    @property
    def c(self):
        """The controlled damper's fixed value (passive and linear runs), N s/m; 0 if none."""
        return self.params[self.layout.controlled] if self.layout.controlled else 0.0

    def network(self):
        """The strut without the controlled damper, values bound (None when empty)."""
        return self.layout.passive_part(self.params)

    def measure(self):
        """Rows of :data:`isdref.vehicle.MEASURES` over the state and the inputs [z_r, u].

        Returns
        -------
        Cm : ndarray, (N_ROWS, n)
        Dm : ndarray, (N_ROWS, 2)
            body_acc = z_s'' (m/s^2), travel = z_s - z_u (m), tire_load =
            kt (z_u - z_r) (N), v = z_s' - z_u', vs = z_s', vu = z_u' (m/s) and
            f_rest (N), the force of the strut without the controlled damper on
            the sprung mass: ms z_s'' = -f_rest - u.
        """
        r = self.real
        return measure_rows(r.acc[0], r.acc_u[0], r.node_pos[:2], r.node_vel[:2],
                            self.params["kt"], self.params["ms"])

    def perturbed(self, changes):
        """This car with some element values changed, realized without the checks (a
        design loop's step; complex values give complex-step derivatives).

        Parameters
        ----------
        changes : dict
            ``{element name: value}``.
        """
        values = {k: [changes.get(e.element.name, e.element.value) for e in self.edges
                      if e.element.kind == k] for k in ("inerter", "damper", "spring")}
        real = realize.realize(self.mech, values, check=False)
        return dataclasses.replace(self, params={**self.params, **changes}, real=real)

    def energy(self, c):
        """:func:`realize.energy` of the car with the controlled damper at `c` N s/m (its
        row last): Q (n, n), G (n_dampers, n), cd (n_dampers,)."""
        Q, G, cd = realize.energy(self.mech, self.real)
        v = self.real.node_vel[0] - self.real.node_vel[1]
        return Q, np.vstack([G, v]), np.append(cd, c)

    def dynamics(self, c):
        """x' = A x + B z_r with the controlled damper fixed at `c` N s/m (eq. 1)."""
        A, B, _, _ = closed_loop(self.real.A, self.real.B, *self.measure(), c)
        return A, B

    def output_matrices(self, c):
        """Outputs y = Cy x + Dy z_r (body acceleration, working space, tire load: the
        quantities of J1, J2, J3, eqs. 22-23) with the damper fixed at `c`."""
        _, _, Cy, Dy = closed_loop(self.real.A, self.real.B, *self.measure(), c)
        return Cy, Dy


# The two functions below are plain numpy that numba also compiles (isdref._exact runs
# them inside its compiled design objective): one definition for every path.

def measure_rows(acc0, acc_u0, pos, vel, kt, ms):
    """Rows of :data:`isdref.vehicle.MEASURES` over the state and the inputs [z_r, u] (eq. 1).

    Parameters
    ----------
    acc0 : ndarray, (n,)
        The sprung mass's acceleration over the state, acc_u0 (2,) over [z_r, u].
    acc_u0 : ndarray, (2,)
    pos, vel : ndarray, (2, n)
        Displacement and velocity of nodes 0 (sprung mass) and 1 (unsprung mass).
    kt, ms : float
        Tire stiffness (N/m) and sprung mass (kg).

    Returns
    -------
    Cm : ndarray, (N_ROWS, n)
    Dm : ndarray, (N_ROWS, 2)
        See :meth:`QuarterCar.measure`.
    """
    n = acc0.shape[0]
    Cm = np.zeros((N_ROWS, n), dtype=acc0.dtype)
    Dm = np.zeros((N_ROWS, 2), dtype=acc0.dtype)
    Cm[BODY_ACC], Dm[BODY_ACC] = acc0, acc_u0
    Cm[TRAVEL] = pos[0] - pos[1]
    Cm[TIRE_LOAD], Dm[TIRE_LOAD, 0] = kt * pos[1], -kt
    Cm[V] = vel[0] - vel[1]
    Cm[VS], Cm[VU] = vel[0], vel[1]
    Cm[F_REST] = -ms * acc0
    Dm[F_REST, 0] = -ms * acc_u0[0]
    Dm[F_REST, 1] = -ms * acc_u0[1] - 1.0
    return Cm, Dm


def closed_loop(A, B, Cm, Dm, c):
    """The car with its controlled damper fixed at `c` N s/m (u = c v, eq. 1).

    Returns
    -------
    A_c : ndarray, (n, n)
    B_z : ndarray, (n, 1)
        From the road elevation z_r.
    Cy : ndarray, (3, n)
    Dy : ndarray, (3, 1)
        The outputs of J1-J3 (body acceleration, working space, tire load).
    """
    v = Cm[V]
    A_c = A + c * np.outer(B[:, 1], v)
    out = slice(BODY_ACC, TIRE_LOAD + 1)
    Cy = Cm[out] + c * np.outer(Dm[out, 1], v)
    return A_c, B[:, :1].copy(), Cy, Dm[out, :1].copy()

def as_vehicle(layout, params, name):
    """The quarter car as a car of one corner (:class:`isdref.vehicle.Vehicle`, kind
    'quarter'): its body the sprung mass ms, its corner the wheel (mu, kt) and the strut.

    Parameters
    ----------
    layout : registry.Layout
    params : dict
        Checked values (:func:`check_params`).
    name : str
        The quarter car of the defaults (a registry name).
    """
    strut = {k: params[k] for k in layout.params}
    corner = Corner("Q", 0.0, 0.0, params["mu"], params["kt"], layout, strut, 0, False)
    return Vehicle(name, "quarter", params["ms"], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, (0.0, 0.0),
                   (corner,))


def build(layout, values=None, vehicle=None):
    """Assemble and realize the quarter car for a strut.

    Parameters
    ----------
    layout : str or registry.Layout
        A registry name ('S0' ... 'S4', 'series', ...), a network expression, or a
        Layout.
    values : dict, optional
        Parameter overrides (see :func:`check_params`).
    vehicle : str, optional
        Quarter car of the defaults (default: the layout's).

    Returns
    -------
    QuarterCar

    Examples
    --------
    >>> from isdref import quartercar
    >>> car = quartercar.build("k | (c + b)", {"k": 6e4, "c": 3000, "b": 300},
    ...                        vehicle="smith_wang2004")
    >>> car.real.coords
    {'dynamic': 1, 'first_order': 0, 'static': 0, 'free': 1}
    """
    layout = registry.lookup(layout)
    vehicle = vehicle or layout.vehicle
    p = check_params(layout, values or {}, vehicle)
    mech, edges = mechanism(as_vehicle(layout, p, vehicle))      # one corner, one body
    return QuarterCar(layout, p, edges, mech.n_nodes, mech, realize.realize(mech), vehicle)
