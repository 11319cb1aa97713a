"""What differs among runs that a table or figure sets side by side: the worlds they
ran, their episode budgets, their other simulator settings. Each difference is one
sentence that the output carries (a figure's note and sidecar, a report's
paragraph), so that CFE on procedural worlds never stands beside MFE on SubT without a
word. Where a comparison would be meaningless the output refuses or leaves it out
instead (pooled panels over different worlds, paired ratios of different episodes).
"""

from __future__ import annotations

from collections.abc import Sequence

from toolkit.analysis.metrics import budget_s
from toolkit.analysis.runs import AnalysisRun, world_kinds
from toolkit.analysis.tables import CROPS, varying_keys

#: The fields of the episode budget (named by their own sentence).
BUDGET = ("max_steps", "dt")


def describe_worlds(worlds: Sequence[str], kinds: dict[str, str]) -> str:
    """"18 worlds: tunnel, urban", "urban_circuit_practice_03", "3 worlds"."""
    if len(worlds) == 1:
        return worlds[0]
    known = list(dict.fromkeys(kinds.get(w, "") for w in worlds))
    return f"{len(worlds)} worlds" + (f": {', '.join(known)}" if all(known) else "")


def differences(runs: Sequence[AnalysisRun]) -> list[str]:
    """One sentence per way ``runs`` differ (none when they ran the same worlds under
    one setting)."""
    notes = []
    by_worlds: dict[frozenset, list[AnalysisRun]] = {}
    for r in runs:
        by_worlds.setdefault(frozenset(r.worlds), []).append(r)
    if len(by_worlds) > 1:
        parts = [f"{', '.join(x.label for x in rs)} on {describe_worlds(rs[0].worlds, world_kinds(rs[0]))}"
                 for rs in by_worlds.values()]
        notes.append(f"the runs ran on different worlds ({'; '.join(parts)}): compare them only where they share "
                     "worlds")
    budgets: dict[float, list[str]] = {}
    for r in runs:
        budgets.setdefault(budget_s(r.sim), []).append(r.label)
    if len(budgets) > 1:
        parts = [f"{b:g} s: {', '.join(labels)}" for b, labels in budgets.items()]
        notes.append(f"the runs have different episode budgets ({'; '.join(parts)}): their areas, speeds and rates "
                     "are over different times")
    # observation crops are left out: only a learned policy reads them, from its checkpoint
    other = [k for k in varying_keys([r.sim for r in runs]) if k not in BUDGET and k not in CROPS]
    if other:
        notes.append(f"the runs differ in simulator settings ({', '.join(other)}): each row and legend names its "
                     "setting")
    return notes
