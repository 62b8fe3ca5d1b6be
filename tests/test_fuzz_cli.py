"""A property-based fuzz of the command line (slow): argument lists drawn from each
command's options, valid and hostile values mixed. Whatever is drawn, ``isdref`` exits
with 0, 2 (bad input) or 3 (a meaningless number), says so in one line, and every --json
output is strict JSON."""
import contextlib
import io
import json

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from isdref import cli

pytestmark = pytest.mark.slow

HOSTILE = ["nan", "inf", "-inf", "-1", "0", "1e308", "-1e-300", "abc", "", "1e-300", "  7 ",
           "(" * 60 + "k" + ")" * 60, "k | ms", "--json", "S9"]
LAYOUTS = ["S0", "S1", "S2", "S3", "S4", "series", "tid", "conventional"]
NETWORKS = ["k | c", "k1 | c | (k2 + b)", "k | (c + b)", "k | c | c2", "k | c | (k2 + c2)"]
SETS = ["k=6e4", "k1=2e4", "c=1500", "b=300", "cmin=500", "cmax=8000", "ms=300", "mu=40",
        "kt=2e5", "k2=8000", "c2=900"]


def _option(flag, values):
    """The flag with one of `values`, or nothing."""
    return st.one_of(st.just([]), st.sampled_from(values).map(lambda v: [flag, v]))


@st.composite
def _model(draw, road=True):
    if draw(st.booleans()):
        argv = [draw(st.sampled_from(LAYOUTS))]
    else:
        argv = ["--network", draw(st.sampled_from(NETWORKS))]
    for item in draw(st.lists(st.sampled_from(SETS), max_size=3, unique=True)):
        argv += ["--set", item]
    argv += draw(_option("--vehicle", ["wang2024", "smith_wang2004"]))
    if not road:
        return argv
    argv += draw(_option("--grade", ["A", "C", "E"]))
    argv += draw(_option("--gq", ["1e-5", "5e-5", "1e300"]))
    argv += draw(_option("--speed", ["10", "25", "0.5"]))
    argv += draw(_option("--road", ["filtered", "white-velocity"]))
    return argv


@st.composite
def _valid(draw):
    """An argument list of one command built from its own options and sensible values."""
    command = draw(st.sampled_from(["linear", "simulate", "vehicle", "optimize", "mjcf"]))
    if command == "linear":
        return ["linear", *draw(_model()), *draw(_option("--damping", ["0", "1500", "1e9"]))]
    if command == "simulate":
        return ["simulate", *draw(_model()),
                *draw(_option("--controller", ["passive", "pdd", "skyhook", "groundhook",
                                               "add", "sh-add"])),
                "--duration", draw(st.sampled_from(["0.05", "0.2"])),
                *draw(_option("--dt", ["1e-3", "5e-4", "0.02"])),
                *draw(_option("--warmup", ["0", "0.1", "0.3"])),
                *draw(_option("--seeds", ["1", "2"])),
                *draw(_option("--engine", ["fast", "mujoco"])),
                *draw(_option("--update", ["stage", "step"]))]
    if command == "vehicle":
        return ["vehicle", draw(st.sampled_from(["half", "full"])),
                *draw(_option("--vehicle", ["bmw320i_half", "wang2024_full", "bmw320i_full"])),
                *draw(_option("--network", ["k1 | c", "k1 | c | (k2 + b)"])),
                *draw(_option("--set", ["ms=900", "mu=40", "kt=2e5", "k1=3e4", "k2=5000",
                                        "b=300", "Iy=900"])),
                "--duration", draw(st.sampled_from(["0.3", "1.5"])), "--warmup", "0",
                *draw(_option("--tracks", ["independent", "identical", "correlated"])),
                *draw(_option("--bump", ["0.05", "-0.02"])),
                *draw(_option("--controller", ["passive", "pdd"])),
                *draw(_option("--speed", ["20", "5"]))]
    if command == "optimize":
        return ["optimize", *draw(_model()), "--objective", "h2",
                "--free", draw(st.sampled_from(["c", "k", "c,b", "k1,c"])),
                *draw(_option("--bounds", ["c=0:1e4", "c=100:5000", "c=0:1e-9", "k=1e3:1e5"])),
                *draw(_option("--constraints", ["none", "paper"])),
                *draw(_option("--minimize", ["J1", "J2", "J3"]))]
    return ["mjcf", *draw(_model(road=False)), *draw(_option("--dt", ["1e-3", "0.01"]))]


@st.composite
def _argv(draw):
    """A valid argument list, half of the time with one token made hostile, one token
    dropped or an unknown flag added."""
    argv = draw(_valid())
    how = draw(st.sampled_from(["valid", "valid", "value", "drop", "flag"]))
    i = draw(st.integers(1, max(1, len(argv) - 1)))
    if how == "value" and len(argv) > 1:
        argv[i] = draw(st.sampled_from(HOSTILE))
    elif how == "drop" and len(argv) > 1:
        del argv[i]
    elif how == "flag":
        argv.insert(i, draw(st.sampled_from(["--zz", "--set", "--seeds", "-x"])))
    if draw(st.booleans()):
        argv.append("--json")
    return argv


def _strict(text):
    def refuse(token):
        raise ValueError(f"non-strict JSON token {token}")
    return json.loads(text, parse_constant=refuse)


@settings(max_examples=2000, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(_argv())
def test_every_argument_list_ends_in_0_2_or_3_with_one_line(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(argv)
    errors = [line for line in err.getvalue().splitlines() if line.startswith("isdref: error")]
    event(f"{argv[0]}: exit {code}")                  # the statistics show the mix reached
    assert code in (0, 2, 3), (argv, err.getvalue())
    assert "Traceback" not in err.getvalue(), argv
    if code:
        last = err.getvalue().strip().splitlines()[-1]       # warnings may come before it
        assert len(errors) == 1 and last == errors[0].strip(), (argv, err.getvalue())
    elif "--json" in argv and argv[0] != "mjcf":
        _strict(out.getvalue())
