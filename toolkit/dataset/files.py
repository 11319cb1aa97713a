"""Where a dataset's files are, and reading its metadata with one-line errors.

Nothing here writes except ``write_json_atomic``; readers open HDF5 files read-only.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import Any

import h5py

from toolkit.rundir import atomic_path
from toolkit.dataset import schema
from toolkit.errors import AutosearchError

_HOW = "a dataset folder holds data/metadata.json and data/main_data.hdf5 (make one with 'autosearch collect')"


@dataclasses.dataclass(frozen=True)
class DatasetFiles:
    """The paths of one dataset folder."""

    root: Path

    @property
    def data(self) -> Path:
        return self.root / schema.DATA_DIR

    @property
    def main(self) -> Path:
        return self.data / schema.MAIN_FILE

    @property
    def metadata(self) -> Path:
        return self.data / schema.METADATA_FILE

    @property
    def parts(self) -> Path:
        return self.data / schema.PARTS_DIR


def locate(path: str | os.PathLike) -> DatasetFiles:
    """The dataset at ``path`` (its folder, or that folder's ``data/``, or a Minari
    dataset id under Minari's root)."""
    path = Path(path)
    if not path.exists() and schema.is_dataset_id(str(path)) and (schema.minari_root() / path).exists():
        path = schema.minari_root() / path  # a Minari id, as minari.load_dataset takes it
    if not path.exists():
        raise AutosearchError(f"dataset folder {str(path)!r} not found: check the path (or give a dataset id "
                              "namespace/name-vN under MINARI_DATASETS_PATH)")
    if not path.is_dir():
        raise AutosearchError(f"{str(path)!r} is a file, not a dataset folder: {_HOW}")
    if path.name == schema.DATA_DIR and (path / schema.METADATA_FILE).is_file():
        path = path.parent
    files = DatasetFiles(path)
    if not files.metadata.is_file():
        raise AutosearchError(f"{str(path)!r} is not a dataset folder: it has no data/metadata.json ({_HOW})")
    return files


def load_metadata(files: DatasetFiles) -> dict[str, Any]:
    """metadata.json as a dict, after checking it is ours and of a version we read."""
    try:
        meta = json.loads(files.metadata.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise AutosearchError(f"{str(files.metadata)!r} is not valid JSON ({type(exc).__name__}: truncated or edited): "
                              "restore it from the collection or re-collect") from None
    if not isinstance(meta, dict):
        raise AutosearchError(f"{str(files.metadata)!r} must hold a JSON object: restore it or re-collect")
    check_format(meta, files)
    return meta


def check_format(meta: dict[str, Any], files: DatasetFiles) -> None:
    fmt, version = meta.get("format"), meta.get("format_version")
    where = str(files.root)
    if fmt is None and isinstance(meta.get("combined_datasets"), list):
        ids = " ".join(map(str, meta["combined_datasets"]))
        raise AutosearchError(f"{where!r} was made by minari.combine_datasets, which keeps neither autosearch's metadata "
                              "(simulator settings, worlds, episode attributes) nor the compression: join the "
                              f"datasets with 'autosearch dataset merge {ids} --out FOLDER/NAME-vN' instead")
    if fmt is None:
        raise AutosearchError(f"{where!r} has no 'format' in its metadata: it was not written by autosearch "
                              f"(autosearch reads {schema.FORMAT} datasets; open other Minari datasets with minari)")
    if fmt != schema.FORMAT:
        raise AutosearchError(f"{where!r} is a dataset of format {fmt!r}, not {schema.FORMAT!r}: give a folder "
                              "written by 'autosearch collect' or 'autosearch dataset merge'")
    if version != schema.FORMAT_VERSION:
        raise AutosearchError(f"{where!r} is {schema.FORMAT} version {version!r}; this toolkit reads version "
                              f"{schema.FORMAT_VERSION}: use the autosearch release that wrote it, or re-collect")


def open_main(files: DatasetFiles) -> h5py.File:
    """main_data.hdf5, read-only."""
    if not files.main.is_file():
        raise AutosearchError(f"{str(files.root)!r} has metadata but no data/main_data.hdf5: the dataset is incomplete, "
                              "re-collect it")
    try:
        return h5py.File(files.main, "r")
    except OSError:
        raise AutosearchError(f"{str(files.main)!r} is not a readable HDF5 file (truncated or half-written): "
                              "re-collect or restore it") from None


def write_json_atomic(path: Path, obj: Any) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(obj, indent=1, sort_keys=False, allow_nan=False))


def data_size_mb(files: DatasetFiles) -> float:
    """Size of every file under data/ in MB (10^6 bytes, one decimal), as Minari counts it."""
    total = sum(p.stat().st_size for p in files.data.rglob("*") if p.is_file() and not p.name.startswith("."))
    return round(total / 1e6, 1)
