"""The network language: one expression for the whole strut between the masses.

Grammar (white space is free)::

    network := part ( '+' part )*          series: the same force through every part
             | part ( '|' part )*          parallel: the same deflection across every part
    part    := NAME | '(' network ')' | 'bridge(' network ( ',' network ){4} ')'
    NAME    := ('k' | 'c' | 'b') [A-Za-z0-9_]*

The first letter of a name gives the element type: ``k`` spring (N/m), ``c``
damper (N s/m), ``b`` inerter (kg). ``+`` and ``|`` never mix without parentheses
(``k | c + b`` is refused rather than guessed), each name appears once, and the
vehicle's and the damping law's names (``ms``, ``mu``, ``kt``, ``cmin``, ``cmax``)
are reserved. The paper's S4 is ``k1 | c | (k4 + (k2 | (k3 + b)))``; the series
damper-inerter layout of the inerter literature is ``k | (c + b)``. A bridge
(:class:`~isdref.networks.Bridge`) lists its five arms: P to A, A to Q, P to B, B to
Q, and A to B, for example ``k1 | c | bridge(k2, b1, c2, k3, c3)``; ``bridge`` followed
by ``(`` is the bridge, not an inerter's name.

:func:`parse` gives a *template*: a network of :class:`~isdref.networks.Element`
with NaN values; :func:`bind` puts values in. :func:`format` prints a network
back (round trip: ``parse(format(parse(s))) == parse(s)``); :func:`canonical`
flattens nested series/parallel groups and sorts parts, so that commuted or
regrouped copies of one network compare equal.
"""
from __future__ import annotations

import math
import re

from .errors import IsdrefError
from .networks import BRIDGE_SYMMETRIES, Bridge, Element, Parallel, Series, describe

KIND_OF = {"k": "spring", "c": "damper", "b": "inerter"}
RESERVED = ("ms", "mu", "kt", "cmin", "cmax")
MAX_DEPTH = 50          # parentheses nested deeper than this are refused (every walk of a
                        # network recurses over its depth)
_TOKEN = re.compile(r"\s*(?:(?P<name>[A-Za-z_][A-Za-z0-9_]*)|(?P<op>[+|(),])|(?P<bad>\S))")


class _Parser:
    """Recursive descent over the token list of one expression."""

    def __init__(self, text):
        self.text = text
        self.tokens = []                      # (kind, value, position)
        for m in _TOKEN.finditer(text):
            kind = m.lastgroup
            self.tokens.append((kind, m.group(kind), m.start(kind)))
        self.tokens.append(("end", "", len(text.rstrip())))
        self.i = 0
        self.names = {}
        self.depth = 0

    def fail(self, pos, what):
        mark = self.text[:pos] + ">>" + self.text[pos:]
        raise IsdrefError(f"bad network expression at character {pos + 1}: {what}: {mark.strip()!r}")

    def peek(self):
        return self.tokens[self.i]

    def take(self):
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def network(self):
        parts = [self.part()]
        op = None
        while self.peek()[0] == "op" and self.peek()[1] in "+|":
            _, sym, pos = self.take()
            if op is not None and sym != op:
                self.fail(pos, f"'{op}' and '{sym}' mixed without parentheses (write "
                               f"'a {op} (b {sym} c)' or '(a {op} b) {sym} c')")
            op = sym
            parts.append(self.part())
        if len(parts) == 1:
            return parts[0]
        return Series(tuple(parts)) if op == "+" else Parallel(tuple(parts))

    def part(self):
        kind, value, pos = self.take()
        if kind == "name" and value == "bridge" and self.peek()[:2] == ("op", "("):
            self.take()
            return Bridge(tuple(self.group(pos, 5)))
        if kind == "name":
            return self.element(value, pos)
        if kind == "op" and value == "(":
            return self.group(pos, 1)[0]
        if kind == "end":
            self.fail(pos, "expected an element name or '(' before the end")
        self.fail(pos, f"expected an element name or '(', got {value!r}")

    def group(self, pos, count):
        """`count` comma-separated networks up to the ')' that closes the '(' at `pos`."""
        self.depth += 1
        if self.depth > MAX_DEPTH:
            self.fail(pos, f"parentheses nested more than {MAX_DEPTH} deep")
        parts = [self.network()]
        while len(parts) < count:
            k, v, p = self.take()
            if (k, v) != ("op", ","):
                self.fail(p, f"a bridge has {count} arms: expected ','"
                             + (f", got {v!r}" if v else " before the end"))
            parts.append(self.network())
        self.depth -= 1
        k, v, p = self.take()
        if (k, v) != ("op", ")"):
            what = "expected ')'" if count == 1 else f"a bridge has {count} arms: expected ')'"
            self.fail(p, what + (f", got {v!r}" if v else " before the end"))
        return parts

    def element(self, name, pos):
        if name in RESERVED:
            self.fail(pos, f"{name!r} is reserved for the vehicle or the damping law")
        if name[0] not in KIND_OF:
            self.fail(pos, f"element name {name!r} must start with k (spring), c (damper) or "
                           "b (inerter)")
        if name in self.names:
            self.fail(pos, f"element {name!r} appears twice (give each element its own name)")
        self.names[name] = pos
        return Element(KIND_OF[name[0]], math.nan, name)


def parse(text: str) -> Element | Series | Parallel:
    """Parse a network expression into a template (values NaN).

    Parameters
    ----------
    text : str
        For example ``'k1 | c | (k4 + (k2 | (k3 + b)))'``.

    Returns
    -------
    Element, Series or Parallel
        The network, its element values NaN (bind them with :func:`bind`).

    Raises
    ------
    IsdrefError
        With the position of the offending character, marked ``>>`` in the text.

    Examples
    --------
    >>> from isdref import expr
    >>> net = expr.parse("k | (c + b)")
    >>> expr.names(net)
    ['k', 'c', 'b']
    >>> expr.format(net)
    'k | (c + b)'
    """
    if not isinstance(text, str) or not text.strip():
        raise IsdrefError("empty network expression")
    p = _Parser(text)
    net = p.network()
    kind, value, pos = p.peek()
    if kind != "end":
        p.fail(pos, f"unexpected {value!r}" + (" (no '(' to close)" if value == ")" else ""))
    return net


def names(net):
    """Element names of a network in the order they appear."""
    if isinstance(net, Element):
        return [net.name]
    return [n for part in net.parts for n in names(part)]


def bind(net, values):
    """A copy of `net` with each element's value taken from `values` (by name).

    Raises
    ------
    IsdrefError
        For an element without a value.
    """
    if isinstance(net, Element):
        if net.name not in values:
            raise IsdrefError(f"no value for element {net.name!r} ({net.unit}); give it with "
                              "values", param="values")
        return Element(net.kind, float(values[net.name]), net.name)
    return type(net)(tuple(bind(p, values) for p in net.parts))


def format(net):
    """The expression text of a network (the inverse of :func:`parse`)."""
    return describe(net)


def readable(net):
    """The expression of `net` with each group's single elements before its sub-groups:
    the same network, nested groups of one kind merged, read without opening two
    brackets at once where an element can come first (the form the report prints).

    Parameters
    ----------
    net : str or network

    Examples
    --------
    >>> readable("k1 | ((k2 | b) + k3)")
    'k1 | (k3 + (k2 | b))'
    """
    return describe(_elements_first(parse(net) if isinstance(net, str) else net))


def _elements_first(net):
    if isinstance(net, Element):
        return net
    parts = tuple(_elements_first(p) for p in net.parts)
    if isinstance(net, Bridge):
        return Bridge(parts)                              # its parts' order is its topology
    flat = [q for p in parts for q in (p.parts if type(p) is type(net) else (p,))]
    return type(net)(tuple(sorted(flat, key=lambda p: not isinstance(p, Element))))


def _key(net):
    if isinstance(net, Element):
        return (0, net.kind, net.name)
    code = 1 if isinstance(net, Series) else 2 if isinstance(net, Parallel) else 3
    return (code, len(net.parts), tuple(_key(p) for p in net.parts))


def canonical(net):
    """Nested series (parallel) groups flattened and parts sorted: one form for every
    commuted or regrouped copy of a network (a bridge: the least of its four
    equivalent orders, :data:`~isdref.networks.BRIDGE_SYMMETRIES`)."""
    if isinstance(net, Element):
        return net
    if isinstance(net, Bridge):
        parts = [canonical(p) for p in net.parts]
        return min((Bridge(tuple(parts[i] for i in order)) for order in BRIDGE_SYMMETRIES),
                   key=_key)
    kind = type(net)
    parts = []
    for p in (canonical(q) for q in net.parts):
        parts.extend(p.parts if isinstance(p, kind) else [p])
    return kind(tuple(sorted(parts, key=_key)))


def direct_branches(net):
    """The parts joined in parallel at the top of `net` (the branches between the masses)."""
    return list(net.parts) if isinstance(net, Parallel) else [net]


def without(net, name):
    """`net` with the top-level parallel branch `name` removed (None if nothing is left)."""
    rest = [p for p in direct_branches(net) if not (isinstance(p, Element) and p.name == name)]
    if not rest:
        return None
    return rest[0] if len(rest) == 1 else Parallel(tuple(rest))
