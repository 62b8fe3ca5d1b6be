"""Figures fit to read: no overlapping labels, no empty bands, units on every axis, one
palette, and one caption (the report's, below the figure)."""
import copy
import itertools
import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.colors as mcolors  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from isdref import engine, figures, linear, paper, report  # noqa: E402
from isdref.errors import IsdrefError  # noqa: E402


@pytest.fixture(scope="module")
def d4():
    return figures.fig4_data(n_cmax=6, n_cmin=4, seeds=1, duration=2.0)


@pytest.fixture(scope="module")
def figs(d4):
    ds = figures.spectra_data(seeds=1, duration=20.0, nperseg=2048)
    out = report._figures(d4, ds)
    for fig in out.values():
        fig.canvas.draw()
    return out


def _overlap(a, b):
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _drawn_texts(fig):
    """Every text a figure draws: tick labels inside their axis's view, axis labels,
    titles, annotations, legend entries and figure texts, with their boxes in pixels."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    out = []

    def add(t):
        if t.get_visible() and t.get_text().strip():
            out.append((t.get_text(), t.get_window_extent(r)))
    for ax in fig.axes:
        for axis, lim in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
            lo, hi = min(lim), max(lim)
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if lo - 1e-9 * (hi - lo) <= tick.get_loc() <= hi + 1e-9 * (hi - lo):
                    add(tick.label1)
                    add(tick.label2)
            add(axis.label)
        for t in (ax.title, ax._left_title, ax._right_title, *ax.texts):
            add(t)
        if ax.get_legend() is not None:
            for t in ax.get_legend().get_texts():
                add(t)
    for t in fig.texts:
        add(t)
    return out


@pytest.fixture(scope="module")
def smoke_results(smoke_report):
    return json.loads((smoke_report / "results.json").read_text())


@pytest.fixture
def study_figures():
    """report._study_figures, its figures closed after the test (pyplot keeps them open)."""
    import matplotlib.pyplot as plt
    made = []

    def draw(res):
        figs = report._study_figures(res)
        made.extend(figs.values())
        return figs
    yield draw
    for fig in made:
        plt.close(fig)


def _assert_no_overlap(figs, least=20):
    for name, fig in figs.items():
        texts = _drawn_texts(fig)
        assert len(texts) >= least, name
        for (ta, a), (tb, b) in itertools.combinations(texts, 2):
            shrunk = a.x0 < b.x1 - 0.5 and b.x0 < a.x1 - 0.5 and a.y0 < b.y1 - 0.5 \
                and b.y0 < a.y1 - 0.5
            assert not shrunk, (name, ta, tb)


def test_no_two_drawn_labels_overlap(figs):
    """Every pair of texts the report's figures draw, half a pixel of touching allowed
    (planted: Fig. 5 drawn 1.5 inches tall puts its gain panel's tick labels on each
    other)."""
    _assert_no_overlap(figs)


def test_no_two_labels_overlap_in_the_studies_figures(smoke_results, study_figures):
    # standard layouts, full vehicle, topology and trade-off, drawn from a report's results
    # (planted: the full car's long y labels ran into its title)
    figs = study_figures(smoke_results)
    figs.pop("topology_best")                       # schematics: tested with the others
    _assert_no_overlap(figs)


def test_structures_that_share_an_optimum_share_one_label(smoke_results, study_figures):
    # in the quick profile S1-S3 all collapse onto k1 | c: their names were printed over
    # each other at the same point of the topology figure
    res = copy.deepcopy(smoke_results)
    rows = [r for r in res["topology"]["networks"] if r["stage"] == "linear" and r["paper"]]
    twin = dict(rows[0], paper="S2,S3")
    res["topology"]["networks"].append(twin)
    fig = study_figures(res)["topology"]
    _assert_no_overlap({"topology": fig})
    labels = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert f"{rows[0]['paper']}, S2, S3" in labels


def test_fig5_has_a_log_axis_the_ratio_with_its_interval_and_the_coherence(figs):
    gain, ratio, coherence = figs["fig5"].axes[:3]
    assert all(ax.get_xscale() == "log" for ax in (gain, ratio, coherence))
    assert gain.get_yscale() == "log"
    assert "ratio" in ratio.get_ylabel() and "coherence" in coherence.get_ylabel()
    assert ratio.collections                                   # the 95 % band


def test_the_gain_ratios_interval_follows_the_coherence_and_the_averages():
    """Bendat & Piersol's normalized random error of an H1 gain: zero where the coherence
    is 1, shrinking as 1/sqrt(n_d)."""
    f = np.array([1.0, 2.0, 3.0])
    d = {"f": f, "averages": 10,
         "gain_sim": {"S0": np.array([2.0, 2.0, 2.0]), "S4": np.array([1.0, 3.0, 2.0])},
         "coherence": {"S0": np.array([1.0, 0.9, 0.5]), "S4": np.array([1.0, 0.9, 0.5])}}
    ratio, lo, hi = figures.gain_ratio(d)
    assert ratio == pytest.approx([0.5, 1.5, 1.0])
    assert lo[0] == hi[0] == ratio[0]
    half = np.log(hi / ratio)
    eps = np.sqrt(0.1 / (0.9 * 20))
    assert half[1] == pytest.approx(1.96 * np.sqrt(2) * eps)
    assert np.log(ratio / lo) == pytest.approx(half)
    more = figures.gain_ratio({**d, "averages": 40})
    assert np.log(more[2][1:] / ratio[1:]) == pytest.approx(half[1:] / 2)


def test_fig4_colour_bars_clear_the_next_panel(figs):
    # before: each colour bar's tick labels ran into the next panel's cmin label
    fig = figs["fig4"]
    r = fig.canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    bars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert len(panels) == 3 and len(bars) == 3
    for bar, nxt in zip(bars[:-1], panels[1:]):
        assert not _overlap(bar.get_tightbbox(r), nxt.yaxis.label.get_window_extent(r))
    assert all(bar.get_ylabel() for bar in bars)            # units on the colour bars


def test_schematics_have_no_empty_band(figs):
    # before: five drawings of different heights in one row, a blank band of 0.33 of the
    # figure's height between the title and the drawings and beside the short ones. Now:
    # no blank band of rows inside the figure above 8 % of its height, and the drawings of
    # one row are equally tall
    fig = figs["schematics"]
    pixels = np.asarray(fig.canvas.buffer_rgba())[..., :3]
    inked = np.flatnonzero((pixels < 250).any(axis=(1, 2)))
    blank = np.diff(inked) - 1
    assert blank.max() / pixels.shape[0] < 0.08
    rows = {}
    for ax in fig.axes:
        rows.setdefault(round(ax.get_position().y0, 2), []).append(ax.get_window_extent().height)
    assert len(rows) == 2
    for heights in rows.values():
        assert max(heights) == pytest.approx(min(heights), rel=0.02)


def test_schematic_labels_clear_every_other_element(figs):
    # before: S4's "k1 15011 N/m" ran into the damper beside it
    fig = figs["schematics"]
    r = fig.canvas.get_renderer()
    checked = 0
    for ax in fig.axes:
        labels = [(t.get_gid()[:-6], t.get_window_extent(r)) for t in ax.texts
                  if (t.get_gid() or "").endswith("-label")]
        symbols = [(a.get_gid()[:-7], a.get_window_extent(r))
                   for a in ax.lines + ax.patches if (a.get_gid() or "").endswith("-symbol")]
        for name, box in labels:
            for other, sym in symbols:
                assert other == name or not _overlap(box, sym), (ax.get_title(), name, other)
            for other, box2 in labels:
                assert other == name or not _overlap(box, box2), (ax.get_title(), name, other)
            checked += 1
    assert checked >= 5 + 2 + 3 + 3 + 5 + 6


def test_every_axis_has_units(figs):
    # before: Fig. 7's PSD axes had no units
    for name in ("fig4", "fig5", "fig6", "fig7"):
        for ax in figs[name].axes:
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                if label:
                    assert "(" in label and ")" in label, (name, label)
    assert all("/Hz" in ax.get_ylabel() for ax in figs["fig7"].axes)


def test_one_palette_for_the_same_system(figs):
    # before: S0 was "k" here and S4 "C3" there, and the standard layouts' colour cycle
    # reused S4's red for another strut
    seen = set()
    for name in ("fig5", "fig6", "fig7"):
        for ax in figs[name].axes:
            for line in ax.lines:
                label = line.get_label()
                system = ("S4" if label.startswith("S4 with PDD") else
                          "S0" if label.startswith("S0") else None)
                if system:
                    assert mcolors.same_color(line.get_color(), figures.COLORS[system]), label
                    seen.add((name, system))
    assert len(seen) == 6
    own = {mcolors.to_hex(figures.COLORS[k]) for k in ("S0", "S4", "S4 linear")}
    assert not own & {mcolors.to_hex(c) for c in figures.OTHERS}
    with figures.style():
        cycle = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    assert not own & {mcolors.to_hex(c) for c in cycle}


def test_one_caption_per_figure(figs):
    # before: each figure's title repeated the report's caption; the caption is now the
    # report's alone
    assert not any(fig.get_suptitle() for fig in figs.values())


def test_fig4_marks_where_eq23_fails_under_each_reading(d4, figs):
    # eq. 23 on the map, one definition (paper.eq23_limits): S0 on the same roads sets the
    # relative reading's J1 bound (Jpass is S0's J1 there); the mask is every bound at once
    s0 = engine.simulate("S0", None, "passive", [0], 2.0)
    assert d4["limits"]["relative"]["J1"] == pytest.approx(s0.J[0, 0, 0], rel=1e-12)
    J1, J2, J3 = d4["J"]
    for reading in paper.READINGS:
        lim = paper.eq23_limits(reading, d4["s0"])
        assert d4["limits"][reading] == pytest.approx(lim, rel=1e-15)
        expect = np.array([[all(np.isfinite(v) and v <= lim[k]
                                for v, k in zip((J1[i, j], J2[i, j], J3[i, j]),
                                                ("J1", "J2", "J3")))
                            for j in range(J1.shape[1])] for i in range(J1.shape[0])])
        assert (figures.fig4_feasible(d4, reading) == expect).all()
    fig = figs["fig4"]
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    outside = np.isfinite(J1) & ~figures.fig4_feasible(d4, "relative")
    assert outside.any()                       # the check below can fail
    for ax in panels:
        assert any("////" in (getattr(c, "hatches", None) or ()) for c in ax.collections)
    legend = " ".join(t.get_text() for leg in fig.legends for t in leg.get_texts())
    n = int(figures.fig4_feasible(d4, "absolute").sum())
    assert f"absolute reading: {n} of {int(np.isfinite(J1).sum())} points feasible" in legend


def test_eq23_has_one_definition():
    absolute = paper.eq23_limits("absolute")
    assert absolute == pytest.approx({"J1": 1.607, "J2": 0.08 / 3, "J3": 3650 / 3})
    rel = paper.eq23_limits("relative", (2.0, 0.5, 1000.0))
    t2 = paper.table2()["S0"]
    assert rel == pytest.approx({"J1": 1.607 * 2.0 / t2["J1"], "J2": 0.08 / 3,
                                 "J3": 3650 / 3 * 1000.0 / t2["J3"]})
    with pytest.raises(IsdrefError, match="unknown reading"):
        paper.eq23_limits("printed")
    with pytest.raises(IsdrefError, match="needs S0"):
        paper.eq23_limits("relative")
    from isdref import topology
    s = topology.Settings(reading="relative")
    lim = paper.eq23_limits("relative", linear.s0_exact(s.road))
    assert s.limits() == {"J2": lim["J2"], "J3": lim["J3"]}


def _hollow_points(fig):
    """(x, y) of every hollow marker drawn (the mark of a point that is not a result)."""
    return {(float(x), float(y)) for ax in fig.axes for line in ax.get_lines()
            if line.get_markerfacecolor() == "none"
            for x, y in zip(line.get_xdata(), line.get_ydata())}


def test_unconverged_optima_are_marked(smoke_results, study_figures):
    res = copy.deepcopy(smoke_results)
    row = next(r for r in res["standard_layouts"] if r["layout"] != "conventional")
    row["converged"] = False
    point = next(p for c in res["tradeoff"]["curves"] if c["kind"] == "exact"
                 for p in c["points"])
    point["converged"] = False
    figs = study_figures(res)
    assert (row["k"] / 1e3, row["improvement_pct"]) in _hollow_points(figs["standard_layouts"])
    # exactly the points the search did not converge on, and nothing else
    loose = {(p["J3"], p["J1"]) for c in res["tradeoff"]["curves"] for p in c["points"]
             if not p.get("converged", True)}
    assert (point["J3"], point["J1"]) in loose
    assert _hollow_points(figs["tradeoff"]) == loose


def test_every_standard_layout_has_its_own_colour_and_marker(smoke_results, study_figures):
    # two layouts that share an optimum (series and damper-series-kb from 40 kN/m) were
    # drawn in one colour, one curve hidden under the other
    fig = study_figures(smoke_results)["standard_layouts"]
    for ax in fig.axes:
        curves = [line for line in ax.get_lines() if not line.get_label().startswith("_")
                  and line.get_markerfacecolor() != "none"]
        looks = {(mcolors.to_hex(line.get_color()), line.get_marker()) for line in curves}
        sizes = [line.get_markersize() for line in curves]
        assert len(curves) >= 4 and len(looks) == len(curves)
        assert sizes == sorted(sizes, reverse=True)        # later ones drawn inside earlier


def test_a_meaningless_optimum_is_marked_too():
    from isdref import standard
    row = {"converged": True, "improvement_pct": float("nan")}
    assert standard._suspect(row)
    assert not standard._suspect(dict(row, improvement_pct=-1e-9))     # round-off
    assert standard._suspect(dict(row, improvement_pct=-0.5))
