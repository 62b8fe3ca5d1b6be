"""Table 2 regression pinned against the golden file.

Regenerate the golden file (after a deliberate change of the model) with
    .venv/bin/isdref table2 --seeds 8 --duration 50 --json > validation/golden/table2.json
"""
import json
from pathlib import Path

import pytest


GOLDEN = Path(__file__).resolve().parents[1] / "validation" / "golden" / "table2.json"


@pytest.fixture(scope="module")
def result(table2_result):
    return table2_result


@pytest.fixture(scope="module")
def golden():
    return json.loads(GOLDEN.read_text())


@pytest.mark.parametrize("name", ["S0", "S1", "S2", "S3", "S4"])
def test_computed_values_match_golden(result, golden, name):
    # deterministic runs (fixed seeds); 1e-9 relative allows only for a different
    # BLAS/compiler rounding, not for any change of the model
    for k in ("J1", "J2", "J3"):
        assert result[name]["computed"][k] == pytest.approx(golden[name]["computed"][k], rel=1e-9)
        assert result[name]["paper"][k] == golden[name]["paper"][k]
    assert result[name]["verdict"] == golden[name]["verdict"]


def test_findings_match_golden(result, golden):
    ours = {f["claim"]: f["verdict"] for f in result["analysis"]["findings"]}
    assert ours == {f["claim"]: f["verdict"] for f in golden["analysis"]["findings"]}
    assert ours == {"C1": "partly reproduced", "C2": "partly reproduced", "C3": "not reproduced"}


def test_s0_exact_row(result):
    s0 = result["analysis"]["s0_exact"]
    assert s0["J1"]["exact"] == pytest.approx(1.8692328522976, rel=1e-10)
    # the paper's row is a plausible single-run value only for runs of ~10 s or less
    assert 5 < s0["J1"]["longest_plausible_run_s"] < 20


def test_s4_network_does_not_matter(result):
    # k4 = 5 N/m: removing S4's network moves J1 by less than 0.1 %
    assert abs(result["analysis"]["ablations"]["S4"]["network removed"]["change_pct"]) < 0.1


def test_every_mean_has_its_confidence_interval(result):
    # the 95 % interval of a mean is Student's t over the seeds (scipy's own interval as
    # the reference), much narrower than the 5-95 % band of single runs; the changes vs
    # S0 have theirs, paired seed by seed
    import numpy as np
    from scipy import stats
    for name in ("S0", "S1", "S2", "S3", "S4"):
        for k in ("J1", "J2", "J3"):
            c = result[name]["cells"][k]
            x = np.array(c["samples"])
            want = stats.t.interval(0.95, x.size - 1, loc=x.mean(), scale=stats.sem(x))
            assert c["ci95"] == pytest.approx(list(want), rel=1e-12)
            assert c["band"][0] < c["ci95"][0] < c["ci95"][1] < c["band"][1]
    d = 100 * (np.array(result["S4"]["cells"]["J1"]["samples"])
               / np.array(result["S0"]["cells"]["J1"]["samples"]) - 1)
    want = stats.t.interval(0.95, d.size - 1, loc=d.mean(), scale=stats.sem(d))
    assert result["analysis"]["changes_vs_s0"]["S4"]["J1"]["ci95_pct"] == pytest.approx(
        list(want), rel=1e-10)


def test_c3_is_judged_against_eq23_under_the_default_reading(result):
    # the one reading of eq. 23: G/3 scaled by S0's J3 on the same roads over the paper's
    # S0 row (1150.3 N), computed here from the rows, not from paper.eq23_limits
    c3 = next(f for f in result["analysis"]["findings"] if f["claim"] == "C3")
    bound = 3650 / 3 * result["S0"]["computed"]["J3"] / 1150.3
    assert c3["bound"]["reading"] == "relative" and c3["bound"]["printed"] == pytest.approx(3650 / 3)
    assert c3["bound"]["J3"] == pytest.approx(bound, rel=1e-12)
    for name, j3 in c3["ours"].items():
        assert c3["checks"][f"{name} on the bound"] == (abs(j3 / bound - 1) < 0.01)
    assert f"{bound:.1f} N (relative reading" in c3["explanation"]
