"""Summary of a mutmut run (``make mutation``): the score per module and every survivor.

Reads mutmut 3's result files (``mutants/**/*.py.meta``, an exit code per mutant) and
classifies each mutant with mutmut's own table (``mutmut.stats.status_by_exit_code``):

- detected: killed by a test, timed out (a mutant that makes a test loop or crawl), or a
  crashed test process;
- undetected: survived, or no test calls the mutated function;
- equivalent: a survivor whose diff changes no behaviour, listed with its reason in
  ``validation/mutation-equivalent.txt`` (``NAME  reason`` per line); these leave the
  denominator, which is then the mutants that change behaviour;
- not run: not checked yet (an interrupted run).

The score is detected / (detected + undetected), per module and overall. Each undetected
mutant is listed by name (``.venv/bin/mutmut show NAME`` prints its diff).

When ``validation/mutation-sample.json`` exists (``benchmarks/mutation_sample.py``), the run
is a census of the mutants run before the sample was drawn plus a random sample of the
rest; the score over all mutants is then the stratified ratio estimate
(D_census + N_rest d_sample) / (D + U)_census + N_rest (d + u)_sample per module, summed over
modules, with a 95 % interval from 4000 seeded bootstrap resamples of each module's sample.

    .venv/bin/python benchmarks/mutation_summary.py > validation/mutation-report.txt
"""
import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.stats import beta

from mutmut.stats import status_by_exit_code

DETECTED = {"killed", "timeout", "segfault", "caught by type check"}
UNDETECTED = {"survived", "no tests"}
EQUIVALENT_FILE = Path("validation/mutation-equivalent.txt")
SAMPLE_FILE = Path("validation/mutation-sample.json")


def equivalents(path=EQUIVALENT_FILE):
    """Mutant name -> reason, from the reviewed list of equivalent mutants."""
    if not path.exists():
        return {}
    rows = (line.split(None, 1) for line in path.read_text().splitlines()
            if line.strip() and not line.startswith("#"))
    return {row[0]: row[1].strip() if len(row) > 1 else "" for row in rows}


def classify(status, name, equivalent):
    """One of detected, undetected, equivalent, not run."""
    if status in DETECTED:
        return "detected"
    if status in UNDETECTED:
        return "equivalent" if name in equivalent else "undetected"
    return "not run" if status == "not checked" else "detected"


def main(root=Path("mutants")):
    metas = sorted(root.rglob("*.py.meta"))
    if not metas:
        sys.exit("no mutmut results under mutants/: run `make mutation` first")
    equivalent = equivalents()
    design = json.loads(SAMPLE_FILE.read_text()) if SAMPLE_FILE.exists() else None
    total, lines, undetected, applied, strata = Counter(), [], [], [], {}
    unsampled_pending = 0
    for meta in metas:
        codes = json.loads(meta.read_text()).get("exit_code_by_key", {})
        module = str(meta.relative_to(root))[:-len(".meta")]
        sampled = set(design["sample"].get(module, [])) if design else set()
        counts, census, sample = Counter(), Counter(), []
        for name, code in codes.items():
            status = status_by_exit_code[code]
            kind = classify(status, name, equivalent)
            counts[kind] += 1
            counts[status] += 1
            if name in sampled:
                sample.append(kind)
            else:
                census[kind] += 1
                unsampled_pending += kind == "not run"
            if kind == "undetected":
                undetected.append(f"{name}  ({status})")
            elif kind == "equivalent":
                applied.append(name)
        total.update(counts)
        lines.append(_row(module, counts))
        if design:
            strata[module] = (census, sample, design["stratum_size"].get(module, 0))
    stats = root / "mutmut-stats.json"
    commit = json.loads(stats.read_text()).get("git_commit") if stats.exists() else None
    print(f"mutants of the source at commit {commit or 'unknown'}")
    print("mutmut results: score = detected / (detected + undetected); detected = killed, "
          "timeout or crashed; equivalent mutants (reviewed, validation/"
          "mutation-equivalent.txt) leave the denominator")
    print("\n".join(lines))
    print(_row("all", total))
    if design and unsampled_pending:   # a finished census needs no estimate
        print(_estimate(strata))
    print("\nundetected mutants (`.venv/bin/mutmut show NAME`):")
    print("\n".join(f"  {s}" for s in undetected) or "  none")
    if applied:
        print("\nequivalent mutants (survived; reviewed, out of the denominator):")
        print("\n".join(f"  {k}  {equivalent[k]}" for k in sorted(applied)))


def _ratio(strata, pick, pending_as=None):
    """Stratified ratio estimate of the score.

    `pick` maps a module's sample list to the one used (itself, or a bootstrap resample);
    sampled mutants not run yet are left out, or counted as `pending_as`.
    """
    det = und = 0.0
    for census, sample, n_rest in strata.values():
        s = [pending_as if k == "not run" else k for k in pick(sample)]
        s = [k for k in s if k is not None and k != "not run"]
        det += census["detected"] + (n_rest * s.count("detected") / len(s) if s else 0)
        und += census["undetected"] + (n_rest * s.count("undetected") / len(s) if s else 0)
    return det / (det + und)


def _exact_lower(strata):
    """Lower 95 % bound of the score with the sampled stratum's undetected fraction at its
    Clopper-Pearson upper bound (pooled over the modules' samples)."""
    kinds = [k for _, s, _ in strata.values() for k in s if k in ("detected", "undetected")]
    x, n = kinds.count("undetected"), len(kinds)
    u_hi = float(beta.ppf(0.975, x + 1, n - x)) if n else 1.0
    det = und = 0.0
    for census, sample, n_rest in strata.values():
        scored = sum(k in ("detected", "undetected") for k in sample) / max(len(sample), 1)
        det += census["detected"] + n_rest * scored * (1 - u_hi)
        und += census["undetected"] + n_rest * scored * u_hi
    return det / (det + und)


def _estimate(strata):
    """The score over all mutants (census + sample) and its 95 % bootstrap interval."""
    rng = np.random.default_rng(15)
    point = _ratio(strata, lambda s: s)
    boot = [_ratio(strata, lambda s: [s[i] for i in rng.integers(0, len(s), len(s))])
            for _ in range(4000)]
    lo, hi = np.percentile(boot, [2.5, 97.5])
    n = sum(len(s) for _, s, _ in strata.values())
    if not any("undetected" in s for _, s, _ in strata.values()):
        lo = _exact_lower(strata)     # the bootstrap collapses: exact binomial bound
    rest = sum(r for _, _, r in strata.values())
    census = sum(sum(c[k] for k in ("detected", "undetected", "equivalent"))
                 for c, _, _ in strata.values())
    text = (f"estimate over all mutants (census of {census} + random sample of {n} of the "
            f"{rest} others): {100 * point:.2f} % (95 % interval {100 * lo:.1f}-"
            f"{100 * hi:.1f} %)")
    pending = sum(s.count("not run") for _, s, _ in strata.values())
    if pending:
        low = _ratio(strata, lambda s: s, "undetected")
        high = _ratio(strata, lambda s: s, "detected")
        text += (f"\n  {pending} sampled mutants not run (left out above); counted all "
                 f"undetected: {100 * low:.1f} %, all detected: {100 * high:.1f} %")
    return text


def _row(module, counts):
    scored = counts["detected"] + counts["undetected"]
    score = f"{100 * counts['detected'] / scored:5.1f} %" if scored else "    -  "
    return (f"{module:26s} {score}  detected {counts['detected']:4d} (killed "
            f"{counts['killed']:4d}, timeout {counts['timeout']:3d})  undetected "
            f"{counts['undetected']:3d} (no tests {counts['no tests']:3d})  equivalent "
            f"{counts['equivalent']:3d}  not run {counts['not run']:4d}")


if __name__ == "__main__":
    main()
