"""Training checkpoints: written atomically, read with ``torch.load(weights_only=True)``
(a checkpoint a collaborator sent is never unpickled), checked before use.

A checkpoint is a dict of tensors and plain values: ``format`` / ``format_version``,
``config`` (the resolved TrainConfig), ``rsl_rl`` (the runner dict), ``obs_shapes``,
``actor_state_dict``, ``critic_state_dict``, ``optimizer_state_dict``,
``learning_rate``, ``iter`` (iterations done) and ``infos`` (the counters
``env_steps``, ``episodes``, ``wall_s``), the curriculum's levels and random stream, and
torch's random state.

The keys rsl-rl's ``OnPolicyRunner.save`` writes are there under its names, so an
rsl-rl user loads the file with ``OnPolicyRunner.load`` into a runner built from
``rsl_rl`` (it sets ``current_learning_iteration`` to ``iter`` and returns ``infos``;
its ``learn(n)`` then runs n more iterations). Version 1 files (``iteration`` and the
counters at the top) are read as version 2.

Reading checks what ``torch.load`` does not: the zip archive's CRCs (torch reads
records without them, so a flipped bit in a weight loads as a wrong number), the
kinds of the entries the toolkit reads (a crafted file's ``config`` or ``rsl_rl``
that is not a mapping), and that the actor's and critic's tensors are finite (a run
that diverged).
"""

from __future__ import annotations

import os
import pickle
import warnings
import zipfile
from pathlib import Path
from typing import Any

import torch

from toolkit.errors import AutosearchError
from toolkit.rundir import atomic_path

FORMAT = "autosearch.checkpoint"
FORMAT_VERSION = 2
#: Versions this toolkit reads (1: before the rsl-rl names ``iter`` and ``infos``).
READS = (1, 2)
#: The counters a checkpoint keeps in ``infos``.
COUNTERS = ("env_steps", "episodes", "wall_s")
LATEST = "latest.pt"


def save_checkpoint(path: str | os.PathLike, payload: dict[str, Any]) -> Path:
    """Write ``payload`` (stamped with the format) to ``path`` atomically."""
    path = Path(path)
    with atomic_path(path) as tmp:
        torch.save({"format": FORMAT, "format_version": FORMAT_VERSION, **payload}, tmp)
    return path


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """A checkpoint's dict, or one line saying what is wrong with the file."""
    path = Path(path)
    if path.is_dir():
        latest = path / "checkpoints" / LATEST
        if not latest.is_file():
            raise AutosearchError(f"{str(path)!r} is a folder without checkpoints/{LATEST}: give a checkpoint file "
                                  "or a training run folder")
        path = latest
    if not path.is_file():
        raise AutosearchError(f"checkpoint {str(path)!r} not found: check the path (runs/NAME/checkpoints/latest.pt)")
    _check_archive(path)
    try:
        with warnings.catch_warnings():  # torch warns before failing on files of other kinds: the error says it
            warnings.simplefilter("ignore")
            data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        if "Unsupported global" in str(exc):  # an object type outside tensors and plain values
            raise AutosearchError(f"{str(path)!r} holds Python objects that autosearch does not unpickle (weights "
                                  "only): it was not written by 'autosearch train'") from None
        raise AutosearchError(f"{str(path)!r} is not a readable checkpoint (truncated, damaged or another kind of "
                              "file): use another checkpoint of the run") from None
    except (RuntimeError, EOFError, zipfile.BadZipFile, OSError, ValueError):
        raise AutosearchError(f"{str(path)!r} is not a readable checkpoint (truncated or damaged): use another "
                              "checkpoint of the run") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise AutosearchError(f"{str(path)!r} is not an autosearch checkpoint (no format {FORMAT!r}; a plain rsl-rl "
                              "file?): give one written by 'autosearch train'")
    if data.get("format_version") not in READS:
        raise AutosearchError(f"{str(path)!r} is checkpoint version {data.get('format_version')!r}; this toolkit reads "
                              f"versions {', '.join(map(str, READS))}")
    if data["format_version"] == 1:
        data["iter"] = data.pop("iteration", 0)
        data["infos"] = {k: data.pop(k) for k in COUNTERS if k in data}
    for key in ("config", "rsl_rl", "obs_shapes", "actor_state_dict"):
        if key not in data:
            raise AutosearchError(f"{str(path)!r} has no {key!r}: the checkpoint is incomplete")
    _check_contents(data, path)
    data["path"] = str(path)
    return data


def is_torchscript(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a TorchScript archive (what ``torch.jit.save`` writes)."""
    try:
        with zipfile.ZipFile(path) as archive:
            return any(name.endswith("/constants.pkl") for name in archive.namelist())
    except (zipfile.BadZipFile, OSError):
        return False


def _check_archive(path: Path) -> None:
    """Refuse a TorchScript export, and an archive a record of which fails its CRC."""
    if not zipfile.is_zipfile(path):
        return  # an older torch format, or not torch's: torch.load says which
    if is_torchscript(path):
        raise AutosearchError(f"{str(path)!r} is a TorchScript export (what 'autosearch export-policy' writes), not a "
                              "training checkpoint: give the checkpoint it was exported from")
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError):
        bad = "its zip directory"
    if bad is not None:  # records are named ARCHIVE/data/K: the archive's name is the file's when it was saved
        raise AutosearchError(f"{str(path)!r} is damaged: its record {bad.partition('/')[2] or bad} fails its "
                              "checksum (the file changed after it was written): use another checkpoint of the run")


def _check_contents(data: dict[str, Any], path: Path) -> None:
    """Refuse entries of the wrong kind and tensors that are not finite."""
    shapes = {"config": dict, "rsl_rl": dict, "obs_shapes": dict, "actor_state_dict": dict}
    wrong = [k for k, kind in shapes.items() if not isinstance(data[k], kind)]
    if not wrong and not isinstance(data["config"].get("sim"), dict):
        wrong = ["config.sim"]
    if not wrong:
        wrong = [f"rsl_rl.{k}" for k in ("actor", "obs_groups") if not isinstance(data["rsl_rl"].get(k), dict)]
    if not wrong and not (isinstance(data.get("iter", 0), int) and isinstance(data.get("infos", {}), dict)):
        wrong = ["iter or infos"]
    for part in ("actor_state_dict", "critic_state_dict"):
        state = data.get(part, {})
        if not wrong and not (isinstance(state, dict) and all(isinstance(v, torch.Tensor) for v in state.values())):
            wrong = [part]
    if wrong:
        raise AutosearchError(f"{str(path)!r}: its {wrong[0]} is not what 'autosearch train' writes (the file was "
                              "made or edited elsewhere): give a checkpoint written by 'autosearch train'")
    for part in ("actor_state_dict", "critic_state_dict"):
        bad = non_finite(data.get(part, {}))
        if bad:
            raise AutosearchError(f"{str(path)!r}: the {part.split('_')[0]}'s {', '.join(bad[:3])} hold NaN or "
                                  "infinity (the training diverged): use an earlier checkpoint of the run")


def non_finite(state: dict[str, torch.Tensor]) -> list[str]:
    """Names of the floating-point tensors of ``state`` holding NaN or infinity."""
    return [k for k, v in state.items() if v.is_floating_point() and not bool(torch.isfinite(v).all())]


def load_state(module: torch.nn.Module, state: dict[str, torch.Tensor], what: str, path: str) -> None:
    """``module.load_state_dict(state)`` with one line naming what differs."""
    own = module.state_dict()
    missing = sorted(set(own) - set(state))
    extra = sorted(set(state) - set(own))
    shapes = [f"{k} {tuple(state[k].shape)} vs {tuple(own[k].shape)}" for k in own
              if k in state and tuple(state[k].shape) != tuple(own[k].shape)]
    if missing or extra or shapes:
        parts = ([f"missing {', '.join(missing[:4])}"] if missing else []) + (
            [f"unexpected {', '.join(extra[:4])}"] if extra else []) + ([f"shapes {'; '.join(shapes[:4])}"] if shapes else [])
        raise AutosearchError(f"{path!r}: the {what} does not fit this model ({'; '.join(parts)}): use the settings "
                              "the checkpoint was trained with")
    module.load_state_dict(state)


def sim_settings(path: str | os.PathLike) -> dict[str, Any]:
    """The simulator settings a checkpoint's policy was trained with (what the method
    registry uses as an evaluation's defaults)."""
    return dict(load_checkpoint(path)["config"]["sim"])
