"""The one verdict rule and the Claim type, and every study's claims through them."""
import math

import pytest

from isdref import claims, figures, paper
from isdref.claims import Claim


def test_the_rule_is_every_some_none():
    assert claims.verdict({"a": True, "b": True}) == "reproduced"
    assert claims.verdict({"a": True, "b": False}) == "partly reproduced"
    assert claims.verdict({"a": False, "b": False}) == "not reproduced"
    assert claims.verdict({"a": math.nan < 1.0}) == "not reproduced"      # NaN never holds
    with pytest.raises(ValueError, match="at least one check"):
        claims.verdict({})


def test_a_claim_carries_its_checks_text_and_verdict():
    c = Claim("C2", {"S1 > S2": False, "S2 > S3": True}, {"S1": 1.0}, {"S1": 1.4}, "why",
              where="Table 2").to_dict()
    assert c["text"] == paper.claims()["C2"]["text"]
    assert c["verdict"] == "partly reproduced" and c["checks"] == {"S1 > S2": False,
                                                                    "S2 > S3": True}
    assert c["where"] == "Table 2" and "summary" not in c and "row_label" not in c


def test_c2_is_partly_reproduced_when_some_of_the_order_holds(table2_result):
    # the legend says 'not reproduced' means none holds: S2 > S3 > S4 holds, S1 > S2 not
    c2 = next(f for f in table2_result["analysis"]["findings"] if f["claim"] == "C2")
    order = c2["ours"]
    assert c2["checks"] == {f"{a} > {b}": order[a] > order[b]
                            for a, b in (("S1", "S2"), ("S2", "S3"), ("S3", "S4"))}
    assert c2["verdict"] == claims.verdict(c2["checks"]) == "partly reproduced"


def test_every_study_judges_by_the_one_rule(table2_result):
    found = list(table2_result["analysis"]["findings"])
    rows = [{"structure": "S0", "law": "passive", "jerk_rms": 100.0, "switches_per_s": 0.0}]
    rows += [{"structure": "S4", "law": k, "jerk_rms": j, "switches_per_s": 1.0}
             for k, j in zip(figures.LAWS, (90.0, 130.0, 500.0, 400.0, 568.0, 848.0))]
    found.append(figures.verdict_c7(rows))
    for c in found:
        assert c["checks"] and c["verdict"] == claims.verdict(c["checks"]), c["claim"]
        assert c["text"] == paper.claims()[c["claim"]]["text"]
    assert {c["claim"] for c in found} == {"C1", "C2", "C3", "C7"}
