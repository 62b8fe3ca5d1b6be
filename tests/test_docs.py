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
