"""Topology search: candidates, the exact stage against closed forms, the PDD stage,
Dask equals serial bit for bit, resume after a kill, bad options."""
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from isdref import cli, expr, networks, optimize, paper, topology
from isdref.errors import IsdrefError
from isdref.road import Road

# the absolute reading (eq. 23 as printed), in which the numbers below were measured and
# cross-checked; the default reading has its own test
SMALL = topology.Settings(max_elements=2, starts=2, bound_starts=2, reading="absolute")


@pytest.fixture(scope="module")
def serial():
    return topology.run(SMALL, scheduler="serial")


def _timeless(res):
    """A result without its timings (the only fields that may differ between runs)."""
    return [{k: v for k, v in r.items() if k != "seconds"} for r in res["networks"]]


def test_every_exact_row_says_whether_it_meets_eq23s_bound_on_j1(serial):
    # absolute reading: Jpass = 1.607 as printed; on this road the best strut of at most
    # two elements (k1 | c, 1.6215) is above it, so the column says "no" for every row
    assert serial["jpass"] == paper.eq23_limits("absolute")["J1"] == 1.607
    rows = [r for r in serial["networks"] if r["stage"] == "linear" and r["J1"] is not None]
    assert rows and all(r["meets_jpass"] == (r["J1"] <= 1.607) for r in rows)
    assert not any(r["meets_jpass"] for r in rows)
    # the default, relative reading: Jpass is S0's exact J1 on the same road, which every
    # feasible optimum beats (k1 | c re-tuned is one of them)
    rel = topology.Settings(max_elements=1, starts=1, bound_starts=0)
    assert rel.reading == paper.DEFAULT_READING == "relative"
    res = topology.run(rel, scheduler="serial")
    jpass = paper.eq23_limits("relative", res["s0_exact"])["J1"]
    assert res["jpass"] == jpass == pytest.approx(res["s0_exact"][0])   # S0's J1 itself
    # G/3 scaled by S0's exact J3 against the paper's S0 row (Table 2: 1150.3 N)
    assert res["limits"]["J3"] == pytest.approx(3650 / 3 * res["s0_exact"][2] / 1150.3,
                                                rel=1e-12)
    assert all(r["meets_jpass"] for r in res["networks"] if r["feasible"])


def test_candidates_drop_what_merges_with_k1_or_c():
    # n <= 2 minimal families: k, c, b (n = 1) and k+c, k+b, c+b, k|c, k|b, c|b (n = 2);
    # k, c and every parallel one with a bare k or c merge with k1 or c (a smaller strut).
    got = {c["network"] for c in topology.candidates(SMALL)}
    assert got == {"b1", "k2 + c2", "k2 + b1", "c2 + b1"}
    counts = {r["n"]: r["searched"] for r in topology.counts(SMALL, topology.candidates(SMALL))}
    assert counts == {1: 1, 2: 3}


def test_paper_networks_are_tagged_and_s4_is_s3s_family():
    cands = {c["paper"]: c for c in topology.candidates(topology.Settings(max_elements=4))
             if c["paper"]}
    assert cands["S1"]["network"] == "b1" and cands["S2"]["network"] == "k2 + b1"
    assert cands["S3"]["network"] == "k2 + (k3 | b1)"
    # S4's T = k4 + (k2 | (k3 + b)) has a 3-parameter family: its own row, marked
    s4 = cands["S4"]
    assert s4["expression"] == paper_expression("S4") and s4["equivalent_to"] == "k2 + (k3 | b1)"


def paper_expression(name):
    from isdref import registry
    return registry.get(name).expression


@pytest.mark.parametrize("k2,k3,k4,b", [(7424.0, 9778.0, 5.0, 3665.0), (1e3, 3e4, 2e4, 50.0)])
def test_s4_network_equals_s3_network_at_mapped_values(k2, k3, k4, b):
    # Closed form (by hand): k4 + (k2 | (k3 + b)) = k' + (k'' | b') with
    # 1/k' = 1/k4 + 1/(k2 + k3), b' = b ((k2 + k3) / k3)^2, k'' = k2 (k2 + k3) / k3.
    s4 = networks.series(networks.spring(k4), networks.parallel(
        networks.spring(k2), networks.series(networks.spring(k3), networks.inerter(b))))
    kk = k2 + k3
    s3 = networks.series(networks.spring(1 / (1 / k4 + 1 / kk)), networks.parallel(
        networks.spring(k2 * kk / k3), networks.inerter(b * (kk / k3) ** 2)))
    s = 1j * np.logspace(-2, 3, 40)
    t4, t3 = (np.array([_impedance(n, x) for x in s]) for n in (s4, s3))
    np.testing.assert_allclose(t4, t3, rtol=1e-12)       # round-off of the rational forms


def _impedance(net, s):
    num, den = networks.impedance(net)
    return np.polyval(num, s) / np.polyval(den, s)


def test_exact_stage_finds_the_closed_form_optimum_of_k_c():
    # Road velocity white noise, no constraints: J1 grows like sqrt(k) (closed_forms.md
    # A.3), so k1 goes to its lower bound 10 kN/m and c to k1 sqrt((ms + mu) / kt)
    # (Scheibe & Smith 2009); J1* = sqrt(q k sqrt(kt (ms + mu))) / ms.
    road = Road(kind="white-velocity", speed=25.0, gq=5e-5)
    s = topology.Settings(max_elements=1, starts=2, road=road, constrained=False)
    base = topology.linear_task(s, {"expression": "k1 | c", "network": "", "elements": 0,
                                    "counts": [0, 0, 0], "paper": "", "aliases": [],
                                    "equivalent_to": ""})
    v = paper.vehicle()
    k, M = 1e4, v["ms"] + v["mu"]
    q = (2 * math.pi * 0.1) ** 2 * 5e-5 * 25.0            # g^2 = (2 pi n0)^2 Gq u
    assert base["params"]["k1"] == pytest.approx(k, rel=1e-9)
    assert base["params"]["c"] == pytest.approx(k * math.sqrt(M / v["kt"]), rel=1e-6)
    assert base["J1"] == pytest.approx(math.sqrt(q * k * math.sqrt(v["kt"] * M)) / v["ms"],
                                       rel=1e-9)


def test_linear_stage_ranks_and_judges(serial):
    rows = [r for r in serial["networks"] if r["stage"] == "linear"]
    assert len(rows) == 5 and serial["counts"][1]["searched"] == 3
    lim = serial["limits"]
    for r in rows:                        # each row is what its parameters give, exactly
        from isdref import linear, quartercar
        car = quartercar.build(r["expression"], r["params"])
        J = linear.stationary_rms(car, car.c, Road())
        assert [J["J1"], J["J2"], J["J3"]] == pytest.approx([r["J1"], r["J2"], r["J3"]],
                                                            rel=1e-10)
        assert r["feasible"] == (r["J2"] <= lim["J2"] * (1 + 1e-6)
                                 and r["J3"] <= lim["J3"] * (1 + 1e-6))
    assert [r["J1"] for r in rows if r["feasible"]] == sorted(r["J1"] for r in rows
                                                              if r["feasible"])
    # the series damper-inerter beats k1 | c; an inerter alone in parallel cannot (the
    # optimum drives b to its lower bound, 4 g): the paper's constraints bind J3
    best = serial["best"]["linear"]
    assert best["network"] == "c2 + b1" and "J3 <= 1216.7" in best["active"]
    base = next(r for r in rows if r["elements"] == 0)
    s1 = next(r for r in rows if r["paper"] == "S1")
    assert best["J1"] < base["J1"] * (1 - 5e-3)
    assert s1["J1"] >= base["J1"] * (1 - 1e-9) and s1["params"]["b1"] < 0.01
    v = serial["verdict"]["linear"]
    assert v["best_vs_baseline_pct"] == pytest.approx(100 * (best["J1"] / base["J1"] - 1))
    assert v["best_vs_S0_pct"] == pytest.approx(100 * (best["J1"] / serial["s0_exact"][0] - 1))


def test_no_searched_network_beats_the_passive_limit_of_its_size(serial):
    """Every feasible row with at most N elements in T (so at most N springs and
    inerters) lies at or above the degree-N limit, and each gap is that row's distance."""
    rows = [r for r in serial["networks"] if r["stage"] == "linear" and r["feasible"]]
    limits = serial["bounds"]
    assert [b["N"] for b in limits] == [1, 2]
    assert limits[1]["bound"] <= limits[0]["bound"]
    for b in limits:
        mine = [r for r in rows if r["elements"] <= b["N"]]
        assert all(r["J1"] >= b["bound"] * (1 - 1e-9) for r in mine)
        best = min(mine, key=lambda r: r["J1"])
        assert b["best"] == best["expression"]
        assert b["gap_percent"] == pytest.approx(100 * (best["J1"] / b["bound"] - 1))
        assert b["J3"] <= serial["limits"]["J3"] * (1 + 1e-9)
    # the limit of degree 1 is the Maxwell strut k2 + c2 with k2 ~ 5.7e5 N/m, outside the
    # search's 10 kN/m spring bound: so the bound sits below every searched network
    assert limits[0]["bound"] == pytest.approx(1.6012726, rel=1e-6)
    assert limits[0]["realization"]["strut"] == "k1 | (k2 + c2)"
    assert limits[0]["realization"]["J"]["J1"] == pytest.approx(limits[0]["bound"], rel=1e-8)
    assert any("passive limit N <= 2" in line for line in topology.format_text(serial))


def test_the_literatures_setting_reproduces_smith_and_wangs_optima():
    """Smith & Wang's car on road velocity white noise, static stiffness fixed at 60 kN/m,
    J1 alone: the search's k1 | c, k1 | c | b1 and k1 | c | (c2 + b1) are the optima of
    the registered conventional, parallel and series layouts (isdref.design on their own
    expressions), and the series strut is the passive limit of one spring or inerter."""
    from isdref import design, registry, standard
    road, k = standard.case_road(), 6e4
    s = topology.Settings(max_elements=2, starts=2, vehicle="smith_wang2004", road=road,
                          constrained=False, k1_bounds=(k, k), bound_starts=2)
    res = topology.run(s, scheduler="serial")
    rows = {r["expression"]: r for r in res["networks"]}
    for layout, strut in (("conventional", "k1 | c"), ("parallel", "k1 | c | b1"),
                          ("series", "k1 | c | (c2 + b1)")):
        lay = registry.get(layout)
        want = design.optimize_h2(lay, [n for n in lay.elements if n != "k"], road=road,
                                  values={"k": k}, starts=2, seed=0, gtol=1e-9).J1
        assert rows[strut]["J1"] == pytest.approx(want, rel=1e-5), layout
        assert rows[strut]["params"]["k1"] == k
    assert res["bounds"][0]["bound"] == pytest.approx(rows["k1 | c | (c2 + b1)"]["J1"], rel=1e-5)
    assert res["car"]["vehicle"] == "smith_wang2004" and res["limits"] == {}
    assert "vs S0" not in res["verdict"]["answer"]
    text = "\n".join(topology.format_text(res))
    assert "smith_wang2004" in text and "white noise" in text and "[60000, 60000]" in text
    with pytest.raises(IsdrefError, match="apply only to stage linear"):
        topology.run(s, stage="pdd", scheduler="serial")


def test_front_is_the_non_dominated_set(serial):
    # every feasible row off the front is beaten by a front row by more than the bounds'
    # precision (1e-6) in J1 or J3 and no worse in the other, or ties one; no front row
    # beats another
    rows = {r["expression"]: r for r in serial["networks"] if r["feasible"]}
    front = serial["front"]
    eps = 1e-6

    def beats(o, r):
        return (o["J1"] <= r["J1"] * (1 + eps) and o["J3"] <= r["J3"] * (1 + eps)
                and (o["J1"] < r["J1"] * (1 - eps) or o["J3"] < r["J3"] * (1 - eps)))

    def ties(o, r):
        return all(abs(o[k] / r[k] - 1) <= eps for k in ("J1", "J3"))
    assert front and len(set(front)) == len(front)
    for e, r in rows.items():
        if e not in front:
            assert any(beats(rows[f], r) or ties(rows[f], r) for f in front), e
    assert not any(beats(rows[a], rows[b]) for a in front for b in front)


def test_dask_localcluster_equals_serial_bit_for_bit(serial):
    res = topology.run(SMALL, scheduler=None, workers=2)
    assert _timeless(res) == _timeless(serial)


_KILLED_AT_ROW = ("import os, signal, sys\n"
                  "from isdref import topology\n"
                  "from isdref.cli import main\n"
                  "put, n = topology.Store.put, []\n"
                  "def put_then_die(self, *args):\n"
                  "    put(self, *args)\n"
                  "    n.append(1)\n"
                  "    if len(n) == int(os.environ['KILL_AT_ROW']):\n"
                  "        os.kill(os.getpid(), signal.SIGKILL)\n"
                  "topology.Store.put = put_then_die\n"
                  "sys.exit(main())\n")


@pytest.mark.parametrize("kill_at", [1, 2, 4])
def test_store_resumes_after_a_kill(tmp_path, serial, kill_at):
    # kill -9 at a deterministic point: the process kills itself right after the store
    # committed its kill_at-th row, so the verdict does not depend on the machine's speed
    store = tmp_path / "search.sqlite"
    args = ["topology", "--max-elements", "2", "--starts", "2", "--scheduler", "serial",
            "--bound-starts", "0", "--store", str(store), "--json",
            "--reading", "absolute"]                        # SMALL's; limits: tested above
    proc = subprocess.run([sys.executable, "-c", _KILLED_AT_ROW, *args], capture_output=True,
                          text=True, env=dict(os.environ, KILL_AT_ROW=str(kill_at)))
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert _rows(store) == kill_at
    out = subprocess.run([sys.executable, "-m", "isdref.cli", *args], capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["resumed"]["linear"] == kill_at
    assert _timeless(res) == json.loads(json.dumps(_timeless(serial)))


def test_an_unreachable_scheduler_fails_within_the_connect_timeout(monkeypatch):
    # fails fast by the project's own setting, not by a wall clock: the client is asked
    # to give up after SCHEDULER_TIMEOUT_S, and its failure is one IsdrefError
    import distributed
    asked = {}

    def client(address, timeout=None):
        asked.update(address=address, timeout=timeout)
        raise OSError("Timed out trying to connect")

    monkeypatch.setattr(distributed, "Client", client)
    with pytest.raises(IsdrefError, match="cannot reach the Dask scheduler"):
        with topology.client("tcp://127.0.0.1:9"):
            pass
    assert asked == {"address": "tcp://127.0.0.1:9", "timeout": "5s"}
    assert 0 < topology.SCHEDULER_TIMEOUT_S <= 10


def _rows(path):
    if not os.path.exists(path):
        return 0
    try:
        with sqlite3.connect(path) as db:
            return db.execute("SELECT count(*) FROM isdref_topology").fetchone()[0]
    except sqlite3.Error:
        return 0


def test_store_refuses_a_file_it_did_not_write(tmp_path, capsys):
    other = tmp_path / "notes.txt"
    other.write_text("keep me")
    assert cli.main(["topology", "--max-elements", "1", "--store", str(other),
                     "--scheduler", "serial"]) == 2
    assert "not an isdref topology store" in capsys.readouterr().err
    assert other.read_text() == "keep me"


@pytest.mark.parametrize("argv,message", [
    (["--max-elements", "0"], "between 1 and 6"),
    (["--max-elements", "7"], "only with --force"),
    (["--scheduler", "tcp://127.0.0.1:9"], "cannot reach the Dask scheduler"),
    (["--max-inerters", "-1"], "must be >= 0"),
])
def test_bad_options_give_one_line_and_exit_2(argv, message):
    out = subprocess.run([sys.executable, "-c",
                          "import sys; from isdref.cli import main; sys.exit(main())",
                          "topology", "--max-elements", "1", *argv],
                         capture_output=True, text=True)
    assert out.returncode == 2 and message in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def test_pdd_stage_improves_on_its_start_and_carries_table2():
    s = topology.Settings(max_elements=1, starts=2, top=1, budget=60, seeds=(0,),
                          duration=10.0, band_seeds=2)
    res = topology.run(s, "pdd", scheduler="serial")
    pdd = {r["expression"]: r for r in res["networks"] if r["stage"] == "pdd"}
    assert set(pdd) == {"k1 | c | b1", "S1 (Table 2)"}
    lin = next(r for r in res["networks"] if r["stage"] == "linear" and r["paper"] == "S1")
    problem = topology._problem(s, "k1 | c | b1")
    start = np.clip([lin["params"].get(n, lin["params"]["c"]) for n in problem.names],
                    problem.lower, problem.upper)
    best = np.array([pdd["k1 | c | b1"]["params"][n] for n in problem.names])
    # PIO keeps its start in the first population (x0), so its optimum is no worse
    assert problem.penalized(best[None])[0] <= problem.penalized(start[None])[0] * (1 + 1e-12)
    t2 = optimize.DesignProblem("S1", (0,), 10.0, 1e-3, "constraint_line", "absolute")
    J = t2.evaluate(t2.paper_point()[None])[0]
    assert [pdd["S1 (Table 2)"][k] for k in ("J1", "J2", "J3")] == pytest.approx(J, rel=1e-12)
    band = pdd["k1 | c | b1"]["band"]["J1"]
    assert band["band"][0] <= band["mean"] <= band["band"][1]
    assert res["crosscheck"] and res["crosscheck"][0]["pass"]
    assert res["paper"]["S1"]["pdd"]["table2"]["J1"] == pdd["S1 (Table 2)"]["J1"]


def test_a_network_without_a_usable_design_is_a_row_that_says_why(serial):
    # In b1 + ((k2 + b2) | (c2 + b3)) no spring holds the junctions' common position to the
    # masses: a zero mode next to 60 rad/s, which the spread guard refuses at every start.
    # The search records the cause and ranks the row last instead of stopping.
    cand = {"expression": "k1 | c | (b1 + ((k2 + b2) | (c2 + b3)))",
            "network": "b1 + ((k2 + b2) | (c2 + b3))", "elements": 5, "counts": [1, 1, 3],
            "paper": "", "aliases": [], "equivalent_to": ""}
    row = topology.linear_task(topology.Settings(max_elements=5, starts=1), cand)
    assert row["J1"] is None and not row["feasible"] and "modes span" in row["error"]
    ranked = topology._rank([row, *serial["networks"]])
    assert ranked[-1] is row
    # a network that contains it (remove b4) inherits no start from it
    bigger = {**cand, "network": "b1 + ((k2 + b2) | (c2 + b3) | b4)",
              "expression": "k1 | c | (b1 + ((k2 + b2) | (c2 + b3) | b4))", "elements": 6}
    assert topology.inherited_starts(bigger, {topology._family_key(row): row}) == []
    assert any("no usable design" in line for line in topology.format_text(
        {**serial, "networks": [row]}))


def test_a_failed_run_leaves_no_store_it_created(tmp_path, capsys):
    store = tmp_path / "new.sqlite"
    assert cli.main(["topology", "--max-elements", "1", "--store", str(store),
                     "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "cannot reach" in capsys.readouterr().err and not store.exists()


def test_ctrl_c_during_a_local_cluster_run_is_one_line(tmp_path):
    # Ctrl-C reaches the whole process group: the workers now ignore it (they inherit
    # SIGINT ignored) and the parent shuts the cluster down (before: 33 lines of worker
    # tracebacks before "interrupted"). The signal is sent once the store holds a row, a
    # point where the cluster is certainly up.
    store = tmp_path / "s.sqlite"
    proc = subprocess.Popen([sys.executable, "-m", "isdref.cli", "topology", "--max-elements",
                             "3", "--workers", "2", "--store", str(store), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    while _rows(store) < 1:
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate()
    assert proc.returncode == 130
    assert err.strip().splitlines() == ["isdref: interrupted"]


def test_a_row_that_did_not_converge_says_why():
    """An unconverged row that ends on a smaller network's optimum (an element at its
    floor) says so; one that does not, says its KKT residual stayed high; a converged row
    says nothing."""
    small = {"stage": "linear", "expression": "k1 | c | (k2 + c2)", "effective":
             "k1 | c | (k2 + c2)", "J1": 1.6110286598, "converged": True, "error": ""}
    floor = {"stage": "linear", "expression": "k1 | c | (k2 + (k3 | c2))",
             "effective": "k1 | c | (k2 + c2)", "J1": 1.6110287420, "converged": False,
             "error": ""}
    stuck = {**floor, "effective": "k1 | c | (k2 + (k3 | c2))", "J1": 1.62}
    rows = [small, floor, stuck]
    assert topology.convergence(small, rows) == ""
    assert "ends on the optimum of k1 | c | (k2 + c2)" in topology.convergence(floor, rows)
    assert "KKT residual" in topology.convergence(stuck, rows)


# --- exact under element bounds ----------------------------------------------------------------

def _bounded_row(expression, network, params, aliases=()):
    return {"expression": expression, "network": network, "elements": len(params) - 2,
            "counts": [0, 0, 0], "paper": "", "aliases": list(aliases), "equivalent_to": "",
            "params": params, "J1": 1.6, "error": ""}


def test_an_optimum_on_a_bound_asks_for_a_parallel_copy_and_its_family():
    s = topology.Settings(max_elements=3, starts=1, bound_starts=0)
    row = _bounded_row("k1 | c | (k2 + c2)", "k2 + c2",
                       {"k1": 1e4, "c": 900.0, "k2": 1e4, "c2": 1200.0},
                       aliases=["c2 + k2 + k3"])            # a stand-in member of its family
    assert topology.on_bound(s, row) == ["k2"]
    seen = set()
    found = topology.widened(s, [row], seen)
    by_network = {c["network"]: (c, start) for c, start in found}
    copy, start = by_network["c2 + (k2 | k3)"]
    assert copy["expression"] == "k1 | c | (c2 + (k2 | k3))" and copy["elements"] == 3
    assert start["k2"] == 1e4 and start["k3"] <= 1e-6 * 1e4 * 1.01      # the copy at its floor
    assert "k2 rests on its upper bound" in copy["because"]
    assert by_network["c2 + k2 + k3"][1] is None                         # a family member
    assert topology.widened(s, [row], seen) == []                         # each network once
    full = topology.Settings(max_elements=2, starts=1, bound_starts=0)   # no room for a copy
    assert [c["network"] for c, _ in topology.widened(full, [row], set())] == ["c2 + k2 + k3"]
    interior = _bounded_row("k1 | c | (k2 + c2)", "k2 + c2",
                            {"k1": 1.2e4, "c": 900.0, "k2": 0.9e4, "c2": 1200.0}, ["c2 + k2 + k3"])
    assert topology.on_bound(s, interior) == [] and topology.widened(s, [interior], set()) == []
    fixed = topology.Settings(max_elements=3, starts=1, bound_starts=0, k1_bounds=(25e3, 25e3))
    stiff = _bounded_row("k1 | c", "", {"k1": 25e3, "c": 900.0})
    assert topology.on_bound(fixed, stiff) == []                         # a fixed k1 is no bound
    assert [c["network"] for c, _ in topology.widened(s, [{**stiff, "params": {
        "k1": 25e3, "c": 900.0}}], set())] == ["k2"]                     # a spring beside k1


def test_the_search_is_exact_under_element_bounds():
    """The issue's two networks: k1 | c | (k2 + (c2 | b1)) reaches 1.604916, and two parallel
    springs beside c2 reach 1.607619 where the search's k1 | c | (k2 + c2) has its one
    spring on the 10 kN/m bound (1.611029); all under the absolute reading, in which the
    issue measured them."""
    s = topology.Settings(max_elements=3, bound_starts=0, reading="absolute")
    def task(network, counts, inherited=()):
        cand = {"expression": topology.strut(network, expr.parse(network)), "network": network,
                "elements": sum(counts), "counts": counts, "paper": "", "aliases": [],
                "equivalent_to": ""}
        return cand, topology.linear_task(s, cand, inherited)

    base = topology.linear_task(s, {"expression": "k1 | c", "network": "", "elements": 0,
                                    "counts": [0, 0, 0], "paper": "", "aliases": [],
                                    "equivalent_to": ""})
    _, maxwell = task("k2 + c2", [1, 1, 0])
    _, inerter = task("k2 + b1", [1, 0, 1])
    finished = {None: base, **{topology._family_key(r): r for r in (maxwell, inerter)}}
    cand = task("k2 + (c2 | b1)", [1, 1, 1])[0]          # its starts, as the search hands them on
    row = topology.linear_task(s, cand, topology.inherited_starts(cand, finished))
    assert row["expression"] == "k1 | c | (k2 + (c2 | b1))"
    assert row["J1"] <= 1.604916 * (1 + 1e-6)
    assert maxwell["J1"] == pytest.approx(1.611029, rel=1e-6)
    assert topology.on_bound(s, maxwell) == ["k2"]
    (pair, start), = topology.widened(s, [maxwell], set())
    row = topology.linear_task(s, pair, [start])
    assert row["J1"] <= 1.607619 * (1 + 1e-6) and row["feasible"] and row["converged"]
    assert row["expression"] == "k1 | c | (c2 + (k2 | k3))"
    assert row["params"]["k2"] + row["params"]["k3"] > 1.5e4         # beyond one spring's bound


def test_a_bounded_optimum_asks_for_the_networks_with_a_redundant_parameter_too():
    s = topology.Settings(max_elements=4, starts=1, bound_starts=0)
    row = _bounded_row("k1 | c | (k2 + (k3 | c2))", "k2 + (k3 | c2)",
                       {"k1": 1e4, "c": 900.0, "k2": 1e4, "k3": 5e3, "c2": 1200.0})
    found = {c["network"]: c for c, _ in topology.widened(s, [row], set())}
    assert "k2 + (k3 | (k4 + c2))" in found                   # = k2 + (k3 | c2) at all s
    assert "one parameter too many" in found["k2 + (k3 | (k4 + c2))"]["because"]
    interior = {**row, "params": {**row["params"], "k2": 5e3}}
    assert topology.widened(s, [interior], set()) == []


def test_a_store_never_resumes_rows_that_other_code_computed(tmp_path, monkeypatch):
    # the store's key holds a digest of isdref's sources and parameter files: rows that
    # another build wrote (whose fields or numbers may differ) are searched again
    s = topology.Settings(max_elements=1, starts=1, bound_starts=0, reading="absolute")
    key = s.key("linear")
    store = topology.Store(tmp_path / "search.sqlite")
    store.put(key, "linear", {"expression": "k2", "J1": 1.5})
    assert "k2" in store.done(key, "linear")
    store.close()
    monkeypatch.setattr(topology, "code_digest", lambda: "another build")
    other = s.key("linear")
    assert other != key
    store = topology.Store(tmp_path / "search.sqlite")
    assert store.done(other, "linear") == {}
    store.close()
    monkeypatch.undo()
    assert len(topology.code_digest()) == 16 and s.key("linear") == key
