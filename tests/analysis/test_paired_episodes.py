import importlib.util
from pathlib import Path

import pytest

from tests.analysis.helpers import eval_run
from toolkit.errors import AutosearchError

_SPEC = importlib.util.spec_from_file_location(
    "paired_episodes", Path(__file__).resolve().parents[2] / "tools" / "paired_episodes.py")
paired = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(paired)


def run(folder: Path, rows: list[tuple[str, int, float]], seed: int = 100):
    eval_run(folder, "m", [{"world": w, "episode": e, "area": m2} for w, e, m2 in rows], seed=seed)
    return paired.load(str(folder))


def test_lost_starts_and_ratio_over_the_rest(tmp_path):
    # No world bank recorded: groups are the names up to their first digit.
    a = run(tmp_path / "a", [("urban100_test_000", 0, 100.0), ("urban200_test_001", 1, 900.0),
                             ("tunnel100_test_000", 2, 500.0), ("urban_circuit_01", 3, 2000.0)])
    b = run(tmp_path / "b", [("urban100_test_000", 0, 800.0), ("urban200_test_001", 1, 1000.0),
                             ("tunnel100_test_000", 2, 400.0), ("urban_circuit_01", 3, 1000.0)])
    # urban: 100 < 0.5 * 800 is lost; the rest is 900 / 1000
    assert paired.compare(a, b, below=0.5) == [("tunnel", 1, 500.0, 400.0, 0, 1.25),
                                               ("urban", 2, 500.0, 900.0, 1, 0.9),
                                               ("urban_circuit_", 1, 2000.0, 1000.0, 0, 2.0)]


def test_runs_of_other_starts_are_refused(tmp_path):
    a = run(tmp_path / "a", [("w1", 0, 1.0)])
    b = run(tmp_path / "b", [("w1", 0, 1.0)], seed=7)
    c = run(tmp_path / "c", [("w1", 1, 1.0)])
    with pytest.raises(AutosearchError, match="different seeds"):
        paired.compare(a, b, 0.5)
    with pytest.raises(AutosearchError, match="different worlds or episodes"):
        paired.compare(a, c, 0.5)
    with pytest.raises(AutosearchError, match="not found"):
        paired.load(str(tmp_path / "missing"))
