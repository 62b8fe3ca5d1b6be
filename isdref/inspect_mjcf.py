"""``isdref inspect``: what an MJCF suspension model contains and which network it
implements.

The model's elements are listed (bodies, joints, tendons, actuators, sensors) and
the suspension is reconstructed from them alone: masses from the bodies, springs
from the tendons' stiffness, inerters from the flywheels (b = I / r^2) and the
travel joint's armature, the tire from the ``tire`` actuator. The reconstruction
is then checked two ways against the structure the file names: parameter by
parameter (the file's own values and Table 2's), and dynamically, by comparing the
frequency response of the file's MuJoCo linearization with the linear reference
built from the reconstructed parameters.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .errors import IsdrefError

INTERFACE = {"actuator": ("tire", "damper"), "sensor": ("body_acc", "travel", "tire_load"),
             "joint": ("zu", "travel"), "body": ("wheel", "chassis")}
_JOINT_TYPES = {0: "free", 1: "ball", 2: "slide", 3: "hinge"}


def load(path):
    """Compile an MJCF file, with one clear error for anything that is not one."""
    import mujoco
    from .mjengine import control_callback
    p = Path(path)
    if not p.is_file():
        raise IsdrefError(f"{path}: no such file")
    try:
        with control_callback(None):
            return mujoco.MjModel.from_xml_path(str(p))
    except ValueError as exc:
        why = " ".join(str(exc).split())[:200] or "unknown error"
        raise IsdrefError(f"{path}: not a valid MJCF model ({why})") from None


def _names(model, kind, count):
    return [getattr(model, kind)(i).name for i in range(count)]


def describe(model):
    """Elements of a model as plain data."""
    import mujoco
    bodies = [{"name": model.body(i).name, "parent": model.body(int(model.body_parentid[i])).name,
               "mass": float(model.body_mass[i]), "inertia": model.body_inertia[i].tolist()}
              for i in range(1, model.nbody)]
    joints = [{"name": model.joint(i).name, "type": _JOINT_TYPES[int(model.jnt_type[i])],
               "body": model.body(int(model.jnt_bodyid[i])).name,
               "armature": float(model.dof_armature[model.jnt_dofadr[i]])}
              for i in range(model.njnt)]
    tendons = []
    for t in range(model.ntendon):
        adr, num = model.tendon_adr[t], model.tendon_num[t]
        coef = {model.joint(int(model.wrap_objid[k])).name: float(model.wrap_prm[k])
                for k in range(adr, adr + num)
                if model.wrap_type[k] == mujoco.mjtWrap.mjWRAP_JOINT}
        tendons.append({"name": model.tendon(t).name, "stiffness": float(model.tendon_stiffness[t]),
                        "damping": float(model.tendon_damping[t]), "coef": coef})
    actuators = [{"name": model.actuator(i).name,
                  "joint": model.joint(int(model.actuator_trnid[i, 0])).name,
                  "gear": float(model.actuator_gear[i, 0]),
                  "gain": model.actuator_gainprm[i, :3].tolist(),
                  "bias": model.actuator_biasprm[i, :3].tolist()} for i in range(model.nu)]
    sensors = [{"name": model.sensor(i).name, "type": mujoco.mjtSensor(int(model.sensor_type[i])).name,
                "dim": int(model.sensor_dim[i])} for i in range(model.nsensor)]
    return {"bodies": bodies, "joints": joints, "tendons": tendons, "actuators": actuators,
            "sensors": sensors}


def _check_interface(model):
    counts = {"actuator": model.nu, "sensor": model.nsensor, "joint": model.njnt,
              "body": model.nbody}
    missing = [f"{kind} {n}" for kind, names in INTERFACE.items()
               for n in names if n not in _names(model, kind, counts[kind])]
    if missing:
        raise IsdrefError("not an isdref suspension model: missing " + ", ".join(missing))


def _text(model, name):
    """A custom text field's data (the bindings have no accessor for texts)."""
    for i in range(model.ntext):
        adr = model.name_textadr[i]
        if model.names[adr:].split(b"\0", 1)[0].decode() == name:
            start = model.text_adr[i]
            return bytes(model.text_data[start:start + model.text_size[i]]).split(b"\0")[0].decode()
    return None


def _numeric(model, name):
    for i in range(model.nnumeric):
        if model.numeric(i).name == name:
            return float(model.numeric(i).data[0])
    return None


def reconstruct(model):
    """The suspension parameters implied by the model's elements alone."""
    info = describe(model)
    chassis, wheel = model.body("chassis").id, model.body("wheel").id
    ms = float(model.body_subtreemass[chassis])
    out = {"ms": ms, "mu": float(model.body_subtreemass[wheel]) - ms}
    tire = next(a for a in info["actuators"] if a["name"] == "tire")
    out["kt"] = -tire["gain"][0] * -tire["gear"]
    for t in info["tendons"]:
        out[t["name"]] = t["stiffness"]
    r = _numeric(model, "pinion_radius")
    flywheels = []
    for j in info["joints"]:
        if j["type"] == "hinge":
            body = model.body(j["body"])
            inertia = float(model.body_inertia[body.id][1])
            entry = {"joint": j["name"], "body": j["body"], "I": inertia, "r": r,
                     "parent": model.body(int(model.body_parentid[body.id])).name}
            if r:
                entry["b"] = inertia / r**2
            flywheels.append(entry)
    armature = next(j["armature"] for j in info["joints"] if j["name"] == "travel")
    if armature:
        out["b"] = armature
        flywheels.append({"joint": "travel", "armature": armature, "b": armature})
    elif flywheels and "b" in flywheels[0]:
        out["b"] = flywheels[0]["b"]
    return out, flywheels


def inspect(path, tol=1e-8):
    """Inspect an MJCF suspension model.

    Returns
    -------
    dict
        ``elements`` (describe()), ``structure``, ``reconstructed``, ``flywheels``,
        ``comparison`` (per parameter: reconstructed, in-file, Table 2), ``network``,
        ``freq_response_error`` and ``implements`` (bool).
    """
    from . import networks, paper, quartercar
    model = load(path)
    _check_interface(model)
    name = _text(model, "isdref_structure")
    if name is None:
        raise IsdrefError("not an isdref suspension model: no custom text 'isdref_structure'")
    structure = networks.get_structure(name)
    rec, flywheels = reconstruct(model)
    infile = {k: _numeric(model, f"param_{k}") for k in structure.params + quartercar.VEHICLE_PARAMS}
    defaults = {**paper.vehicle(), **paper.default_params(structure.name)}
    comparison = []
    for k in structure.params + quartercar.VEHICLE_PARAMS:
        if k in ("c", "cmin", "cmax"):
            continue
        got = rec.get(k, 0.0)
        comparison.append({"parameter": k, "reconstructed": got, "in_file": infile[k],
                           "table2": defaults[k],
                           "matches_file": bool(np.isclose(got, infile[k], rtol=1e-12, atol=1e-12)),
                           "matches_table2": bool(np.isclose(got, defaults[k], rtol=1e-12,
                                                             atol=1e-12))})
    values = {k: (rec.get(k, 0.0) if k not in ("c", "cmin", "cmax") else infile[k])
              for k in structure.params + quartercar.VEHICLE_PARAMS}
    err = _fr_error(model, structure.name, values)
    return {"path": str(path), "structure": structure.name, "elements": describe(model),
            "reconstructed": rec, "flywheels": flywheels, "comparison": comparison,
            "network": networks.describe(structure.network(values)),
            "freq_response_error": err, "implements": bool(err <= tol)}


def _fr_error(model, structure, values):
    """Largest relative difference, 0.1-30 Hz, between the model's linearization and
    the linear reference of `structure` with `values`."""
    from . import linear, quartercar
    from .crosscheck import FREQS_HZ
    from .mjengine import control_callback, linearize_model
    car = quartercar.build(structure, values)
    with control_callback(None):
        A, B, C, D = linearize_model(model, values["c"])
    ref = linear.frequency_response(car, values["c"], FREQS_HZ)
    n = A.shape[0]
    H = np.array([C @ np.linalg.solve(2j * np.pi * f * np.eye(n) - A, B)[:, 0] + D[:, 0]
                  for f in FREQS_HZ]).T
    return float(np.max(np.abs(H - ref) / np.abs(ref)))


def prepare_gl():
    """Choose MuJoCo's offscreen GL backend: OSMesa (Debian package libosmesa6) unless
    MUJOCO_GL says otherwise. Must run before mujoco is first imported."""
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])


def render(path, out, width=640, height=480):
    """Render the model offscreen to a PNG (call :func:`prepare_gl` before mujoco is
    imported)."""
    prepare_gl()
    import mujoco
    from matplotlib import image
    model = load(path)
    data = mujoco.MjData(model)
    if model.nkey:
        mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:                                    # no GL backend available
        raise IsdrefError(f"offscreen rendering failed ({exc}); install libosmesa6 or set "
                          "MUJOCO_GL") from None
    try:
        cam = mujoco.MjvCamera()
        cam.lookat[:] = (0.2, 0.0, 0.35)
        cam.distance, cam.azimuth, cam.elevation = 3.0, 90.0, -12.0
        renderer.update_scene(data, camera=cam)
        pixels = renderer.render()
    finally:
        renderer.close()
    image.imsave(out, pixels)
    return out


def format_text(res):
    """Inspection as text lines for people."""
    el = res["elements"]
    lines = [f"{res['path']}: isdref {res['structure']}, T = {res['network']}"]
    lines.append("bodies:    " + ", ".join(f"{b['name']} ({b['mass']:g} kg, in {b['parent']})"
                                           for b in el["bodies"]))
    lines.append("joints:    " + ", ".join(f"{j['name']} ({j['type']}"
                                           + (f", armature {j['armature']:g}" if j["armature"] else "")
                                           + ")" for j in el["joints"]))
    lines.append("tendons:   " + ", ".join(
        f"{t['name']} (k = {t['stiffness']:g} N/m; " + ", ".join(
            f"{c:+.4g} {j}" for j, c in t["coef"].items()) + ")" for t in el["tendons"]))
    lines.append("actuators: " + ", ".join(f"{a['name']} (on {a['joint']})" for a in el["actuators"]))
    lines.append("sensors:   " + ", ".join(f"{s['name']} ({s['type']})" for s in el["sensors"]))
    for f in res["flywheels"]:
        if "I" in f:
            lines.append(f"inerter:   flywheel {f['body']} on {f['parent']}: I = {f['I']:.6g} kg m^2, "
                         f"r = {f['r']:g} m, b = I/r^2 = {f.get('b', float('nan')):.6g} kg")
        else:
            lines.append(f"inerter:   armature of travel, b = {f['b']:.6g} kg")
    lines.append(f"{'parameter':10s} {'reconstructed':>14s} {'in file':>12s} {'Table 2':>12s}")
    for c in res["comparison"]:
        flag = "" if c["matches_table2"] else ("  (differs from Table 2)" if c["matches_file"]
                                                else "  MISMATCH with the file's parameters")
        lines.append(f"{c['parameter']:10s} {c['reconstructed']:14.6g} {c['in_file']:12.6g} "
                     f"{c['table2']:12.6g}{flag}")
    lines.append(f"frequency response vs the linear reference, 0.1-30 Hz: max rel. error "
                 f"{res['freq_response_error']:.2e} -> "
                 + ("implements " + res["structure"] if res["implements"]
                    else "does NOT implement " + res["structure"]))
    return lines
