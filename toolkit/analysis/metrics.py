"""Metrics of episodes, one definition each (DESIGN.md section 4), used by every table,
figure and report of the toolkit.

- search speed (the paper's m²/s): A / T, T the episode's own duration. It rewards
  crashing early: a robot that sees 20 m² and collides after 1 s scores 20 m²/s.
- search rate: A(T_end) / T_budget, T_budget = max_steps · dt of the run's simulator
  config; an episode that ends early keeps the area it had, and scores it over the
  whole budget. Equal to the search speed for episodes that run to the time limit.
- coverage: A / the reachable free area (written by the simulator).
- collided: the episode ended in a collision.
- artifacts found: artifacts of the world whose cells the camera searched by the
  episode's end (the SubT Challenge's score), of the world's total; an episode that ends
  early keeps what it found, like the search rate.
- physical bound: a camera of range r on a robot of top speed v searches at most
  π r² + 2 r v T square metres in time T (a disc of radius r swept along a path of
  length v T); methods are reported as a fraction of it and of an oracle planner.

``eval_summary`` is the table 'autosearch eval' prints: per world, then pooled per world
kind and over all worlds, with the mean searched area A(T_end) beside the speeds.
"""

from __future__ import annotations

from collections import Counter

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from toolkit.analysis.bootstrap import mean_interval
from toolkit.analysis.worldsets import pooled_sets


def budget_s(sim: Mapping[str, Any]) -> float:
    """T_budget = max_steps · dt (s) of a resolved simulator config."""
    return float(sim["max_steps"]) * float(sim["dt"])


def search_speed(area_m2, duration_s) -> np.ndarray:
    """The paper's search speed A / T (m²/s), T each episode's own duration (> 0)."""
    return np.asarray(area_m2, np.float64) / np.asarray(duration_s, np.float64)


def search_rate(area_m2, budget: float) -> np.ndarray:
    """Search rate over the budget A(T_end) / T_budget (m²/s)."""
    return np.asarray(area_m2, np.float64) / float(budget)


def bound_m2(camera_range: float, v_max: float, t) -> np.ndarray:
    """Most area a camera of range r on a robot of top speed v can search in time t:
    π r² + 2 r v t (m²)."""
    return math.pi * camera_range**2 + 2.0 * camera_range * v_max * np.asarray(t, np.float64)


def bound_speed(camera_range: float, v_max: float, t) -> np.ndarray:
    """The physical bound as a speed, (π r² + 2 r v t) / t (m²/s): at the paper's
    r = 5 m, v = 0.6 m/s and t = 500 s, 6.16 m²/s."""
    return bound_m2(camera_range, v_max, t) / np.asarray(t, np.float64)


@dataclasses.dataclass(frozen=True)
class EpisodeMetrics:
    """Per-episode metrics of one run, float64 / bool arrays (n,) in episodes.csv order.

    ``speed_bound`` is each episode's A / bound(T) (the fraction of the bound of its own
    duration, i.e. of its search speed); ``rate_bound`` is A / bound(T_budget).
    """

    world: np.ndarray
    episode: np.ndarray
    alpha: np.ndarray
    area: np.ndarray
    duration: np.ndarray
    speed: np.ndarray
    rate: np.ndarray
    coverage: np.ndarray
    collided: np.ndarray
    speed_bound: np.ndarray
    rate_bound: np.ndarray
    start: np.ndarray
    """float (n, 3) start pose (NaN where the run did not record it): pairs episodes of
    two methods."""
    artifacts: np.ndarray
    """float (n,) artifacts found by the episode's end (NaN where the run did not record
    them: training runs, runs from before artifacts)."""
    artifacts_total: np.ndarray
    """float (n,) artifacts of the episode's world (NaN where not recorded)."""
    seed: np.ndarray
    """int64 (n,) the run's seed of each episode (-1 where episodes.csv has no seed
    column: training runs): pairs episodes of two methods."""

    def select(self, mask: np.ndarray) -> EpisodeMetrics:
        return EpisodeMetrics(**{f.name: getattr(self, f.name)[mask] for f in dataclasses.fields(self)})

    def __len__(self) -> int:
        return len(self.area)


def episode_metrics(columns: Mapping[str, np.ndarray], sim: Mapping[str, Any], kind: str = "eval") -> EpisodeMetrics:
    """Metrics of every episode of a run's columns (``toolkit.rundir.Run.columns``).

    An evaluation's duration is its ``time_s`` and a collision is ``collisions > 0``; a
    training run's duration is ``steps · dt`` and a collision its ``collision`` flag.
    """
    area = np.asarray(columns["searched_m2"], np.float64)
    n = len(area)
    if kind == "train":
        duration = np.asarray(columns["steps"], np.float64) * float(sim["dt"])
        collided = np.asarray(columns["collision"]).astype(bool)
    else:
        duration = np.asarray(columns["time_s"], np.float64)
        collided = np.asarray(columns["collisions"], np.float64) > 0
    if np.any(~(duration > 0)):
        raise ValueError("every episode needs a positive duration")
    budget = budget_s(sim)
    r, v = float(sim["camera_range"]), float(sim["v_max"])
    alpha = np.asarray(columns["alpha"], np.float64) if "alpha" in columns else np.full(n, np.nan)
    start = (np.stack([np.asarray(columns[k], np.float64) for k in ("start_x", "start_y", "start_yaw")], axis=1)
             if all(k in columns for k in ("start_x", "start_y", "start_yaw")) else np.full((n, 3), np.nan))
    found, total = (np.asarray(columns[k], np.float64) if k in columns else np.full(n, np.nan)
                    for k in ("artifacts_found", "artifacts_total"))
    return EpisodeMetrics(
        world=np.asarray(columns["world"]).astype(str), episode=np.asarray(columns["episode"], np.int64),
        alpha=alpha, area=area, duration=duration, speed=search_speed(area, duration),
        rate=search_rate(area, budget), coverage=np.asarray(columns["coverage"], np.float64), collided=collided,
        speed_bound=area / bound_m2(r, v, duration), rate_bound=area / bound_m2(r, v, budget), start=start,
        artifacts=found, artifacts_total=total,
        seed=np.asarray(columns["seed"], np.int64) if "seed" in columns else np.full(n, -1, np.int64))


@dataclasses.dataclass(frozen=True)
class Summary:
    """Mean, max, sample standard deviation (ddof 1; NaN for one value) and bootstrap
    95 % interval of the mean (``toolkit.analysis.bootstrap``) of n values."""

    n: int
    mean: float
    max: float
    std: float
    lo: float
    hi: float

    @classmethod
    def of(cls, values, strata=None) -> Summary:
        x = np.asarray(values, np.float64)
        if x.size == 0:
            nan = float("nan")
            return cls(0, nan, nan, nan, nan, nan)
        lo, hi = mean_interval(x, strata)
        std = float(x.std(ddof=1)) if x.size > 1 else float("nan")
        return cls(int(x.size), float(x.mean()), float(x.max()), std, lo, hi)


def eval_summary(rows: Sequence[dict[str, Any]], kinds: Mapping[str, str] | None = None) -> list[dict[str, Any]]:
    """The summary of an evaluation's rows (``toolkit.evaluate.runner.COLUMNS``): one
    row per world (in order of first appearance), then, over more than one world, the
    pooled rows (``worldsets.pooled_sets``: per world kind of ``kinds``, world name ->
    kind, and all worlds) with ``pooled`` True.

    Each row: ``name``, ``worlds``, ``episodes``, ``searched_mean`` (mean A(T_end), m²:
    an episode that ends early keeps its area, as the search rate counts it),
    ``speed_mean`` and ``speed_max`` (the paper's A/T, m²/s), ``coverage_mean``,
    ``collisions``, ``exhausted``, ``artifacts_mean`` found by the end and
    ``artifacts_total`` (mean of the worlds' totals per episode; NaN and 0 for rows
    without artifact columns), ``ends``: episodes per ``end_reason`` (those that ended
    so; empty for runs written before the column). Pooled rows pool episodes: every
    world of an evaluation has the same number.
    """
    names = list(dict.fromkeys(r["world"] for r in rows))
    sets = [(w, [w], False) for w in names]
    if len(names) > 1:
        sets += [(name, ws, True) for name, ws in pooled_sets(names, kinds or {})]
    out = []
    for name, ws, pooled in sets:
        sel = [r for r in rows if r["world"] in ws]
        area = np.array([r["searched_m2"] for r in sel], np.float64)
        speed = search_speed(area, [r["time_s"] for r in sel])
        out.append({
            "name": name, "pooled": pooled, "worlds": len(ws), "episodes": len(sel),
            "searched_mean": float(area.mean()), "speed_mean": float(speed.mean()), "speed_max": float(speed.max()),
            "coverage_mean": float(np.mean([r["coverage"] for r in sel])),
            "collisions": int(sum(r["collisions"] for r in sel)), "exhausted": int(sum(r["exhausted"] for r in sel)),
            "artifacts_mean": float(np.mean([r.get("artifacts_found", np.nan) for r in sel])),
            "artifacts_total": float(np.mean([r.get("artifacts_total", 0) for r in sel])),
            "ends": dict(Counter(r["end_reason"] for r in sel if r.get("end_reason"))),
        })
    return out
