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

    .venv/bin/python benchmarks/mutation_summary.py > validation/mutation-report.txt
"""
import json
import sys
from collections import Counter
from pathlib import Path

from mutmut.stats import status_by_exit_code

DETECTED = {"killed", "timeout", "segfault", "caught by type check"}
UNDETECTED = {"survived", "no tests"}
EQUIVALENT_FILE = Path("validation/mutation-equivalent.txt")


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
    total, lines, undetected = Counter(), [], []
    for meta in metas:
        codes = json.loads(meta.read_text()).get("exit_code_by_key", {})
        counts = Counter()
        for name, code in codes.items():
            status = status_by_exit_code[code]
            kind = classify(status, name, equivalent)
            counts[kind] += 1
            counts[status] += 1
            if kind == "undetected":
                undetected.append(f"{name}  ({status})")
        total.update(counts)
        module = str(meta.relative_to(root))[:-len(".meta")]
        lines.append(_row(module, counts))
    print("mutmut results: score = detected / (detected + undetected); detected = killed, "
          "timeout or crashed; equivalent mutants (reviewed, validation/"
          "mutation-equivalent.txt) leave the denominator")
    print("\n".join(lines))
    print(_row("all", total))
    print("\nundetected mutants (`.venv/bin/mutmut show NAME`):")
    print("\n".join(f"  {s}" for s in undetected) or "  none")
    if equivalent:
        print("\nequivalent mutants (reviewed):")
        print("\n".join(f"  {k}  {v}" for k, v in sorted(equivalent.items())))


def _row(module, counts):
    scored = counts["detected"] + counts["undetected"]
    score = f"{100 * counts['detected'] / scored:5.1f} %" if scored else "    -  "
    return (f"{module:26s} {score}  detected {counts['detected']:4d} (killed "
            f"{counts['killed']:4d}, timeout {counts['timeout']:3d})  undetected "
            f"{counts['undetected']:3d} (no tests {counts['no tests']:3d})  equivalent "
            f"{counts['equivalent']:3d}  not run {counts['not run']:4d}")


if __name__ == "__main__":
    main()
