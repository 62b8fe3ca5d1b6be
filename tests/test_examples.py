"""Every example of the gallery (examples/) runs, as a user would run it, and draws its
figure: a broken example fails here before it breaks the documentation."""
import ctypes.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("plot_*.py"))


def test_there_are_eight_examples_or_more():
    assert len(EXAMPLES) >= 8


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(path, tmp_path, request):
    if "render" in path.read_text() and not ctypes.util.find_library("OSMesa"):
        pytest.skip("libosmesa6 not installed (make test installs it as root)")
    # an Agg backend whose show() saves the figure: the example must draw something
    shim = tmp_path / "sitecustomize.py"
    shim.write_text("import atexit, matplotlib\nmatplotlib.use('Agg')\n"
                    "import matplotlib.pyplot as plt\n"
                    "def _save(*a, **k):\n"
                    f"    plt.gcf().savefig({str(tmp_path / 'figure.png')!r})\n"
                    "plt.show = _save\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path),
                                                      os.environ.get("PYTHONPATH", "")]))
    if ctypes.util.find_library("OSMesa"):
        env["MUJOCO_GL"] = "osmesa"           # the offscreen renderer, chosen before import
    if "ISDREF_REPORT" in path.read_text():
        # the example reads a report's results: the session's smoke report (writing one
        # is the report tests' job), not a second one
        env["ISDREF_REPORT"] = str(request.getfixturevalue("smoke_report"))
    out = subprocess.run([sys.executable, str(path)], capture_output=True, text=True,
                         cwd=tmp_path, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip()                                   # it reports its numbers
    assert (tmp_path / "figure.png").stat().st_size > 10_000
