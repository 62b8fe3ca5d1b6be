"""Command line: ``isdref linear | report``.

Bad input never shows a traceback: it prints one line ``isdref: error: ...`` on
stderr and exits with code 2.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

from . import linear, networks
from .errors import IsdrefError
from .road import GRADES, Road


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line and exit code 2."""

    def error(self, message):
        raise IsdrefError(message)


def _parse_set(items):
    values = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise IsdrefError(f"malformed --set {item!r}; expected NAME=VALUE")
        try:
            values[name.strip()] = float(value)
        except ValueError:
            raise IsdrefError(f"--set {name.strip()}: {value!r} is not a number") from None
    return values


def _finite_nonneg(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number >= 0")
    return v


def _positive(text):
    v = _finite_nonneg(text)
    if v == 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def _grade(text):
    g = text.upper()
    if g not in GRADES:
        raise argparse.ArgumentTypeError(f"unknown road grade {text!r}; choose one of A..H")
    return g


def _structure(text):
    try:
        return networks.get_structure(text).name
    except IsdrefError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add_model_args(p):
    p.add_argument("structure", type=_structure, help="S0, S1, S2, S3 or S4")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a parameter (k1, k2, k3, k4, b, c, cmin, cmax, ms, mu, kt)")
    p.add_argument("--grade", type=_grade, default="C", help="ISO 8608 road grade A..H (C)")
    p.add_argument("--speed", type=_positive, default=20.0, help="vehicle speed in m/s (20)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _print_linear(res):
    print(f"{res['structure']}  T = {res['network']}  (fixed damper c = {res['damping']:g} N s/m)")
    print(f"road: grade {res['road']['grade']}, u = {res['road']['speed']:g} m/s")
    print(f"  {'J1  RMS body acceleration':32s} {res['J1']:12.6g} m/s^2")
    print(f"  {'J2  RMS working space':32s} {res['J2']:12.6g} m")
    print(f"  {'J3  RMS dynamic tire load':32s} {res['J3']:12.6g} N")
    print(f"  {'smallest modal damping ratio':32s} {res['min_damping_ratio']:12.3g}"
          f"  at {res['min_damping_freq_hz']:.3g} Hz")
    if not res["stationary"]:
        print(f"  warning: damping ratio below {linear.STATIONARY_DAMPING:g}: the RMS above is "
              "the exact stationary value, but no finite simulation approaches it")


def _cmd_linear(args):
    road = Road(grade=args.grade, speed=args.speed)
    res = linear.summary(args.structure, _parse_set(args.set), args.damping, road)
    if args.json:
        print(json.dumps(res))
    else:
        _print_linear(res)


def _cmd_report(args):
    from . import report
    path = report.write(args.out)
    print(f"report written to {path}")


def make_parser():
    """The argument parser of the ``isdref`` command."""
    parser = _Parser(prog="isdref", description="Reference validation of ISD suspensions "
                     "(Wang et al. 2024, WEVJ 15(1), 8).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("linear", help="exact linear results (Lyapunov) for a structure")
    _add_model_args(p)
    p.add_argument("--damping", type=_finite_nonneg, metavar="C",
                   help="fixed damper in N s/m (default: c = 1000)")
    p.set_defaults(func=_cmd_linear)
    p = sub.add_parser("report", help="write the validation report")
    p.add_argument("--out", default="report", help="output folder (default: ./report)")
    p.set_defaults(func=_cmd_report)
    return parser


def main(argv=None):
    """Entry point of the ``isdref`` console script."""
    try:
        args = make_parser().parse_args(argv)
        args.func(args)
    except IsdrefError as exc:
        print(f"isdref: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("isdref: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
