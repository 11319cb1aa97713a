"""The rollout dataset format: names, version, spaces, dtypes and metadata keys.

A dataset is a folder in the layout of Minari 0.5 (Farama), written with plain h5py::

    DATASET_DIR/                       e.g. <minari root>/autosearch/cfe-v0
      data/metadata.json               JSON object, rewritten atomically (temp + rename)
      data/main_data.hdf5              groups episode_0 ... episode_{K-1}
      data/parts/part_000000.h5 ...    only while collecting (see ``writer``)

Episode group ``episode_k`` (attributes ``id`` = k, ``total_steps`` = N, ``seed`` and
the scalars in ``EPISODE_ATTRS``)::

    observations/<key>   (N + 1, ...)  the observation after reset and after each step
    actions              (N, 2) float32 (v m/s, w rad/s) as applied (clipped); with
                         discrete actions (N,) int64 indices
    rewards              (N,) float32
    terminations         (N,) bool     collision (the last step only)
    truncations          (N,) bool     time limit (the last step only)
    infos/<key>          (N + 1, ...)  the state at each observation (``INFO_FIELDS``)

Every dataset is gzip-compressed and chunked per episode (a chunk never spans two
episodes). Arrays and JSON strings only, never pickles.

Observations are the simulator's, stored as ``toolkit.sim.observation`` declares (its
stored codes: crops as uint8 codes, the other keys as float32); the spaces declare the
codes' true bounds (high 2 for the map, 1 or 200 for searched, not 255) and
``jpeg_encoding`` is false, so that no Minari version takes them for JPEG images.
``observation.decode`` gives back the simulator's float32 values exactly.

A decision dataset (``collect --decisions``, metadata ``decisions``) holds one step per
planning decision instead: observations ``candidates`` (N + 1, K, F),
``candidate_mask`` (N + 1, K) and ``decision`` (N + 1, G) as a learned selector sees
them (``decision_spaces``), actions (N,) int64 (the chosen candidate), the reward
summed up to the next decision, and the infos ``DECISION_INFO_FIELDS``.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from toolkit.errors import AutosearchError
from toolkit.sim import observation
from toolkit.sim.config import SimConfig, saved_value
from toolkit.sim.constants import DISCRETE_ACTIONS

#: Our format name and version (metadata keys ``format`` and ``format_version``).
FORMAT = "autosearch.rollouts"
FORMAT_VERSION = 1
#: Stamped as ``minari_version``: the oldest Minari release we test against. Minari
#: 0.5.0, 0.5.3 and 0.5.4 all read a dataset stamped "0.5.0" (0.5.0 refuses "0.5.4").
MINARI_VERSION = "0.5.0"
DATA_FORMAT = "hdf5"

DATA_DIR = "data"
MAIN_FILE = "main_data.hdf5"
METADATA_FILE = "metadata.json"
PARTS_DIR = "parts"

#: The part files a main_data.hdf5 may link to while collecting: parts/part_NNNNNN.h5.
_PART_LINK = re.compile(r"parts/(part_\d{6}\.h5)")


def part_of_link(filename: str) -> str | None:
    """The part file named by an external link of main_data.hdf5, or None when the link
    leads anywhere else (an absolute path, ``..``, another folder): links must stay
    inside the dataset, or copying or deleting one dataset silently breaks another."""
    m = _PART_LINK.fullmatch(filename)
    return m[1] if m else None


#: Metadata keys Minari needs to load (and ``dataset_size`` to list) a dataset.
MINARI_KEYS = ("dataset_id", "data_format", "minari_version", "total_episodes", "total_steps",
               "observation_space", "action_space", "dataset_size", "jpeg_encoding")
#: Keys that ``minari list`` and ``minari show`` display (not needed to load).
MINARI_DISPLAY_KEYS = ("author", "author_email", "code_permalink", "algorithm_name")
#: Our own metadata keys, written by ``collect`` and ``merge``.
OWN_KEYS = ("format", "format_version", "description", "sim_config", "policy", "seed",
            "worlds", "world_banks", "collection", "info_fields", "packages", "git_commit")



def stored_levels(sim_config: dict[str, Any]) -> dict[str, int]:
    """The crop codes of a dataset, from its metadata ``sim_config``."""
    return observation.crop_levels(bool(saved_value(sim_config, "crop_pooling")))


#: Per-step infos (N + 1 rows: the state after reset and after each step, like the
#: observations): key -> (dtype, per-row shape, description).
INFO_FIELDS: dict[str, tuple[str, tuple[int, ...], str]] = {
    "pose": ("float32", (3,), "robot pose (x m, y m, yaw rad) in the world frame"),
    "searched_m2": ("float32", (), "searched area so far, m²"),
    "coverage": ("float32", (), "searched area / reachable free area of the world"),
    "world": ("int32", (), "index of the world in metadata 'worlds'"),
    "alpha": ("float32", (), "frontier planner's alpha this episode (NaN: the method has none)"),
    "artifacts_found": ("int32", (), "artifacts of the world found so far (their cells searched by the camera)"),
    "expert_action": ("float32", (2,), "what the expert method (collect --expert) would do at this observation, "
                      "(v m/s, w rad/s), while the collected method drove; NaN at the final observation"),
    "guide": ("float32", (observation.GUIDE_DIM,), "the frontier guide's values at this observation (collect --guide; "
              "toolkit.frontier.guide): cos and sin of the bearing to its path ahead in the robot's frame, "
              "d / (d + scale) of the path left, 1 while it has a goal; NaN at the final observation"),
}
#: Info keys that may hold NaN (everything else must be finite).
NAN_ALLOWED = frozenset({"alpha", "expert_action", "guide"})
#: Info keys added after format version 1 was first written: a dataset has them when its
#: metadata ``info_fields`` lists them (datasets collected before do not).
LATER_INFO_FIELDS = frozenset({"artifacts_found"})
#: Info keys only some datasets record (``expert_action``: those collected with an
#: expert; ``guide``: with a guide); as the later ones, a dataset has them when its
#: metadata lists them.
OPTIONAL_INFO_FIELDS = frozenset({"expert_action", "guide"})


#: The infos of a decision dataset (``collect --decisions``; one row per decision,
#: ``DECISION_INFO_FIELDS``): the state fields of ``INFO_FIELDS`` at each decision.
DECISION_STATE_FIELDS = ("pose", "searched_m2", "coverage", "world", "alpha", "artifacts_found")
DECISION_INFO_FIELDS: dict[str, tuple[str, tuple[int, ...], str]] = {
    **{k: INFO_FIELDS[k] for k in DECISION_STATE_FIELDS},
    "step": ("int32", (), "the simulator step of the decision (its time is step x dt; a decision lasts until the "
             "next one's step)"),
    "planner_choice": ("int64", (), "the index of the candidate the planner itself chooses at this decision (the "
                       "clone's target)"),
}


def info_fields(expert: bool, guide: bool = False) -> dict[str, dict[str, Any]]:
    """metadata ``info_fields`` of a new collection (with the expert's labels, the
    guide's values, or neither)."""
    recorded = {"expert_action": expert, "guide": guide}
    return {k: {"dtype": d, "shape": list(s), "description": t} for k, (d, s, t) in INFO_FIELDS.items()
            if recorded.get(k, True)}


def decision_info_fields() -> dict[str, dict[str, Any]]:
    """metadata ``info_fields`` of a decision dataset."""
    return {k: {"dtype": d, "shape": list(s), "description": t} for k, (d, s, t) in DECISION_INFO_FIELDS.items()}


#: Bound of the unbounded candidate features in a decision dataset's space (float32's
#: largest: JSON has no infinity).
UNBOUNDED = float(np.finfo(np.float32).max)


def decision_spaces(decisions: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(observation space, action space) of a decision dataset from its metadata
    ``decisions``: the selector's groups (``candidates`` [K, F], ``candidate_mask`` [K]
    in {0, 1}, ``decision`` [G]) and the index of the chosen candidate, Discrete(K)."""
    k, f, g = int(decisions["candidates"]), len(decisions["candidate_features"]), len(decisions["decision_features"])
    sub = {"candidate_mask": box(0.0, 1.0, (k,), "float32"),
           "candidates": box(-UNBOUNDED, UNBOUNDED, (k, f), "float32"),
           "decision": box(-UNBOUNDED, UNBOUNDED, (g,), "float32")}
    return {"type": "Dict", "subspaces": sub}, discrete(k)


#: Entries of metadata ``decisions`` added after decision datasets were first written,
#: with the value a dataset without one was collected with.
DECISION_DEFAULTS = {"driver": "planner", "clearance": 0.3, "far_utility": 0.0}


def decision_settings(decisions: Any) -> Any:
    """A metadata ``decisions`` entry with ``DECISION_DEFAULTS`` where it has none."""
    return {**DECISION_DEFAULTS, **decisions} if isinstance(decisions, dict) else decisions


def decision_problem(decisions: Any) -> str | None:
    """Why a metadata ``decisions`` entry cannot describe a decision dataset (None: it can)."""
    if not isinstance(decisions, dict):
        return "metadata decisions must be an object (the selector's settings and feature names)"
    for key in ("method", "alpha", "candidates", "interval", "spacing", "candidate_features", "decision_features"):
        if key not in decisions:
            return f"metadata decisions has no {key!r}: re-collect the dataset with 'autosearch collect --decisions'"
    k, interval = decisions["candidates"], decisions["interval"]
    if not (isinstance(k, int) and k >= 1 and isinstance(interval, int) and interval >= 1):
        return f"metadata decisions needs candidates and interval >= 1, got {k!r} and {interval!r}"
    if not all(isinstance(v, list) and v and all(isinstance(n, str) for n in v)
               for v in (decisions["candidate_features"], decisions["decision_features"])):
        return "metadata decisions' candidate_features and decision_features must be lists of names"
    return None

#: Episode attributes besides Minari's ``id``, ``total_steps`` and ``seed``.
EPISODE_ATTRS = {
    "episode_index": "index of the episode in its collection run (its random streams derive from it)",
    "world": "name of the world",
    "method": "policy that acted",
    "alpha": "frontier alpha (NaN: none)",
    "searched_m2": "area searched in the episode, m²",
    "search_speed": "searched m² / episode duration s (the paper's figure)",
    "coverage": "searched area / reachable free area",
    "collision": "the episode ended in a collision",
}

_ID = re.compile(r"^(?P<ns>[A-Za-z0-9_.-]+)/(?P<name>[A-Za-z0-9_.-]+)-v(?P<version>\d+)$")


# --- spaces, in Minari's JSON form (minari.serialization.serialize_space) ------------------
def box(low, high, shape: tuple[int, ...], dtype: str) -> dict[str, Any]:
    """A gymnasium Box as Minari serialises it: full nested lists of bounds."""
    lo = np.broadcast_to(np.asarray(low, dtype=dtype), shape)
    hi = np.broadcast_to(np.asarray(high, dtype=dtype), shape)
    return {"type": "Box", "dtype": dtype, "shape": list(shape), "low": lo.tolist(), "high": hi.tolist()}


def discrete(n: int) -> dict[str, Any]:
    return {"type": "Discrete", "dtype": "int64", "start": 0, "n": int(n)}


def observation_space(config: SimConfig) -> dict[str, Any]:
    """The Dict space of stored observations for a simulator config (``observation``'s
    stored fields, keys sorted)."""
    sub = {key: box(f.low, f.high, f.shape, f.dtype) for key, f in observation.fields(config, stored=True).items()}
    return {"type": "Dict", "subspaces": {key: sub[key] for key in sorted(sub)}}


def action_space(config: SimConfig) -> dict[str, Any]:
    if config.discrete_actions:
        return discrete(len(DISCRETE_ACTIONS))
    return box([config.v_min, -config.w_max], [config.v_max, config.w_max], (2,), "float32")


def space_json(space: dict[str, Any]) -> str:
    """The string Minari keeps in metadata.json (a JSON document inside a JSON string)."""
    return json.dumps(space)


def parse_space(text: Any, what: str) -> dict[str, Any]:
    """A serialised space back as a dict, checked enough to be used."""
    try:
        space = json.loads(text) if isinstance(text, str) else None
    except json.JSONDecodeError:
        space = None
    if not isinstance(space, dict) or space.get("type") not in ("Box", "Discrete", "Dict"):
        raise AutosearchError(f"metadata {what} is not a serialised gymnasium space: rewrite the dataset with 'autosearch collect'")
    return space


def space_arrays(space: dict[str, Any]) -> tuple[np.dtype, tuple[int, ...], np.ndarray, np.ndarray]:
    """(dtype, shape, low, high) of a Box or Discrete space dict."""
    if space["type"] == "Discrete":
        return np.dtype("int64"), (), np.array(space["start"]), np.array(space["start"] + space["n"] - 1)
    dtype = np.dtype(space["dtype"])
    return dtype, tuple(space["shape"]), np.asarray(space["low"], dtype), np.asarray(space["high"], dtype)


# --- dataset ids -------------------------------------------------------------------------------
def is_dataset_id(text: str) -> bool:
    return bool(_ID.match(text))


def minari_root() -> Path:
    """Where Minari keeps local datasets: ``MINARI_DATASETS_PATH``, else ~/.minari/datasets."""
    return Path(os.environ.get("MINARI_DATASETS_PATH") or Path.home() / ".minari" / "datasets")


def parse_dataset_id(dataset_id: str) -> tuple[str, str, int]:
    """(namespace, name, version) of an id 'namespace/name-vN'."""
    m = _ID.match(dataset_id or "")
    if not m:
        raise AutosearchError(f"dataset id {dataset_id!r} must look like 'namespace/name-vN' (e.g. autosearch/cfe-v0)")
    return m["ns"], m["name"], int(m["version"])


def folder_dataset_id(folder_name: str, dataset_id: str | None = None, namespace: str = "autosearch") -> str:
    """The id of a new dataset in a folder named ``folder_name``: ``dataset_id``, or by
    default ``namespace/<folder>``. Refused unless the folder is named as the id's
    ``name-vN``: Minari finds a dataset by its folder, and ``minari list`` fails on a
    folder without a version."""
    if dataset_id is not None:
        _, name, version = parse_dataset_id(dataset_id)
        if folder_name != f"{name}-v{version}":
            raise AutosearchError(f"dataset id {dataset_id!r} needs its folder named {name}-v{version}, not "
                                  f"{folder_name!r} (Minari finds datasets by folder): use --out .../{name}-v{version}")
        return dataset_id
    candidate = f"{namespace}/{folder_name}"
    if not _ID.match(candidate):
        name = re.sub(r"[^A-Za-z0-9_.-]", "_", folder_name) or "rollouts"
        raise AutosearchError(f"dataset folder {folder_name!r} must be named NAME-vN, e.g. {name}-v0: it is the "
                              "dataset's Minari id, and 'minari list' fails on a folder without a version")
    return candidate
