"""What the procedural generators share (toolkit/worldgen/procedural.py)."""

from __future__ import annotations

import pytest

from toolkit.worldgen.procedural import ramp
from toolkit.worldgen.tunnel import TunnelGenerator
from toolkit.worldgen.urban import UrbanGenerator


def test_ramp_runs_from_easy_to_hard_and_rounds():
    assert ramp(0.75, 0.4, 0.0) == 0.75
    assert ramp(0.75, 0.4, 1.0) == 0.4
    # 0.75 + (0.4 - 0.75) * 0.5 = 0.575.
    assert ramp(0.75, 0.4, 0.5) == 0.575
    # 0.08 + 0.02 / 3 = 0.08667: three decimals by default, four when asked.
    assert ramp(0.08, 0.10, 1 / 3) == 0.087
    assert ramp(0.08, 0.10, 1 / 3, digits=4) == 0.0867


@pytest.mark.parametrize("cls", [TunnelGenerator, UrbanGenerator])
def test_from_difficulty_labels_the_generator_and_takes_its_own_knobs(cls):
    gen = cls.from_difficulty(0.25, 100, 1)
    assert type(gen) is cls
    assert (gen.difficulty, gen.size_m, gen.resolution) == (0.25, 100.0, 1.0)
    assert isinstance(gen.size_m, float) and isinstance(gen.resolution, float)
    assert gen.params() == {"size_m": 100.0, "resolution": 1.0, **cls._knobs_for(0.25, 100.0)}
