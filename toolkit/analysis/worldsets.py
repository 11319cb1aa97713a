"""Pooled world sets: what every pooled row and panel of the toolkit pools, named once.

A run over many worlds is read per world kind (``tunnel``, ``urban``, ``subt-urban``,
from the world bank: ``toolkit.analysis.runs.world_kinds``) and over all its worlds.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

ALL = "all worlds"
#: More worlds than this are shown pooled by default (a panel or row per world would
#: bury the comparison).
AUTO_WORLDS = 6


def pooled_sets(worlds: Sequence[str], kinds: Mapping[str, str]) -> list[tuple[str, list[str]]]:
    """(name, worlds) of each pooled set of ``worlds``: one per world kind, in order of
    first appearance, where every world has a kind and they are of two kinds or more
    (one kind is all worlds); then all worlds."""
    worlds = list(dict.fromkeys(worlds))
    of = [kinds.get(w, "") for w in worlds]
    out = []
    if all(of) and len(set(of)) > 1:
        out = [(k, [w for w, kw in zip(worlds, of) if kw == k]) for k in dict.fromkeys(of)]
    return out + [(ALL, worlds)]


def set_label(name: str, worlds: int) -> str:
    """How tables and panels name a pooled set: "all 18 worlds", "tunnel (9 worlds)"."""
    if name == ALL and worlds > 1:
        return f"all {worlds} worlds"
    return f"{name} ({worlds} world{'s' if worlds != 1 else ''})"
