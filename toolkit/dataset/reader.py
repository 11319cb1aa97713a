"""Read rollout datasets: episodes, and shuffled mini-batches of transitions for training.

``RolloutReader(path)`` opens a dataset read-only (metadata checked, HDF5 opened lazily)
and reads whole episodes; ``iter_batches`` yields shuffled mini-batches of transitions
(or of length-L sequences) as numpy arrays; ``TransitionDataset`` is the same as a
PyTorch ``IterableDataset`` of tensors (torch is imported only when it is used).

Shuffling is chunk-aligned: episodes are chunks on disk, so a batch stream reads whole
episodes in a random order into a buffer of ``buffer_transitions`` transitions (every
read one sequential decompression), then draws the buffer's transitions in a random
order. Every transition is yielded once per pass.

A dataset whose observations were made with another simulator config than the one it
is used with (beams, crops, ranges, episode length, speed limits) is refused with the
fields that differ.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import h5py
import numpy as np

from toolkit.dataset import schema
from toolkit.dataset.episode import Episode
from toolkit.dataset.files import DatasetFiles, load_metadata, locate, open_main
from toolkit.errors import AutosearchError
from toolkit.frontier.guide import saved_guide
from toolkit.sim import observation
from toolkit.sim.config import SimConfig

#: Batch fields, in the order they are yielded.
FIELDS = ("observations", "actions", "rewards", "terminations", "truncations", "next_observations", "index",
          "expert_actions", "guide")
DEFAULT_FIELDS = ("observations", "actions", "rewards", "terminations", "truncations")
#: Batch fields read from optional per-observation infos: field -> (info key, how to
#: collect a dataset that has it).
OPTIONAL_FIELDS = {"expert_actions": ("expert_action", "--expert"), "guide": ("guide", "--guide")}


def check_spec(metadata: dict[str, Any], config: SimConfig, where: str) -> None:
    """Refuse a dataset whose observations do not fit ``config``."""
    diffs = observation.spec_mismatch(metadata.get("sim_config") or {}, config)
    if diffs:
        raise AutosearchError(f"dataset {where!r} does not match the simulator config: {'; '.join(diffs)}. "
                              "Use a config with the dataset's settings (metadata.json 'sim_config') or collect a "
                              "dataset with this config")


class RolloutReader:
    """A dataset folder, read-only.

    Args:
        path: the dataset folder (or its ``data/``).
        sim_config: if given, the dataset's observation spec must match it.

    Attributes:
        metadata: metadata.json as a dict.
        observation_space, action_space: the spaces as dicts (Minari's JSON form).
        lengths: int64 (K,) steps of each episode (from metadata-free episode attributes).
    """

    def __init__(self, path: str | os.PathLike, sim_config: SimConfig | None = None):
        self.files: DatasetFiles = locate(path)
        self.metadata = meta = load_metadata(self.files)
        where = str(self.files.root)
        for key in ("total_episodes", "total_steps", "observation_space", "action_space", "sim_config"):
            if key not in meta:
                raise AutosearchError(f"{where!r}: metadata.json has no {key!r}: the dataset is damaged, re-collect it")
        self.observation_space = schema.parse_space(meta["observation_space"], "observation_space")
        self.action_space = schema.parse_space(meta["action_space"], "action_space")
        if self.observation_space["type"] != "Dict":
            raise AutosearchError(f"{where!r}: observation_space must be a Dict space of {', '.join(observation.KEYS)}")
        self.obs_keys = tuple(self.observation_space["subspaces"])
        if sim_config is not None:
            check_spec(meta, sim_config, where)
        self._fh: h5py.File | None = None
        self._lengths: np.ndarray | None = None

    # --- files ---------------------------------------------------------------------------
    @property
    def file(self) -> h5py.File:
        if self._fh is None:
            self._fh = open_main(self.files)
        return self._fh

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> RolloutReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __len__(self) -> int:
        return int(self.metadata["total_episodes"])

    def group(self, k: int) -> h5py.Group:
        name = f"episode_{k}"
        if not 0 <= k < len(self):
            raise AutosearchError(f"episode {k} out of range: {str(self.files.root)!r} holds {len(self)} episodes")
        link = self.file.get(name, getlink=True)
        if isinstance(link, h5py.ExternalLink) and schema.part_of_link(link.filename) is None:
            raise AutosearchError(f"{name} of {str(self.files.root)!r} links to {link.filename!r}, outside the "
                                  "dataset's parts/ folder: refusing to follow it (run 'autosearch dataset validate')")
        try:
            group = self.file[name]
        except (KeyError, OSError):
            raise AutosearchError(f"{str(self.files.root)!r} lists {len(self)} episodes but {name} cannot be opened "
                                  "(missing or half-written): run 'autosearch dataset validate' on it") from None
        return group

    def _dataset(self, k: int, path: str, group: h5py.Group | None = None) -> h5py.Dataset:
        ds = (self.group(k) if group is None else group).get(path)
        if not isinstance(ds, h5py.Dataset):
            raise AutosearchError(f"episode_{k} of {str(self.files.root)!r} has no {path!r}: the file is damaged; "
                                  "run 'autosearch dataset validate' on it")
        return ds

    def _read(self, k: int, path: str, out: np.ndarray | None = None, start: int = 0, rows: int | None = None,
              group: h5py.Group | None = None) -> np.ndarray:
        """Episode k's array at ``path``, or read into ``out[start:]``; ``rows``: the
        number of rows it must have."""
        ds = self._dataset(k, path, group)
        if rows is not None and (not ds.shape or ds.shape[0] != rows) or out is not None and ds.shape[1:] != out.shape[1:]:
            raise AutosearchError(f"episode_{k}/{path} of {str(self.files.root)!r} has shape {ds.shape}, expected "
                                  f"{(rows, *(ds.shape[1:] if out is None else out.shape[1:]))}: run "
                                  "'autosearch dataset validate' on it")
        try:
            if out is None:
                return ds[()]
            ds.read_direct(out, dest_sel=np.s_[start: start + ds.shape[0]])
            return out
        except (OSError, ValueError, TypeError) as exc:
            raise AutosearchError(f"cannot read episode_{k}/{path} of {str(self.files.root)!r} ({exc}): the file is "
                                  "corrupted or truncated; run 'autosearch dataset validate' on it") from None

    @property
    def has_expert(self) -> bool:
        """The dataset records an expert's action at every observation (``collect --expert``)."""
        return "expert_action" in (self.metadata.get("info_fields") or {})

    @property
    def guide(self) -> dict[str, Any] | None:
        """The settings of the frontier guide whose values the dataset records at every
        observation (``collect --guide``; ``GuideConfig`` as plain values), or None."""
        if "guide" not in (self.metadata.get("info_fields") or {}):
            return None
        return saved_guide(self.metadata.get("guide"))  # collected before a setting existed: its old value

    # --- episodes ----------------------------------------------------------------------------
    @property
    def lengths(self) -> np.ndarray:
        if self._lengths is None:
            self._lengths = np.array([int(self.group(k).attrs.get("total_steps", -1)) for k in range(len(self))],
                                     np.int64)
            if (self._lengths < 1).any():
                bad = int(np.flatnonzero(self._lengths < 1)[0])
                raise AutosearchError(f"episode_{bad} of {str(self.files.root)!r} has no valid 'total_steps' "
                                      "attribute: run 'autosearch dataset validate' on it")
        return self._lengths

    def _length(self, k: int, group: h5py.Group) -> int:
        n = group.attrs.get("total_steps")
        if n is None or not np.issubdtype(np.asarray(n).dtype, np.integer) or int(n) < 1:
            raise AutosearchError(f"episode_{k} of {str(self.files.root)!r} has no valid 'total_steps' attribute: "
                                  "run 'autosearch dataset validate' on it")
        return int(n)

    def attrs(self, k: int) -> dict[str, Any]:
        """An episode's attributes as plain Python values."""
        return {key: (v.item() if isinstance(v, np.generic) else v) for key, v in self.group(k).attrs.items()}

    def episode(self, k: int) -> Episode:
        """Episode k, every array read."""
        group = self.group(k)
        n = self._length(k, group)  # N steps: N + 1 rows of observations and infos, N of the rest
        infos = group.get("infos")
        info_keys = list(infos.keys()) if isinstance(infos, h5py.Group) else []
        return Episode(
            observations={key: self._read(k, f"observations/{key}", rows=n + 1, group=group) for key in self.obs_keys},
            actions=self._read(k, "actions", rows=n, group=group),
            rewards=self._read(k, "rewards", rows=n, group=group),
            terminations=self._read(k, "terminations", rows=n, group=group),
            truncations=self._read(k, "truncations", rows=n, group=group),
            infos={key: self._read(k, f"infos/{key}", rows=n + 1, group=group) for key in info_keys},
            attrs=self.attrs(k),
        )

    def array(self, k: int, path: str) -> np.ndarray:
        """One array of episode k (e.g. ``rewards``, ``infos/pose``), checked to have
        the episode's number of rows (N, or N + 1 for observations and infos)."""
        extra = 1 if path.startswith(("observations/", "infos/")) else 0
        return self._read(k, path, rows=int(self.lengths[k]) + extra)

    def episodes(self, indices: Sequence[int] | None = None) -> Iterator[Episode]:
        for k in range(len(self)) if indices is None else indices:
            yield self.episode(int(k))

    # --- mini-batches --------------------------------------------------------------------------
    def iter_batches(self, batch_size: int = 256, shuffle: bool = True, seed: int = 0,
                     buffer_transitions: int = 65536, fields: Sequence[str] = DEFAULT_FIELDS,
                     obs_keys: Sequence[str] | None = None, decode: bool = True, seq_len: int = 1,
                     episodes: Sequence[int] | None = None, drop_last: bool = False,
                     prefetch: bool = True, stride: int = 1, first: int = 0) -> Iterator[dict[str, Any]]:
        """Mini-batches of transitions (``seq_len`` 1) or sequences.

        Args:
            batch_size: transitions (or sequences) per batch.
            shuffle: random episode order and random order within each buffer.
            seed: seed of the shuffling (same seed, same batches).
            buffer_transitions: transitions read before drawing from them (memory: about
                2.3 kB each with 32 x 32 crops, twice with ``prefetch``).
            fields: any of ``FIELDS``; ``next_observations`` are the observations after
                each action (an episode's last one is its final observation);
                ``index`` is int64 (B, 2): (episode, step) of each transition (of the
                first step of each sequence); ``expert_actions`` float32 (B, 2): the
                expert's (v, w) at each observation (datasets with ``has_expert``);
                ``guide`` float32 (B, 4): the frontier guide's values at each
                observation (datasets with a ``guide``).
            obs_keys: observation keys to read (default all).
            decode: observations as the simulator's float32 values; else as stored
                (uint8 crop codes: 4x less to copy, e.g. to a GPU that decodes them).
            seq_len: L > 1 yields windows of L consecutive steps inside one episode
                (episodes shorter than L are skipped).
            stride: windows begin at every ``stride``-th step of an episode (1: every
                step; L: windows that do not overlap).
            first: the step of an episode where the first window begins (then
                ``first + stride``, ...); 0 <= first < stride.
            episodes: episode indices to draw from (default all), e.g. a train split.
            drop_last: drop the last, smaller batch.
            prefetch: read the next buffer in a background thread while this one is
                drawn from (HDF5 decompression overlaps the consumer's work).

        Yields:
            dicts with the requested fields: ``observations`` and ``next_observations``
            dicts of (B, ...) arrays (B, L, ... for sequences), ``actions`` (B, 2),
            ``rewards`` (B,), ``terminations`` and ``truncations`` (B,) bool, ``index``.
        """
        keys = self._check_batch_request(batch_size, buffer_transitions, seq_len, stride, first, fields, obs_keys)
        rng = np.random.default_rng(seed)
        order = np.arange(len(self)) if episodes is None else np.asarray(episodes, np.int64)
        lengths = self.lengths[order] if len(order) else np.zeros(0, np.int64)
        keep = lengths >= seq_len + first
        order, lengths = order[keep], lengths[keep]
        if shuffle:
            perm = rng.permutation(len(order))
            order, lengths = order[perm], lengths[perm]
        if not len(order):
            return
        fills = _fills(order, lengths, buffer_transitions)
        read_obs = "observations" in fields or "next_observations" in fields
        # observation-rowed arrays (N + 1 rows an episode): the observations, optional infos
        obs_paths = [f"observations/{k}" for k in (keys if read_obs else ())]
        obs_paths += [f"infos/{info}" for field, (info, _) in OPTIONAL_FIELDS.items() if field in fields]
        step_fields = [f for f in ("actions", "rewards", "terminations", "truncations") if f in fields]
        slots = [({}, {}), ({}, {})]  # two buffer sets: one drawn from, one being filled
        window = np.arange(seq_len)
        levels = schema.stored_levels(self.metadata["sim_config"]) if decode else None

        def fill(slot: int, eps: np.ndarray, lens: np.ndarray) -> np.ndarray:
            samples = self._fill(slots[slot], eps, lens, obs_paths, step_fields, first, seq_len, stride)
            return samples[rng.permutation(len(samples))] if shuffle else samples

        pool = ThreadPoolExecutor(1, thread_name_prefix="rollout-prefetch") if prefetch and len(fills) > 1 else None
        cutter = _Cutter(batch_size)
        try:
            pending = pool.submit(fill, 0, *fills[0]) if pool else None
            for f_i in range(len(fills)):
                samples = pending.result() if pool else fill(f_i % 2, *fills[f_i])
                if pool and f_i + 1 < len(fills):
                    pending = pool.submit(fill, (f_i + 1) % 2, *fills[f_i + 1])
                for batch in cutter.cut(samples, lambda rows: self._gather(*slots[f_i % 2], rows, fields, keys,
                                                                           window)):
                    yield _finish(batch, levels)
        finally:
            if pool is not None:
                pool.shutdown(wait=True, cancel_futures=True)
        if cutter.carry is not None and not drop_last:
            yield _finish(cutter.carry, levels)

    def _check_batch_request(self, batch_size: int, buffer_transitions: int, seq_len: int, stride: int, first: int,
                             fields: Sequence[str], obs_keys: Sequence[str] | None) -> tuple[str, ...]:
        """Refuse impossible ``iter_batches`` arguments; return the observation keys."""
        if batch_size < 1 or buffer_transitions < 1 or seq_len < 1 or stride < 1:
            raise AutosearchError("batch_size, buffer_transitions, seq_len and stride must be at least 1")
        if not 0 <= first < stride:
            raise AutosearchError(f"first must be in [0, stride): got first={first}, stride={stride}")
        unknown = sorted(set(fields) - set(FIELDS))
        if unknown:
            raise AutosearchError(f"unknown batch field(s) {', '.join(unknown)}: use {', '.join(FIELDS)}")
        keys = tuple(self.obs_keys if obs_keys is None else obs_keys)
        missing = sorted(set(keys) - set(self.obs_keys))
        if missing:
            raise AutosearchError(f"observation key(s) {', '.join(missing)} not in the dataset; it has {', '.join(self.obs_keys)}")
        recorded = self.metadata.get("info_fields") or {}
        for field, (info, option) in OPTIONAL_FIELDS.items():
            if field in fields and info not in recorded:
                raise AutosearchError(f"{str(self.files.root)!r} has no infos/{info}: collect it with {option}")
        return keys

    def _fill(self, slot: tuple[dict, dict], eps: np.ndarray, lens: np.ndarray, obs_paths: Sequence[str],
              step_fields: Sequence[str], first: int, seq_len: int, stride: int) -> np.ndarray:
        """Read episodes ``eps`` (their lengths ``lens``) into the buffers ``slot``
        (observation-rowed arrays, step-rowed arrays; grown as needed); return the
        samples int64 (S, 4): obs row, action row, episode, step of each window's
        first step (every ``stride``-th from ``first``, whole windows of ``seq_len``)."""
        obs_buf, step_buf = slot
        n_act = int(lens.sum())
        for path in obs_paths:
            obs_buf[path] = _sized(obs_buf.get(path), n_act + len(eps), self._dataset(int(eps[0]), path))
        for f in step_fields:
            step_buf[f] = _sized(step_buf.get(f), n_act, self._dataset(int(eps[0]), f))
        off_obs = off_act = 0
        blocks = []
        for k, t in zip(eps.tolist(), lens.tolist()):
            group = self.group(k)
            for path in obs_paths:
                self._read(k, path, obs_buf[path], off_obs, t + 1, group)
            for f in step_fields:
                self._read(k, f, step_buf[f], off_act, t, group)
            span = np.arange(first, t - seq_len + 1, stride, dtype=np.int64)
            blocks.append(np.stack([off_obs + span, off_act + span, np.full_like(span, k), span], axis=1))
            off_obs += t + 1
            off_act += t
        return np.concatenate(blocks)

    @staticmethod
    def _gather(obs_buf, step_buf, samples: np.ndarray, fields, keys, window: np.ndarray) -> dict[str, Any]:
        """The batch of ``samples`` (S, 4): obs row, action row, episode, step."""
        so, sa = samples[:, 0], samples[:, 1]
        if len(window) > 1:
            so = so[:, None] + window
            sa = sa[:, None] + window
        out: dict[str, Any] = {}
        if "observations" in fields:
            out["observations"] = {key: obs_buf[f"observations/{key}"][so] for key in keys}
        for f in ("actions", "rewards", "terminations", "truncations"):
            if f in fields:
                out[f] = step_buf[f][sa]
        if "next_observations" in fields:
            out["next_observations"] = {key: obs_buf[f"observations/{key}"][so + 1] for key in keys}
        for field, (info, _) in OPTIONAL_FIELDS.items():
            if field in fields:
                out[field] = obs_buf[f"infos/{info}"][so]
        if "index" in fields:
            out["index"] = samples[:, 2:4].copy()
        return out

    def transitions(self) -> int:
        return int(self.lengths.sum())


def _sized(buf: np.ndarray | None, rows: int, ds: h5py.Dataset) -> np.ndarray:
    """``buf`` if it holds ``rows`` rows shaped like ``ds``'s, else a new (larger) buffer."""
    if buf is not None and buf.shape[0] >= rows and buf.shape[1:] == ds.shape[1:] and buf.dtype == ds.dtype:
        return buf
    size = max(rows, 0 if buf is None else min(2 * buf.shape[0], rows * 2))
    return np.empty((size, *ds.shape[1:]), ds.dtype)


def _fills(order: np.ndarray, lengths: np.ndarray, buffer_transitions: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """The episodes (and their lengths) of each buffer fill, in order: whole episodes
    until ``buffer_transitions`` is reached."""
    fills, start, acc = [], 0, 0
    for i, t in enumerate(lengths):
        acc += int(t)
        if acc >= buffer_transitions:
            fills.append((order[start: i + 1], lengths[start: i + 1]))
            start, acc = i + 1, 0
    if start < len(order):
        fills.append((order[start:], lengths[start:]))
    return fills


class _Cutter:
    """Cuts batches of ``size`` out of consecutive blocks of samples (one per buffer
    fill), carrying a smaller rest over to the next block."""

    def __init__(self, size: int):
        self.size = size
        self.carry: dict[str, Any] | None = None

    def cut(self, samples: np.ndarray, gather: Callable[[np.ndarray], dict[str, Any]]) -> Iterator[dict[str, Any]]:
        """The whole batches of this block (the first completes the carry); ``gather``
        reads the rows of samples."""
        pos = 0
        if self.carry is not None:
            need = self.size - _batch_len(self.carry)
            self.carry = _concat(self.carry, gather(samples[:need]))
            pos = need
            if _batch_len(self.carry) < self.size:
                return
            yield self.carry
            self.carry = None
        while pos + self.size <= len(samples):
            yield gather(samples[pos: pos + self.size])
            pos += self.size
        if pos < len(samples):
            self.carry = gather(samples[pos:])


def _batch_len(batch: dict[str, Any]) -> int:
    first = next(iter(batch.values()))
    if isinstance(first, dict):
        first = next(iter(first.values()))
    return int(first.shape[0])


def _concat(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for key, value in a.items():
        if isinstance(value, dict):
            out[key] = {k: np.concatenate([v, b[key][k]]) for k, v in value.items()}
        else:
            out[key] = np.concatenate([value, b[key]])
    return out


def _finish(batch: dict[str, Any], levels: dict[str, int] | None) -> dict[str, Any]:
    """The batch with its observations decoded by ``levels`` (None: left as stored)."""
    if levels is not None:
        for key in ("observations", "next_observations"):
            if key in batch:
                batch[key] = observation.decode(batch[key], levels)
    return batch


# --- PyTorch ----------------------------------------------------------------------------------
def _to_torch(batch: dict[str, Any]):
    import torch

    return {k: ({kk: torch.from_numpy(vv) for kk, vv in v.items()} if isinstance(v, dict) else torch.from_numpy(v))
            for k, v in batch.items()}


def _make_torch_dataset_class():
    import torch

    class TransitionDataset(torch.utils.data.IterableDataset):
        """Shuffled mini-batches of a rollout dataset as dicts of torch tensors.

        Use with ``torch.utils.data.DataLoader(ds, batch_size=None)`` (the dataset batches
        itself); with ``num_workers`` > 0 each worker reads its share of the episodes.
        Each pass reshuffles: call ``set_epoch(e)`` before each epoch for a shuffle fixed
        by (seed, epoch, worker); without it, passes in this process count themselves
        and DataLoader workers use the seed torch gives each (set by torch.manual_seed).

        Args:
            path: the dataset folder.
            sim_config: the simulator config the data will be used with; a dataset whose
                observation spec differs is refused (AutosearchError naming the fields).
            batch_size, shuffle, seed, buffer_transitions, fields, obs_keys, decode,
            seq_len, episodes, drop_last: as ``RolloutReader.iter_batches``.
        """

        def __init__(self, path: str | os.PathLike, sim_config: SimConfig | None = None, batch_size: int = 256,
                     shuffle: bool = True, seed: int = 0, buffer_transitions: int = 65536,
                     fields: Sequence[str] = DEFAULT_FIELDS, obs_keys: Sequence[str] | None = None,
                     decode: bool = True, seq_len: int = 1, episodes: Sequence[int] | None = None,
                     drop_last: bool = False):
            super().__init__()
            reader = RolloutReader(path, sim_config)  # checks the metadata and spec now
            self.path = reader.files.root
            self.metadata = reader.metadata
            self._episodes = np.arange(len(reader)) if episodes is None else np.asarray(episodes, np.int64)
            lengths = reader.lengths[self._episodes] if len(self._episodes) else np.zeros(0, np.int64)
            reader.close()
            self.samples = int(np.maximum(lengths - seq_len + 1, 0).sum())
            self.batch_size = batch_size
            self._kw = dict(batch_size=batch_size, shuffle=shuffle, buffer_transitions=buffer_transitions,
                            fields=tuple(fields), obs_keys=obs_keys, decode=decode, seq_len=seq_len,
                            drop_last=drop_last)
            self.seed = seed
            self.epoch: int | None = None
            self._passes = 0

        def set_epoch(self, epoch: int) -> None:
            self.epoch = int(epoch)

        def __len__(self) -> int:
            full, rest = divmod(self.samples, self.batch_size)
            return full + (1 if rest and not self._kw["drop_last"] else 0)

        def __iter__(self):
            info = torch.utils.data.get_worker_info()
            episodes = self._episodes
            if self.epoch is not None:
                key = [self.seed, self.epoch]
            elif info is not None:
                key = [self.seed, info.seed % 2**63]  # a new worker (and torch seed) every epoch
            else:
                key = [self.seed, self._passes]
                self._passes += 1
            if info is not None:
                episodes = episodes[info.id:: info.num_workers]
                key.append(info.id)
            seed = int(np.random.SeedSequence(key).generate_state(1)[0])
            with RolloutReader(self.path) as reader:
                for batch in reader.iter_batches(seed=seed, episodes=episodes, **self._kw):
                    yield _to_torch(batch)

    return TransitionDataset


def __getattr__(name: str):
    # ``TransitionDataset`` subclasses torch's IterableDataset: build it (and import
    # torch) only when someone asks for it, so the rest of the toolkit stays torch-free.
    if name == "TransitionDataset":
        cls = _make_torch_dataset_class()
        globals()[name] = cls
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
