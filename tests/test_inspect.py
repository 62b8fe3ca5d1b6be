"""`isdref inspect`: listing, network reconstruction, bad files, rendering."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from isdref import inspect_mjcf, mjcf
from isdref.errors import IsdrefError
from isdref.table2 import STRUCTURES


@pytest.mark.parametrize("name", list(STRUCTURES))
def test_committed_models_implement_their_structure(name):
    res = inspect_mjcf.inspect(mjcf.path(name))
    assert res["structure"] == name and res["implements"]
    # the frequency responses agree to round-off (threshold of the crosscheck)
    assert res["freq_response_error"] < 1e-8
    assert all(c["matches_file"] and c["matches_table2"] for c in res["comparison"])
    if name in ("S2", "S3", "S4"):
        f = res["flywheels"][0]
        assert f["I"] / f["r"] ** 2 == pytest.approx(res["reconstructed"]["b"], rel=1e-14)


def test_tampered_model_is_caught(tmp_path):
    # a wrong tendon coefficient (r -> 2r) is a different network: detected dynamically
    text = mjcf.generate("S3").replace('joint="theta_b" coef="0.02"', 'joint="theta_b" coef="0.04"')
    path = tmp_path / "s3_bad.xml"
    path.write_text(text)
    res = inspect_mjcf.inspect(path)
    assert not res["implements"] and res["freq_response_error"] > 1e-3
    assert any("tendon 'k2': coefficients" in c for c in res["causes"])


S4 = mjcf.generate("S4")
# (edit of s4.xml, words every cause must contain): before, each was either
# reported as implementing S4 with exit 0, or ended in a traceback
TAMPERED = {
    "param_k2 deleted": (('<numeric name="param_k2" data="7424.0" />', ""),
                         "param_k2 is missing"),
    "pinion_radius deleted": (('<numeric name="pinion_radius" data="0.02" />', ""),
                              "pinion_radius is missing"),
    "label S2": (('data="S4"', 'data="S2"'), "label 'S2' names 'k1 | c | (b + k2)'"),
    "label unknown": (('data="S4"', 'data="S9"'), "which isdref does not know"),
    "equality": (("<keyframe>", '<equality><joint joint1="travel" joint2="theta_b" '
                                'polycoef="0 1 0 0 0"/></equality><keyframe>'),
                 "equality constraint"),
    "joint damping": (('<joint name="travel" type="slide" axis="0 0 1" />',
                       '<joint name="travel" type="slide" axis="0 0 1" damping="50"/>'),
                      "joint 'travel': damping is 50"),
    "tendon damping": (('name="k1" stiffness="15011.0"', 'name="k1" stiffness="15011.0" damping="9"'),
                       "tendon 'k1': damping is 9"),
    "damper gain": (('gainprm="0 0 -1"', 'gainprm="0 0 -1.1"'), "actuator 'damper': gain"),
    "tire bias": (('biasprm="0 -190000.0 0"', 'biasprm="0.001 -190000.0 0"'),
                  "actuator 'tire': bias"),
    "extra motor": (("</actuator>", '<motor name="extra" joint="travel"/></actuator>'),
                    "actuator 'extra' is not part of the declared S4 model"),
}


@pytest.mark.parametrize("case", list(TAMPERED))
def test_every_difference_is_a_named_cause(tmp_path, case):
    (old, new), words = TAMPERED[case]
    assert old in S4
    path = tmp_path / "s4.xml"
    path.write_text(S4.replace(old, new, 1))
    res = inspect_mjcf.inspect(path)
    assert not res["implements"]
    assert any(words in c for c in res["causes"]), res["causes"]
    from isdref import cli
    assert cli.main(["inspect", str(path)]) == 1


def test_changed_parameter_is_flagged(tmp_path):
    path = tmp_path / "s4_b.xml"
    path.write_text(mjcf.generate("S4", {"b": 1000.0}))
    res = inspect_mjcf.inspect(path)
    b = next(c for c in res["comparison"] if c["parameter"] == "b")
    assert res["implements"] and b["matches_file"] and not b["matches_table2"]


@pytest.mark.parametrize("content, message", [
    ("not xml at all", "not a valid MJCF"),
    ("<mujoco><worldbody><body><joint type='slide'/><geom size='.1'/></body></worldbody>"
     "</mujoco>", "not an isdref suspension model"),
])
def test_not_a_suspension(tmp_path, content, message):
    path = tmp_path / "x.xml"
    path.write_text(content)
    with pytest.raises(IsdrefError, match=message):
        inspect_mjcf.inspect(path)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "isdref.cli", *args], capture_output=True,
                          text=True)


def test_cli_inspect_and_bad_files(tmp_path):
    out = _cli("inspect", str(mjcf.path("S4")))
    assert out.returncode == 0 and "implements S4" in out.stdout and "b = I/r^2 = 3665" in out.stdout
    for args in (("inspect", str(tmp_path / "missing.xml")), ("inspect", __file__),
                 ("inspect", str(mjcf.path("S1")), "--render", str(tmp_path / "x.jpg"))):
        bad = _cli(*args)
        assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr


def test_render_into_unwritable_folder_is_one_line(tmp_path):
    # before: a traceback after the model was inspected
    import os
    folder = tmp_path / "ro"
    folder.mkdir()
    if os.geteuid() == 0:
        if subprocess.run(["chattr", "+i", str(folder)], capture_output=True).returncode:
            pytest.skip("chattr +i not supported here")
    else:
        folder.chmod(0o555)
    try:
        bad = _cli("inspect", str(mjcf.path("S1")), "--render", str(folder / "x.png"))
    finally:
        if os.geteuid() == 0:
            subprocess.run(["chattr", "-i", str(folder)], check=True)
        folder.chmod(0o755)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert "cannot write" in bad.stderr


def test_render(tmp_path):
    import ctypes.util
    if not ctypes.util.find_library("OSMesa"):
        pytest.skip("libosmesa6 not installed (make test installs it as root)")
    png = tmp_path / "s3.png"
    out = _cli("inspect", str(mjcf.path("S3")), "--render", str(png))
    assert out.returncode == 0, out.stderr
    from matplotlib import image
    img = image.imread(png)
    assert img.shape[:2] == (480, 640) and np.std(img) > 0.02        # not a blank frame


# --- every attribute the generator writes, and the response at the damper's limits ----------

_S3 = Path(__file__).resolve().parents[1] / "mjmodels" / "s3.xml"


@pytest.mark.parametrize("old, new, words", [
    ('gainprm="0 0 -1" ctrlrange="0 1000000"', 'gainprm="0 0 -1" ctrlrange="0 2000"',
     "damper"),                                             # PDD needs cmax 9817
    ('biasprm="0 -190000.0 0"', 'biasprm="0 -190000.0 0" forcerange="-50 50"', "force range"),
    ('<fixed name="k3" stiffness="2122.0" springlength="0">',
     '<fixed name="k3" stiffness="2122.0" springlength="0" range="-0.01 0.01">', "tendon 'k3'"),
    ('<accelerometer name="body_acc" site="imu" />',
     '<accelerometer name="body_acc" site="imu" cutoff="5" />', "cutoff"),
    ('timestep="0.001"', 'timestep="0.05"', "timestep 0.05 s"),
    ('integrator="RK4"', 'integrator="Euler"', "option integrator"),
    ('<text name="isdref_vehicle" data="wang2024" />',
     '<text name="isdref_vehicle" data="wang2025" />', "does not know"),
    ('<numeric name="param_k1" data="15128.0" />', '<numeric name="param_k1" data="15128.02" />',
     "15128.02"),
])
def test_inspect_sees_every_attribute_and_the_damper_limits(tmp_path, old, new, words):
    # before: each of these "implements S3" with exit 0, though its response differs by
    # 3-100 % or diverges (the comparison ignored ranges, limits, sensor processing and
    # options; the frequency check ran at the fixed damper only)
    text = _S3.read_text()
    assert text.count(old) == 1
    path = tmp_path / "s3.xml"
    path.write_text(text.replace(old, new))
    res = inspect_mjcf.inspect(path)
    assert not res["implements"]
    assert any(words in c for c in res["causes"]), res["causes"]
    assert inspect_mjcf.inspect(_S3)["implements"]
