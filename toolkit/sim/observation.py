"""What a policy sees, declared once: the names, shapes, dtypes and codes of the
observations, and how they are grouped for a policy.

The simulator fills these arrays (``BatchSim.obs``); rollout datasets and the
Gymnasium env hold them as stored codes; the RL env, behaviour cloning and exported
policies read them as three groups. Every one of them takes the layout from here.

Simulator observations (float32, batch axis first; none reads the ground truth):

- ``lidar`` (N, beams): distances / lidar_range, beam b at heading + 2 pi b / beams;
- ``map`` (N, K, S, S): egocentric crop of the robot's LiDAR map at each of the K crop
  scales, codes as ``MAP_OBS_VALUE`` (0 unknown, 0.5 free, 1 occupied); row 0 ahead,
  column 0 left; with ``crop_pooling``, a crop cell two or more world cells wide reads
  its block: 1 if a known cell of it is occupied, else 0.5 if one is known, else 0;
- ``searched`` (N, K, S, S): the same crop of the searched layer (0 / 1; pooled: the
  block's searched share, in steps of 1 / ``POOLED_LEVELS``);
- ``last_action`` (N, 2): last (v / v_max, w / w_max);
- ``time`` (N, 1): elapsed fraction of the episode.

Stored codes (datasets, the Gymnasium env): the crops as uint8 codes, value x level
(``crop_levels``: map 0 / 1 / 2; searched 0 / 1, or the share x ``POOLED_LEVELS``);
the other keys as they are. ``encode`` and ``decode`` convert exactly, both ways.

Policy groups (float32): ``lidar`` [N, beams]; ``crops`` [N, 2K, S, S], the K map
scales then the K searched scales; ``state`` [N, 3 + G], the last action, the elapsed
fraction, then the G = ``GUIDE_DIM`` values of a frontier guide where the policy has
one (``toolkit.frontier.guide``). ``write_groups`` and ``groups`` build them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from toolkit.sim.constants import MAP_OBS_VALUE, OBS_DTYPE, POOLED_LEVELS

#: Observation keys in stored order (gymnasium's Dict space sorts its keys).
KEYS = ("last_action", "lidar", "map", "searched", "time")
CROP_KEYS = ("map", "searched")

#: Policy groups and the keys each joins, in order, along axis 1.
LIDAR, CROPS, STATE = "lidar", "crops", "state"
GUIDE = "guide"
GROUP_KEYS: dict[str, tuple[str, ...]] = {LIDAR: ("lidar",), CROPS: ("map", "searched"),
                                          STATE: ("last_action", "time", GUIDE)}
#: Values a frontier guide adds to ``state``.
GUIDE_DIM = 4

#: Simulator settings that change what an observation or action means, or its shape: a
#: policy or dataset of other values is refused naming them.
SPEC_FIELDS = ("lidar_beams", "lidar_range", "crop_size", "crop_resolution", "crop_scales", "crop_pooling",
               "max_steps", "dt", "v_min", "v_max", "w_max", "discrete_actions")

#: The map's codes are evenly spaced (0, 0.5, 1 = code / 2), so encoding and decoding are
#: one multiply or divide, faster than a table lookup; checked here so a change of
#: ``MAP_OBS_VALUE`` cannot silently corrupt stored observations.
MAP_TOP = len(MAP_OBS_VALUE) - 1
if not np.array_equal(MAP_OBS_VALUE, np.arange(len(MAP_OBS_VALUE), dtype=np.float32) / np.float32(MAP_TOP)):
    raise RuntimeError("MAP_OBS_VALUE must be evenly spaced codes for the stored encoding")


@dataclasses.dataclass(frozen=True)
class Field:
    """One observation key: per-env shape, dtype and bounds (scalars or arrays)."""

    shape: tuple[int, ...]
    dtype: str
    low: Any
    high: Any


def crop_levels(pooled: bool) -> dict[str, int]:
    """The stored code of value 1 per crop key (code = value x level): the map's three
    codes; searched bits, or with pooled crops shares in steps of 1 / ``POOLED_LEVELS``."""
    return {"map": MAP_TOP, "searched": POOLED_LEVELS if pooled else 1}


#: The codes of point-sampled crops (datasets collected before pooling existed).
POINT_LEVELS = crop_levels(False)


def fields(config, stored: bool = False) -> dict[str, Field]:
    """The observation keys of simulator ``config`` in stored order: the simulator's
    float32 values, or with ``stored`` the codes of datasets and the Gymnasium env.
    Without crops (``crop_size`` 0) there are no crop keys."""
    s, k = config.crop_size, len(config.crop_scales)
    out = {
        "last_action": Field((2,), "float32", [config.v_min / config.v_max, -1.0], [1.0, 1.0]),
        "lidar": Field((config.lidar_beams,), "float32", 0.0, 1.0),
    }
    if s > 0:
        levels = crop_levels(config.crop_pooling)
        for key in CROP_KEYS:
            out[key] = Field((k, s, s), "uint8", 0, levels[key]) if stored else Field((k, s, s), "float32", 0.0, 1.0)
    out["time"] = Field((1,), "float32", 0.0, 1.0)
    return out


def allocate(config, num_envs: int) -> dict[str, np.ndarray]:
    """Zeroed simulator observation buffers (every key; crops of size 0 without crops)."""
    s, k = config.crop_size, len(config.crop_scales)
    return {
        "lidar": np.zeros((num_envs, config.lidar_beams), OBS_DTYPE),
        "map": np.zeros((num_envs, k, s, s), OBS_DTYPE),
        "searched": np.zeros((num_envs, k, s, s), OBS_DTYPE),
        "last_action": np.zeros((num_envs, 2), OBS_DTYPE),
        "time": np.zeros((num_envs, 1), OBS_DTYPE),
    }


def encode(obs: Mapping[str, np.ndarray], out: dict[str, np.ndarray] | None = None, rows=None,
           levels: Mapping[str, int] = POINT_LEVELS) -> dict[str, np.ndarray]:
    """The simulator's float32 observations as stored codes (crops: uint8 value x
    ``levels[key]``; empty crops are left out).

    ``obs`` holds (B, ...) arrays. With ``out`` given (arrays of the stored dtypes), the
    rows are written into ``out[key][rows]`` instead (``rows`` an index or tuple of index
    arrays) and ``out`` is returned.
    """
    result = {} if out is None else out
    for key, value in obs.items():
        if key in CROP_KEYS:
            if value.size == 0:
                continue
            code = np.rint(value * levels[key]).astype(np.uint8)  # e.g. 0, 0.5, 1 -> 0, 1, 2 exactly
        else:
            code = value
        if out is None:
            result[key] = np.array(code, dtype=code.dtype)
        else:
            out[key][rows] = code
    return result


def decode(obs: Mapping[str, np.ndarray], levels: Mapping[str, int] = POINT_LEVELS) -> dict[str, np.ndarray]:
    """Stored codes back as the simulator's float32 values (what a policy sees): a
    float32 division, as the simulator's ``_quantise`` rounds, so equal bit for bit."""
    return {key: np.divide(value, levels[key], dtype=np.float32) if key in CROP_KEYS else value
            for key, value in obs.items()}


def group_shapes(config, guide_dim: int = 0) -> dict[str, tuple[int, ...]]:
    """Per-env shape of each policy group for simulator ``config``."""
    s, k = config.crop_size, len(config.crop_scales)
    return {LIDAR: (config.lidar_beams,), CROPS: (2 * k, s, s), STATE: (3 + guide_dim,)}


def policy_groups(config) -> list[str]:
    """The groups a policy reads (no crops without crops)."""
    return [LIDAR, CROPS, STATE] if config.crop_size > 0 else [LIDAR, STATE]


def group_buffers(config, num_envs: int, guide_dim: int = 0) -> dict[str, np.ndarray]:
    """Zeroed float32 group arrays for ``num_envs`` envs."""
    return {g: np.zeros((num_envs, *shape), np.float32) for g, shape in group_shapes(config, guide_dim).items()}


def write_groups(obs: Mapping[str, np.ndarray], out: Mapping[str, Any], guide: np.ndarray | None = None) -> None:
    """Fill the group arrays ``out`` (numpy, or anything numpy writes through, e.g.
    ``tensor.numpy()`` views) from the simulator's float32 observations ``obs`` and the
    guide's (N, G) values (zeros where ``out``'s state has room and ``guide`` is None)."""
    for group, keys in GROUP_KEYS.items():
        dst = out[group]
        if dst.size == 0:
            continue
        at = 0
        for key in keys:
            if key == GUIDE:
                if dst.shape[1] > at:
                    dst[:, at:] = 0.0 if guide is None else guide
                continue
            src = obs[key]
            dst[:, at:at + src.shape[1]] = src
            at += src.shape[1]


def groups(obs: Mapping[str, np.ndarray], guide: np.ndarray | None = None, guide_dim: int = 0) -> dict[str, np.ndarray]:
    """New float32 group arrays from (B, ...) simulator observations (decoded, see
    ``decode``), shaped from ``obs`` itself: datasets without crops give ``crops`` of
    shape (B, 0, 0, 0); ``state`` carries ``guide_dim`` guide values (zeros without
    ``guide``)."""
    n = obs["lidar"].shape[0]
    if "map" in obs and obs["map"].size:
        crops = (obs["map"].shape[1] + obs["searched"].shape[1], *obs["map"].shape[2:])
    else:
        crops = (0, 0, 0)
    out = {LIDAR: np.empty((n, obs["lidar"].shape[1]), np.float32), CROPS: np.empty((n, *crops), np.float32),
           STATE: np.empty((n, 3 + guide_dim), np.float32)}
    write_groups(obs, out, None if guide is None else guide[:, :guide_dim])
    return out


def spec_mismatch(saved: Mapping[str, Any], config, what: str = "dataset", here: str = "config",
                  fields: tuple[str, ...] = SPEC_FIELDS) -> list[str]:
    """'field=saved (what) vs current (here)' for every value of ``fields`` that
    differs between a saved simulator config (a dataset's or checkpoint's; fields added
    after it was written read as their old values) and ``config``."""
    from toolkit.sim.config import saved_value

    mine = config.to_dict()
    diffs = []
    for name in fields:
        theirs = saved_value(saved, name)
        if _plain(theirs) != _plain(mine[name]):
            diffs.append(f"{name}={theirs!r} ({what}) vs {mine[name]!r} ({here})")
    return diffs


def _plain(v):
    return list(v) if isinstance(v, (list, tuple)) else v
