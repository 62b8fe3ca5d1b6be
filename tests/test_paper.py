"""The paper's data files against DIGEST.md's tables."""
import math
import re
from pathlib import Path

import pytest

from isdref import paper

DIGEST = Path(__file__).resolve().parents[2] / "shared" / "paper" / "DIGEST.md"

# Table 2 as transcribed independently from DIGEST section 7 (k1, k2, k3, k4, b, cmax, cmin).
TABLE2 = {
    "S0": ({"k1": 22000, "c": 1000}, 1.607, 0.01691, 1150.3),
    "S1": ({"k1": 15160, "b": 16, "cmax": 9293, "cmin": 1025}, 1.4247, 0.0139, 1216.7),
    "S2": ({"k1": 15337, "k2": 2544, "b": 5, "cmax": 9617, "cmin": 750}, 1.3883, 0.0152, 1216.7),
    "S3": ({"k1": 15128, "k2": 9814, "k3": 2122, "b": 1936, "cmax": 9817, "cmin": 777},
           1.2986, 0.0163, 1216.7),
    "S4": ({"k1": 15011, "k2": 7424, "k3": 9778, "k4": 5, "b": 3665, "cmax": 9961, "cmin": 788},
           1.2359, 0.0158, 1216.7),
}


@pytest.mark.parametrize("name", TABLE2)
def test_table2_matches_transcription(name):
    params, j1, j2, j3 = TABLE2[name]
    row = paper.table2()[name]
    assert row["params"] == params
    assert (row["J1"], row["J2"], row["J3"]) == (j1, j2, j3)


def test_table1_values():
    t = paper.table1()
    expected = {"ms": 320, "mu": 45, "k1": 22000, "c": 1000, "kt": 190000, "speed": 20,
                "gq": 2.56e-4, "static_load": 3650, "fd": 0.08}
    assert {k: t[k]["value"] for k in expected} == expected
    assert all(t[k]["provenance"] in ("paper", "derived", "interpretation") for k in t)
    # G = (ms + mu) g with g = 10 (derived entry)
    assert (t["ms"]["value"] + t["mu"]["value"]) * t["g"]["value"] == t["static_load"]["value"]


def test_constraints_and_bounds():
    c = paper.constraints()
    assert c["J1_max"]["value"] == 1.607
    assert math.isclose(c["J2_max"]["value"], 0.08 / 3, rel_tol=1e-15)
    assert math.isclose(c["J3_max"]["value"], 3650 / 3, rel_tol=1e-15)
    assert paper.bounds()["k1"] == (10000.0, 25000.0)
    assert paper.bounds("prose")["k1"] == (15000.0, 25000.0)
    assert paper.bounds()["b"] == (0.0, 4000.0)


def test_claims_present():
    assert sorted(paper.claims()) == [f"C{i}" for i in range(1, 8)]
    assert paper.claims()["C1"]["J1_change_pct"] == -23.1


def _digest_table2():
    rows = {}
    for line in DIGEST.read_text().splitlines():
        m = re.match(r"\|\s*(S[0-4])\s*\|(.*)\|(.*)\|(.*)\|(.*)\|\s*$", line)
        if not m or "=" not in m.group(2):
            continue
        # DIGEST writes S0's passive damper as C; isdref names it c
        params = {k.replace("C", "c"): float(v) for k, v in re.findall(r"(\w+)\s*=\s*([\d.]+)", m.group(2))}
        nums = [float(re.match(r"\s*([\d.]+)", g).group(1)) for g in m.groups()[2:]]
        rows[m.group(1)] = (params, *nums)
    return rows


@pytest.mark.skipif(not DIGEST.exists(), reason="shared/paper/DIGEST.md not beside the repo")
def test_table2_matches_digest_file():
    rows = _digest_table2()
    assert sorted(rows) == list(TABLE2)
    for name, (params, j1, j2, j3) in rows.items():
        row = paper.table2()[name]
        assert row["params"] == params
        assert (row["J1"], row["J2"], row["J3"]) == (j1, j2, j3)


def test_one_reading_of_eq23_is_the_default_of_every_study_and_command():
    """One problem definition: the exact design, the topology search, the passive limit,
    the PDD design problem, the tuned controller comparison and every command that reads
    eq. 23 default to paper.DEFAULT_READING; the report's stages take those defaults."""
    import inspect

    from isdref import cli, design, nonlinear, optimize, passivebound, topology
    assert paper.DEFAULT_READING in paper.READINGS
    default = paper.DEFAULT_READING
    assert topology.Settings().reading == default
    assert optimize.DesignProblem("S4", seeds=(0,), duration=1.0).reading == default
    for fn in (design.optimize_h2, passivebound.default_problem):
        assert inspect.signature(fn).parameters["reading"].default == default, fn
    assert inspect.signature(nonlinear.tuned_study).parameters["reading"].default is None
    parser = cli.make_parser()
    for argv in (["optimize", "S4"], ["topology"], ["bound"]):
        assert cli._reading(parser.parse_args(argv)) == default, argv
    # the relative reading scales by S0 on the problem's own car and road: the Smith & Wang
    # car's S0 (947.8 N of tire load here), not the paper's (1294.4 N)
    from isdref import linear
    from isdref.road import Road
    road = Road(grade="C", speed=25.0)
    s = topology.Settings(vehicle="smith_wang2004", road=road)
    j3 = linear.s0_exact(road, "smith_wang2004")[2]
    assert s.limits()["J3"] == pytest.approx(3650 / 3 * j3 / 1150.3, rel=1e-12)
    assert passivebound.default_problem("smith_wang2004", road).limits == s.limits()
    # a reading with nothing to read is refused, and the old flag is gone
    for argv in (["optimize", "--network", "k1 | c", "--free", "c", "--reading", "absolute"],
                 ["optimize", "S4", "--tire-constraint", "absolute"],
                 ["bound", "--constraints", "none", "--reading", "absolute"],
                 ["topology", "--constraints", "none", "--reading", "relative"]):
        assert cli.main(argv) == 2, argv
