"""The second hostile audit's repro commands (issue 26): each gives exit 2 or 3 with one
line, or a correct result. Every test here failed on the code before its fix."""
import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import isdref
from isdref import expr, table2, vehicle
from isdref.errors import IsdrefError
from test_cli import run


def _one_line(out, code=2, needle=""):
    lines = out.stderr.strip().splitlines()
    return out.returncode == code and len(lines) == 1 and needle in lines[0]


# --- bump runs ------------------------------------------------------------------------------

def test_bump_run_applies_its_warmup():
    base = ("vehicle", "half", "--bump", "0.05", "--duration", "3", "--json")
    a = json.loads(run(*base, "--warmup", "0").stdout)
    b = json.loads(run(*base, "--warmup", "0.5").stdout)
    assert b["warmup"] == 0.5
    # the car is at rest until the bump reaches it at t = 1 s: leaving out the first 0.5 s
    # divides the same sum of squares by 2.5 s instead of 3 s (before: warmup ignored)
    for q in ("heave_acc", "pitch_acc"):
        ratio = b["body"][q]["mean"] / a["body"][q]["mean"]
        assert ratio == pytest.approx(np.sqrt(3.0 / 2.5), rel=1e-9), q


@pytest.mark.parametrize("args, needle", [
    (("--bump", "0.05", "--duration", "0.5", "--warmup", "0"), "ends before the bump"),
    (("--bump", "0.05", "--duration", "3", "--warmup", "2"), "would leave out the bump"),
    (("--bump", "0.05", "--bump-length", "0.001", "--duration", "3", "--warmup", "0"),
     "less than two steps"),
    (("--bump", "nan", "--duration", "3"), "must be a finite number"),
    (("--speed", "1e-6", "--duration", "1", "--warmup", "0"), "raise the speed or the step"),
])
def test_meaningless_vehicle_runs_are_refused(args, needle):
    out = run("vehicle", "half", *args)
    assert _one_line(out, 2, needle), out.stderr


def test_delay_is_bounded_before_allocation():
    v = vehicle.load("wang2024_half")
    with pytest.raises(IsdrefError, match="raise the speed"):
        vehicle.delay_samples(v, 1e-6, 1e-3)            # 2.6e9 samples: never allocated
    assert vehicle.delay_samples(v, 20.0, 1e-3)[1] == 131


def test_table2_with_one_seed_has_no_infinite_spread():
    res = table2.evaluate(seeds=1, duration=2.0, ablations=False)
    verdicts = [res[n]["verdict"][k] for n in table2.STRUCTURES for k in ("J1", "J2", "J3")]
    assert not any("inf" in v for v in verdicts)
    assert any("no spread to compare with: 1 seed(s)" in v for v in verdicts)


# --- topology stores --------------------------------------------------------------------------

def _topology(store):
    return run("topology", "--max-elements", "1", "--starts", "1", "--scheduler", "serial",
               "--bound-starts", "0", "--store", str(store))     # the store, not the limits


def test_a_named_pipe_is_refused_without_opening_it(tmp_path):
    fifo = tmp_path / "store"
    os.mkfifo(fifo)
    out = subprocess.run([sys.executable, "-m", "isdref.cli", "topology", "--max-elements",
                          "1", "--scheduler", "serial", "--store", str(fifo)],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "not an isdref topology store" in out.stderr


def _db(path, *statements):
    with sqlite3.connect(path) as db:
        for s in statements:
            db.execute(s)


@pytest.mark.parametrize("statements", [
    (),                                                            # a user's empty database
    ("CREATE TABLE isdref_topology (a TEXT)",),                      # a foreign table
    ("CREATE TABLE notes (x TEXT)",),
])
def test_a_database_isdref_did_not_write_is_refused_untouched(tmp_path, statements):
    store = tmp_path / "mine.sqlite"
    _db(store, "CREATE TABLE keep (x TEXT)" if not statements else statements[0],
        *statements[1:])
    if not statements:
        _db(store, "DROP TABLE keep")
    before = store.read_bytes()
    out = _topology(store)
    assert _one_line(out, 2, "not an isdref topology store"), out.stderr
    assert store.read_bytes() == before


@pytest.mark.parametrize("row", ["not json", "{}", "[1, 2]", '{"expression": "other"}'])
def test_a_corrupt_row_is_one_line(tmp_path, row):
    store = tmp_path / "s.sqlite"
    assert _topology(store).returncode == 0
    with sqlite3.connect(store) as db:
        db.execute("UPDATE isdref_topology SET row = ?", (row,))
    out = _topology(store)
    assert _one_line(out, 2, "not one isdref wrote"), out.stderr


def test_a_read_only_store_is_refused_untouched(tmp_path):
    # a store its owner marked read-only (no write bit: refused even for root, who may
    # write anyway) is one line, exit 2, and is left as it was
    store = tmp_path / "s.sqlite"
    assert _topology(store).returncode == 0
    before = store.read_bytes()
    store.chmod(0o444)
    out = _topology(store)
    assert _one_line(out, 2, "is read-only"), out.stderr
    assert store.read_bytes() == before


# --- parser, vehicle files, API ---------------------------------------------------------------

def test_deep_nesting_is_one_line():
    text = "(" * 500 + "k" + ")" * 500
    with pytest.raises(IsdrefError, match="nested more than 50 deep"):
        expr.parse(text)
    assert expr.format(expr.parse("(" * 50 + "k | c" + ")" * 50)) == "k | c"
    assert _one_line(run("linear", "--network", text), 2, "nested")


def test_deep_nesting_in_a_model_is_a_verdict_not_a_traceback(tmp_path):
    # inspect reads the network from the model's custom text with the same parser: the
    # model does not implement S4 (exit 1, inspect's verdict) and says why, no traceback
    model = (Path(__file__).resolve().parents[1] / "mjmodels" / "s4.xml").read_text()
    start = model.index('name="isdref_network" data="') + len('name="isdref_network" data="')
    end = model.index('"', start)
    bad = tmp_path / "deep.xml"
    bad.write_text(model[:start] + "(" * 500 + "k" + ")" * 500 + model[end:])
    out = run("inspect", str(bad))
    assert out.returncode == 1 and out.stderr == "", out.stderr
    assert "does NOT implement S4" in out.stdout and "nested more than 50 deep" in out.stdout


@pytest.mark.parametrize("text, needle", [
    (b"[v]\nkind = 'half'\nms = 6\xff40\n", "not a UTF-8 text file"),
])
def test_a_vehicle_file_that_is_not_text(tmp_path, text, needle):
    path = tmp_path / "car.toml"
    path.write_bytes(text)
    with pytest.raises(IsdrefError, match=needle):
        vehicle.load(str(path))


@pytest.mark.parametrize("value", ["true", '"640"'])
def test_a_vehicle_number_must_be_a_number(tmp_path, value):
    lines = ["[mine]", "kind = 'half'", f"ms = {value}", "Iy = 1081.6", "a = 1.3", "b = 1.3",
             "[mine.axles.front]", "mu = 45.0", "kt = 190000.0", "strut = 'S0'",
             "[mine.axles.rear]", "mu = 45.0", "kt = 190000.0", "strut = 'S0'"]
    path = tmp_path / "car.toml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(IsdrefError, match="ms must be a number"):
        vehicle.load(str(path))


@pytest.mark.parametrize("call, needle", [
    (lambda: isdref.linear_rms(["k", "c"]), "layout must be"),
    (lambda: isdref.linear_rms("S0", road="filtered"), "road must be an isdref.Road"),
    (lambda: isdref.simulate("S0", seeds=None, duration=0.1), "seeds must be"),
    (lambda: isdref.simulate("S0", seeds=[1.5], duration=0.1), "seeds must be"),
    (lambda: isdref.simulate("S0", seeds=[True], duration=0.1), "seeds must be"),
    (lambda: isdref.linear_rms("S0", {"k1": True}), "k1 must be a number, got True"),
    (lambda: isdref.linear_rms("S0", {"k1": "22000"}), "k1 must be a number"),
])
def test_api_misuse_is_an_isdref_error_not_a_coercion(call, needle):
    with pytest.raises(IsdrefError, match=needle):
        call()


# --- exact design -----------------------------------------------------------------------------

def test_a_design_optimum_that_never_settles_says_so():
    # c in [0, 1e-9]: the exact J1 1.2e6 m/s^2 is the stationary value of a car whose wheel
    # hop rings for ever (damping ratio 1.6e-13); before, reported feasible, no warning
    from isdref import design, linear
    res = design.optimize_h2("S0", ["c"], {"c": (0.0, 1e-9)})
    assert not res.stationary and res.min_damping_ratio < linear.STATIONARY_DAMPING
    out = run("optimize", "S0", "--objective", "h2", "--free", "c", "--bounds", "c=0:1e-9")
    assert out.returncode == 0 and "no finite simulation approaches it" in out.stderr
    assert design.optimize_h2("S0", ["c"]).stationary


def test_a_free_element_given_zero_is_still_designed():
    # b = 0 removes the inerter from the realized network; every start was derived from
    # that network, so "no stable design" (before). Now the design starts inside b's bounds
    # and reaches the optimum found from a positive start.
    from isdref import design
    a = design.optimize_h2("series", ["b"], values={"b": 0.0})
    b = design.optimize_h2("series", ["b"], values={"b": 1.0})
    assert a.params["b"] == pytest.approx(b.params["b"], rel=1e-6)
    assert a.J1 == pytest.approx(b.J1, rel=1e-9)


def test_mujoco_runs_a_strut_without_a_controlled_damper():
    # found by the CLI fuzz: the MuJoCo path read cmin from a strut that has none (KeyError)
    from isdref import engine, mjengine
    fast = engine.simulate("series", None, "passive", [0], 0.5)
    mj = mjengine.simulate("series", None, "passive", [0], 0.5)
    np.testing.assert_allclose(mj.J[0], fast.J[0], rtol=1e-9)   # the engines agree: 1e-9


def test_a_bump_run_names_the_bump_and_takes_no_random_road_options():
    # an audit of issue 23's surfaces: the output named the random road's Gq and printed
    # its linear reference beside the bump result, and --seeds was accepted and ignored
    out = run("vehicle", "half", "--bump", "0.05", "--duration", "3", "--warmup", "0", "--json")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["road"] == {"kind": "bump", "height": 0.05, "length": 5.0, "start_s": 1.0,
                           "speed": 20.0}
    assert res["linear_fixed_dampers"]["rms"] is None
    for extra in (("--seeds", "3"), ("--grade", "B"), ("--gq", "1e-5")):
        bad = run("vehicle", "half", "--bump", "0.05", "--duration", "3", "--warmup", "0", *extra)
        assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, extra
    text = run("vehicle", "half", "--bump", "0.05", "--duration", "3", "--warmup", "0").stdout
    assert "half-cosine bump of 0.05 m" in text and "1 run" in text and "Gq" not in text
