"""Output safety: nothing isdref writes deletes what it did not write.

Before these guards `isdref report --out DIR` replaced whatever DIR held (`--out .`
in a repository wiped it), a second concurrent report crashed, SIGTERM left a
hidden build folder, the report folder got mode 0700 and MuJoCo left
MUJOCO_LOG.TXT in the working folder.
"""
import contextlib
import io
import os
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
                             text=True, timeout=120)                # a second process, too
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
    _, err = proc.communicate(timeout=60)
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
