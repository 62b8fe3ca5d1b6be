"""MJCF models (menagerie style): generated == committed, load, step, interface, energy."""
import mujoco
import numpy as np
import pytest

from isdref import crosscheck, mjcf, mjengine, quartercar
from isdref.errors import IsdrefError
from isdref.table2 import STRUCTURES
from isdref.road import Road

NAMES = list(STRUCTURES)
FILES = sorted(mjcf.MODEL_DIR.glob("*.xml"))


def test_every_structure_has_a_committed_file():
    assert [p.name for p in FILES] == [f"{n.lower()}.xml" for n in NAMES]


@pytest.mark.parametrize("name", NAMES)
def test_committed_file_equals_generator(name):
    assert mjcf.path(name).read_text() == mjcf.generate(name), \
        "regenerate with `isdref mjcf --write`"


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_loads_with_plain_mujoco_and_has_the_interface(path):
    m = mujoco.MjModel.from_xml_path(str(path))
    assert [m.actuator(i).name for i in range(m.nu)] == ["tire", "damper"]
    assert [m.sensor(i).name for i in range(m.nsensor)] == ["body_acc", "travel", "tire_load"]
    assert m.key("passive").ctrl[1] == 1000.0
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert np.all(m.opt.gravity == 0)


@pytest.mark.parametrize("name", NAMES)
def test_masses_and_inertance_are_exact(name):
    m = mujoco.MjModel.from_xml_path(str(mjcf.path(name)))
    p = quartercar.build(name).params
    lay = mjcf.layout(name)
    # the mass each slide joint carries is ms and ms + mu (flywheels included)
    assert m.body_subtreemass[m.body("chassis").id] == pytest.approx(p["ms"], rel=1e-15)
    assert m.body_subtreemass[m.body("wheel").id] == pytest.approx(p["ms"] + p["mu"], rel=1e-15)
    r = m.numeric("pinion_radius").data[0]
    for f in lay.flywheels:
        inertia = m.body_inertia[m.body(f"flywheel_{f.element}").id][1]
        assert inertia / r**2 == pytest.approx(p["b"], rel=1e-14)           # b = I / r^2


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_steps_without_warnings_and_keeps_energy_balance(path, rng):
    # 10 s with a random road (through the control callback, linear between
    # samples) and a random damper command held for 0.1 s at a time. Energy
    # balance: E(T) - E(0) + int c v^2 dt = int Kt (z_r - z_u) z_r' dt, with E
    # MuJoCo's kinetic + tendon-spring energy plus the tire spring's. Per-step
    # trapezoidal quadrature of the powers has relative error ~(w dt)^2 / 12 with
    # w ~ 69 rad/s (wheel hop): 4e-4 at the models' dt = 1e-3, 2.5e-5 at the
    # dt = 2.5e-4 used here; tolerance 2e-4 of the work done.
    m = mujoco.MjModel.from_xml_path(str(path))
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    m.opt.timestep = 2.5e-4
    d = mujoco.MjData(m)
    dt, n = m.opt.timestep, 40_000
    z = Road().sample(n, dt, rng)
    c = np.repeat(rng.uniform(0, 8000, n // 400), 400)
    kt = m.numeric("param_kt").data[0]

    def road(model, data):
        u = data.time / dt
        k = min(int(np.floor(u + 1e-9)), n - 1)
        data.ctrl[0] = z[k] + (u - k) * (z[k + 1] - z[k])

    d.qpos[0] = z[0]
    zu, v, energy = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1)
    with mjengine.control_callback(road):
        for k in range(n + 1):
            zu[k], v[k] = d.qpos[0], d.qvel[1]
            d.ctrl[1] = c[min(k, n - 1)]
            mujoco.mj_step(m, d)                      # energy of the state at t_k
            energy[k] = d.energy.sum() + 0.5 * kt * (zu[k] - z[min(k, n)]) ** 2
    assert all(d.warning[i].number == 0 for i in range(len(d.warning)))
    force = kt * (z - zu)                              # tire force on the wheel, t_0..t_n
    slope = np.diff(z) / dt
    work = np.sum(slope * 0.5 * (force[:-1] + force[1:])) * dt
    dissipated = np.sum(c * 0.5 * (v[:-1] ** 2 + v[1:] ** 2)) * dt
    stored = energy[n] - energy[0]
    assert stored + dissipated - work == pytest.approx(0.0, abs=2e-4 * abs(work))


@pytest.mark.parametrize("name", NAMES)
def test_three_engine_crosscheck(name):
    # the checks of `isdref crosscheck` on a 5 s road path (thresholds justified
    # in isdref.crosscheck)
    res = crosscheck.check_structure(name, duration=5.0)
    failed = {k: v["error"] for k, v in res.items() if not v["pass"]}
    assert not failed


INSIDE = [("k | (c + b)", dict(k=6e4, c=3000.0, b=300.0)),
          ("k | c | (k2 + c2)", dict(k=6e4, c=2000.0, k2=2e4, c2=1500.0)),
          ("k | c | (c2 + k2 + b)", dict(k=6e4, c=2000.0, k2=2e4, c2=1500.0, b=200.0))]


@pytest.mark.parametrize("text, values", INSIDE, ids=[t for t, _ in INSIDE])
def test_networks_with_dampers_inside_through_both_engines(text, values):
    # A damper between junctions, an inerter between junctions, free integrators:
    # the fast engine equals the exact response (RK4 error), MuJoCo equals the exact
    # response and the fast engine of the strut it integrates (the network plus its
    # parasitic inertances) to round-off, and the parasitic inertances cost what
    # the crosscheck measures (thresholds justified in isdref.crosscheck)
    res = crosscheck.check_structure(text, values, "smith_wang2004", duration=3.0)
    failed = {k: v["error"] for k, v in res.items() if not v.get("pass", True)}
    assert not failed
    if "parasitic" in res:
        assert 0 < res["parasitic_cost"]["error"] < 5e-3     # 0.3 kg across 1500 N s/m


@pytest.mark.parametrize("name", ["S1", "S3", "S4"])
@pytest.mark.parametrize("law", ["passive", "pdd"])
def test_batched_model_equals_single_cars(name, law):
    # N cars in one model with one callback for all: every car's trajectory equals its
    # own single-car model's (same tree per car, same road and law code): bit for bit
    # on MuJoCo 4.0.1, allowed 1e-12 relative for other summation orders
    z = np.array([Road().sample(400, 1e-3, np.random.default_rng(s)) for s in range(3)])
    b = quartercar.build(name).params["b"]
    sets = [{"b": b}, {"b": 0.5 * b}, {"b": 2.0 * b, "k1": 18000.0}]
    batch = mjengine.simulate_batch(name, sets, z, 1e-3, law)
    for i, values in enumerate(sets):
        one = mjengine.simulate_path(name, z[i], 1e-3, law, values)
        np.testing.assert_allclose(batch[i], one, rtol=1e-12, atol=1e-12 * np.abs(one).max())


def test_callback_is_restored():
    def mine(m, d):
        pass
    mujoco.set_mjcb_control(mine)
    try:
        z = Road().sample(50, 1e-3, np.random.default_rng(0))
        mjengine.simulate_path("S3", z, 1e-3, "pdd")
        assert mujoco.get_mjcb_control() is mine
    finally:
        mujoco.set_mjcb_control(None)


def test_mujoco_engine_equals_fast_engine_metrics():
    from isdref import engine
    a = mjengine.simulate("S4", None, "pdd", [1, 2], 3.0)
    b = engine.simulate("S4", None, "pdd", [1, 2], 3.0)
    # same equations, tableau, inputs and law code: RMS agree to round-off
    np.testing.assert_allclose(a.J, b.J, rtol=1e-9)
    np.testing.assert_allclose(a.frac_min, b.frac_min, atol=2e-3)


def test_pruned_network_still_builds():
    # S4 with k4 = 0 carries no network force: the model is the plain k1 | c car
    m = mujoco.MjModel.from_xml_string(mjcf.generate("S4", {"k4": 0.0}))
    assert m.nq == 2 and m.ntendon == 1


def _fr_error(model, structure="S1", values=None):
    from isdref import linear
    from isdref.crosscheck import FREQS_HZ
    ref = linear.frequency_response(quartercar.build(structure, values, "wang2024"), 1000.0,
                                    FREQS_HZ)
    A, B, C, D = mjengine.linearize_model(model, 1000.0)
    n = A.shape[0]
    H = np.array([C @ np.linalg.solve(2j * np.pi * f * np.eye(n) - A, B)[:, 0] + D[:, 0]
                  for f in FREQS_HZ]).T
    return float(np.max(np.abs(H - ref) / np.abs(ref)))


def test_armature_is_exact_where_an_equality_coupling_slips():
    # Two ways to put S1's inerter between the masses: the armature b of `travel`
    # (what s1.xml does) and a flywheel (I = b r^2) tied to `travel` by an
    # <equality><joint> (theta = travel / r). MuJoCo's equality is a soft
    # constraint: with default solref/solimp the flywheel slips against the rack and
    # the response is off by several per cent, while the armature agrees with the
    # reference to round-off.
    exact = mujoco.MjModel.from_xml_path(str(mjcf.path("S1")))
    assert _fr_error(exact) < 1e-8
    r, b = 0.02, 16.0
    inertia = b * r * r
    xml = mjcf.generate("S1").replace(' armature="16.0"', "").replace('mass="45.0"', 'mass="44.5"')
    flywheel = (f'<body name="flywheel_b" pos="0.45 0 0.25"><joint name="theta_b" type="hinge" '
                f'axis="0 1 0"/><inertial pos="0 0 0" mass="0.5" diaginertia="{0.6 * inertia} '
                f'{inertia} {0.6 * inertia}"/></body>\n    </body>\n  </worldbody>\n  <equality>'
                f'<joint joint1="theta_b" joint2="travel" polycoef="0 {1 / r} 0 0 0"/></equality>')
    xml = xml.replace("    </body>\n  </worldbody>", flywheel, 1)
    soft = mujoco.MjModel.from_xml_string(xml)
    assert soft.neq == 1 and soft.nq == 3
    assert _fr_error(soft) > 0.02                      # measured 6.5 % on MuJoCo 4.0.1


# three inerters in series around two junctions: the one that closes the loop spans two
# flywheels, so the generator nests them in one chain (mjcf.joint_map's `chained`)
LOOPS = {"k1 | c | (b1 + (k2 | b2) + (k3 | b3))":
         {"k1": 22000.0, "c": 1000.0, "b1": 120.0, "k2": 8000.0, "b2": 60.0, "k3": 15000.0,
          "b3": 90.0},
         "k1 | c | bridge(k2, b1, b2, k3, b3)":
         {"k1": 22000.0, "c": 1000.0, "k2": 9000.0, "b1": 80.0, "b2": 50.0, "k3": 12000.0,
          "b3": 70.0}}


def _cross_branch_model():
    """Two bodies in separate trees joined by a tendon with armature 30 kg."""
    return """<mujoco><option gravity="0 0 0"/><worldbody>
      <body><joint name="x1" type="slide"/><inertial pos="0 0 0" mass="100" diaginertia="1 1 1"/></body>
      <body><joint name="x2" type="slide"/><inertial pos="0 0 0" mass="20" diaginertia="1 1 1"/></body>
      </worldbody><tendon><fixed name="b" armature="30"><joint joint="x1" coef="1"/>
      <joint joint="x2" coef="-1"/></fixed></tendon></mujoco>"""


def test_mujoco_drops_a_tendon_armatures_coupling_across_trees_and_isdref_refuses_it():
    # the cause of the chain below and of the vehicles' refusal: the mass matrix should be
    # [[130, -30], [-30, 50]]; MuJoCo keeps the diagonal only (and warns). When a MuJoCo
    # release models the coupling, this test fails: the refusals can then go
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = mujoco.MjModel.from_xml_string(_cross_branch_model())
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    full = np.zeros((2, 2))
    for k in range(2):                            # M e_k (mj_fullM's signature changed in 4)
        column = np.zeros(2)
        mujoco.mj_mulM(m, d, column, np.eye(2)[k].copy())
        full[:, k] = column
    assert full[0, 0] == 130.0 and full[1, 1] == 50.0 and full[0, 1] == 0.0
    with pytest.raises(IsdrefError, match="compiler warned.*inertial coupling between"):
        mjengine.compile_model(_cross_branch_model())


@pytest.mark.parametrize("expression", sorted(LOOPS))
def test_an_inerter_closing_a_loop_across_flywheels_is_exact(expression):
    # before the chain, MuJoCo dropped its coupling: frequency response 8 (800 %) off,
    # J1 61 % off against the exact response; now round-off, as any other strut
    lay = mjcf.layout(expression, LOOPS[expression], vehicle="wang2024")
    assert lay.chained
    model = mjengine.compile_model(mjcf.generate(expression, LOOPS[expression],
                                                 vehicle="wang2024"))
    assert _fr_error(model, expression, LOOPS[expression]) < 1e-8
    # every flywheel in one chain on the chassis, its inertia still I = b r^2
    names = [model.body(i).name for i in range(model.nbody)]
    chain = [n for n in names if n.startswith("flywheel_")]
    for up, down in zip(chain, chain[1:]):
        assert model.body(int(model.body_parentid[model.body(down).id])).name == up
    assert model.body(int(model.body_parentid[model.body(chain[0]).id])).name == "chassis"
    assert model.body_subtreemass[model.body("chassis").id] == pytest.approx(
        quartercar.build(expression, LOOPS[expression], "wang2024").params["ms"], rel=1e-15)


def test_a_chained_model_runs_as_the_unchained_one_with_and_without_friction(monkeypatch):
    # S2's single flywheel needs no chain; forced into one it must be the same car (a
    # chain of one: hinge and friction tendon over one joint)
    t = np.arange(3001) * 1e-3
    z = 0.01 * np.sin(2 * np.pi * 1.3 * t)
    plain = [mjengine.simulate_path("S2", z, 1e-3, "passive", inerter_friction=f)[0]
             for f in (0.0, 20.0)]
    monkeypatch.setattr(mjcf, "branch_crossings", lambda *a, **k: ["forced"])
    assert mjcf.layout("S2").chained
    assert 'name="friction_b"' in mjcf.generate("S2", inerter_friction=20.0)
    chained = [mjengine.simulate_path("S2", z, 1e-3, "passive", inerter_friction=f)[0]
               for f in (0.0, 20.0)]
    scale = np.max(np.abs(plain[0]))
    assert np.max(np.abs(chained[0] - plain[0])) <= 1e-12 * scale
    assert np.max(np.abs(chained[1] - plain[1])) <= 1e-9 * scale


def test_only_mujocos_own_compiler_warning_refuses_a_model(monkeypatch):
    # a warning someone else raises while the model compiles (another thread, a library)
    # is passed on, not taken for MuJoCo's
    import warnings
    real = mujoco.MjSpec.from_string(mjcf.generate("S0"))

    class Spec:
        nuserdata = 0

        def compile(self):
            warnings.warn("not MuJoCo's", RuntimeWarning)
            return real.compile()

    monkeypatch.setattr(mujoco.MjSpec, "from_string", staticmethod(lambda text: Spec()))
    with pytest.warns(RuntimeWarning, match="not MuJoCo's"):
        assert mjengine.compile_model("ignored").nq == 2
