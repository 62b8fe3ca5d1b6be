"""The network language and the layout registry."""
import math
import re
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isdref import cli, expr, paper, registry
from isdref.errors import IsdrefError
from isdref.networks import Element, Parallel, Series


def test_paper_s4_and_series_layout():
    s4 = expr.parse("k1 | c | (k4 + (k2 | (k3 + b)))")
    assert isinstance(s4, Parallel) and [p.name for p in s4.parts[:2]] == ["k1", "c"]
    assert expr.names(s4) == ["k1", "c", "k4", "k2", "k3", "b"]
    series = expr.parse("k | (c + b)")
    assert isinstance(series, Parallel) and isinstance(series.parts[1], Series)
    assert [e.kind for e in (series.parts[0], *series.parts[1].parts)] == \
        ["spring", "damper", "inerter"]


@pytest.mark.parametrize("text, where, words", [
    ("k | c + b", 7, "mixed without parentheses"),
    ("k | (c + b", 11, "expected ')'"),
    ("k | (c + + b)", 10, "expected an element name"),
    ("k | ms", 5, "reserved"),
    ("k | cmax", 5, "reserved"),
    ("x | k", 1, "must start with k"),
    ("k | k", 5, "appears twice"),
    ("k)", 2, "no '(' to close"),
    ("k | c # b", 7, "unexpected '#'"),
    ("", None, "empty"),
])
def test_parse_errors_point_at_the_character(text, where, words):
    with pytest.raises(IsdrefError, match=re.escape(words)) as err:
        expr.parse(text)
    if where is not None:
        msg = str(err.value)
        assert f"at character {where}:" in msg
        marked = msg.split(": ")[-1].strip("'")
        assert marked.replace(">>", "") == text.strip() and marked.index(">>") == where - 1


def _trees():
    leaf = st.sampled_from(["k", "c", "b"])
    return st.recursive(leaf, lambda kids: st.tuples(st.sampled_from(["+", "|"]),
                                                     st.lists(kids, min_size=2, max_size=3)),
                        max_leaves=8)


def _text(tree, counter):
    if isinstance(tree, str):
        counter[tree] = counter.get(tree, 0) + 1
        return f"{tree}{counter[tree]}"
    op, parts = tree
    return "(" + f" {op} ".join(_text(p, counter) for p in parts) + ")"


@settings(max_examples=300, deadline=None)
@given(tree=_trees(), spaces=st.booleans())
def test_round_trip_and_canonical_form(tree, spaces):
    text = _text(tree, {})
    if not spaces:
        text = text.replace(" ", "")
    net = expr.parse(text)
    assert expr.parse(expr.format(net)) == net              # printing loses nothing
    canon = expr.canonical(net)
    assert expr.canonical(canon) == canon                    # idempotent


@settings(max_examples=200, deadline=None)
@given(tree=_trees(), data=st.data())
def test_canonical_form_ignores_order_and_grouping(tree, data):
    net = expr.parse(_text(tree, {}))

    def shuffle(n):
        if isinstance(n, Element):
            return n
        parts = [shuffle(p) for p in n.parts]
        parts = data.draw(st.permutations(parts))
        if len(parts) > 2 and data.draw(st.booleans()):      # regroup two parts
            parts = [type(n)((parts[0], parts[1]))] + list(parts[2:])
        return type(n)(tuple(parts))

    assert expr.canonical(shuffle(net)) == expr.canonical(net)


@settings(max_examples=200, deadline=None)
@given(tree=_trees())
def test_readable_form_is_the_same_network_with_single_elements_first(tree):
    net = expr.parse(_text(tree, {}))
    text = expr.readable(net)
    assert expr.canonical(expr.parse(text)) == expr.canonical(net)      # the same network

    def elements_first(n):
        if isinstance(n, Element):
            return True
        flags = [isinstance(p, Element) for p in n.parts]
        return (flags == sorted(flags, reverse=True)
                and not any(type(p) is type(n) for p in n.parts)       # groups merged
                and all(elements_first(p) for p in n.parts))

    assert elements_first(expr.parse(text)), text


def test_readable_form_of_s3():
    assert expr.readable(registry.lookup("S3").expression) == "k1 | c | (k3 + (k2 | b))"


def test_registry_paper_entries_use_the_paper_tables():
    for name in ("S0", "S1", "S2", "S3", "S4"):
        lay = registry.get(name)
        assert lay.group == "wang2024" and lay.vehicle == "wang2024"
        assert lay.defaults == {k: float(v) for k, v in paper.default_params(name).items()}
    assert registry.get("s4").name == "S4"
    assert registry.vehicle("wang2024") == paper.vehicle()      # one set of numbers


def test_registry_literature_entries_cite_and_parse():
    lit = registry.layouts("literature")
    assert {"conventional", "parallel", "series"} <= {lay.name for lay in lit}
    for lay in lit:
        assert lay.citation and lay.vehicle == "smith_wang2004"
        assert set(lay.defaults) == set(lay.elements)
        assert set(lay.bounds) == set(lay.elements)


def test_user_expression_takes_matching_defaults():
    lay = registry.layout_for("(b + c) | k")                 # the series layout, reordered
    assert lay.defaults == registry.get("series").defaults and lay.controlled is None
    assert registry.layout_for("k | c").controlled == "c"    # a direct damper branch


@pytest.mark.parametrize("text, name, words", [
    ("k | (c + b)", "c", "not one"),
    ("k | c", "k", "not one"),
    ("k | c", "c9", "no element"),
])
def test_controlled_must_be_a_direct_damper(text, name, words):
    with pytest.raises(IsdrefError, match=words):
        registry.layout_for(text, name)


@pytest.mark.parametrize("args, words", [
    (("linear", "--network", "k | c + b"), "mixed without parentheses"),
    (("linear", "--network", "k | (c + b)", "--controlled", "c"), "not one"),
    (("linear", "S4", "--network", "k | c"), "not both"),
    (("linear",), "not both"),
    (("linear", "--network", "k | q"), "must start with"),
    (("linear", "--network", "k | c2", "--set", "k=1e4"), "no value for c2"),
    (("simulate", "--network", "k | (c + b)", "--controller", "pdd", "--duration", "1"),
     "needs a controlled damper"),
    (("linear", "S1", "--vehicle", "truck"), "unknown vehicle"),
    (("linear", "S1", "--road", "bumpy"), "invalid choice"),
])
def test_bad_networks_are_one_line_exit_2(capsys, args, words):
    code = cli.main(list(args))
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and words in err[0], err


def test_cli_network_command_end_to_end():
    out = subprocess.run([sys.executable, "-m", "isdref.cli", "linear", "--network",
                          "k | (c + b)", "--road", "white-velocity", "--gq", "5e-5",
                          "--speed", "25"], capture_output=True, text=True)
    assert out.returncode == 0 and "k | (c + b)" in out.stdout and "J1" in out.stdout


@pytest.mark.parametrize("text, message", [
    ("k | c + b", "at character 7: '|' and '+' mixed without parentheses (write 'a | (b + c)' "
                  "or '(a | b) + c'): 'k | c >>+ b'"),
    ("k + c | b", "at character 7: '+' and '|' mixed without parentheses (write 'a + (b | c)' "
                  "or '(a + b) | c'): 'k + c >>| b'"),
    ("k | (c + b", "at character 11: expected ')' before the end: 'k | (c + b>>'"),
    ("k | (c + b k", "at character 12: expected ')', got 'k': 'k | (c + b >>k'"),
    ("k | (c + + b)", "at character 10: expected an element name or '(', got '+': "
                      "'k | (c + >>+ b)'"),
    ("k |", "at character 4: expected an element name or '(' before the end: 'k |>>'"),
    ("k | ms", "at character 5: 'ms' is reserved for the vehicle or the damping law: "
               "'k | >>ms'"),
    ("x | k", "at character 1: element name 'x' must start with k (spring), c (damper) or "
              "b (inerter): '>>x | k'"),
    ("k | k", "at character 5: element 'k' appears twice (give each element its own name): "
              "'k | >>k'"),
    ("(k | c) + b)", "at character 12: unexpected ')' (no '(' to close): '(k | c) + b>>)'"),
    ("k | c # b", "at character 7: unexpected '#': 'k | c >># b'"),
    ("k c", "at character 3: unexpected 'c': 'k >>c'"),
    ("  k | c +  ", "at character 9: '|' and '+' mixed without parentheses (write 'a | (b + c)' "
                    "or '(a | b) + c'): 'k | c >>+'"),
])
def test_parse_error_messages_in_full(text, message):
    # the whole message a user reads: position (1-based, in the text as given), what is
    # wrong, and the text marked '>>' at that character
    with pytest.raises(IsdrefError) as err:
        expr.parse(text)
    assert str(err.value) == "bad network expression " + message


@pytest.mark.parametrize("text", ["", "   ", None, 5])
def test_empty_or_non_text_expression(text):
    with pytest.raises(IsdrefError) as err:
        expr.parse(text)
    assert str(err.value) == "empty network expression"


def test_parse_builds_the_tree():
    # one element, one group of each kind, nesting by parentheses, names typed by first letter
    one = expr.parse("k2")
    assert isinstance(one, Element) and (one.kind, one.name) == ("spring", "k2")
    assert [e.kind for e in (expr.parse(n) for n in ("k", "c_1", "b9"))] == \
        ["spring", "damper", "inerter"]
    net = expr.parse(" k1 + ( c | b ) + k2 ")
    assert isinstance(net, Series) and len(net.parts) == 3
    assert [type(p) for p in net.parts] == [Element, Parallel, Element]
    assert expr.names(net) == ["k1", "c", "b", "k2"] and expr.parse("((k))").name == "k"
    assert isinstance(expr.parse("k | c"), Parallel) and isinstance(expr.parse("k + c"), Series)
    assert all(math.isnan(e.value) for e in (one, expr.parse("b")))      # a template


def test_bind_values_and_missing_value_message():
    net = expr.bind(expr.parse("k | (c + b)"), {"k": "6e4", "c": 3000, "b": 3e2, "x": 1})
    assert net == Parallel((Element("spring", 60000.0, "k"),
                            Series((Element("damper", 3000.0, "c"),
                                    Element("inerter", 300.0, "b")))))
    assert type(net.parts[0].value) is float
    with pytest.raises(IsdrefError) as err:
        expr.bind(expr.parse("k | b2"), {"k": 1.0})
    assert str(err.value) == "no value for element 'b2' (kg); give it with values"
    assert cli.message(err.value) == ("no value for element 'b2' (kg); give it with --set "
                                      "NAME=VALUE")


def test_without_and_direct_branches():
    k, c, b = (Element("spring", 1.0, "k"), Element("damper", 2.0, "c"),
               Element("inerter", 3.0, "b"))
    assert expr.direct_branches(Parallel((k, c, b))) == [k, c, b]
    assert expr.direct_branches(Series((c, b))) == [Series((c, b))]
    assert expr.without(Parallel((k, c, b)), "c") == Parallel((k, b))
    assert expr.without(Parallel((k, c)), "c") == k
    assert expr.without(c, "c") is None and expr.without(k, "c") == k
    # only a direct branch is taken out: a damper inside a series group stays
    inner = Parallel((k, Series((c, b))))
    assert expr.without(inner, "c") == inner
    assert expr.without(Parallel((k, c, Series((Element("damper", 4.0, "c2"), b)))), "c") == \
        Parallel((k, Series((Element("damper", 4.0, "c2"), b))))


def test_canonical_flattens_and_sorts():
    # elements before groups, elements by kind (damper, inerter, spring) then name; nested
    # groups of the same kind merge
    got = expr.canonical(expr.parse("(c2 + b) | k | (k2 | c)"))
    assert expr.format(got) == "c | k | k2 | (c2 + b)"
    assert expr.canonical(expr.parse("k1 + (k2 + (b | c))")) == expr.canonical(
        expr.parse("(c | b) + k2 + k1"))
    assert expr.canonical(expr.parse("b")) == expr.parse("b")
