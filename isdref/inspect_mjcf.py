"""``isdref inspect``: what an MJCF suspension model contains and which network it
implements.

The model's elements are listed (bodies, joints, tendons, actuators, sensors) and
the suspension is reconstructed from them alone: masses from the bodies, springs
from the tendons' stiffness, inerters from the flywheels (b = I / r^2) and the
travel joint's armature, the tire from the ``tire`` actuator. The model is then
checked three ways against the structure the file declares:

* parameter by parameter: the reconstructed values against the file's declared
  ``param_*`` values (and Table 2's);
* element by element: against the model the generator writes for the declared
  structure and values, so that every element, equality constraint, joint or
  tendon damping, joint stiffness, friction, armature, actuator gain, bias, gear
  or transmission and sensor that differs -- and every element the interface does
  not know -- is named as a cause;
* dynamically: the frequency response of the file's MuJoCo linearization against
  the linear reference built from the reconstructed parameters.

The model implements its declared structure when the list of causes is empty;
``isdref inspect`` then exits with 0, otherwise with 1 and prints the causes.
"""
from __future__ import annotations

import os
import tempfile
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
                        "damping": float(model.tendon_damping[t]),
                        "armature": float(model.tendon_armature[t]), "coef": coef})
    actuators = [{"name": model.actuator(i).name,
                  "joint": _target(model, _trn_obj(model.actuator_trntype[i]),
                                   model.actuator_trnid[i, 0]),
                  "gear": float(model.actuator_gear[i, 0]),
                  "gain": model.actuator_gainprm[i, :3].tolist(),
                  "bias": model.actuator_biasprm[i, :3].tolist()} for i in range(model.nu)]
    sensors = [{"name": model.sensor(i).name, "type": mujoco.mjtSensor(int(model.sensor_type[i])).name,
                "dim": int(model.sensor_dim[i])} for i in range(model.nsensor)]
    return {"bodies": bodies, "joints": joints, "tendons": tendons, "actuators": actuators,
            "sensors": sensors}


def _check_interface(model):
    import mujoco
    counts = {"actuator": model.nu, "sensor": model.nsensor, "joint": model.njnt,
              "body": model.nbody}
    missing = [f"{kind} {n}" for kind, names in INTERFACE.items()
               for n in names if n not in _names(model, kind, counts[kind])]
    if missing and mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, "isdref_kind") >= 0:
        raise IsdrefError("a half or full car (isdref.vehiclemjcf): inspect reads quarter-car "
                          "models; check a vehicle with the crosscheck of vehicles "
                          "(isdref.crosscheck.check_vehicle) or compare it with the generator's "
                          "model of its file (isdref.vehiclemjcf)")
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
    """The suspension implied by the model's elements alone.

    Returns
    -------
    values : dict
        ms, mu, kt and every element: springs from tendon stiffness, dampers from
        tendon damping, inerters from flywheels (b = I / r^2), tendon armature and
        the travel joint's armature.
    flywheels : list of dict
        Each flywheel and armature with its inertance; parasitic ones flagged.
    """
    info = describe(model)
    chassis, wheel = model.body("chassis").id, model.body("wheel").id
    ms = float(model.body_subtreemass[chassis])
    out = {"ms": ms, "mu": float(model.body_subtreemass[wheel]) - ms}
    tire = next(a for a in info["actuators"] if a["name"] == "tire")
    out["kt"] = -tire["gain"][0] * -tire["gear"]
    for t in info["tendons"]:
        for attr in ("stiffness", "damping", "armature"):
            if t[attr]:
                out[t["name"]] = t[attr]
    r = _numeric(model, "pinion_radius")
    flywheels = []
    for j in info["joints"]:
        if j["type"] != "hinge":
            continue
        body = model.body(j["body"])
        inertia = float(model.body_inertia[body.id][1])
        parasitic = j["body"].startswith("parasitic_")
        element = j["name"][len("theta_"):] if j["name"].startswith("theta_") else j["name"]
        entry = {"joint": j["name"], "body": j["body"], "element": element, "I": inertia,
                 "r": r, "parasitic": parasitic,
                 "parent": model.body(int(model.body_parentid[body.id])).name}
        if r:
            entry["b"] = inertia / r**2
            if not parasitic:
                out[element] = entry["b"]
        flywheels.append(entry)
    armature = next(j["armature"] for j in info["joints"] if j["name"] == "travel")
    if armature:
        direct = [n for n, (i, j) in _node_pairs(model).items()
                  if {i, j} == {0, 1} and n not in out and n.startswith("b")]
        name = direct[0] if direct else "b_travel"
        out[name] = armature
        flywheels.append({"joint": "travel", "element": name, "armature": armature,
                          "b": armature, "parasitic": False})
    return out, flywheels


def _node_pairs(model):
    """``{element: (i, j)}`` from the custom texts isdref_nodes_<element>."""
    out = {}
    for i in range(model.ntext):
        name = _text_name(model, i)
        if name.startswith("isdref_nodes_"):
            try:
                a, b = (int(x) for x in _text(model, name).split())
            except ValueError:
                continue
            out[name[len("isdref_nodes_"):]] = (a, b)
    return out


def _text_name(model, i):
    adr = model.name_textadr[i]
    return model.names[adr:].split(b"\0", 1)[0].decode()


def recovered_network(model, values):
    """The network the model's elements form, by series-parallel reduction of the node
    graph the model names (canonical form), or None with the reason.

    Returns
    -------
    (str or None, str)
    """
    from . import expr
    from .networks import Element, Parallel, Series
    pairs = _node_pairs(model)
    edges = []
    for name, (i, j) in pairs.items():
        if name not in values:
            return None, f"element {name!r} is named in the node list but not in the model"
        edges.append([Element(expr.KIND_OF.get(name[0], "spring"), values[name], name), i, j])
    unnamed = [n for n in values if n not in pairs and n not in ("ms", "mu", "kt")]
    if unnamed:
        return None, f"elements {', '.join(unnamed)} have no node list (isdref_nodes_*)"
    controlled = _text(model, "isdref_controlled")
    if controlled:                         # the damper actuator: a direct branch
        edges.append([Element("damper", 1.0, controlled), 0, 1])
    while len(edges) > 1:
        groups = {}
        for e in edges:
            groups.setdefault(frozenset(e[1:]), []).append(e)
        group = next((g for g in groups.values() if len(g) > 1), None)
        if group is not None:                                # parallel elements
            for e in group:
                edges.remove(e)
            edges.append([Parallel(tuple(e[0] for e in group)), *group[0][1:]])
            continue
        degree = {}
        for _, i, j in edges:
            degree[i] = degree.get(i, 0) + 1
            degree[j] = degree.get(j, 0) + 1
        inner = [n for n, d in degree.items() if n >= 2 and d == 2]
        if not inner:
            break
        a, b = [e for e in edges if inner[0] in e[1:]]          # series through a junction
        edges.remove(a)
        edges.remove(b)
        ends = [x for x in a[1:] + b[1:] if x != inner[0]]
        edges.append([Series((a[0], b[0])), ends[0], ends[1]])
    if len(edges) != 1 or set(edges[0][1:]) != {0, 1}:
        return None, "the elements do not form a series-parallel network between the masses"
    return expr.format(expr.canonical(edges[0][0])), ""


def inspect(path, tol=1e-8):
    """Inspect an MJCF suspension model.

    Returns
    -------
    dict
        ``elements`` (describe()), ``structure``, ``declared`` (the network the file
        declares), ``recovered`` (the network its elements form, canonical form),
        ``reconstructed``, ``flywheels``, ``comparison`` (per parameter:
        reconstructed, in-file, registry default), ``parasitic``,
        ``freq_response_error``, ``causes`` (everything that differs from the
        declared structure) and ``implements`` (bool: no causes).
    """
    from . import expr, quartercar, registry
    model = load(path)
    _check_interface(model)
    label = _text(model, "isdref_structure")
    declared = _text(model, "isdref_network")
    if label is None and declared is None:
        raise IsdrefError("not an isdref suspension model: no custom text 'isdref_network'")
    rec, flywheels = reconstruct(model)
    recovered, why = recovered_network(model, rec)
    out = {"path": str(path), "structure": label, "declared": declared, "recovered": recovered,
           "elements": describe(model), "reconstructed": rec, "flywheels": flywheels,
           "comparison": [], "parasitic": {}, "network": declared, "freq_response_error": None}
    causes = [] if recovered else [f"network not recovered: {why}"]
    controlled = _text(model, "isdref_controlled")
    try:
        if declared is None:
            raise IsdrefError(f"no custom text isdref_network (label {label!r})")
        lay = registry.layout_for(declared, controlled)
        if label in registry.names():
            known = registry.resolve(label, None, controlled)
            if expr.canonical(known.template) != expr.canonical(lay.template):
                causes.append(f"label {label!r} names {known.expression!r}, the file declares "
                              f"{declared!r}")
            else:
                lay = known
        elif label not in (None, "custom"):
            causes.append(f"declares structure {label!r}, which isdref does not know")
    except IsdrefError as exc:
        out.update(causes=causes + [f"declared network unusable: {exc}"], implements=False)
        return out
    if recovered and recovered != expr.format(expr.canonical(lay.template)):
        causes.append(f"the elements form {recovered!r}, the file declares {declared!r}")
    names = lay.params + quartercar.VEHICLE_PARAMS
    infile = {k: _numeric(model, f"param_{k}") for k in names}
    causes += [f"declared parameter param_{k} is missing" for k, v in infile.items() if v is None]
    if _numeric(model, "pinion_radius") is None:
        causes.append("custom numeric pinion_radius is missing: the flywheels' inertance "
                      "b = I / r^2 cannot be reconstructed")
    vehicle = _text(model, "isdref_vehicle") or lay.vehicle
    if vehicle not in registry.vehicles():
        causes.append(f"declares vehicle {vehicle!r}, which isdref does not know (known: "
                      f"{', '.join(registry.vehicles())})")
    defaults = {**registry.vehicle(vehicle if vehicle in registry.vehicles() else lay.vehicle),
                **lay.defaults}
    declared_values = {k: (v if v is not None else rec.get(k, defaults.get(k, 0.0)))
                       for k, v in infile.items()}
    fixed = set(registry.LAW_PARAMS) | ({lay.controlled} if lay.controlled else set())
    for k in names:
        if k in fixed:
            continue
        got = rec.get(k, 0.0)
        row = {"parameter": k, "reconstructed": got, "in_file": infile[k],
               "table2": defaults.get(k),
               "matches_file": infile[k] is not None and _close(got, infile[k]),
               "matches_table2": defaults.get(k) is not None and _close(got, defaults[k])}
        out["comparison"].append(row)
        if infile[k] is not None and not row["matches_file"]:
            causes.append(f"parameter {k}: the elements give {got:.12g}, the file declares "
                          f"{infile[k]:.12g}")
    out["parasitic"] = {f["element"]: f.get("b") for f in flywheels if f["parasitic"]}
    causes += _element_differences(model, lay, declared_values)
    values = {k: (rec.get(k, declared_values[k]) if k not in fixed else declared_values[k])
              for k in names}
    err, modes = None, []
    for c in _settings(lay, values):
        try:
            e, lam = _fr_error(model, lay, values, out["parasitic"], c)
        except IsdrefError as exc:
            causes.append(f"no linear reference for the reconstructed parameters: {exc}")
            break
        err = e if err is None else max(err, e)
        modes.append((f"c = {c:g} N s/m", lam))
        if not e <= tol:
            causes.append(f"with the damper at {c:g} N s/m the frequency response differs from "
                          f"the linear reference of {lay.expression!r} by {e:.3g} (relative, "
                          f"0.1-30 Hz; tolerance {tol:g})")
    causes += _step_causes(model, modes)
    out.update(structure=label if label not in (None, "custom") else lay.expression,
               network=lay.expression, freq_response_error=err, causes=causes,
               implements=not causes)
    return out


def _close(a, b):
    return bool(np.isclose(a, b, rtol=1e-12, atol=1e-12))


def _element_differences(model, lay, values):
    """Causes: every element of `model` that differs from the generated model of
    layout `lay` with `values`, and every element the generated model lacks."""
    import mujoco

    from . import mjcf
    structure = lay.name if lay.name != "custom" else repr(lay.expression)
    try:
        expected = mujoco.MjModel.from_xml_string(
            mjcf.generate(lay, values, dt=float(model.opt.timestep)))
    except (IsdrefError, ValueError) as exc:
        return [f"the declared values do not give a valid model ({' '.join(str(exc).split())})"]
    causes = []
    if np.any(model.opt.gravity != 0.0):
        causes.append(f"gravity {model.opt.gravity.tolist()} is on (isdref models leave it out)")
    for i in range(model.neq):
        eq = model.eq(i)
        causes.append(f"equality constraint {eq.name or i} "
                      f"({mujoco.mjtEq(int(model.eq_type[i])).name}) couples joints or bodies")
    for kind, fields in _FIELDS.items():
        have = _named(model, kind)
        want = _named(expected, kind)
        for n in sorted(set(have) - set(want)):
            causes.append(f"{kind} {n!r} is not part of the declared {structure} model"
                          + _extra_detail(model, kind, have[n]))
        for n in sorted(set(want) - set(have)):
            causes.append(f"{kind} {n!r} of the declared {structure} model is missing")
        for n in sorted(set(have) & set(want)):
            for label, get in fields:
                a, b = get(model, have[n]), get(expected, want[n])
                if not _same(a, b):
                    causes.append(f"{kind} {n!r}: {label} is {_show(a)}, the declared {structure} "
                                  f"model has {_show(b)}")
    for name in sorted(n for n in dir(model.opt) if not n.startswith("_")):
        a, b = getattr(model.opt, name), getattr(expected.opt, name)
        if name in _OPTIONS_NOT_COMPARED or callable(a):
            continue
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if not _same(a, b):
            causes.append(f"option {name} is {_show(a)}, the declared {structure} model has "
                          f"{_show(b)}")
    colliding = [model.geom(i).name or str(i) for i in range(model.ngeom)
                 if model.geom_contype[i] or model.geom_conaffinity[i]]
    if colliding:
        causes.append(f"geoms {', '.join(colliding)} can collide (isdref models have no contacts)")
    return causes


def _named(model, kind):
    count = {"body": model.nbody, "joint": model.njnt, "tendon": model.ntendon,
             "actuator": model.nu, "sensor": model.nsensor}[kind]
    return {getattr(model, kind)(i).name or f"#{i}": i for i in range(count)}


def _extra_detail(model, kind, i):
    import mujoco
    if kind == "actuator":
        trn = model.actuator_trnid[i, 0]
        on = model.joint(int(trn)).name if model.actuator_trntype[i] == 0 and trn >= 0 else "?"
        return f" (an actuator on {on}, gain {model.actuator_gainprm[i, :3].tolist()})"
    if kind == "sensor":
        return f" ({mujoco.mjtSensor(int(model.sensor_type[i])).name})"
    return ""


def _same(a, b):
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    a, b = np.atleast_1d(a), np.atleast_1d(b)
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=1e-9, atol=1e-12))


def _show(a):
    if isinstance(a, str):
        return repr(a)
    a = np.atleast_1d(a)
    return str(a.tolist()) if a.size > 1 else f"{float(a[0]):.12g}"


def _target(m, objtype, objid):
    """Name of the object an actuator or sensor acts on ('' if none)."""
    import mujoco
    try:
        return mujoco.mj_id2name(m, int(objtype), int(objid)) or ""
    except Exception:                                   # an object type without names
        return ""


def _trn_obj(trntype):
    """The mjtObj type an actuator transmission of type `trntype` (mjtTrn) acts on."""
    import mujoco
    T, O = mujoco.mjtTrn, mujoco.mjtObj
    return {int(T.mjTRN_JOINT): O.mjOBJ_JOINT, int(T.mjTRN_JOINTINPARENT): O.mjOBJ_JOINT,
            int(T.mjTRN_SLIDERCRANK): O.mjOBJ_SITE, int(T.mjTRN_TENDON): O.mjOBJ_TENDON,
            int(T.mjTRN_SITE): O.mjOBJ_SITE, int(T.mjTRN_BODY): O.mjOBJ_BODY}.get(
                int(trntype), O.mjOBJ_UNKNOWN)


def _jnt(attr):
    return lambda m, i: getattr(m, attr)[m.jnt_dofadr[i]]


_FIELDS = {
    "body": [("mass", lambda m, i: m.body_mass[i]), ("inertia", lambda m, i: m.body_inertia[i]),
             ("parent", lambda m, i: m.body(int(m.body_parentid[i])).name)],
    "joint": [("type", lambda m, i: float(m.jnt_type[i])), ("axis", lambda m, i: m.jnt_axis[i]),
              ("armature", _jnt("dof_armature")), ("damping", _jnt("dof_damping")),
              ("friction loss", _jnt("dof_frictionloss")),
              ("stiffness", lambda m, i: m.jnt_stiffness[i]),
              ("limited", lambda m, i: float(m.jnt_limited[i])),
              ("range", lambda m, i: m.jnt_range[i]),
              ("actuator force limited", lambda m, i: float(m.jnt_actfrclimited[i])),
              ("actuator force range", lambda m, i: m.jnt_actfrcrange[i])],
    "tendon": [("stiffness", lambda m, i: m.tendon_stiffness[i]),
               ("damping", lambda m, i: m.tendon_damping[i]),
               ("friction loss", lambda m, i: m.tendon_frictionloss[i]),
               ("spring length", lambda m, i: m.tendon_lengthspring[i]),
               ("coefficients", lambda m, i: m.wrap_prm[m.tendon_adr[i]:m.tendon_adr[i]
                                                         + m.tendon_num[i]]),
               ("limited", lambda m, i: float(m.tendon_limited[i])),
               ("range", lambda m, i: m.tendon_range[i])],
    "actuator": [("transmission type", lambda m, i: float(m.actuator_trntype[i])),
                 ("target", lambda m, i: _target(m, _trn_obj(m.actuator_trntype[i]),
                                                 m.actuator_trnid[i, 0])),
                 ("gear", lambda m, i: m.actuator_gear[i]),
                 ("gain", lambda m, i: np.r_[m.actuator_gaintype[i], m.actuator_gainprm[i, :3]]),
                 ("bias", lambda m, i: np.r_[m.actuator_biastype[i], m.actuator_biasprm[i, :3]]),
                 ("dynamics", lambda m, i: np.r_[m.actuator_dyntype[i],
                                                 m.actuator_dynprm[i, :3]]),
                 ("control limited", lambda m, i: float(m.actuator_ctrllimited[i])),
                 ("control range", lambda m, i: m.actuator_ctrlrange[i]),
                 ("force limited", lambda m, i: float(m.actuator_forcelimited[i])),
                 ("force range", lambda m, i: m.actuator_forcerange[i]),
                 ("activation limited", lambda m, i: float(m.actuator_actlimited[i])),
                 ("activation range", lambda m, i: m.actuator_actrange[i])],
    "sensor": [("type", lambda m, i: float(m.sensor_type[i])),
               ("object", lambda m, i: _target(m, m.sensor_objtype[i], m.sensor_objid[i])),
               ("cutoff", lambda m, i: m.sensor_cutoff[i]),
               ("noise", lambda m, i: m.sensor_noise[i]),
               ("dimension", lambda m, i: float(m.sensor_dim[i]))],
}
# options compared with the generated model's (the step is the file's own, judged by RK4's
# accuracy bound instead; gravity has its own message)
_OPTIONS_NOT_COMPARED = {"timestep", "gravity"}


def _settings(lay, values):
    """The damper settings the declared law can use (N s/m): the fixed value, and cmin
    and cmax for a semi-active layout (where a clamp of the file would show)."""
    if not lay.controlled:
        return [0.0]
    return sorted({values[lay.controlled], values["cmin"], values["cmax"]})


def _step_causes(model, modes):
    """A cause when the file's time step is beyond RK4's stability or accuracy bound for
    the model's modes (``[(label, eigenvalues)]``, one per damper setting; see
    :mod:`isdref.guards`)."""
    import mujoco

    from . import guards
    from .errors import NumericalError
    if model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
        return []                                   # the option comparison names it
    try:
        guards.check_rk4_step(float(model.opt.timestep), modes)
    except NumericalError as exc:
        return [f"timestep {model.opt.timestep:g} s: {exc}"]
    return []


def _fr_error(model, lay, values, parasitic, c):
    """Largest relative difference, 0.1-30 Hz, between the model's linearization with the
    damper at `c` N s/m and the linear reference of layout `lay` with `values` and the
    model's parasitic inertances (``{damper: b_p}``), and the linearization's
    eigenvalues (1/s)."""
    from . import linear, mjcf, quartercar
    from .crosscheck import FREQS_HZ
    from .mjengine import control_callback, linearize_model
    ref_lay, ref_values = mjcf.with_parasitic(lay, values, parasitic)
    car = quartercar.build(ref_lay, ref_values)
    with control_callback(None):
        A, B, C, D = linearize_model(model, c)
    ref = linear.frequency_response(car, c, FREQS_HZ)
    n = A.shape[0]
    H = np.array([C @ np.linalg.solve(2j * np.pi * f * np.eye(n) - A, B)[:, 0] + D[:, 0]
                  for f in FREQS_HZ]).T
    return float(np.max(np.abs(H - ref) / np.abs(ref))), np.linalg.eigvals(A)


def prepare_gl():
    """Choose MuJoCo's offscreen GL backend: OSMesa (Debian package libosmesa6) unless
    MUJOCO_GL says otherwise. Must run before mujoco is first imported."""
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])


def check_render_target(out):
    """Refuse a render target that is not a PNG path in an existing, writable folder
    (checked by creating and removing a probe file there, so that read-only and
    immutable folders are caught before any work)."""
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise IsdrefError(f"out: a rendering is a PNG file; got {str(out)!r}", param="out")
    folder = out.parent
    if not folder.is_dir():
        raise IsdrefError(f"out: folder {str(folder)!r} does not exist", param="out")
    if out.exists() and not out.is_file():
        raise IsdrefError(f"out: {str(out)!r} exists and is not a file", param="out")
    try:
        fd, probe = tempfile.mkstemp(prefix=".isdref-probe-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise IsdrefError(f"out: cannot write into {str(folder)!r} ({exc.strerror})",
                          param="out") from None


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
    try:
        image.imsave(out, pixels)
    except OSError as exc:
        raise IsdrefError(f"out: cannot write {str(out)!r} ({exc.strerror})",
                          param="out") from None
    return out


def _tendon_value(t):
    if t["stiffness"]:
        return f"k = {t['stiffness']:g} N/m"
    if t["damping"]:
        return f"c = {t['damping']:g} N s/m"
    return f"b = {t['armature']:g} kg (armature)"


def format_text(res):
    """Inspection as text lines for people."""
    el = res["elements"]
    lines = [f"{res['path']}: isdref {res['structure']}",
             f"declared network:  {res['declared']}",
             f"recovered network: {res['recovered'] or 'not recovered'} (from the elements)"]
    lines.append("bodies:    " + ", ".join(f"{b['name']} ({b['mass']:g} kg, in {b['parent']})"
                                           for b in el["bodies"]))
    lines.append("joints:    " + ", ".join(f"{j['name']} ({j['type']}"
                                           + (f", armature {j['armature']:g}" if j["armature"] else "")
                                           + ")" for j in el["joints"]))
    lines.append("tendons:   " + ", ".join(
        f"{t['name']} ({_tendon_value(t)}; " + ", ".join(
            f"{c:+.4g} {j}" for j, c in t["coef"].items()) + ")" for t in el["tendons"]))
    lines.append("actuators: " + ", ".join(f"{a['name']} (on {a['joint']})" for a in el["actuators"]))
    lines.append("sensors:   " + ", ".join(f"{s['name']} ({s['type']})" for s in el["sensors"]))
    for f in res["flywheels"]:
        if "I" in f and f["parasitic"]:
            lines.append(f"parasitic: flywheel {f['body']} across damper {f['element']}: "
                         f"b_p = {f.get('b', float('nan')):.4g} kg (MuJoCo needs inertia on a "
                         "first-order junction)")
        elif "I" in f:
            b = f"b = I/r^2 = {f['b']:.6g} kg" if "b" in f else "b unknown (no pinion_radius)"
            r = f"r = {f['r']:g} m" if f["r"] else "r missing"
            lines.append(f"inerter:   flywheel {f['body']} on {f['parent']}: I = {f['I']:.6g} kg m^2, "
                         f"{r}, {b}")
        else:
            lines.append(f"inerter:   armature of travel, b = {f['b']:.6g} kg")
    lines.append(f"{'parameter':10s} {'reconstructed':>14s} {'in file':>12s} {'registry':>12s}")
    for c in res["comparison"]:
        flag = "" if c["matches_table2"] or c["table2"] is None else (
            "  (differs from the registry's default)" if c["matches_file"]
            else "  MISMATCH with the file's parameters")
        infile = "missing" if c["in_file"] is None else f"{c['in_file']:.6g}"
        default = "-" if c["table2"] is None else f"{c['table2']:.6g}"
        lines.append(f"{c['parameter']:10s} {c['reconstructed']:14.6g} {infile:>12s} "
                     f"{default:>12s}{flag}")
    if res["freq_response_error"] is not None:
        lines.append(f"frequency response vs the linear reference, 0.1-30 Hz: max rel. error "
                     f"{res['freq_response_error']:.2e}")
    if res["implements"]:
        lines.append(f"-> implements {res['structure']}")
    else:
        lines.append(f"-> does NOT implement {res['structure']}, because:")
        lines += [f"   - {c}" for c in res["causes"]]
    return lines
