"""Check a dataset folder against every rule of the format, reading only.

``validate(path)`` returns a ``Report``: ``problems`` (the dataset breaks a rule: one
line each, naming the episode and array) and ``notes`` (harmless: episodes flushed but
not yet committed by an interrupted writer, leftover part files, a folder name that
differs from the dataset id). Files are opened read-only; nothing is ever modified.

Rules: a dataset folder with data/metadata.json and data/main_data.hdf5; our format and
version; every metadata key Minari needs, of the right type and value; spaces that
parse and equal those of the recorded simulator config; an ``env_spec``, where there is
one (datasets collected before it was recorded have none), naming the search env with
the recorded simulator config and worlds; ``episode_0 .. episode_{K-1}``
present and readable, attributes ``id`` (= k), ``total_steps`` (= N) and ``seed``;
observations for exactly the space's keys with N + 1 rows, actions, rewards,
terminations and truncations with N rows, infos with N + 1 rows, each of the declared
dtype and shape (infos added later, ``schema.LATER_INFO_FIELDS``, and the optional
``expert_action`` and ``guide`` only where the metadata lists them), artifacts found
never decreasing; guide values in [-1, 1] with a goal flag of 0 or 1; values inside the
spaces' bounds, no NaN or infinity (except the documented NaN alpha of methods without
one, and the expert's and the guide's NaN at the final observation); one flag
(termination xor truncation) on the last step and none before; totals in the metadata
equal to the file's.

A decision dataset (metadata ``decisions``, ``collect --decisions``) has the spaces of
its decisions (``schema.decision_spaces``) and the infos ``DECISION_INFO_FIELDS``; each
choice (the action) and each planner's choice index a real candidate of its row (mask
1), and the decisions' steps count up from 0 by the interval (the final row: where the
episode ended, at most one interval on).
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from toolkit.dataset import schema
from toolkit.dataset.files import data_size_mb, load_metadata, locate
from toolkit.errors import AutosearchError
from toolkit.gym_spec import ENTRY_POINT, ENV_ID
from toolkit.sim.config import SimConfig, with_added

_EPISODE = re.compile(r"^episode_(\d+)$")


@dataclasses.dataclass
class Report:
    path: str
    problems: list[str] = dataclasses.field(default_factory=list)
    notes: list[str] = dataclasses.field(default_factory=list)
    episodes: int = 0
    steps: int = 0
    complete: bool | None = None
    """The collection finished (metadata ``collection.complete``); None: not recorded."""
    planned: int | None = None
    """Episodes the collection planned (``collection.episodes_planned``)."""
    decisions: bool = False
    """A decision dataset: its steps are decisions (metadata ``decisions``)."""

    @property
    def ok(self) -> bool:
        return not self.problems


class _Problems(list):
    def __init__(self, limit: int):
        super().__init__()
        self.limit = limit
        self.dropped = 0

    def add(self, text: str) -> None:
        if len(self) < self.limit:
            self.append(text)
        else:
            self.dropped += 1


def validate(path: str | os.PathLike, max_problems: int = 100) -> Report:
    """Check the dataset at ``path``; see the module docstring for the rules."""
    report = Report(str(path))
    problems = _Problems(max_problems)
    try:
        files = locate(path)
        meta = load_metadata(files)
    except AutosearchError as exc:
        report.problems.append(str(exc))
        return report
    spaces = _check_metadata(meta, files.root, problems, report.notes)
    report.decisions = "decisions" in meta
    collection = meta.get("collection") if isinstance(meta.get("collection"), dict) else {}
    if isinstance(collection.get("complete"), bool):
        report.complete = collection["complete"]
    if isinstance(collection.get("episodes_planned"), int):
        report.planned = collection["episodes_planned"]
    if not files.main.is_file():
        problems.add("data/main_data.hdf5 is missing: the dataset is incomplete, re-collect it")
    else:
        try:
            fh = h5py.File(files.main, "r")
        except OSError:
            problems.add("data/main_data.hdf5 is not a readable HDF5 file (truncated or half-written): "
                         "re-collect or restore it")
        else:
            with fh:
                _check_file(fh, meta, spaces, files, problems, report)
    report.problems = list(problems)
    if problems.dropped:
        report.problems.append(f"... and {problems.dropped} more problems")
    return report


# --- metadata ------------------------------------------------------------------------------------
def _check_metadata(meta: dict[str, Any], root: Path, problems: _Problems, notes: list[str]):
    """Check metadata.json; return (observation space, action space) dicts or None."""
    for key in schema.MINARI_KEYS + ("sim_config", "worlds"):
        if key not in meta:
            problems.add(f"metadata.json has no {key!r} (Minari and autosearch readers need it): re-collect or restore it")
    did = meta.get("dataset_id")
    if isinstance(did, str):
        try:
            ns, name, version = schema.parse_dataset_id(did)
        except AutosearchError as exc:
            problems.add(f"metadata dataset_id: {exc}")
        else:
            if root.name != f"{name}-v{version}":
                notes.append(f"dataset_id {did!r}: Minari finds it at <MINARI_DATASETS_PATH>/{ns}/{name}-v{version}; "
                             f"this folder is named {root.name!r}")
    elif did is not None:
        problems.add(f"metadata dataset_id must be a string 'namespace/name-vN', got {did!r}")
    if "data_format" in meta and meta["data_format"] != schema.DATA_FORMAT:
        problems.add(f"metadata data_format is {meta['data_format']!r}, must be {schema.DATA_FORMAT!r}")
    if "minari_version" in meta and meta["minari_version"] != schema.MINARI_VERSION:
        problems.add(f"metadata minari_version is {meta['minari_version']!r}, must be {schema.MINARI_VERSION!r} "
                     "(Minari 0.5.0 refuses datasets stamped with later versions)")
    if "jpeg_encoding" in meta and meta["jpeg_encoding"] is not False:
        problems.add("metadata jpeg_encoding must be false (the crops are codes, not JPEG images)")
    for key in ("total_episodes", "total_steps"):
        v = meta.get(key)
        if key in meta and not (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
            problems.add(f"metadata {key} must be a non-negative integer, got {v!r}")
    if "dataset_size" in meta and not isinstance(meta["dataset_size"], (int, float)):
        problems.add(f"metadata dataset_size must be a number of MB, got {meta['dataset_size']!r}")
    if "worlds" in meta and not (isinstance(meta["worlds"], list)
                                 and all(isinstance(w, dict) and "name" in w for w in meta["worlds"])):
        problems.add("metadata worlds must be a list of {name, ...} entries")
    config = None
    if isinstance(meta.get("sim_config"), dict):
        try:
            config = SimConfig.from_dict(meta["sim_config"])
        except (AutosearchError, TypeError) as exc:
            problems.add(f"metadata sim_config is not a valid simulator config: {exc}")
    elif "sim_config" in meta:
        problems.add("metadata sim_config must be an object of SimConfig fields")
    decisions = meta.get("decisions")
    if "decisions" in meta:
        problem = schema.decision_problem(decisions)
        if problem:
            problems.add(problem)
            decisions = None
    # a corrupt decisions entry: the stored spaces, not the simulator's steps
    expected_spaces = (schema.decision_spaces(decisions) if decisions else None if "decisions" in meta else
                       (schema.observation_space(config), schema.action_space(config)) if config is not None else None)
    spaces = []
    for j, key in enumerate(("observation_space", "action_space")):
        if key not in meta:
            spaces.append(None)
            continue
        try:
            space = schema.parse_space(meta[key], key)
        except AutosearchError as exc:
            problems.add(str(exc))
            spaces.append(None)
            continue
        if expected_spaces is not None and space != expected_spaces[j]:
            problems.add(f"metadata {key} does not match the one of its {'decisions' if decisions else 'sim_config'} "
                         f"({_space_summary(space)} vs {_space_summary(expected_spaces[j])})")
            space = expected_spaces[j]  # check the episodes against what was recorded
        spaces.append(space)
    if "env_spec" in meta:
        problem = _env_spec_problem(meta["env_spec"], config, meta.get("worlds"))
        if problem:
            problems.add(problem)
    if spaces[0] is not None and spaces[0]["type"] != "Dict":
        problems.add("metadata observation_space must be a Dict space")
        spaces[0] = None
    return spaces[0], spaces[1]


def _env_spec_problem(text: Any, config: SimConfig | None, worlds: Any) -> str | None:
    """Why metadata ``env_spec`` would not rebuild the env the data came from (None:
    it would, or the sim config is too broken to tell)."""
    try:
        spec = json.loads(text) if isinstance(text, str) else None
    except json.JSONDecodeError:
        spec = None
    if not isinstance(spec, dict) or not isinstance(spec.get("kwargs"), dict):
        return ("metadata env_spec is not a Gymnasium EnvSpec as JSON (Minari's recover_environment reads it): "
                "re-collect, or remove the key")
    if spec.get("id") != ENV_ID or spec.get("entry_point") != ENTRY_POINT:
        return f"metadata env_spec names {spec.get('id')!r} at {spec.get('entry_point')!r}, not {ENV_ID} at {ENTRY_POINT}"
    kwargs = spec["kwargs"]
    if config is not None:
        try:
            same = SimConfig.from_dict(with_added(kwargs.get("sim"))) == config
        except (AutosearchError, TypeError):
            same = False
        if not same:
            return "metadata env_spec's sim settings differ from sim_config: the env it builds is not the data's"
    names = [w.get("name") for w in worlds] if isinstance(worlds, list) else None
    if names is not None and kwargs.get("world_names") != names:
        return "metadata env_spec's world_names differ from the metadata's worlds: the env it builds is not the data's"
    return None


def _space_summary(space: dict[str, Any]) -> str:
    if space.get("type") == "Dict":
        return "{" + ", ".join(f"{k}: {_space_summary(v)}" for k, v in space.get("subspaces", {}).items()) + "}"
    if space.get("type") == "Box":
        return f"{space.get('dtype')}{tuple(space.get('shape', ()))}"
    return f"Discrete({space.get('n')})"


# --- the HDF5 file ------------------------------------------------------------------------------
def _check_file(fh: h5py.File, meta, spaces, files, problems: _Problems, report: Report) -> None:
    total = meta.get("total_episodes") if isinstance(meta.get("total_episodes"), int) else 0
    names = list(fh.keys())
    extra = []
    for name in names:
        m = _EPISODE.match(name)
        if not m:
            problems.add(f"main_data.hdf5 holds {name!r}, which is not an episode group")
        elif int(m[1]) >= total:
            extra.append(name)
    if extra:
        report.notes.append(f"{len(extra)} episode(s) past total_episodes={total} (flushed but not committed when the "
                            "writer stopped); readers ignore them")
    steps = checked = 0
    n_worlds = len(meta.get("worlds") or [])
    outside = 0
    for k in range(total):
        name = f"episode_{k}"
        link = fh.get(name, getlink=True)
        if link is None:
            problems.add(f"{name} is missing (metadata lists {total} episodes)")
            continue
        if isinstance(link, h5py.ExternalLink) and schema.part_of_link(link.filename) is None:
            outside += 1
            problems.add(f"{name} links to {link.filename!r}, outside the dataset's data/parts/: links must stay inside "
                         "the dataset (an absolute path or '..' breaks when either dataset is moved, copied or "
                         "deleted); re-collect it, or merge it into a self-contained dataset")
            continue
        if name not in fh:
            problems.add(f"{name} cannot be opened: its part file is missing, truncated or half-written")
            continue
        try:
            group = fh[name]
        except (KeyError, OSError):
            problems.add(f"{name} cannot be opened: its part file is missing, truncated or half-written")
            continue
        if not isinstance(group, h5py.Group):
            problems.add(f"{name} is not a group")
            continue
        n = _check_episode(group, name, k, spaces, n_worlds, problems, _info_keys(meta), _interval(meta))
        steps += n
        checked += n > 0
    report.episodes = total
    report.steps = steps
    if isinstance(meta.get("total_steps"), int) and checked == total and steps != meta["total_steps"]:
        problems.add(f"metadata total_steps={meta['total_steps']} but the episodes hold {steps} steps")
    _check_leftovers(fh, files, meta, report, outside)


def _check_leftovers(fh: h5py.File, files, meta, report: Report, outside: int = 0) -> None:
    linked = set()
    for name in fh:
        link = fh.get(name, getlink=True)
        if isinstance(link, h5py.ExternalLink):
            part = schema.part_of_link(link.filename)
            if part is not None:
                linked.add(part)
    # with links that lead outside, an unreferenced part may be the one copy of episodes
    verdict = "keep it until the links above are fixed" if outside else "safe to delete"
    if files.parts.is_dir():
        for p in sorted(files.parts.iterdir()):
            if p.name.startswith("."):
                report.notes.append(f"parts/{p.name}: a temporary file of an interrupted flush (safe to delete)")
            elif p.name not in linked:
                report.notes.append(f"parts/{p.name} is not referenced by main_data.hdf5 ({verdict})")
    size = meta.get("dataset_size")
    if isinstance(size, (int, float)) and abs(data_size_mb(files) - size) > 0.15:
        report.notes.append(f"metadata dataset_size={size} MB, the files hold {data_size_mb(files)} MB")


def _read(ds: h5py.Dataset, where: str, problems: _Problems):
    try:
        return ds[()]
    except (OSError, ValueError, TypeError) as exc:
        problems.add(f"{where}: unreadable ({str(exc).splitlines()[0]}): the file is corrupted or truncated")
        return None


def _get_dataset(group: h5py.Group, path: str, where: str, problems: _Problems):
    try:
        obj = group.get(path)
    except (OSError, KeyError):
        obj = None
    if obj is None:
        problems.add(f"{where}/{path} is missing")
        return None
    if not isinstance(obj, h5py.Dataset):
        problems.add(f"{where}/{path} is a group, must be an array")
        return None
    return obj


def _check_array(group, path, where, rows, shape, dtype, problems, low=None, high=None, nan_ok=False):
    """Check one array's shape, dtype and values; return it (or None)."""
    ds = _get_dataset(group, path, where, problems)
    if ds is None:
        return None
    want = (rows, *shape)
    if ds.shape != want:
        plus_one = path.startswith(("observations/", "infos/"))
        problems.add(f"{where}/{path} has shape {ds.shape}, must be {want} "
                     f"({'N + 1' if plus_one else 'N'} rows for N = total_steps)")
        return None
    if ds.dtype != dtype:
        problems.add(f"{where}/{path} has dtype {ds.dtype}, must be {dtype}")
        return None
    data = _read(ds, f"{where}/{path}", problems)
    if data is None:
        return None
    if data.dtype.kind == "f" and not nan_ok:
        bad = int(np.count_nonzero(~np.isfinite(data)))
        if bad:
            problems.add(f"{where}/{path} holds {bad} NaN or infinite value(s)")
            return data
    if low is not None and data.size:
        with np.errstate(invalid="ignore"):
            below = data < low
            above = data > high
        if below.any() or above.any():
            problems.add(f"{where}/{path} has values in [{data.min()}, {data.max()}] outside the space's bounds "
                         f"[{np.min(low)}, {np.max(high)}]")
    return data


def _plain(value):
    return value.item() if isinstance(value, np.generic) else value


def _info_keys(meta: dict[str, Any]) -> dict[str, tuple[str, tuple[int, ...], str]]:
    """The infos every episode must hold: all of ``INFO_FIELDS``, less the later and
    optional ones that the metadata does not list (a dataset collected before they
    existed, or without an expert); a decision dataset's ``DECISION_INFO_FIELDS``."""
    if "decisions" in meta:
        return schema.DECISION_INFO_FIELDS
    listed = meta.get("info_fields")
    listed = listed if isinstance(listed, dict) else {}
    listed_only = schema.LATER_INFO_FIELDS | schema.OPTIONAL_INFO_FIELDS
    return {k: v for k, v in schema.INFO_FIELDS.items() if k not in listed_only or k in listed}


def check_episode(group: h5py.Group, k: int, observation_space, action_space, n_worlds: int,
                  meta: dict[str, Any], max_problems: int = 10) -> list[str]:
    """Every rule an episode group must follow (see the module docstring), as problem
    lines naming the episode and array (empty: it is valid); ``meta`` is the dataset's
    metadata (which infos it records). Reads every array, so a corrupt chunk (its
    Fletcher-32 checksum) is found."""
    problems = _Problems(max_problems)
    _check_episode(group, f"episode_{k}", k, (observation_space, action_space), n_worlds, problems,
                   _info_keys(meta), _interval(meta))
    return list(problems)


def _interval(meta: dict[str, Any]) -> int | None:
    """A decision dataset's steps between decisions (None: a dataset of steps)."""
    decisions = meta.get("decisions")
    return None if "decisions" not in meta or schema.decision_problem(decisions) else decisions["interval"]


def _check_episode(group: h5py.Group, where: str, k: int, spaces, n_worlds: int, problems: _Problems,
                   info_fields: dict[str, tuple[str, tuple[int, ...], str]], interval: int | None = None) -> int:
    attrs = group.attrs
    if "id" not in attrs or int(attrs["id"]) != k:
        problems.add(f"{where}: attribute id is {_plain(attrs.get('id'))!r}, must be {k}")
    n = attrs.get("total_steps")
    if n is None or not np.issubdtype(np.asarray(n).dtype, np.integer) or int(n) < 1:
        problems.add(f"{where}: attribute total_steps is {_plain(n)!r}, must be the episode's step count (>= 1)")
        return 0
    n = int(n)
    if "seed" not in attrs:
        problems.add(f"{where}: attribute seed is missing")
    obs_space, act_space = spaces
    read = {}
    obs = group.get("observations")
    if not isinstance(obs, h5py.Group):
        problems.add(f"{where}/observations is missing (a group with one array per observation key)")
    elif obs_space is not None:
        want = set(obs_space["subspaces"])
        have = set(obs.keys())
        for key in sorted(have - want):
            problems.add(f"{where}/observations/{key} is not in the observation space ({', '.join(sorted(want))})")
        for key in sorted(want):
            dtype, shape, low, high = schema.space_arrays(obs_space["subspaces"][key])
            read[key] = _check_array(group, f"observations/{key}", where, n + 1, shape, dtype, problems, low, high)
    if act_space is not None:
        dtype, shape, low, high = schema.space_arrays(act_space)
        read["actions"] = _check_array(group, "actions", where, n, shape, dtype, problems, low, high)
    _check_array(group, "rewards", where, n, (), np.dtype("float32"), problems)
    term = _check_array(group, "terminations", where, n, (), np.dtype("bool"), problems)
    trunc = _check_array(group, "truncations", where, n, (), np.dtype("bool"), problems)
    if term is not None and trunc is not None:
        if term[:-1].any() or trunc[:-1].any():
            first = int(np.flatnonzero(term[:-1] | trunc[:-1])[0])
            problems.add(f"{where}: the episode ends at step {first} (a flag is set) but goes on to step {n - 1}")
        if term[-1] == trunc[-1]:
            problems.add(f"{where}: the last step must be terminated (collision) or truncated (time limit), "
                         f"exactly one; it has terminations={bool(term[-1])}, truncations={bool(trunc[-1])}")
    infos = group.get("infos")
    if not isinstance(infos, h5py.Group):
        problems.add(f"{where}/infos is missing (the group must exist, even empty)")
        return n
    infos_read = {}
    for key, (dtype, shape, _) in info_fields.items():
        data = infos_read[key] = _check_array(group, f"infos/{key}", where, n + 1, shape, np.dtype(dtype), problems,
                                              nan_ok=key in schema.NAN_ALLOWED)
        if key == "world" and data is not None and data.size and (data.min() < 0 or data.max() >= n_worlds):
            problems.add(f"{where}/infos/world has indices outside 0..{n_worlds - 1} (the metadata's worlds)")
        if key == "artifacts_found" and data is not None and data.size and (data[0] < 0 or np.any(np.diff(data) < 0)):
            problems.add(f"{where}/infos/artifacts_found must count up from 0 or more (an artifact stays found)")
        if key in ("expert_action", "guide") and data is not None and data.size:
            acted = data[:-1]  # every observation the method acted on; the final one is NaN
            if not np.isfinite(acted).all():
                problems.add(f"{where}/infos/{key} has NaN or infinity before the final observation (it is recorded "
                             "at every observation the method acted on)")
            elif key == "guide" and (np.abs(acted).max(initial=0.0) > 1.0 or not np.isin(acted[:, 3], (0.0, 1.0)).all()):
                problems.add(f"{where}/infos/guide has values outside [-1, 1] or a goal flag (its last column) "
                             "other than 0 or 1")
    if interval is not None:
        _check_decisions(where, n, interval, read.get("candidate_mask"), read.get("actions"), infos_read, problems)
    return n


def _check_decisions(where: str, n: int, interval: int, mask, actions, infos: dict, problems: _Problems) -> None:
    """A decision episode's own rules (module doc), on the arrays already read and
    checked for shape and dtype (None: unreadable or malformed, reported already)."""
    step, choice = infos.get("step"), infos.get("planner_choice")
    if step is not None:
        want = np.arange(n) * interval
        last = int(step[-1]) - int(step[-2]) if n >= 1 else 0
        if not np.array_equal(step[:-1], want) or not 1 <= last <= interval:
            problems.add(f"{where}/infos/step must count 0, {interval}, {2 * interval}, ... (one decision every "
                         f"{interval} steps) and end at most {interval} steps after the last decision")
    if mask is None:
        return
    m = mask > 0.5
    for name, picks, rows in (("actions", actions, n), ("infos/planner_choice", choice, n + 1)):
        if picks is None or picks.shape != (rows,) or picks.min(initial=0) < 0 or picks.max(initial=0) >= m.shape[1]:
            continue  # its shape and bounds are reported already
        if not m[np.arange(rows), picks].all():
            first = int(np.flatnonzero(~m[np.arange(rows), picks])[0])
            problems.add(f"{where}/{name}: row {first} chooses candidate {int(picks[first])}, which its row's "
                         "candidate_mask marks as padding (a choice must be a real candidate)")
