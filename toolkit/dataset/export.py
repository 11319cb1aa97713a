"""Export a dataset to D4RL's flat layout: one HDF5 file of N-row arrays over all
episodes (N = total steps), episodes ending where ``terminals | timeouts``.

Layout (format ``autosearch.d4rl`` version 1)::

    observations         (N, D) float32: the simulator's observation values before each
                         action, keys concatenated in sorted order (root attribute
                         ``observation_layout``: key, start, stop, shape of each), or with
                         ``obs_layout="dict"`` a group observations/<key> (N, ...) as stored
    next_observations    the same, after each action (an episode's last row is its final
                         observation); left out with ``next_observations=False``
    actions              (N, 2) float32      rewards  (N,) float32
    terminals            (N,) bool (collision)   timeouts (N,) bool (time limit)
    infos/<key>          (N, ...) the state at each row's observation (pose, searched_m2,
                         coverage, world, alpha, artifacts_found, and expert_action and
                         guide where recorded), plus infos/episode and infos/step (int32;
                         a decision dataset keeps its own step, the simulator's)

Root attributes: ``format``, ``format_version``, ``dataset_id``, ``metadata`` (the
source's metadata.json). Written to a temporary file and renamed.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np

from toolkit.h5file import new_hdf5
from toolkit.dataset import schema
from toolkit.dataset.reader import RolloutReader
from toolkit.dataset.writer import GZIP_LEVEL, LIBVER
from toolkit.errors import AutosearchError
from toolkit.sim import observation

FORMAT = "autosearch.d4rl"
FORMAT_VERSION = 1
LAYOUTS = ("flat", "dict")
_CHUNK_BYTES = 1 << 20


@dataclasses.dataclass
class ExportResult:
    path: Path
    rows: int
    episodes: int
    bytes: int


def _create(fh: h5py.Group, name: str, shape: tuple[int, ...], dtype) -> h5py.Dataset:
    row = max(1, int(np.prod(shape[1:], dtype=np.int64)) * np.dtype(dtype).itemsize)
    chunks = (max(1, min(shape[0], _CHUNK_BYTES // row)), *shape[1:])
    return fh.create_dataset(name, shape=shape, dtype=dtype, chunks=chunks, compression="gzip",
                             compression_opts=GZIP_LEVEL, shuffle=np.dtype(dtype).itemsize > 1, track_times=False)


def _check_shapes(ep, k: int, subspaces, act_shape, infos, where: str) -> None:
    """Refuse an episode whose arrays do not have the shapes of the spaces (and of the
    infos of the episodes before it), naming the episode and array."""
    want = {f"observations/{key}": tuple(subspaces[key]["shape"]) for key in subspaces}
    want["actions"] = tuple(act_shape)
    want.update({f"infos/{key}": tuple(ds.shape[1:]) for key, ds in infos.items()})
    have = {**{f"observations/{key}": v for key, v in ep.observations.items()}, "actions": ep.actions,
            **{f"infos/{key}": v for key, v in ep.infos.items()}}
    for path, shape in want.items():
        if path in have and tuple(have[path].shape[1:]) != shape:
            raise AutosearchError(f"episode_{k}/{path} of {where!r} has rows of shape {tuple(have[path].shape[1:])}, "
                                  f"expected {shape}: run 'autosearch dataset validate' on it")


def export_d4rl(path: str | os.PathLike, out: str | os.PathLike, obs_layout: str = "flat",
                next_observations: bool = True, on_episode: Callable[[int], None] | None = None) -> ExportResult:
    """Write the dataset at ``path`` as one D4RL-style file ``out``."""
    if obs_layout not in LAYOUTS:
        raise AutosearchError(f"unknown observation layout {obs_layout!r}: use {' or '.join(LAYOUTS)}")
    out = Path(out)
    with RolloutReader(path) as reader:
        n = reader.transitions()
        if n == 0:
            raise AutosearchError(f"{str(reader.files.root)!r} holds no episodes: nothing to export")
        subspaces = reader.observation_space["subspaces"]
        keys = list(subspaces)
        layout, start = [], 0
        for key in keys:
            size = int(np.prod(subspaces[key]["shape"], dtype=np.int64))
            layout.append({"key": key, "start": start, "stop": start + size, "shape": subspaces[key]["shape"]})
            start += size
        act_dtype, act_shape, _, _ = schema.space_arrays(reader.action_space)
        levels = schema.stored_levels(reader.metadata["sim_config"])
        # an export is a few times the dataset's bytes, flat more than dict (the measured
        # ratios: docs/results/2026-12-13-dataset-size-and-speed.md); the hint covers them
        source = sum(p.stat().st_size for p in reader.files.data.rglob("*") if p.is_file())
        hint = int(source * (4 if obs_layout == "flat" else 2.5)) + (1 << 20)
        with new_hdf5(out, hint, "the export", libver=LIBVER) as fh:
            fh.attrs["format"] = FORMAT
            fh.attrs["format_version"] = FORMAT_VERSION
            fh.attrs["dataset_id"] = reader.metadata.get("dataset_id", "")
            fh.attrs["metadata"] = json.dumps(reader.metadata)
            fh.attrs["observation_layout"] = json.dumps(layout)
            obs_names = ["observations"] + (["next_observations"] if next_observations else [])
            obs_ds = {}
            for name in obs_names:
                if obs_layout == "flat":
                    obs_ds[name] = _create(fh, name, (n, start), np.float32)
                else:
                    obs_ds[name] = {k: _create(fh, f"{name}/{k}", (n, *subspaces[k]["shape"]), subspaces[k]["dtype"])
                                    for k in keys}
            actions = _create(fh, "actions", (n, *act_shape), act_dtype)
            rewards = _create(fh, "rewards", (n,), np.float32)
            terminals = _create(fh, "terminals", (n,), bool)
            timeouts = _create(fh, "timeouts", (n,), bool)
            infos = {}
            row = 0
            for k in range(len(reader)):
                ep = reader.episode(k)  # row counts checked against total_steps
                t = len(ep)
                _check_shapes(ep, k, subspaces, act_shape, infos, str(reader.files.root))
                sl = slice(row, row + t)
                for name, rows in (("observations", slice(0, t)), ("next_observations", slice(1, t + 1))):
                    if name not in obs_ds:
                        continue
                    part = {key: v[rows] for key, v in ep.observations.items()}
                    if obs_layout == "flat":
                        dec = observation.decode(part, levels)
                        obs_ds[name][sl] = np.concatenate([dec[key].reshape(t, -1) for key in keys], axis=1)
                    else:
                        for key in keys:
                            obs_ds[name][key][sl] = part[key]
                actions[sl] = ep.actions
                rewards[sl] = ep.rewards
                terminals[sl] = ep.terminations
                timeouts[sl] = ep.truncations
                # a decision dataset's own step (the simulator's) is kept
                extra = {"episode": np.full(t, k, np.int32), "step": np.arange(t, dtype=np.int32)}
                for key, value in {**extra, **{kk: vv[:t] for kk, vv in ep.infos.items()}}.items():
                    if key not in infos:
                        infos[key] = _create(fh, f"infos/{key}", (n, *value.shape[1:]), value.dtype)
                    infos[key][sl] = value
                row += t
                if on_episode is not None:
                    on_episode(k)
            if row != n:
                raise AutosearchError(f"{str(reader.files.root)!r}: the episodes hold {row} steps but their "
                                      f"total_steps attributes say {n}: run 'autosearch dataset validate'")
        return ExportResult(out, n, len(reader), out.stat().st_size)
