"""The paper's data, loaded from ``isdref/data/paper/*.toml`` (one place, with provenance).

Every number the suite takes from Wang et al. 2024 comes through this module. Each
entry in the files says whether it is printed in the paper, derived from printed
values, or an interpretation (see ``../shared/paper/DIGEST.md``).
"""
from __future__ import annotations

import functools
import tomllib
from importlib import resources

K1_READINGS = ("constraint_line", "prose")
# The readings of eq. 23's J1 and J3 bounds: scaled by S0 on the problem's roads, or as
# printed. Every study, command and section of the report takes the default unless told
# otherwise: isdref's road (its reading of eq. 14) is rougher than the one behind the paper's
# Table 2 (S0's exact J1 1.87 against 1.607 m/s^2), and every RMS of a linear car scales with
# the road's sqrt(Gq), so the relative reading poses the paper's problem with the paper's
# margins ("J1 <= Jpass": no worse than the passive S0 on the same road), while the printed
# numbers pose a stricter one on this road.
READINGS = ("relative", "absolute")
DEFAULT_READING = "relative"


@functools.cache
def _load(name):
    return tomllib.loads(resources.files("isdref.data").joinpath("paper", f"{name}.toml")
                         .read_text(encoding="utf-8"))


def table1():
    """Table 1 entries: ``{name: {'value', 'unit', 'meaning', 'provenance', 'source'}}``."""
    return _load("table1")


def table2():
    """Table 2 rows ``{'S0'..'S4': {'params', 'J1', 'J2', 'J3', ...}}``."""
    return _load("table2")


def constraints():
    """Constraint entries J1_max, J2_max, J3_max (eq. 23) with provenance."""
    return _load("constraints")["constraints"]


def eq23_limits(reading, s0=None):
    """The bounds of eq. 23 on J1, J2 and J3 under a reading: the one definition of the
    design problem's constraints, used by every study.

    Parameters
    ----------
    reading : {'relative', 'absolute'}
        'relative' (:data:`DEFAULT_READING`): the J1 and J3 bounds scaled by S0's value on
        the problem's roads over the paper's Table 2 value (the paper's margins, on
        isdref's road). 'absolute': as printed (J1 <= Jpass = 1.607 m/s^2, J2 <= fd/3,
        J3 <= G/3).
    s0 : sequence of float, optional
        S0's J1, J2, J3 on the problem's roads (needed for 'relative').

    Returns
    -------
    dict
        ``{'J1': m/s^2, 'J2': m, 'J3': N}``.
    """
    from .errors import IsdrefError
    if reading not in READINGS:
        raise IsdrefError(f"unknown reading {reading!r} of eq. 23; choose "
                          f"{' or '.join(READINGS)}")
    c = constraints()
    out = {k: c[f"{k}_max"]["value"] for k in ("J1", "J2", "J3")}
    if reading == "relative":
        if s0 is None:
            raise IsdrefError("the relative reading of eq. 23 needs S0's J1-J3 on the "
                              "problem's roads")
        t2 = table2()["S0"]
        out["J1"] *= s0[0] / t2["J1"]
        out["J3"] *= s0[2] / t2["J3"]
    return out


def bounds(k1_reading="constraint_line"):
    """Parameter bounds of eq. 24 as ``{name: (low, high)}``.

    Parameters
    ----------
    k1_reading : {'constraint_line', 'prose'}
        Which of the paper's two k1 ranges to use: [10000, 25000] N/m from the
        constraint line or [15000, 25000] N/m from the prose.
    """
    raw = _load("constraints")["bounds"]
    out = {k: tuple(v) for k, v in raw.items() if k != "k1"}
    out["k1"] = tuple(raw["k1"][k1_reading])
    return out


def fig4_ranges():
    """Damping ranges of Fig. 4 in N s/m: ``{'cmax': (lo, hi), 'cmin': (lo, hi)}``."""
    raw = _load("constraints")["fig4"]
    return {"cmax": tuple(raw["cmax"]), "cmin": tuple(raw["cmin"])}


def claims():
    """Claims C1-C7 (DIGEST section 7)."""
    return _load("claims")


def vehicle():
    """Quarter-car constants in SI units: ms, mu (kg), kt (N/m)."""
    t = table1()
    return {name: t[name]["value"] for name in ("ms", "mu", "kt")}


def default_params(structure):
    """The paper's parameter values for a structure (Table 2; c from Table 1).

    Parameters
    ----------
    structure : str
        'S0' ... 'S4'.

    Returns
    -------
    dict
        Values for every name in the structure's parameter list; the fixed damper
        ``c`` of the passive/linear runs is Table 1's C = 1000 N s/m, and S0's
        damping range is [c, c] (a semi-active law on S0 needs cmin/cmax set).
    """
    p = dict(table2()[structure]["params"])
    p.setdefault("c", table1()["c"]["value"])
    p.setdefault("cmin", p["c"])
    p.setdefault("cmax", p["c"])
    return p
