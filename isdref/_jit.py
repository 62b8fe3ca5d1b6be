"""Compiled code keyed by its sources: numba's ``njit`` with a cache folder per build.

numba's on-disk cache is indexed by the modification time and size of the file that
defines a function; a change in a function it calls from another file (the damping
law of :mod:`isdref.controllers` inside the engine's kernels) goes unseen, so warm
caches return the old law's numbers (numba issue 1833). Every compiled function of
isdref is therefore cached under a folder named by a digest of every module that
holds compiled code, the kernel generator's template included, of
``isdref.__version__`` and of numba's and MuJoCo's versions (the native control
callback reads mjData at offsets of one MuJoCo build): a change to any of them is a new
folder, compiled afresh. Nothing else in numba's configuration changes (the folder
is set only while isdref's own functions are decorated).

The cache root is ``$ISDREF_CACHE_DIR``, else ``$XDG_CACHE_HOME/isdref`` (``~/.cache``
when unset), else a per-user temporary folder when that is not writable.
"""
from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from contextlib import contextmanager
from importlib.metadata import version as _version
from pathlib import Path

import numba
from numba.core import config

# every module whose functions numba compiles (tests/test_jit.py checks the list is whole)
# (quartercar and linear hold plain numpy functions that _exact compiles; vehicle the rows'
# numbers and this module the fast-math flags, which compiled code folds in)
JITTED = ("_exact", "_jit", "controllers", "engine", "kernelgen", "linear", "mjengine",
          "quartercar", "realize", "road", "vehicle", "vehiclesim")
_PACKAGE = Path(__file__).resolve().parent
# fast-math without nnan/ninf (blow-ups stay visible) and without reassoc/contract: the
# arithmetic follows the source order, so kernels specialized per law agree bit for bit
FASTMATH = {"nsz", "arcp"}


@functools.cache
def digest():
    """Hex digest of the compiled sources, isdref's, numba's and MuJoCo's versions (16 digits)."""
    from . import __version__
    versions = f"isdref {__version__}; numba {numba.__version__}; mujoco {_version('mujoco')}"
    h = hashlib.sha256(versions.encode())
    for name in JITTED:
        h.update(name.encode() + b"\0" + (_PACKAGE / f"{name}.py").read_bytes() + b"\0")
    return h.hexdigest()[:16]


def _writable(folder):
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
        return True
    except OSError:
        return False


@functools.cache
def build_dir():
    """This build's cache folder, ``<root>/build-<digest>`` (created; see the module
    docstring for the root)."""
    roots = []
    if os.environ.get("ISDREF_CACHE_DIR"):
        roots.append(Path(os.environ["ISDREF_CACHE_DIR"]))
    roots.append(Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "isdref")
    roots.append(Path(tempfile.gettempdir()) / f"isdref-cache-{os.getuid()}")
    for root in roots:
        folder = root / f"build-{digest()}"
        if _writable(folder):
            return folder
    raise OSError(f"no writable cache folder among {', '.join(map(str, roots))}")


@contextmanager
def _cache_dir():
    """numba's CACHE_DIR set to this build's folder while a dispatcher is made."""
    previous = config.CACHE_DIR
    config.CACHE_DIR = str(build_dir() / "numba")
    try:
        yield
    finally:
        config.CACHE_DIR = previous


def njit(**options):
    """``numba.njit(**options)`` whose on-disk cache (``cache=True``) lives in
    :func:`build_dir`."""
    def decorate(func):
        with _cache_dir():
            return numba.njit(**options)(func)
    return decorate


def cfunc(signature, **options):
    """``numba.cfunc(signature, **options)`` (compiled at once) with its cache in
    :func:`build_dir`."""
    def decorate(func):
        with _cache_dir():
            return numba.cfunc(signature, **options)(func)
    return decorate
