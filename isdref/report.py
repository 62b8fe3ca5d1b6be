"""The validation report (the main job): ``isdref report``.

Sections present so far: provenance, the interpretations chosen, and the exact
linear reference for S0-S4 beside Table 2. The report is written atomically: it
is built in a temporary folder beside the target and swapped in only when
complete, so a failed or interrupted run leaves the previous report intact.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
from importlib import metadata
from pathlib import Path

from . import linear, networks, paper
from .road import Road

INTERPRETATIONS = {
    "road": "eq. 14 in the standard form z_r' = -0.111 u z_r + 2 pi n0 sqrt(Gq u) w, "
            "n0 = 0.1 1/m, w unit-intensity white noise (DIGEST section 4)",
    "S4 numerator": "s^2 in the first numerator term of eq. 13 (dimensional analysis; "
                    "DIGEST section 2); S4 is built as k4 + (k2 | (k3 + b))",
    "linear damper": "S1-S4 linear (passive) results use a fixed damper c = 1000 N s/m",
    "gravity": "left out; coordinates are deviations from static equilibrium",
    "body-acceleration gain": "|Z_s''/Z_r'| in 1/s (with respect to road velocity)",
}


def _provenance():
    versions = {}
    for pkg in ("isdref", "numpy", "scipy", "control", "mujoco", "matplotlib", "pandas"):
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                                cwd=Path(__file__).parent, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = None
    return {"versions": versions, "git_commit": commit}


def build():
    """Compute the report's results.

    Returns
    -------
    dict
        ``provenance``, ``interpretations`` and ``linear`` (one row per structure).
    """
    return {"provenance": _provenance(), "interpretations": INTERPRETATIONS,
            "linear": [linear.summary(name, {}, None, Road()) for name in networks.STRUCTURES]}


def _markdown(res):
    t2 = paper.table2()
    lines = ["# isdref validation report", "",
             "Paper: Wang et al., World Electric Vehicle Journal 2024, 15(1), 8.", "",
             "## Provenance", ""]
    lines += [f"- {k}: {v}" for k, v in res["provenance"]["versions"].items()]
    lines += [f"- git commit: {res['provenance']['git_commit']}", "", "## Interpretations", ""]
    lines += [f"- **{k}**: {v}" for k, v in res["interpretations"].items()]
    lines += ["", "## Exact linear reference (fixed damper, Lyapunov RMS)", "",
              "| structure | J1 m/s^2 (paper) | J2 m (paper) | J3 N (paper) | min damping ratio | stationary |",
              "|---|---|---|---|---|---|"]
    for row in res["linear"]:
        p = t2[row["structure"]]
        lines.append(f"| {row['structure']} | {row['J1']:.4g} ({p['J1']}) | {row['J2']:.4g} "
                     f"({p['J2']}) | {row['J3']:.5g} ({p['J3']}) | "
                     f"{row['min_damping_ratio']:.3g} at {row['min_damping_freq_hz']:.3g} Hz | "
                     f"{'yes' if row['stationary'] else 'NO'} |")
    lines += ["", "Only S0 is a passive design in the paper; the S1-S4 rows use the fixed damper "
              "c = 1000 N s/m in place of the PDD law, so they are not comparable with Table 2.",
              ""]
    return "\n".join(lines)


def write(out):
    """Build the report and write it atomically to folder `out`.

    Returns
    -------
    pathlib.Path
        The report folder.
    """
    out = Path(out).resolve()
    res = build()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        (tmp / "results.json").write_text(json.dumps(res, indent=2))
        (tmp / "report.md").write_text(_markdown(res))
        old = None
        if out.exists():
            old = out.with_name(f".{out.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            out.rename(old)
        tmp.rename(out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out
