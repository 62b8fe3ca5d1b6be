"""Test-session isolation, loaded before any test module imports isdref.

Every cache the suite writes goes to one fresh temporary folder, removed at the end of
the session: isdref's compiled kernels and numba's cache (``ISDREF_CACHE_DIR``,
``NUMBA_CACHE_DIR``), matplotlib's (``MPLCONFIGDIR``), Dask's scratch space
(``DASK_TEMPORARY_DIRECTORY``) and anything else under ``XDG_CACHE_HOME``. A run then
gives the same verdict whatever an earlier run, another checkout or an edit left behind,
and subprocesses inherit the same folders. Hypothesis draws the same cases every run
(a derandomized profile). Developers who want warm caches between
local runs set ``ISDREF_TEST_CACHE=keep`` (the user's own caches are then used).
"""
import os
import shutil
import tempfile

from hypothesis import settings

# property-based tests draw the same cases on every run: a verdict never depends on luck
settings.register_profile("isdref", derandomize=True)
settings.load_profile("isdref")

_KEEP = os.environ.get("ISDREF_TEST_CACHE") == "keep"
# pytest-xdist's workers inherit the folder the controlling process made (and leave its
# removal to it): one session, one set of caches, each kernel compiled once
_WORKER = "PYTEST_XDIST_WORKER" in os.environ and "ISDREF_TEST_ROOT" in os.environ
_ROOT = None if _KEEP else (os.environ["ISDREF_TEST_ROOT"] if _WORKER
                            else tempfile.mkdtemp(prefix="isdref-test-cache-"))
if _ROOT is not None and not _WORKER:
    os.environ["ISDREF_TEST_ROOT"] = _ROOT
    os.environ["ISDREF_TEST_ROOT_OWNER"] = str(os.getpid())      # tests/test_suite.py
if _ROOT is not None:
    for var, sub in (("ISDREF_CACHE_DIR", "isdref"), ("NUMBA_CACHE_DIR", "numba"),
                     ("MPLCONFIGDIR", "matplotlib"), ("DASK_TEMPORARY_DIRECTORY", "dask"),
                     ("XDG_CACHE_HOME", "xdg")):
        os.environ[var] = os.path.join(_ROOT, sub)
        os.makedirs(os.environ[var], exist_ok=True)


def pytest_report_header(config):
    return (f"isdref caches: {_ROOT} (removed at the end)" if _ROOT else
            "isdref caches: the user's own (ISDREF_TEST_CACHE=keep)")


def pytest_unconfigure(config):
    if _ROOT is not None and not _WORKER:
        shutil.rmtree(_ROOT, ignore_errors=True)       # the folder this session made
