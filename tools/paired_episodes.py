"""Compare two evaluation runs start by start: where does method A lose to method B?

Both runs must have evaluated the same worlds, seed and starts (e.g. two methods under
one ``heldout_*.yaml``); their episodes are paired by world and episode id
(``toolkit.analysis.pairing``, as the report's paired ratios are). Per kind of world
(from the run's world bank; without it, the name up to its first digit), it prints the
mean searched m² of each, the number of episodes in which A searched less than
``--below`` times what B searched from the same start ("lost"), and A / B over the
other episodes. A mean can hide that a policy matches a planner on most starts and
fails on a few:

    python tools/paired_episodes.py runs/ppo_test runs/cfe_test
"""

from __future__ import annotations

import argparse
import re
import sys
from collections import defaultdict

from toolkit.analysis.metrics import episode_metrics
from toolkit.analysis.pairing import pair_episodes
from toolkit.analysis.runs import AnalysisRun, load_run, world_kinds
from toolkit.errors import AutosearchError

COMMAND = "tools/paired_episodes.py"


def load(folder: str) -> AnalysisRun:
    """An evaluation run, checked by the analysis' reader (one-line refusals)."""
    return load_run(folder, "eval", COMMAND)


def group_of(world: str, kinds: dict[str, str]) -> str:
    """The world's kind from its bank, else its name up to the first digit."""
    return kinds.get(world) or re.match(r"\D*", world).group(0) or world


def compare(a: AnalysisRun, b: AnalysisRun, below: float) -> list[tuple]:
    """Per group: (group, episodes, mean A, mean B, lost, A / B over the rest)."""
    ma, mb = (episode_metrics(r.run.columns, r.sim) for r in (a, b))
    p = pair_episodes(ma, mb)
    if not p:
        raise AutosearchError(f"the runs cannot be paired: {p.reason}: pair runs of one evaluation config and seed")
    kinds = world_kinds(a)
    pairs = defaultdict(list)
    for w, x, y in zip(ma.world[p.a], ma.area[p.a], mb.area[p.b]):
        pairs[group_of(str(w), kinds)].append((float(x), float(y)))
    rows = []
    for g, ab in sorted(pairs.items()):
        lost = [x < below * y for x, y in ab]
        rest = [(x, y) for (x, y), lo in zip(ab, lost) if not lo]
        ratio = sum(x for x, _ in rest) / max(sum(y for _, y in rest), 1e-9) if rest else float("nan")
        rows.append((g, len(ab), sum(x for x, _ in ab) / len(ab), sum(y for _, y in ab) / len(ab), sum(lost), ratio))
    return rows


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_a", help="evaluation run folder of method A")
    p.add_argument("run_b", help="evaluation run folder of method B (same config, seed and starts)")
    p.add_argument("--below", type=float, default=0.5, help="A lost a start when it searched under this times B")
    args = p.parse_args(argv)
    try:
        if not 0 < args.below <= 1:
            raise AutosearchError("--below must be in (0, 1]")
        rows = compare(load(args.run_a), load(args.run_b), args.below)
    except AutosearchError as e:
        sys.exit(f"error: {e}")
    width = max(len("worlds"), *(len(r[0]) for r in rows))
    print(f"{'worlds':{width}} {'episodes':>8} {'A m²':>7} {'B m²':>7} {'lost':>5} {'A/B rest':>8}")
    for g, n, ma, mb, lost, ratio in rows:
        print(f"{g:{width}} {n:8d} {ma:7.0f} {mb:7.0f} {lost:5d} {ratio:8.3f}")


if __name__ == "__main__":
    main()
