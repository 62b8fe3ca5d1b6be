"""The suite's own guarantees: the same verdict on a loaded machine, no test that can hang
CI, caches of its own."""
import os
import re
from pathlib import Path

TESTS = Path(__file__).resolve().parent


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
