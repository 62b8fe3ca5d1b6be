"""Library errors name the API's parameters; the command line names its flags."""
import ast
import re
from pathlib import Path

import pytest

import isdref
from isdref import cli
from isdref.errors import IsdrefError

PACKAGE = Path(isdref.__file__).parent
FLAG = re.compile(r"(^|[\s(])--[a-z]")


def _messages(tree):
    """(line, text) of every string literal inside a raise of an isdref error."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call) \
                and getattr(node.exc.func, "id", "") in ("IsdrefError", "NumericalError"):
            for sub in ast.walk(node.exc):
                if isinstance(sub, ast.Constant) and isinstance(sub.value, str):
                    yield sub.lineno, sub.value


def test_no_library_error_names_a_command_line_flag():
    # isdref.optimize_h2("series", []) said "--free needs at least one parameter"; only the
    # command line knows its flags
    found = [f"{path.name}:{line}: {text!r}" for path in sorted(PACKAGE.glob("*.py"))
             if path.name != "cli.py"
             for line, text in _messages(ast.parse(path.read_text()))
             if FLAG.search(text)]
    assert not found, "\n".join(found)


def test_the_api_names_its_parameter():
    with pytest.raises(IsdrefError, match="^free needs at least one parameter") as info:
        isdref.optimize_h2("S0", [])
    assert info.value.param == "free"


@pytest.mark.parametrize("argv, line", [
    (["optimize", "S0", "--objective", "h2", "--free", ""],
     "isdref: error: --free needs at least one parameter"),
    (["linear", "S0", "--set", "k1=5", "--network", "k | c"],
     "isdref: error: name a layout (e.g. S4) or give --network EXPR, not both"),
])
def test_the_command_line_names_its_flag(capsys, argv, line):
    assert cli.main(argv) == 2
    assert capsys.readouterr().err.strip() == line


def test_a_message_without_its_parameter_is_left_as_it_is():
    exc = IsdrefError("something else went wrong", param="free")
    assert cli.message(exc) == "something else went wrong"
    assert cli.message(IsdrefError("free: x", param="free")) == "--free: x"
    assert cli.message(IsdrefError("k1_bounds must be 0 < LOW <= HIGH", param="k1_bounds")) \
        == "--k1 must be 0 < LOW <= HIGH"


def test_an_error_keeps_its_parameter_through_pickling():
    # a Dask worker's error reaches the parent pickled
    import pickle
    from isdref.errors import NumericalError
    for exc in (IsdrefError("store x: y", param="store"), NumericalError("dt too large",
                                                                          param="dt")):
        back = pickle.loads(pickle.dumps(exc))
        assert type(back) is type(exc) and str(back) == str(exc) and back.param == exc.param
