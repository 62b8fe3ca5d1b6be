"""Statistics of Monte Carlo studies on common random roads: seed lists and 95 % confidence
intervals of means (Student's t with seeds - 1 degrees of freedom)."""
from __future__ import annotations

import math

import numpy as np

from .errors import IsdrefError


def ci95(values):
    """Mean and 95 % half-width of per-seed values: t_{0.975, n-1} s / sqrt(n) (0 for one
    seed).

    Parameters
    ----------
    values : array_like
        One value per seed.

    Returns
    -------
    (float, float)
    """
    from scipy import stats
    a = np.asarray(values, dtype=float)
    if a.size < 2:
        return float(a.mean()), 0.0
    return float(a.mean()), float(stats.t.ppf(0.975, a.size - 1) * a.std(ddof=1)
                                  / math.sqrt(a.size))


def seed_list(seeds):
    """Seeds 0 .. seeds - 1 of a study with intervals (which need two)."""
    if isinstance(seeds, bool) or not (isinstance(seeds, int) and seeds >= 2):
        raise IsdrefError(f"a study's 95 % intervals need at least 2 seeds, got {seeds!r}")
    return list(range(seeds))
