"""Episodes grouped per method x setting x world, and the summary table of every
metric over those groups (the rows of the report's tables).

A *setting* is a run's resolved simulator config; runs of one method, setting and world
pool their episodes. Its label names only the simulator fields that differ among the
runs being compared (e.g. "LiDAR 30 m, random start").
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from typing import Any

import numpy as np

from toolkit.analysis.bootstrap import ratio_interval
from toolkit.analysis.metrics import EpisodeMetrics, Summary, budget_s, bound_speed, episode_metrics
from toolkit.analysis.pairing import Pairing, pair_episodes
from toolkit.analysis.runs import AnalysisRun, short, world_kinds

#: Simulator fields an oracle planner does not use (it plans on the ground truth and
#: searches with the camera; crops are observations): an oracle run matches runs that
#: differ from it only in these.
ORACLE_FREE = ("lidar_range", "lidar_beams", "crop_size", "crop_resolution", "crop_scales", "crop_pooling")
ORACLE = "oracle-camera-frontier"


def _label(key: str, value: Any) -> str:
    if key == "lidar_range":
        return f"LiDAR {value:g} m"
    if key == "random_start":
        return "random start" if value else "fixed start"
    if key == "lidar_beams":
        return f"{value} beams"
    if key == "max_steps":
        return f"{value} steps"
    return f"{key}={value}"


def sim_key(sim: dict[str, Any], drop: Sequence[str] = ()) -> str:
    """A hashable, canonical form of a simulator config (without ``drop``)."""
    return json.dumps({k: v for k, v in sim.items() if k not in drop}, sort_keys=True)


#: Observation-crop fields: named in a setting's label only when nothing else differs
#: (frontier methods do not read the crops).
CROPS = ("crop_size", "crop_resolution", "crop_scales", "crop_pooling")


def varying_keys(sims: Sequence[dict[str, Any]]) -> list[str]:
    """Simulator fields whose values differ among ``sims`` (sorted)."""
    keys = sorted({k for s in sims for k in s})
    return [k for k in keys if len({json.dumps(s.get(k), sort_keys=True) for s in sims}) > 1]


def label_keys(sims: Sequence[dict[str, Any]]) -> list[str]:
    """The fields that setting labels name: those that vary, crops only when alone."""
    keys = varying_keys(sims)
    rest = [k for k in keys if k not in CROPS]
    return rest or keys


def setting_label(sim: dict[str, Any], keys: Sequence[str]) -> str:
    return ", ".join(_label(k, sim.get(k)) for k in keys)


def alpha_label(alpha: tuple[float, float] | None) -> str:
    """"α 0.5" (fixed), "α U(0.25, 0.75)" (drawn per episode), "" (no alpha)."""
    if alpha is None:
        return ""
    lo, hi = alpha
    return f"α {lo:g}" if lo == hi else f"α U({lo:g}, {hi:g})"


def describe_setting(sim: dict[str, Any], alpha: tuple[float, float] | None, keys: Sequence[str],
                     with_alpha: bool = True) -> str:
    """What sets a run apart in a table: the simulator fields ``keys`` of ``sim`` and
    (``with_alpha``) its alpha; "" when neither."""
    return ", ".join(x for x in (setting_label(sim, keys), alpha_label(alpha) if with_alpha else "") if x)


@dataclasses.dataclass
class Group:
    """The episodes of one method in one setting on one world (runs pooled)."""

    method: str
    """What tables call the runs' method: their label, else the method."""
    world: str
    kind: str
    """World kind from its bank (``subt-urban``, ``tunnel``, ...), "" when unknown."""
    setting: str
    """Label of the setting among the compared runs ("" when all share it)."""
    sim: dict[str, Any]
    runs: list[str]
    metrics: EpisodeMetrics
    base_method: str = ""
    """The registry's method the runs ran (``method`` may be a label)."""
    alpha: tuple[float, float] | None = None
    """The runs' alpha setting (``AnalysisRun.alpha``)."""

    @property
    def name(self) -> str:
        """Legend name: short method name and, where settings differ, the setting."""
        return short(self.method) + (f" ({self.setting})" if self.setting else "")


def groups(runs: Sequence[AnalysisRun]) -> list[Group]:
    """Groups in the order of the runs, then of their worlds. Runs of one method at
    two alpha settings are two groups, whose settings name their alpha."""
    keys = label_keys([r.sim for r in runs])
    alphas: dict[str, set] = {}
    for r in runs:
        alphas.setdefault(r.display, set()).add(r.alpha)
    out: dict[tuple, Group] = {}
    for r in runs:
        kinds = world_kinds(r)
        m = episode_metrics(r.run.columns, r.sim, r.kind)
        setting = describe_setting(r.sim, r.alpha, keys, with_alpha=len(alphas[r.display]) > 1)
        for w in r.worlds:
            sel = m.select(m.world == w)
            k = (r.display, sim_key(r.sim), r.alpha, w)
            if k in out:
                g = out[k]
                g.runs.append(r.label)
                g.metrics = concat([g.metrics, sel])
            else:
                out[k] = Group(r.display, w, kinds.get(w, ""), setting, r.sim, [r.label], sel, r.method, r.alpha)
    return list(out.values())


def concat(parts: Sequence[EpisodeMetrics]) -> EpisodeMetrics:
    """The episodes of ``parts`` (at least one) in order, as one EpisodeMetrics."""
    return EpisodeMetrics(**{f.name: np.concatenate([getattr(m, f.name) for m in parts])
                             for f in dataclasses.fields(parts[0])})


def oracle_for(g: Group, all_groups: Sequence[Group]) -> Group | None:
    """The oracle group of ``g``'s world whose setting differs at most in what the
    oracle does not use."""
    key = sim_key(g.sim, ORACLE_FREE)
    for o in all_groups:
        if o.method == ORACLE and o.world == g.world and sim_key(o.sim, ORACLE_FREE) == key:
            return o
    return None


def ratio(a: np.ndarray, b: np.ndarray, pair: bool, strata_a=None, strata_b=None) -> dict[str, Any]:
    """mean(a) / mean(b) with its bootstrap interval (``toolkit.analysis.bootstrap``)."""
    mb = float(np.mean(b))
    value = float(np.mean(a)) / mb if mb > 0 else float("inf")
    lo, hi = ratio_interval(a, b, paired=pair, strata_a=strata_a, strata_b=strata_b)
    return {"ratio": value, "lo": lo, "hi": hi, "paired": pair}


def paired_ratio(a: np.ndarray, b: np.ndarray, pairing: Pairing, strata_a=None, strata_b=None) -> dict[str, Any]:
    """:func:`ratio` of the per-episode values ``a`` and ``b`` of two runs: paired
    where ``pairing`` pairs their episodes, else unpaired (``strata_a``, ``strata_b``:
    labels kept fixed in every resample, e.g. the episodes' worlds)."""
    if pairing:
        return ratio(a[pairing.a], b[pairing.b], True, None if strata_a is None else np.asarray(strata_a)[pairing.a])
    return ratio(a, b, False, strata_a, strata_b)


def summary_rows(all_groups: Sequence[Group]) -> list[dict[str, Any]]:
    """Per group: episodes, search speed (A/T) and search rate (A/T_budget) as
    ``Summary``, mean coverage, episodes with a collision, fraction of the physical
    bound (of the speed: mean of A / bound(T); of the rate: mean rate / bound speed at
    T_budget) and of the oracle (mean rate / the oracle's, with interval; None without
    an oracle run of that world), and artifacts found by the end as ``Summary`` (n = 0
    for runs without them) of ``artifacts_total`` (0 when unknown)."""
    rows = []
    for g in all_groups:
        m = g.metrics
        budget = budget_s(g.sim)
        o = oracle_for(g, all_groups) if g.method != ORACLE else None
        rows.append({
            "method": g.method, "name": g.name, "world": g.world, "kind": g.kind, "setting": g.setting,
            "episodes": len(m), "speed": Summary.of(m.speed), "rate": Summary.of(m.rate),
            "coverage": float(m.coverage.mean()), "collided": int(m.collided.sum()),
            "speed_bound": float(m.speed_bound.mean()), "rate_bound": float(m.rate_bound.mean()),
            "bound_speed_budget": float(bound_speed(g.sim["camera_range"], g.sim["v_max"], budget)),
            "oracle": None if o is None else paired_ratio(m.rate, o.metrics.rate, pair_episodes(m, o.metrics)),
            "artifacts": Summary.of(m.artifacts[np.isfinite(m.artifacts)]),
            "artifacts_total": int(np.nanmax(m.artifacts_total)) if np.isfinite(m.artifacts_total).any() else 0,
        })
    return rows
