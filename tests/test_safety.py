"""Output safety: nothing isdref writes deletes what it did not write.

Before these guards `isdref report --out DIR` replaced whatever DIR held (`--out .`
in a repository wiped it), a second concurrent report crashed, SIGTERM left a
hidden build folder, the report folder got mode 0700 and MuJoCo left
MUJOCO_LOG.TXT in the working folder.
"""
import contextlib
import io
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import time

from types import SimpleNamespace

import pytest

from isdref import cli as isdref_cli
from isdref import outdir
from isdref.errors import IsdrefError

ISDREF = [sys.executable, "-m", "isdref.cli"]


def cli(*args, cwd=None):
    """The command line in-process (cli.main), run from `cwd`."""
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    try:
        os.chdir(cwd or old)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = isdref_cli.main(list(args))
    finally:
        os.chdir(old)
    return SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def _refused(out, *needles):
    lines = out.stderr.strip().splitlines()
    return (out.returncode == 2 and len(lines) == 1 and lines[0].startswith("isdref: error:")
            and all(n in lines[0] for n in needles))


def test_report_refuses_a_repository_and_the_current_folder(tmp_path):
    repo = tmp_path / "repo"
    repo.mkdir()
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    (repo / "source.py").write_text("precious = 1\n")
    for target in (".", str(repo)):
        out = cli("report", "--out", target, cwd=repo)
        assert _refused(out, "refusing"), out.stderr
        # refused before any work: no build folder, lock or report left beside the source
        assert sorted(p.name for p in repo.iterdir()) == [".git", "source.py"]
        assert sorted(p.name for p in tmp_path.iterdir()) == ["repo"]
    assert (repo / "source.py").read_text() == "precious = 1\n" and (repo / ".git").is_dir()


@pytest.mark.parametrize("target", ["/", "~"])
def test_report_refuses_root_and_home(target):
    assert _refused(cli("report", "--out", os.path.expanduser(target)), "refusing")


def test_report_refuses_a_folder_that_is_not_a_report(tmp_path):
    folder = tmp_path / "data"
    folder.mkdir()
    (folder / "measurements.csv").write_text("1,2,3\n")
    assert _refused(cli("report", "--out", str(folder)), "is not an isdref report")
    assert (folder / "measurements.csv").read_text() == "1,2,3\n"


def test_report_refuses_bad_parents_before_any_work(tmp_path):
    (tmp_path / "file").write_text("x")
    assert _refused(cli("report", "--out", str(tmp_path / "file" / "rep")), "not a folder")
    locked = tmp_path / "locked"
    locked.mkdir()
    if os.geteuid() == 0:                  # root ignores modes: make the folder immutable
        if subprocess.run(["chattr", "+i", str(locked)], capture_output=True).returncode:
            pytest.skip("chattr +i not supported here")
    else:
        locked.chmod(0o555)
    try:
        out = cli("report", "--out", str(locked / "rep"))
        assert _refused(out, "cannot write the report"), out.stderr
    finally:
        if os.geteuid() == 0:
            subprocess.run(["chattr", "-i", str(locked)], check=True)
        locked.chmod(0o755)
    assert list(locked.iterdir()) == []


def _fake_report(tmp, text="new"):
    (tmp / "figures").mkdir()
    (tmp / "figures" / "a.png").write_text(text)
    (tmp / "index.html").write_text(text)


def test_replace_keeps_foreign_files_and_swaps_atomically(tmp_path):
    out = tmp_path / "rep"
    with outdir.OutputFolder(out, "report") as tmp:
        _fake_report(tmp, "old")
    assert (out / outdir.MANIFEST).is_file()
    with outdir.OutputFolder(out, "report") as tmp:
        _fake_report(tmp, "new")
    assert (out / "index.html").read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]     # old copy and lock gone
    (out / "notes.txt").write_text("mine")
    with pytest.raises(IsdrefError, match="did not write"):
        outdir.OutputFolder(out, "report")
    assert (out / "notes.txt").read_text() == "mine"


def _write_manifest(out, **changes):
    path = out / outdir.MANIFEST
    manifest = json.loads(path.read_text())
    manifest.update(changes)
    path.write_text(json.dumps(manifest))


def test_a_tampered_manifest_deletes_nothing_outside(tmp_path):
    # the old report's manifest is read back, never trusted: entries that leave the folder
    # (../, absolute) are ignored, and so is a listed file whose content is not what the
    # report wrote
    out = tmp_path / "rep"
    victim, absolute = tmp_path / "victim.txt", tmp_path / "elsewhere" / "abs.txt"
    absolute.parent.mkdir()
    victim.write_text("keep")
    absolute.write_text("keep")
    with outdir.OutputFolder(out, "report") as tmp:
        _fake_report(tmp, "old")
    files = json.loads((out / outdir.MANIFEST).read_text())["files"]
    _write_manifest(out, files=files + ["../victim.txt", str(absolute), "figures/../../victim.txt"])
    (out / "index.html").write_text("edited by the user")           # not what was written
    with outdir.OutputFolder(out, "report") as tmp:
        _fake_report(tmp, "new")
    assert victim.read_text() == "keep" and absolute.read_text() == "keep"
    assert (out / "index.html").read_text() == "new"
    kept = tmp_path / "rep.previous"
    assert (kept / "index.html").read_text() == "edited by the user"   # kept, not deleted
    assert not (kept / "figures").exists()                            # verified: deleted


def test_a_symlinked_subfolder_is_never_followed(tmp_path):
    out, mine = tmp_path / "rep", tmp_path / "myfigs"
    with outdir.OutputFolder(out, "report") as tmp:
        _fake_report(tmp, "old")
    shutil.rmtree(out / "figures")
    mine.mkdir()
    (mine / "a.png").write_text("old")          # same name and content as the report's file
    (out / "figures").symlink_to(mine)
    with outdir.OutputFolder(out, "report") as tmp:
        _fake_report(tmp, "new")
    assert (mine / "a.png").read_text() == "old"
    assert (tmp_path / "rep.previous" / "figures").is_symlink()
    assert (out / "figures" / "a.png").read_text() == "new" and not (out / "figures").is_symlink()


def test_an_old_manifest_without_digests_deletes_nothing(tmp_path):
    # a manifest that cannot prove what was written (no digests, as before this check, or a
    # forged one) leaves every file where it is, in rep.previous
    out = tmp_path / "rep"
    with outdir.OutputFolder(out, "report") as tmp:
        _fake_report(tmp, "old")
    _write_manifest(out, sha256={"index.html": "0" * 64})
    with outdir.OutputFolder(out, "report") as tmp:
        _fake_report(tmp, "new")
    assert (tmp_path / "rep.previous" / "index.html").read_text() == "old"


def test_failure_leaves_old_folder_and_no_debris(tmp_path):
    out = tmp_path / "rep"
    with outdir.OutputFolder(out, "report") as tmp:
        _fake_report(tmp, "old")
    with pytest.raises(RuntimeError):
        with outdir.OutputFolder(out, "report") as tmp:
            _fake_report(tmp, "new")
            raise RuntimeError("interrupted")
    assert (out / "index.html").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_second_writer_fails_with_one_line(tmp_path):
    out = tmp_path / "rep"
    with outdir.OutputFolder(out, "report"):
        with pytest.raises(IsdrefError, match="another isdref process is writing"):
            with outdir.OutputFolder(out, "report"):
                pass
        res = subprocess.run(ISDREF + ["report", "--out", str(out)], capture_output=True,
                             text=True)                             # a second process, too
        assert _refused(res, "another isdref process")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_modes_follow_umask(tmp_path):
    code = ("import os, sys; os.umask(0o027); from isdref import outdir\n"
            "with outdir.OutputFolder(sys.argv[1], 'report') as t:\n"
            "    (t / 'index.html').write_text('x')\n")
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "rep")], check=True)
    assert stat.S_IMODE((tmp_path / "rep").stat().st_mode) == 0o750
    assert stat.S_IMODE((tmp_path / "rep" / "index.html").stat().st_mode) == 0o640


def test_sigterm_cleans_up(tmp_path):
    proc = subprocess.Popen(ISDREF + ["report", "--out", str(tmp_path / "rep")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # the point of interest is a build under way: wait for its folder (a hang is caught
    # by the per-test timeout, not by a clock here)
    while not any(p.name.startswith(".rep.build-") for p in tmp_path.iterdir()):
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    # Python runs the handler when the main thread next returns from compiled code (a numba
    # compilation or a kernel call), which on a loaded machine with cold caches can take
    # minutes: no clock here either, the per-test timeout catches a hang
    try:
        _, err = proc.communicate()
    finally:
        proc.kill()                                   # a no-op once it has exited
    assert proc.returncode == 143 and "terminated" in err
    assert list(tmp_path.iterdir()) == []


def test_mujoco_leaves_no_log_file(tmp_path):
    # a NaN state makes MuJoCo warn (mjWARN_BADQVEL), which by default it writes to
    # MUJOCO_LOG.TXT in the working folder; isdref reads data.warning instead
    code = ("import mujoco, numpy as np\nfrom isdref import mjcf, mjengine\n"
            "m = mujoco.MjModel.from_xml_path(str(mjcf.path('S0')))\n"
            "d = mujoco.MjData(m)\nd.qvel[:] = np.nan\nmujoco.mj_step(m, d)\n"
            "assert d.warning[mujoco.mjtWarning.mjWARN_BADQVEL].number > 0\n")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path, capture_output=True)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_a_failed_write_removes_the_parents_it_made(tmp_path):
    out = tmp_path / "a" / "b" / "rep"
    with pytest.raises(RuntimeError):
        with outdir.OutputFolder(out, "report") as tmp:
            _fake_report(tmp)
            raise RuntimeError("terminated")
    assert list(tmp_path.iterdir()) == []                    # a/, a/b/ gone with the build


def test_a_killed_writers_build_is_removed_by_the_next(tmp_path):
    # SIGKILL leaves the build folder: the next writer removes it under the lock when its
    # mark names a process that is gone; a folder without the mark is not isdref's to remove
    out = tmp_path / "rep"
    code = ("import os, sys\nfrom isdref import outdir\n"
            "with outdir.OutputFolder(sys.argv[1], 'report') as t:\n"
            "    (t / 'index.html').write_text('partial')\n    os._exit(9)\n")
    subprocess.run([sys.executable, "-c", code, str(out)])
    stale = [p for p in tmp_path.iterdir() if p.name.startswith(".rep.build-")]
    assert len(stale) == 1
    lookalike = tmp_path / ".rep.build-mine"
    lookalike.mkdir()
    (lookalike / "notes.txt").write_text("mine")
    with outdir.OutputFolder(out, "report") as tmp:
        _fake_report(tmp)
    assert not stale[0].exists()
    assert (lookalike / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == [".rep.build-mine", "rep"]


def test_a_full_disk_is_one_line_and_leaves_the_old_report(tmp_path, monkeypatch):
    import errno
    out = tmp_path / "rep"
    with outdir.OutputFolder(out, "report") as tmp:
        _fake_report(tmp, "old")

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(out))

    monkeypatch.setattr(outdir, "_sha256", full)            # while the manifest is written
    with pytest.raises(OSError):
        with outdir.OutputFolder(out, "report") as tmp:
            _fake_report(tmp, "new")
    assert (out / "index.html").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]
    from isdref import report
    monkeypatch.setattr(report, "write", full)
    res = SimpleNamespace(**dict(zip(("code", "err"), _main("report", "--out", str(out)))))
    assert res.code == 2 and res.err.strip().splitlines() == [
        f"isdref: error: No space left on device ({out})"]


def _main(*args):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = isdref_cli.main(list(args))
    return code, err.getvalue()
