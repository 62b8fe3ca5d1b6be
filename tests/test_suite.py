"""The suite's own guarantees: the same verdict on a loaded machine, no test that can hang
CI, caches of its own; and the package's layers."""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent


def test_every_test_has_a_time_limit(pytestconfig):
    assert pytestconfig.pluginmanager.hasplugin("timeout")
    assert 0 < float(pytestconfig.getini("timeout")) <= 900


def test_no_test_asserts_on_elapsed_time():
    # speed is a benchmark's business (ratios within one process), never a test verdict
    clock = re.compile(r"perf_counter|time\.time\(|monotonic\(")
    offenders = [f"{p.name}:{i}" for p in TESTS.glob("*.py") if p.name != "test_suite.py"
                 for i, line in enumerate(p.read_text().splitlines(), 1)
                 if clock.search(line) and "monkeypatch" not in line]
    assert not offenders


def test_the_session_writes_its_caches_to_its_own_folder():
    if os.environ.get("ISDREF_TEST_CACHE") == "keep":
        return                                            # the developer's opt-out
    from isdref import _jit
    root = Path(os.environ["ISDREF_CACHE_DIR"]).parent
    assert root.name.startswith("isdref-test-cache-")
    assert _jit.build_dir().is_relative_to(root)
    for var in ("NUMBA_CACHE_DIR", "MPLCONFIGDIR", "DASK_TEMPORARY_DIRECTORY", "XDG_CACHE_HOME"):
        assert Path(os.environ[var]).is_relative_to(root), var


def test_xdist_workers_share_the_controllers_cache_folder():
    # a worker that made a folder of its own would compile every kernel again
    if os.environ.get("ISDREF_TEST_CACHE") == "keep" or "PYTEST_XDIST_WORKER" not in os.environ:
        return
    assert os.environ["ISDREF_TEST_ROOT_OWNER"] != str(os.getpid())   # made by the controller
    assert Path(os.environ["ISDREF_CACHE_DIR"]).parent == Path(os.environ["ISDREF_TEST_ROOT"])


def _lint_imports(root):
    """import-linter's contracts of `root`/pyproject.toml on the package in `root`."""
    return subprocess.run([sys.executable, "-c", "import sys, importlinter.cli as c; "
                           "sys.exit(c.lint_imports(no_cache=True, no_logo=True))"],
                          cwd=root, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(root)})


def test_every_module_imports_only_from_the_layers_below_it():
    # pyproject.toml's layers contract (network < model < engines < studies < report <
    # api < cli): no module imports a layer above its own, lazily or not
    out = _lint_imports(ROOT)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]


@pytest.mark.parametrize("module, planted, broken", [
    ("kernelgen", "from .engine import BLOW_UP", "isdref.kernelgen -> isdref.engine"),
    ("mjengine", "from .vehiclesim import evaluate", "no import cycle between its modules "
                                                     "BROKEN")])
def test_the_import_contracts_fail_on_a_cycle(tmp_path, module, planted, broken):
    # the engine <-> kernelgen cycle of issue 19 (across layers), and a cycle between two
    # modules of one layer, planted in a copy of the package
    shutil.copytree(ROOT / "isdref", tmp_path / "isdref",
                    ignore=shutil.ignore_patterns("__pycache__", "data"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    (tmp_path / "isdref" / "data").mkdir()
    (tmp_path / "isdref" / "data" / "__init__.py").write_text("")
    path = tmp_path / "isdref" / f"{module}.py"
    path.write_text(path.read_text() + f"\n\ndef _planted():\n    {planted}\n")
    out = _lint_imports(tmp_path)
    assert out.returncode == 1 and broken in out.stdout
