"""Every public function and class of isdref has a docstring (python-control's habit)."""
import importlib
import inspect
import pkgutil

import isdref

MODULES = [importlib.import_module(f"isdref.{m.name}") for m in pkgutil.iter_modules(isdref.__path__)]


def test_public_api_is_documented():
    missing = []
    for mod in MODULES:
        assert mod.__doc__, mod.__name__
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
                continue
            if inspect.isfunction(obj) or inspect.isclass(obj) or hasattr(obj, "py_func"):
                if not (obj.__doc__ or "").strip():
                    missing.append(f"{mod.__name__}.{name}")
    assert not missing, missing


# --- the built documentation, the public API's docstrings and type hints ---------------------

import os                                          # noqa: E402
import subprocess                                  # noqa: E402
import sys                                         # noqa: E402
from pathlib import Path                           # noqa: E402

import pytest                                      # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PUBLIC = [n for n in isdref.__all__ if n != "registry"]
# numpydoc's checks held on the public API (python-control's habit: every parameter and
# every return documented); the extended summary, See Also and Examples are not required
CHECKS = {"GL08", "PR01", "PR02", "PR03", "PR04", "PR06", "PR07", "PR08", "PR09", "PR10",
          "RT01", "RT02", "RT03", "SS01", "SS02", "SS03", "SS05"}


def test_the_docs_build_without_a_warning(tmp_path):
    # every page, the API reference and the gallery's pages (examples are executed by
    # `make docs` and by tests/test_examples.py, not here)
    env = dict(os.environ, ISDREF_DOCS_RUN_EXAMPLES="0", MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b",
                          "html", "-d", str(tmp_path / "doctrees"), str(ROOT / "docs"),
                          str(tmp_path / "html")], capture_output=True, text=True, env=env,
                         cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    pages = {p.relative_to(tmp_path / "html").as_posix() for p in (tmp_path / "html").rglob("*.html")}
    assert {"index.html", "getting-started.html", "api.html", "guide/networks.html",
            "validation.html", "auto_examples/index.html"} <= pages
    assert len([p for p in pages if p.startswith("auto_examples/plot_")]) >= 8


@pytest.mark.parametrize("name", PUBLIC)
def test_public_api_passes_numpydoc_validation(name):
    from numpydoc.validate import validate
    obj = getattr(isdref, name)
    errors = [f"{code}: {msg}" for code, msg in
              validate(f"{obj.__module__}.{obj.__qualname__}")["errors"] if code in CHECKS]
    assert not errors, errors


@pytest.mark.parametrize("name", PUBLIC)
def test_public_functions_have_type_hints(name):
    obj = getattr(isdref, name)
    if inspect.isclass(obj):
        return                                     # dataclasses: annotated fields
    sig = inspect.signature(obj)
    missing = [p for p, v in sig.parameters.items() if v.annotation is inspect.Parameter.empty]
    assert not missing and sig.return_annotation is not inspect.Signature.empty, missing


def test_the_package_is_marked_typed():
    assert (Path(isdref.__file__).parent / "py.typed").is_file()
