"""Three-engine cross-validation: MuJoCo vs the linear reference vs the fast engine.

For each structure:

* ``freq_response``: continuous-time linearization of the MuJoCo model (central
  differences of ``mj_forward``) against python-control's frequency response of
  the reference model, max relative error over 0.1-30 Hz and the three outputs.
  The models are linear, so the differences are exact up to round-off:
  THRESHOLDS allow 1e-8 (measured ~1e-12).
* ``mujoco_vs_exact`` (passive): MuJoCo RK4 at dt = 1e-3 s on a road path, against
  the exact first-order-hold response to the same piecewise-linear path:
  normalized RMS error of the three time histories. RK4's global error at this
  step is ~7e-7 of the signal: threshold 1e-5.
* ``mujoco_vs_fast`` (passive) and ``mujoco_vs_fast_pdd``: MuJoCo against the fast
  engine on the same path. Both integrate the same equations with the same RK4
  tableau, the same stage inputs and the same law code, so they differ by
  round-off only (measured ~1e-10): threshold 1e-6.

Each check also reports the relative differences of the RMS values J1-J3.
"""
from __future__ import annotations

import numpy as np

from . import engine, linear, mjengine, quartercar
from .networks import STRUCTURES
from .road import Road

THRESHOLDS = {"freq_response": 1e-8, "mujoco_vs_exact": 1e-5, "mujoco_vs_fast": 1e-6,
              "mujoco_vs_fast_pdd": 1e-6}
FREQS_HZ = np.logspace(-1, np.log10(30.0), 200)


def _nrmse(a, b):
    """Largest normalized RMS error over rows (outputs)."""
    return float(np.max(np.sqrt(np.mean((a - b) ** 2, axis=1) / np.mean(b**2, axis=1))))


def _rms_diff(a, b):
    ra, rb = np.sqrt(np.mean(a**2, axis=1)), np.sqrt(np.mean(b**2, axis=1))
    return dict(zip(("J1", "J2", "J3"), (np.abs(ra - rb) / rb).tolist()))


def _entry(name, error, extra=None):
    out = {"error": error, "threshold": THRESHOLDS[name], "pass": bool(error <= THRESHOLDS[name])}
    if extra:
        out["rms_rel_diff"] = extra
    return out


def check_structure(structure, duration=10.0, dt=1e-3, seed=0, road=None):
    """Run every check for one structure.

    Returns
    -------
    dict
        ``{check: {'error', 'threshold', 'pass', ['rms_rel_diff']}}``.
    """
    road = road or Road()
    car = quartercar.build(structure)
    c = car.params["c"]
    A, B, C, D = mjengine.linearize(structure)
    s = 2j * np.pi * FREQS_HZ
    ref = linear.frequency_response(car, c, FREQS_HZ)
    n = A.shape[0]
    H = np.array([C @ np.linalg.solve(si * np.eye(n) - A, B)[:, 0] + D[:, 0] for si in s]).T
    out = {"freq_response": _entry("freq_response", float(np.max(np.abs(H - ref) / np.abs(ref))))}
    n_steps = int(round(duration / dt))
    z = road.sample(n_steps, dt, np.random.default_rng(seed))
    exact = linear.path_response(car, c, z, dt)
    mj = mjengine.simulate_path(structure, z, dt, "passive")[:3]
    fast = engine.simulate(structure, None, "passive", [seed], duration, dt, road_paths=z[None],
                           record_every=1).history[0, 0, :3]
    out["mujoco_vs_exact"] = _entry("mujoco_vs_exact", _nrmse(mj, exact), _rms_diff(mj, exact))
    out["mujoco_vs_fast"] = _entry("mujoco_vs_fast", _nrmse(mj, fast), _rms_diff(mj, fast))
    mj_pdd = mjengine.simulate_path(structure, z, dt, "pdd")[:3]
    fast_pdd = engine.simulate(structure, None, "pdd", [seed], duration, dt, road_paths=z[None],
                               record_every=1).history[0, 0, :3]
    out["mujoco_vs_fast_pdd"] = _entry("mujoco_vs_fast_pdd", _nrmse(mj_pdd, fast_pdd),
                                       _rms_diff(mj_pdd, fast_pdd))
    return out


def run(structures=tuple(STRUCTURES), **kwargs):
    """Cross-validation of several structures: ``{structure: check_structure(...)}``."""
    return {name: check_structure(name, **kwargs) for name in structures}


def table(results):
    """The results as text lines for people."""
    lines = [f"{'structure':9s} {'check':20s} {'error':>10s} {'threshold':>10s}  result"]
    for name, checks in results.items():
        for check, r in checks.items():
            lines.append(f"{name:9s} {check:20s} {r['error']:10.2e} {r['threshold']:10.0e}  "
                         f"{'pass' if r['pass'] else 'FAIL'}")
    return lines
