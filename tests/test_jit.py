"""Compiled code is keyed by a digest of its sources (isdref._jit): a change to any
compiled module, the damping law in particular, is never served from a stale cache."""
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import isdref
from isdref import _jit, engine, kernelgen

PACKAGE = Path(isdref.__file__).parent


def test_every_compiled_module_is_in_the_digest():
    # a module that compiles with numba but is missing from JITTED would be cached by
    # numba's stamp of its own file only: the stale-cache hazard again
    compiled = {p.stem for p in PACKAGE.glob("*.py") if p.stem != "_jit"
                and re.search(r"@(numba\.)?njit\b", p.read_text())}
    # plain functions of other modules compiled where they are used: njit(...)(module.f)
    compiled |= {m for p in PACKAGE.glob("*.py")
                 for m in re.findall(r"\bnjit\([^)]*\)\((\w+)\.", p.read_text())}
    # modules whose constants compiled code folds: `from .m import NAME` in a compiled
    # module (e.g. the measurement rows of isdref.vehicle)
    compiled |= {m for p in PACKAGE.glob("*.py") if p.stem in compiled
                 for m, names in re.findall(r"^from \.(\w+) import \(?([^)\n]*)", p.read_text(),
                                            re.M)
                 if re.search(r"\b[A-Z][A-Z0-9_]+\b", names)}
    assert compiled == set(_jit.JITTED)
    assert not [p.name for p in PACKAGE.glob("*.py")
                if re.search(r"^\s*@numba\.njit", p.read_text(), re.M)]   # all through _jit


def test_digest_follows_every_compiled_source_and_the_version(tmp_path, monkeypatch):
    copy = tmp_path / "isdref"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__", "data"))
    monkeypatch.setattr(_jit, "_PACKAGE", copy)
    _jit.digest.cache_clear()
    try:
        seen = {_jit.digest()}
        for name in _jit.JITTED:
            path = copy / f"{name}.py"
            text = path.read_text()
            path.write_text(text + "\n# a change\n")
            seen.add(_jit.digest.__wrapped__())
            path.write_text(text)
        assert len(seen) == 1 + len(_jit.JITTED)
        monkeypatch.setattr(isdref, "__version__", "0.0.0-other")
        assert _jit.digest.__wrapped__() not in seen
    finally:
        _jit.digest.cache_clear()


def test_kernels_and_numba_caches_live_in_the_build_folder():
    engine.simulate("S0", None, "passive", [0], 0.01, 1e-3)
    build = _jit.build_dir()
    assert build.name == f"build-{_jit.digest()}"
    assert any((build / "kernels").glob("k_*.py"))
    assert Path(engine._sample._cache._cache_path).is_relative_to(build / "numba")
    assert kernelgen._LOADED                       # quarter-car and vehicle kernels alike
    assert all(Path(k._cache._cache_path).is_relative_to(build / "numba")
               for k in kernelgen._LOADED.values())


_PROBE = ("from isdref import engine; "
          "print(repr(float(engine.simulate('S0', None, 'passive', [0], 1.0, 1e-3).J[0, 0, 0])))")


def test_a_changed_law_is_never_served_from_a_warm_cache(tmp_path):
    # the bug: kernels keyed by pattern and law only, numba keyed by the kernel's own
    # file, so a changed controllers.command kept returning the old J1 with warm caches
    copy = tmp_path / "src"
    shutil.copytree(PACKAGE, copy / "isdref", ignore=shutil.ignore_patterns("__pycache__"))
    env = {"PATH": "/usr/bin:/bin", "PYTHONPATH": str(copy),
           "ISDREF_CACHE_DIR": str(tmp_path / "cache"), "HOME": str(tmp_path)}

    def j1():
        out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                             env=env, cwd=tmp_path, timeout=600)
        assert out.returncode == 0, out.stderr
        return float(out.stdout)

    before = j1()
    law = copy / "isdref" / "controllers.py"
    text = law.read_text()
    assert text.count("        return c_fixed\n") == 1
    law.write_text(text.replace("        return c_fixed\n", "        return 2.0 * c_fixed\n"))
    after = j1()                                        # the same cache folder, warm
    assert after != before
    assert after == pytest.approx(before, rel=0.5)      # still a car: stiffer damping
