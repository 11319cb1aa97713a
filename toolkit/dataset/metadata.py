"""The metadata of a new collection: Minari's keys (with the ``env_spec`` that
``recover_environment`` builds the env from), ours, and a description written from the
settings."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from toolkit.dataset import schema
from toolkit.dataset.config import CollectConfig
from toolkit.frontier.decision import DECISION_FEATURES, candidate_features
from toolkit.gym_spec import env_spec_json
from toolkit.methods import method_source
from toolkit.provenance import code_permalink, file_sha256, git_commit, git_identity, package_versions
from toolkit.settings import to_plain
from toolkit.worldgen.bank import WorldBank


def _description(cfg: CollectConfig, bank: WorldBank) -> str:
    lo, hi = cfg.alpha_range
    alpha = "" if not cfg.uses_alpha else f", alpha {lo:g}" if lo == hi else f", alpha ~ U({lo:g}, {hi:g})"
    names = ", ".join(bank.names[:4]) + (f" and {len(bank) - 4} more" if len(bank) > 4 else "")
    shard = "" if cfg.shard[1] == 1 else f", shard {cfg.shard[0]}/{cfg.shard[1]}"
    expert = "" if cfg.expert is None else f" labelled by {cfg.expert}"
    expert += f", guided by {cfg.guide.method}" if cfg.guide.enabled else ""
    d = cfg.decisions
    driven = f", guide-follower's controller driving, clearance {d.clearance:g} m" if d.driver == "guide" else ""
    kind = f"decisions (up to {d.candidates} candidates every {d.interval} steps{driven})" if d.enabled else "rollouts"
    return (f"{cfg.method} {kind}{expert}{alpha} on {len(bank)} world(s) of {Path(cfg.worlds).name} ({names}): "
            f"{cfg.episodes} episodes of up to {cfg.sim.max_steps} steps of {cfg.sim.dt:g} s, seed {cfg.seed}{shard}")


def credits(authors, commit: str | None) -> dict[str, Any]:
    """Minari's ``author``, ``author_email`` and ``code_permalink``: the authors given,
    else git's user (name and email); the permalink only where the code has a URL
    (``minari show`` prints it as a link; a dataset without one leaves it out)."""
    name, email = git_identity()
    authors, emails = (list(authors), []) if authors else ([name] if name else [], [email] if email else [])
    link = code_permalink(commit)
    return {"author": authors, "author_email": emails, **({"code_permalink": link} if link else {})}


def decisions_entry(cfg: CollectConfig) -> dict[str, Any]:
    """metadata ``decisions`` of a decision collection: the selector's settings (its
    planner's alpha; None for a learned selector, whose checkpoint holds it) and the
    names of the features, in their stored order."""
    d = cfg.decisions
    return {"method": cfg.method, "alpha": float(cfg.alpha_range[0]) if cfg.method in ("camera-frontier",
                                                                                         "map-frontier") else None,
            "candidates": d.candidates, "interval": d.interval, "spacing": d.spacing, "driver": d.driver,
            "clearance": d.clearance, "far_utility": d.far_utility,
            "candidate_features": list(candidate_features(d.far_utility)),
            "decision_features": list(DECISION_FEATURES)}


def build_metadata(cfg: CollectConfig, bank: WorldBank, dataset_id: str, argv: list[str] | None) -> dict[str, Any]:
    """Every metadata key except the totals and size (the writer adds those). A decision
    collection has no ``env_spec``: the env it would rebuild steps the simulator, not
    decisions."""
    r = cfg.episode_range
    commit, versions = git_commit(), package_versions()
    decisions = decisions_entry(cfg) if cfg.decisions.enabled else None
    obs_space, act_space = (schema.decision_spaces(decisions) if decisions else
                            (schema.observation_space(cfg.sim), schema.action_space(cfg.sim)))
    return {
        "dataset_id": dataset_id,
        "data_format": schema.DATA_FORMAT,
        "minari_version": schema.MINARI_VERSION,
        "observation_space": schema.space_json(obs_space),
        "action_space": schema.space_json(act_space),
        "jpeg_encoding": False,
        "format": schema.FORMAT,
        "format_version": schema.FORMAT_VERSION,
        "description": cfg.description or _description(cfg, bank),
        "algorithm_name": cfg.method,
        **credits(cfg.author, commit),
        **({} if decisions else {"env_spec": env_spec_json(cfg.worlds, bank.names, cfg.sim)}),
        "sim_config": cfg.sim.to_dict(),
        "policy": {
            "method": cfg.method,
            "alpha_range": list(cfg.alpha_range) if cfg.uses_alpha else None,
            "source": method_source(cfg.method),
            "frontier": to_plain(cfg.frontier) if cfg.uses_alpha else None,
            **({"fallback": to_plain(cfg.fallback)} if cfg.method == "ppo-fallback" else {}),
            "expert": cfg.expert,
        },
        "seed": cfg.seed,
        "worlds": [{"name": w.name, "bank": 0, "reachable_area_m2": float(w.reachable_area_m2)} for w in bank],
        "world_banks": [{"file": str(cfg.worlds), "sha256": file_sha256(cfg.worlds)}],
        "collection": {
            "episodes_planned": cfg.episodes,
            "shard": list(cfg.shard),
            "episode_indices": [r.start, r.stop],
            "envs": cfg.envs,
            "complete": False,
            "command": list(argv if argv is not None else sys.argv),
            "config": cfg.to_dict(),
        },
        "info_fields": (schema.decision_info_fields() if decisions else
                        schema.info_fields(cfg.expert is not None, cfg.guide.enabled)),
        **({"decisions": decisions} if decisions else {}),
        "guide": to_plain(cfg.guide) if cfg.guide.enabled else None,
        "packages": versions,
        "git_commit": commit,
    }
