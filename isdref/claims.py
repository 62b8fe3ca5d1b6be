"""The paper's claims C1-C7 and the one rule that judges them.

Every study that checks a claim states it as named checks, each True when that part of
the claim holds on our numbers; :func:`verdict` turns them into the report's three
words (every part holds, some do, none does), the rule its legend states.
"""
from __future__ import annotations

from dataclasses import dataclass

from . import paper

VERDICTS = ("reproduced", "partly reproduced", "not reproduced")


def verdict(checks: dict) -> str:
    """'reproduced' when every check holds, 'partly reproduced' when some do, 'not
    reproduced' when none does.

    Parameters
    ----------
    checks : dict
        ``{part of the claim: bool}``, at least one.
    """
    held = [bool(v) for v in checks.values()]
    if not held:
        raise ValueError("a claim needs at least one check")
    return VERDICTS[0] if all(held) else VERDICTS[1] if any(held) else VERDICTS[2]


@dataclass(frozen=True)
class Claim:
    """One claim of the paper against our numbers.

    Attributes
    ----------
    claim : str
        Its id, ``C1`` ... ``C7`` (text from :func:`isdref.paper.claims`).
    checks : dict
        ``{part of the claim: bool}``: what decides the verdict.
    ours, paper :
        The numbers behind it, ours and the paper's.
    explanation : str
        How the checks were made, with the numbers.
    summary : str, optional
        One line for the findings.
    where : str, optional
        The report's section with the evidence.
    row_label : str, optional
        What the rows of ``ours`` are.
    """

    claim: str
    checks: dict
    ours: object
    paper: object
    explanation: str
    summary: str | None = None
    where: str | None = None
    row_label: str | None = None

    @property
    def text(self) -> str:
        """The claim as the paper makes it."""
        return paper.claims()[self.claim]["text"]

    @property
    def verdict(self) -> str:
        """:func:`verdict` of the checks."""
        return verdict(self.checks)

    def to_dict(self) -> dict:
        """JSON-ready: claim, text, verdict, checks, ours, paper, explanation and the
        optional fields that are set."""
        out = {"claim": self.claim, "text": self.text, "verdict": self.verdict,
               "checks": {k: bool(v) for k, v in self.checks.items()}, "ours": self.ours,
               "paper": self.paper, "explanation": self.explanation}
        out.update({k: getattr(self, k) for k in ("summary", "where", "row_label")
                    if getattr(self, k) is not None})
        return out
