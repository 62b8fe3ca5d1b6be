"""Draw a seeded random sample of the mutants a mutmut run has not reached yet.

A full ``make mutation`` takes hours on two cores, most of it in the mutants whose tests
are slow (mutmut runs the cheap ones first). This script turns an interrupted run into a
stratified estimate: the mutants already run are a census of their stratum; the ones not
run form a second stratum, from which it draws a random sample (per module, proportional
to its size, at least ``--min-per-module``) and writes it to
``validation/mutation-sample.json``. Run those mutants (``make mutation MUTANTS="..."``,
the names are printed one per line); ``benchmarks/mutation_summary.py`` then estimates the
score over all mutants with a 95 % interval.

    .venv/bin/python benchmarks/mutation_sample.py --size 300 --seed 15
"""
import argparse
import json
import random
import sys
from collections import defaultdict
from pathlib import Path

SAMPLE_FILE = Path("validation/mutation-sample.json")


def not_run_by_module(root=Path("mutants")):
    """Module path -> names of its mutants without a result."""
    out = defaultdict(list)
    for meta in sorted(root.rglob("*.py.meta")):
        codes = json.loads(meta.read_text()).get("exit_code_by_key", {})
        module = str(meta.relative_to(root))[:-len(".meta")]
        out[module] += sorted(k for k, v in codes.items() if v is None)
    return {k: v for k, v in out.items() if v}


def draw(stratum, size, seed, min_per_module):
    """Proportional allocation of `size` draws over the modules (seeded, sorted input)."""
    total = sum(len(v) for v in stratum.values())
    rng = random.Random(seed)
    sample = {}
    for module, names in sorted(stratum.items()):
        n = min(len(names), max(min_per_module, round(size * len(names) / total)))
        sample[module] = sorted(rng.sample(names, n))
    return sample


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=300, help="total sample size")
    p.add_argument("--seed", type=int, default=15)
    p.add_argument("--min-per-module", type=int, default=10)
    args = p.parse_args(argv)
    if args.size < 1 or args.min_per_module < 1:
        sys.exit("--size and --min-per-module must be positive")
    if not any(Path("mutants").rglob("*.py.meta")):
        sys.exit("no mutmut results under mutants/: start `make mutation` first")
    stratum = not_run_by_module()
    if not stratum:
        sys.exit("every mutant has a result: nothing to sample (a census needs no sample)")
    sample = draw(stratum, args.size, args.seed, args.min_per_module)
    SAMPLE_FILE.write_text(json.dumps({
        "seed": args.seed,
        "stratum_size": {m: len(v) for m, v in stratum.items()},
        "sample": sample}, indent=1) + "\n")
    print("\n".join(n for names in sample.values() for n in names))


if __name__ == "__main__":
    main()
