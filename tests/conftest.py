"""Shared fixtures."""
import numpy as np
import pytest

STRUCTURE_NAMES = ("S0", "S1", "S2", "S3", "S4")


@pytest.fixture
def rng():
    """A fixed-seed generator, so every test is reproducible."""
    return np.random.default_rng(20240108)


@pytest.fixture(scope="session")
def table2_result():
    """Table 2 re-evaluated at 8 seeds x 50 s with its ablations (the golden file's
    settings), computed once per session for every test that reads it."""
    from isdref import table2
    return table2.evaluate(seeds=8, duration=50.0)


# Every test that reads the session's smoke report runs on one pytest-xdist worker
# (`--dist loadgroup`, Makefile), so the report is written once per session, not once
# per worker: about 100 s of CPU on a cold cache.
SMOKE_GROUP = "smoke_report"


@pytest.hookimpl(tryfirst=True)          # before pytest-xdist reads the groups
def pytest_collection_modifyitems(items):
    for item in items:
        if "smoke_report" in item.fixturenames or "ISDREF_REPORT" in _example_text(item):
            item.add_marker(pytest.mark.xdist_group(SMOKE_GROUP))


def _example_text(item):
    """The source of a gallery example a test runs (test_examples.py), else ''."""
    path = getattr(item, "callspec", None) and item.callspec.params.get("path")
    return path.read_text() if hasattr(path, "read_text") else ""


@pytest.fixture(scope="session")
def smoke_report(tmp_path_factory):
    """A smoke-profile report (the machinery; its statistics mean nothing), with its PDF
    where Chromium is, written once per session for every test that reads one."""
    import shutil
    from isdref import report
    out = tmp_path_factory.mktemp("rep") / "report"
    report.write(out, "smoke", pdf=bool(shutil.which("chromium")
                                       or shutil.which("chromium-browser")))
    return out
