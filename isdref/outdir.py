"""Safe output folders: nothing isdref writes deletes what it did not write.

An output folder (the validation report) is built in a temporary folder beside its
target and swapped in only when complete. The rules:

* the target is refused when it is ``/``, a home folder, the current folder or one
  of its ancestors, a folder holding a ``.git`` entry, or a folder that holds the
  running isdref or its Python environment;
* an existing target must be empty or an isdref output of the same kind: a folder
  whose manifest (``isdref-manifest.json``) lists every file in it. Anything else
  is refused before any computation;
* the parent must accept a new folder: checked by creating the temporary folder
  before any computation (so read-only, immutable and file-in-the-way parents
  fail at once, with one clear line);
* one writer at a time: a lock (``flock``) on a hidden file beside the target;
  a second writer fails at once with a clear line;
* the swap is atomic where Linux allows it (``renameat2(RENAME_EXCHANGE)``); the
  old folder is kept until the new one is in place, and then only the files its
  manifest lists are deleted -- a folder left holding anything else is kept, and
  said so;
* a manifest read back is never trusted: a listed file is deleted only when its path
  stays inside the old folder without passing through a link, it is a regular file,
  and its content has the SHA-256 recorded when it was written (a listed folder only
  when it is a real, empty folder there); anything else is left alone;
* on any failure, SIGINT or SIGTERM (raised as KeyboardInterrupt by the command
  line), the temporary folder, the lock and the parent folders it created are removed;
  a build folder that a killed writer (SIGKILL) left beside the target, marked with
  that writer's process id, is removed by the next writer, under the lock;
* folder and file modes follow the user's umask.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import errno
import fcntl
import hashlib
import json
import os
import shutil
import stat
import sys
import tempfile
from pathlib import Path, PurePosixPath

from .errors import IsdrefError

MANIFEST = "isdref-manifest.json"
_BUILD_MARK = ".isdref-build"        # in a build folder until its commit: the writer's pid
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _listing(folder):
    """Relative paths of every file and folder below `folder` (folders end in '/')."""
    out = []
    for root, dirs, files in os.walk(folder):
        rel = Path(root).relative_to(folder)
        out += [f"{(rel / d).as_posix()}/" for d in dirs] + [(rel / f).as_posix() for f in files]
    return sorted(out)


def _forbidden(target):
    """Why `target` must never be replaced, or None."""
    cwd = Path.cwd().resolve()
    if target == Path(target.anchor):
        return "it is the file-system root"
    homes = {Path.home().resolve(), Path("/root"), Path("/home")}
    if target in homes or target.parent == Path("/home"):
        return "it is a home folder"
    if target == cwd or target in cwd.parents:
        return "it is the current folder or one of its ancestors"
    if (target / ".git").exists():
        return "it holds a .git entry (a repository)"
    package = Path(__file__).resolve().parent
    for held in (package, Path(sys.prefix).resolve()):
        if target == held or target in held.parents:
            return f"it holds {held}"
    return None


def check_target(out, kind):
    """Validate an output folder before any computation.

    Parameters
    ----------
    out : str or Path
        The folder to write.
    kind : str
        What isdref writes there (e.g. ``'report'``); an existing folder must be
        an isdref output of this kind.

    Returns
    -------
    Path
        The resolved target.

    Raises
    ------
    IsdrefError
        With the reason the target is refused.
    """
    target = Path(out).expanduser().resolve()
    why = _forbidden(target)
    if why:
        raise IsdrefError(f"refusing to write the {kind} to {target}: {why}")
    if target.exists() or target.is_symlink():
        if not target.is_dir() or target.is_symlink():
            raise IsdrefError(f"{target} exists and is not a folder")
        entries = _listing(target)
        if entries:
            manifest = _read_manifest(target)
            if manifest is None or manifest.get("kind") != kind:
                raise IsdrefError(f"{target} exists and is not an isdref {kind} (no {MANIFEST} "
                                  f"of kind {kind!r}); refusing to replace it: choose a new "
                                  "folder or remove it yourself")
            foreign = sorted(set(entries) - set(manifest["files"]) - {MANIFEST})
            if foreign:
                shown = ", ".join(foreign[:5]) + (" ..." if len(foreign) > 5 else "")
                raise IsdrefError(f"{target} holds files isdref did not write ({shown}); "
                                  "refusing to replace it: move them or choose another folder")
    ancestor = target.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise IsdrefError(f"cannot create {target}: {ancestor} is not a folder")
    return target


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _inside(folder, rel):
    """``folder / rel`` when `rel` is a plain relative path that stays inside `folder`
    and passes through no link (the resolved path is the literal one), else None."""
    parts = PurePosixPath(rel.rstrip("/")).parts
    if not parts or rel.startswith("/") or any(p in ("..", ".", "") for p in parts):
        return None
    literal = Path(os.path.realpath(folder)).joinpath(*parts)
    path = Path(folder).joinpath(*parts)
    return path if os.path.realpath(path) == str(literal) else None


def _read_manifest(folder):
    try:
        data = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    ok = isinstance(data, dict) and isinstance(data.get("files"), list)
    return data if ok else None


def read_back(folder, kind, prefix=""):
    """The files an isdref output folder holds, read back as the rules above say.

    Parameters
    ----------
    folder : str or Path
        An isdref output folder.
    kind : str
        Its kind (``'report'``).
    prefix : str
        Only the files whose path starts with it (``'figures/'``).

    Returns
    -------
    dict
        ``{relative path: bytes}`` of every listed file under `prefix`.

    Raises
    ------
    IsdrefError
        When the folder has no valid manifest of that kind, or a listed file leaves the
        folder, passes through a link, is not a regular file, or no longer has the
        content whose SHA-256 the manifest recorded.
    """
    folder = Path(folder)
    manifest = _read_manifest(folder) if folder.is_dir() and not folder.is_symlink() else None
    digests = manifest.get("sha256") if manifest else None
    if manifest is None or manifest.get("kind") != kind or not isinstance(digests, dict):
        raise IsdrefError(f"{folder}: not an isdref {kind} (no valid {MANIFEST} with digests)")
    out = {}
    for rel in manifest["files"]:
        if not isinstance(rel, str) or rel.endswith("/") or not rel.startswith(prefix):
            continue
        path = _inside(folder, rel)
        try:
            regular = path is not None and stat.S_ISREG(os.lstat(path).st_mode)
        except OSError:
            regular = False
        if not regular:
            raise IsdrefError(f"{folder}: {rel!r} is not a file inside the {kind}")
        data = path.read_bytes()
        if hashlib.sha256(data).hexdigest() != digests.get(rel):
            raise IsdrefError(f"{folder / rel}: changed since isdref wrote it")
        out[rel] = data
    return out


def _exchange(a, b):
    """Swap two paths atomically (Linux renameat2); False where unsupported."""
    libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
    fn = getattr(libc, "renameat2", None)
    if fn is None:
        return False
    res = fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if res == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


class OutputFolder:
    """A folder written atomically and safely (see the module docstring).

    Use as a context manager: ``with OutputFolder(out, 'report') as tmp:`` write
    the files into ``tmp`` (a Path); on normal exit the folder is swapped in with
    its manifest, on any exception (or interrupt) everything isdref created is
    removed and the old folder is untouched.

    Parameters
    ----------
    out : str or Path
    kind : str
        What is written (``'report'``).
    """

    def __init__(self, out, kind):
        self.kind = kind
        self.target = check_target(out, kind)
        self.tmp = None
        self._lock_fd = None
        self._made = []                 # parent folders this writer created, outermost first
        self.kept_old = None

    def __enter__(self):
        try:
            self._made_parents()
            self._lock()
            self._remove_stale_builds()
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.build-",
                                             dir=self.target.parent))
            os.chmod(self.tmp, 0o777 & ~_umask())
            (self.tmp / _BUILD_MARK).write_text(f"{os.getpid()}\n")
        except OSError as exc:
            self._abandon()
            raise IsdrefError(f"cannot write the {self.kind} to {self.target}: "
                              f"{exc.strerror or exc}") from None
        return self.tmp

    def __exit__(self, kind, value, tb):
        if kind is not None:
            self._abandon()
            return False
        try:
            self._commit()
        except BaseException:
            self._abandon()
            raise
        self._unlock()
        return False

    def _made_parents(self):
        missing = []
        p = self.target.parent
        while not p.exists():
            missing.append(p)
            p = p.parent
        for folder in reversed(missing):
            folder.mkdir()
            self._made.append(folder)

    def _abandon(self):
        """Remove what this writer created: the build folder, the lock, and the parent
        folders it made (when they are still empty)."""
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None
        self._unlock()
        for folder in reversed(self._made):
            try:
                folder.rmdir()
            except OSError:
                break

    def _remove_stale_builds(self):
        """Build folders of an earlier writer of this target that was killed (SIGKILL leaves
        them): under the lock no other writer is alive, and only folders that carry this
        module's mark, written by a process that is gone, are removed."""
        for p in self.target.parent.glob(f".{self.target.name}.build-*"):
            mark = p / _BUILD_MARK
            if p.is_symlink() or not p.is_dir() or mark.is_symlink() or not mark.is_file():
                continue
            try:
                pid = int(mark.read_text().strip())
            except (OSError, ValueError):
                continue
            if not _alive(pid):
                shutil.rmtree(p, ignore_errors=True)

    # --- lock ---------------------------------------------------------------------
    def _lock_path(self):
        return self.target.parent / f".{self.target.name}.isdref-lock"

    def _lock(self):
        path = self._lock_path()
        while True:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise IsdrefError(f"another isdref process is writing {self.target} (lock "
                                  f"{path}); try again when it has finished") from None
            try:                                   # the holder before us may have unlinked it
                same = os.stat(path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self._lock_fd = fd
                return
            os.close(fd)

    def _unlock(self):
        if self._lock_fd is None:
            return
        try:
            os.unlink(self._lock_path())
        except FileNotFoundError:
            pass
        os.close(self._lock_fd)
        self._lock_fd = None

    # --- commit -------------------------------------------------------------------
    def _commit(self):
        (self.tmp / _BUILD_MARK).unlink()
        files = _listing(self.tmp)
        manifest = {"kind": self.kind, "writer": "isdref", "files": files,
                    "sha256": {rel: _sha256(self.tmp / rel) for rel in files
                               if not rel.endswith("/")}}
        (self.tmp / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
        if self.target.exists():
            check_target(self.target, self.kind)           # still ours after the build?
            if _exchange(self.tmp, self.target):
                old, self.tmp = self.tmp, None           # now the old report: never abandoned
            else:
                old = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.old-",
                                            dir=self.target.parent))
                os.rmdir(old)
                os.rename(self.target, old)
                try:
                    os.rename(self.tmp, self.target)
                except OSError:
                    os.rename(old, self.target)          # the old report back in place
                    raise
                self.tmp = None
            self._remove_old(old)
        else:
            os.rename(self.tmp, self.target)
            self.tmp = None

    def _remove_old(self, old):
        """Delete what the old folder's manifest lists and it can prove it wrote (module
        docstring); keep anything else."""
        manifest = _read_manifest(old) or {"files": []}
        digests = manifest.get("sha256") if isinstance(manifest.get("sha256"), dict) else {}
        listed = {r for r in manifest["files"] if isinstance(r, str)}
        for rel in sorted(listed, key=lambda r: (r.endswith("/"), -r.count("/"))):
            path = _inside(old, rel)
            if path is None:
                continue
            try:
                mode = os.lstat(path).st_mode
                if rel.endswith("/"):
                    if stat.S_ISDIR(mode):
                        os.rmdir(path)
                elif stat.S_ISREG(mode) and digests.get(rel) == _sha256(path):
                    os.unlink(path)
            except OSError:
                pass
        own = old / MANIFEST
        if own.is_file() and not own.is_symlink():
            own.unlink()
        try:
            old.rmdir()
        except OSError:
            keep = self.target.with_name(f"{self.target.name}.previous")
            if not keep.exists():
                os.rename(old, keep)
                old = keep
            self.kept_old = old
