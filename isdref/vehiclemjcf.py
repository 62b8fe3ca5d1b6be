"""MJCF models of half and full cars, generated from the one realization of
:mod:`isdref.vehicle`.

Mechanism (gravity off: coordinates are deviations from static equilibrium):

* body ``body`` (the sprung mass) on three joints in series: slide ``heave`` (z),
  hinge ``pitch`` about y (theta, positive nose down), hinge ``roll`` about x (phi,
  positive right side down; full car only), its centre of gravity on the joint axes.
  MuJoCo's kinematics of the body are exact; its mass matrix is diag(ms, Iy, Ix) at
  every attitude because the body's yaw inertia is set equal to Iy (the kinetic
  energy of roll nested in pitch is Ix phi'^2 + (Iy cos^2 phi + Iz sin^2 phi)
  theta'^2; there is no yaw freedom, so Iz has no other effect), which keeps the
  equations of motion exactly those of the linear model;
* wheels ``wheel_<corner>`` on slide joints ``zu_<corner>`` in the world;
* the strut of each corner acts along the fixed tendon ``travel_<corner>`` = z -
  x theta + y phi - z_u, the small-angle kinematics of the strut's attachment
  (the body point above the wheel, stated in :mod:`isdref.vehicle`);
  its elements are fixed tendons and flywheel-rack inerters exactly as on the
  quarter car (:func:`isdref.mjcf.joint_map`), every flywheel housed on its
  corner's wheel (which only translates, so the flywheels add no coupling);
* actuators per corner: ``tire_<corner>``, force kt (z_u - z_r) with ctrl = z_r in
  m, and ``damper_<corner>``, force -ctrl * travel' along the travel tendon with
  ctrl = c in N s/m;
* sensors per corner: ``body_acc_<corner>`` (framelinacc of the body point, world
  frame, exact kinematics: it differs from the small-angle acceleration at second
  order in the angles), ``travel_<corner>`` (tendonpos), ``tire_load_<corner>``
  (actuatorfrc); for the body: ``heave_acc`` (framelinacc of the centre of gravity,
  world frame), ``angular_acc`` (frameangacc, world frame: x roll, y pitch) and
  ``seat_acc`` (framelinacc of the seat point);
* keyframe ``passive``: roads at 0, dampers at their fixed values.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from . import mjcf, vehicle as vehicle_mod
from .errors import IsdrefError
from .mjcf import PINION_RADIUS, TIMESTEP, _fmt

BODY_HEIGHT = 0.6           # m, drawing only (gravity off)
BODY_JOINTS = {"quarter": ("heave",), "half": ("heave", "pitch"),
               "full": ("heave", "pitch", "roll")}     # the body coordinates' joints
_JOINT_AXES = (("slide", "0 0 1"), ("hinge", "0 1 0"), ("hinge", "1 0 0"))


@dataclass(frozen=True)
class VehicleLayout:
    """How a vehicle maps onto MuJoCo joints.

    Attributes
    ----------
    model : vehicle.VehicleModel
    jm : mjcf.JointMap
        Joints (heave, pitch, [roll], zu_<corner> ..., theta_<element> ...), the
        realization's state from [qpos, qvel], flywheels and tendons.
    flywheel_mass : float
        Mass of each flywheel body, kg (taken from its wheel).
    timestep : float
    """

    model: vehicle_mod.VehicleModel
    jm: mjcf.JointMap
    flywheel_mass: float
    timestep: float

    @property
    def joints(self):
        """MuJoCo joints in qpos order."""
        return self.jm.joints


def _corner_of(element_name, corners):
    """The corner an element belongs to (its name ends in _<corner> on a car of more than
    one corner)."""
    if len(corners) == 1:
        return 0
    suffix = element_name.rsplit("_", 1)[-1]
    return [c.name for c in corners].index(suffix)


def layout(vehicle, dt=TIMESTEP):
    """Map a vehicle's realization onto MuJoCo joints (see the module docstring).

    Parameters
    ----------
    vehicle : vehicle.Vehicle, vehicle.VehicleModel or str
    dt : float
        RK4 step, s (sets the parasitic inertances of first-order junctions).

    Returns
    -------
    VehicleLayout
    """
    model = vehicle if isinstance(vehicle, vehicle_mod.VehicleModel) else \
        vehicle_mod.build(vehicle)
    v = model.vehicle
    if v.kind == "full" and v.Ix > 2.0 * v.Iy:
        raise IsdrefError(f"vehicle {v.name}: the MJCF body needs Ix <= 2 Iy (its yaw inertia "
                          f"is Iy), got Ix {v.Ix:g}, Iy {v.Iy:g}")
    base_joints = list(BODY_JOINTS[v.kind]) + [f"zu_{c.name}" for c in v.corners]
    ng = len(base_joints)
    translation = np.array(model.mech.translating)
    jm = mjcf.joint_map(model.mech, model.real, model.edges, np.eye(ng), base_joints,
                        translation, dt, lambda e: _corner_of(e.element.name, v.corners))
    jm = _tree_order(jm, len(v.coords), len(v.corners))
    body = list(BODY_JOINTS[v.kind])
    parent = {j: (body[k - 1] if k else None) for k, j in enumerate(body)}
    parent.update({f"zu_{c.name}": None for c in v.corners})
    parent.update({f"theta_{f.element}": f"zu_{v.corners[f.housing].name}"
                   for f in jm.flywheels})
    crossing = mjcf.branch_crossings(jm.joints, jm.tendons, parent)
    if crossing:
        # the body and each wheel are separate kinematic trees (so that the equations of
        # motion are exactly the linear model's), and MuJoCo adds a tendon's armature only
        # within one branch: an inerter whose deflection spans two (a direct inerter from
        # the body to a wheel, or a path of inerters from the one to the other) would lose
        # its coupling (measured on S1: J2 and J3 4 % off)
        raise IsdrefError(f"vehicle {v.name}: the vehicles' MuJoCo model cannot carry "
                          f"inerter {', '.join(crossing)} of "
                          f"{v.corners[0].layout.expression!r}: its deflection spans two branches "
                          "of the model's kinematic trees (the body's and a wheel's, or two "
                          "flywheels), and MuJoCo models no inertial coupling between "
                          "branches; run it in the compiled engine, or a "
                          "quarter car in isdref simulate")
    per_wheel = [sum(f.housing == i for f in jm.flywheels) for i in range(len(v.corners))]
    light = min((c.mu / n for c, n in zip(v.corners, per_wheel) if n), default=np.inf)
    return VehicleLayout(model, jm, min(mjcf.FLYWHEEL_MASS, 0.1 * light), dt)


def _tree_order(jm, nb, nc):
    """The joint map with its joints in MuJoCo's qpos order (depth first: the body's
    joints, then each wheel's slide followed by the flywheels it houses)."""
    host = {f"theta_{f.element}": f.housing for f in jm.flywheels}
    order = list(range(nb))
    for i in range(nc):
        order.append(nb + i)
        order += [k for k, j in enumerate(jm.joints) if host.get(j) == i]
    n = len(jm.joints)
    cols = np.r_[order, n + np.array(order)]
    return mjcf.JointMap([jm.joints[k] for k in order], jm.nodes[:, order], jm.to_state[:, cols],
                         jm.flywheels, [(a, b, c, coef[order]) for a, b, c, coef in jm.tendons])


def travel_coefficients(vlay, i):
    """The travel tendon of corner i over the joints: z - x theta + y phi - z_u."""
    v = vlay.model.vehicle
    c = v.corners[i]
    row = np.zeros(len(vlay.joints))
    nb = len(v.coords)
    row[:nb] = vlay.model.body_row(c.x, c.y)
    row[vlay.joints.index(f"zu_{c.name}")] = -1.0
    return row


def generate(vehicle, dt=TIMESTEP):
    """The MJCF text of a half or full car.

    Parameters
    ----------
    vehicle : vehicle.Vehicle or str
    dt : float
        RK4 step in s.

    Returns
    -------
    str
    """
    vlay = layout(vehicle, dt)
    v = vlay.model.vehicle
    root = ET.Element("mujoco", model=f"isdref_{v.name}")
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    option = ET.SubElement(root, "option", timestep=_fmt(dt), integrator="RK4",
                           gravity="0 0 0")
    ET.SubElement(option, "flag", constraint="disable", contact="disable")   # none in the model
    vis = ET.SubElement(root, "visual")
    ET.SubElement(vis, "global", offwidth="960", offheight="720")
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "texture", name="grid", type="2d", builtin="checker", width="256",
                  height="256", rgb1=".25 .27 .3", rgb2=".35 .37 .4")
    ET.SubElement(asset, "material", name="grid", texture="grid", texrepeat="8 8")
    _custom(root, vlay)
    _bodies(root, vlay)
    tendon = ET.SubElement(root, "tendon")
    for i, c in enumerate(v.corners):
        t = ET.SubElement(tendon, "fixed", name=f"travel_{c.name}")
        _coefficients(t, vlay.joints, travel_coefficients(vlay, i))
    attr = {"spring": "stiffness", "damper": "damping", "inerter": "armature"}
    for name, kind, value, coef in vlay.jm.tendons:
        extra = {"springlength": "0"} if kind == "spring" else {}
        t = ET.SubElement(tendon, "fixed", name=name, **{attr[kind]: _fmt(value)}, **extra)
        _coefficients(t, vlay.joints, coef)
    act = ET.SubElement(root, "actuator")
    for c in v.corners:
        # force = -Kt z_r - Kt (-z_u) = Kt (z_u - z_r); joint force = -that (as the quarter car)
        ET.SubElement(act, "general", name=f"tire_{c.name}", joint=f"zu_{c.name}", gear="-1",
                      gainprm=_fmt(-c.kt), biastype="affine", biasprm=f"0 {_fmt(-c.kt)} 0")
        ET.SubElement(act, "general", name=f"damper_{c.name}", tendon=f"travel_{c.name}",
                      gaintype="affine", gainprm="0 0 -1", ctrlrange="0 1000000")
    sens = ET.SubElement(root, "sensor")
    for c in v.corners:
        ET.SubElement(sens, "framelinacc", name=f"body_acc_{c.name}", objtype="site",
                      objname=f"corner_{c.name}")
        ET.SubElement(sens, "tendonpos", name=f"travel_{c.name}", tendon=f"travel_{c.name}")
        ET.SubElement(sens, "actuatorfrc", name=f"tire_load_{c.name}", actuator=f"tire_{c.name}")
    ET.SubElement(sens, "framelinacc", name="heave_acc", objtype="site", objname="cg")
    ET.SubElement(sens, "frameangacc", name="angular_acc", objtype="body", objname="body")
    ET.SubElement(sens, "framelinacc", name="seat_acc", objtype="site", objname="seat")
    key = ET.SubElement(root, "keyframe")
    ctrl = " ".join(f"0 {_fmt(c0)}" for c0 in vlay.model.fixed_dampers())
    ET.SubElement(key, "key", name="passive", ctrl=ctrl)
    ET.indent(root, space="  ")
    header = (f"<!-- isdref vehicle {v.name} ({v.kind} car): generated by `isdref mjcf "
              f"--vehicle` from the vehicle description; do not edit. -->\n")
    return header + ET.tostring(root, encoding="unicode") + "\n"


def _coefficients(tendon, joints, coef):
    for joint, a in zip(joints, coef):
        if a != 0.0:
            ET.SubElement(tendon, "joint", joint=joint, coef=_fmt(a))


def _custom(root, vlay):
    v = vlay.model.vehicle
    custom = ET.SubElement(root, "custom")
    ET.SubElement(custom, "text", name="isdref_vehicle", data=v.name)
    ET.SubElement(custom, "text", name="isdref_kind", data=v.kind)
    ET.SubElement(custom, "numeric", name="pinion_radius", data=_fmt(PINION_RADIUS))
    for key in ("ms", "Ix", "Iy", "a", "b", "track_front", "track_rear"):
        ET.SubElement(custom, "numeric", name=f"vehicle_{key}", data=_fmt(getattr(v, key)))
    for c in v.corners:
        ET.SubElement(custom, "text", name=f"isdref_network_{c.name}", data=c.layout.expression)
        if c.layout.controlled:
            ET.SubElement(custom, "text", name=f"isdref_controlled_{c.name}",
                          data=c.layout.controlled)
        for key in ("mu", "kt"):
            ET.SubElement(custom, "numeric", name=f"param_{key}_{c.name}",
                          data=_fmt(getattr(c, key)))
        for key in c.layout.params:
            ET.SubElement(custom, "numeric", name=f"param_{key}_{c.name}",
                          data=_fmt(c.values[key]))
    for e in vlay.model.edges:
        ET.SubElement(custom, "text", name=f"isdref_nodes_{e.element.name}",
                      data=f"{e.i} {e.j}")
    for f in vlay.jm.flywheels:
        if f.parasitic:
            ET.SubElement(custom, "numeric", name=f"parasitic_{f.element}", data=_fmt(f.b))


def _bodies(root, vlay):
    """Worldbody: road, the body with its sites, the wheels with their flywheels."""
    v = vlay.model.vehicle
    r = PINION_RADIUS
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 -6 6", dir="0 1 -1", diffuse=".8 .8 .8")
    ET.SubElement(world, "geom", name="road", type="plane", size="4 3 .1", pos="0 0 -0.35",
                  material="grid", contype="0", conaffinity="0")
    body = ET.SubElement(world, "body", name="body", pos=f"0 0 {BODY_HEIGHT}")
    for name, (kind, axis) in zip(BODY_JOINTS[v.kind], _JOINT_AXES):
        ET.SubElement(body, "joint", name=name, type=kind, axis=axis)
    # a quarter car's body only slides: its rotational inertia (1 kg m^2) is never used
    Iy = v.Iy if v.kind != "quarter" else 1.0
    Ix = v.Ix if v.kind == "full" else Iy
    ET.SubElement(body, "inertial", pos="0 0 0", mass=_fmt(v.ms),
                  diaginertia=f"{_fmt(Ix)} {_fmt(Iy)} {_fmt(Iy)}")
    half_width = 0.5 * max(v.track_front, v.track_rear, 0.6)
    ET.SubElement(body, "geom", name="shell", type="box",
                  size=f"{_fmt(0.5 * (v.a + v.b) + 0.4)} {_fmt(half_width)} 0.15",
                  pos=f"{_fmt(0.5 * (v.a - v.b))} 0 0", rgba=".3 .5 .8 .6", contype="0",
                  conaffinity="0")
    ET.SubElement(body, "site", name="cg", pos="0 0 0")
    ET.SubElement(body, "site", name="seat", pos=f"{_fmt(v.seat[0])} {_fmt(v.seat[1])} 0")
    for c in v.corners:
        ET.SubElement(body, "site", name=f"corner_{c.name}", pos=f"{_fmt(c.x)} {_fmt(c.y)} 0")
    flywheels = {f.element: f for f in vlay.jm.flywheels}
    wheels = []
    for i, c in enumerate(v.corners):
        n_fly = sum(f.housing == i for f in vlay.jm.flywheels)
        wheel = ET.SubElement(world, "body", name=f"wheel_{c.name}",
                              pos=f"{_fmt(c.x)} {_fmt(c.y)} 0")
        ET.SubElement(wheel, "joint", name=f"zu_{c.name}", type="slide", axis="0 0 1")
        ET.SubElement(wheel, "inertial", pos="0 0 0",
                      mass=_fmt(c.mu - vlay.flywheel_mass * n_fly), diaginertia="1 1 1")
        ET.SubElement(wheel, "geom", name=f"tire_{c.name}", type="cylinder", size="0.3 0.1",
                      euler="1.5707963267948966 0 0", rgba=".15 .15 .15 1", contype="0",
                      conaffinity="0")
        ET.SubElement(wheel, "geom", name=f"strut_{c.name}", type="capsule",
                      fromto=f"0 0 0 0 0 {BODY_HEIGHT}", size="0.03", rgba=".7 .7 .7 .6",
                      contype="0", conaffinity="0")
        wheels.append(wheel)
    count = [0] * len(v.corners)
    for joint in vlay.joints:                                         # flywheels, in qpos order
        if not joint.startswith("theta_"):
            continue
        f = flywheels[joint[len("theta_"):]]
        side = 1.0 if v.corners[f.housing].y >= 0 else -1.0
        inertia = f.b * r * r                                         # I = b r^2
        fly = ET.SubElement(wheels[f.housing], "body",
                            name=f"{'parasitic' if f.parasitic else 'flywheel'}_{f.element}",
                            pos=f"{_fmt(0.3 * count[f.housing])} {_fmt(side * 0.25)} 0.3")
        count[f.housing] += 1
        ET.SubElement(fly, "joint", name=joint, type="hinge", axis="0 1 0")
        ET.SubElement(fly, "inertial", pos="0 0 0", mass=_fmt(vlay.flywheel_mass),
                      diaginertia=f"{_fmt(0.6 * inertia)} {_fmt(inertia)} {_fmt(0.6 * inertia)}")
        rgba = ".6 .6 .6 .5" if f.parasitic else ".85 .55 .1 1"
        ET.SubElement(fly, "geom", name=f"disk_{f.element}", type="cylinder",
                      size="0.12 0.015", euler="1.5707963267948966 0 0", rgba=rgba,
                      contype="0", conaffinity="0")


EXAMPLES = (("wang2024_half", None), ("wang2024_full", None), ("wang2024_full", "S4"),
            ("bmw320i_full", None))


def example_name(name, strut=None):
    """File name of a committed vehicle model, e.g. 'wang2024_full_s4.xml'."""
    return f"{name}{'_' + strut.lower() if strut else ''}.xml"


def example(name, strut=None):
    """The vehicle of a committed example (the registered vehicle, its strut replaced)."""
    v = vehicle_mod.load(name)
    return v.with_strut(strut) if strut else v


MODEL_DIR = mjcf.MODEL_DIR / "vehicles"


def write_examples(folder=MODEL_DIR):
    """Write the committed vehicle models (:data:`EXAMPLES`) into `folder`."""
    from pathlib import Path
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, strut in EXAMPLES:
        target = folder / example_name(name, strut)
        target.write_text(generate(example(name, strut)))
        out.append(target)
    return out
