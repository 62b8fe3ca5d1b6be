"""Where the gain comes from: each step from S0 to S4 + PDD on common roads."""
import pytest

from isdref import decomposition, engine, linear, montecarlo, quartercar, topology
from isdref.errors import IsdrefError
from isdref.road import Road

SEEDS, DURATION = 6, 30.0


@pytest.fixture(scope="module")
def search():
    return topology.run(topology.Settings(max_elements=1, starts=1, bound_starts=0), "linear",
                        "serial")


@pytest.fixture(scope="module")
def dec(search):
    return decomposition.run(search, seeds=SEEDS, duration=DURATION)


def test_rows_are_the_steps_in_order(dec):
    assert [r["key"] for r in dec.rows] == list(decomposition.ROWS[:-1])   # no PDD stage
    assert "PDD stage did not run" in dec.settings["optima"]
    for r in dec.rows:
        assert r["ci95"][0] < r["J1"] < r["ci95"][1]
        assert r["J1"] == pytest.approx(sum(r["ci95"]) / 2, rel=1e-12)
    assert dec.rows[0]["change_pct"] == 0.0 and dec.rows[0]["change_ci95_pct"] == [0.0, 0.0]


def test_changes_are_paired_seed_by_seed(dec):
    # an independent evaluation of two rows on the same seeds: the change is the mean of
    # the per-seed ratios (paired), not the ratio of the means, with Student's t interval
    seeds = list(range(SEEDS))
    s0 = engine.simulate("S0", None, "passive", seeds, DURATION).J[0][:, 0]
    s4 = engine.simulate("S4", None, "pdd", seeds, DURATION).J[0][:, 0]
    row = {r["key"]: r for r in dec.rows}["S4 + PDD"]
    d = 100 * (s4 / s0 - 1)
    mean, half = montecarlo.ci95(d)
    assert row["J1"] == s4.mean()
    assert row["change_pct"] == pytest.approx(d.mean(), rel=1e-12)
    assert row["change_ci95_pct"] == pytest.approx([mean - half, mean + half], rel=1e-12)
    assert abs(row["change_pct"] - 100 * (s4.mean() / s0.mean() - 1)) > 1e-6


def test_passive_rows_agree_with_the_exact_stationary_rms(dec, search):
    # the Monte Carlo mean of every passive row brackets (within 3 of its half-widths) the
    # exact J1 of the same car, and the re-tuned k1 | c is the search's own optimum
    for r in dec.rows:
        if r["law"] != "passive":
            assert r["exact_J1"] is None
            continue
        car = quartercar.build(r["expression"] if r["params"] else
                               ("S0" if r["key"] == "S0" else "S4"), r["params"] or None)
        assert r["exact_J1"] == pytest.approx(linear.stationary_rms(car, car.c, Road())["J1"],
                                              rel=1e-12)
        half = (r["ci95"][1] - r["ci95"][0]) / 2
        assert abs(r["J1"] - r["exact_J1"]) < 3 * half, r["key"]
    tuned = {r["key"]: r for r in dec.rows}["k1 | c re-tuned"]
    row = next(x for x in search["networks"] if x["stage"] == "linear" and x["elements"] == 0)
    assert tuned["exact_J1"] == pytest.approx(row["J1"], rel=1e-9)


def test_the_network_of_s4_does_nothing_and_the_sentence_says_so(dec):
    rows = {r["key"]: r for r in dec.rows}
    a, b = rows["S4 + PDD"]["J1"], rows["S4 + PDD without its network"]["J1"]
    assert abs(a / b - 1) < 1e-3                        # k4 = 5 N/m disconnects it
    text = decomposition.sentence(dec)
    assert f"its network changes J1 by {100 * (a / b - 1):+.2f} %" in text
    assert f"S4 + PDD {rows['S4 + PDD']['change_pct']:+.1f} %" in text
    frame = dec.to_frame()
    assert list(frame["step"]) == [r["label"] for r in dec.rows]
    assert "Where the gain comes from" in dec.to_text()


def test_one_seed_or_another_car_is_refused(search):
    with pytest.raises(IsdrefError, match="at least 2 seeds"):
        decomposition.run(search, seeds=1, duration=5.0)
    other = {**search, "settings": {**search["settings"], "vehicle": "smith_wang2004"}}
    with pytest.raises(IsdrefError, match="paper's S0 and S4"):
        decomposition.run(other, seeds=2, duration=5.0)
