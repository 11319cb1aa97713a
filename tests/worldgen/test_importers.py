"""Import by suffix and the start option, as the CLI uses them."""

import math

import numpy as np
import pytest
from PIL import Image

from toolkit.errors import AutosearchError
from toolkit.worldgen.importers import import_world, parse_pose


def test_parse_pose():
    assert parse_pose(None) is None
    assert parse_pose("1,2") == (1.0, 2.0, 0.0)
    assert parse_pose("1.5,-2,0.5") == (1.5, -2.0, 0.5)
    for bad in ("1", "1,2,3,4", "a,b", ""):
        with pytest.raises(AutosearchError, match="is not X,Y or X,Y,YAW"):
            parse_pose(bad)
    for bad in ("nan,1", "1,inf", "1,2,nan", "1e308,1e308"):
        with pytest.raises(AutosearchError, match="give finite numbers"):
            parse_pose(bad)


def test_dispatch_by_suffix(shared_dir, tmp_path):
    depot = import_world(shared_dir / "maps/nav2_depot/depot.yaml")  # keeps its 0.05 m
    assert depot.kind == "rosmap" and depot.resolution == 0.05 and depot.name == "depot"
    assert import_world(shared_dir / "maps/nav2_depot/depot.yaml", 0.5).resolution == 0.5
    ucp = import_world(shared_dir / "subt/worlds/urban_circuit_practice_03.sdf")
    assert ucp.kind == "subt-urban" and ucp.name == "urban_circuit_practice_03"
    img = np.full((40, 60), 255, np.uint8)
    img[:, 0] = img[:, -1] = img[0] = img[-1] = 0
    Image.fromarray(img).save(tmp_path / "room.png")
    room = import_world(tmp_path / "room.png", 0.1, name="room", start=(1.0, 1.0, math.pi / 2))
    assert room.shape == (40, 60) and room.start == (1.0, 1.0, math.pi / 2)


@pytest.mark.parametrize("make, kwargs, message", [
    (lambda d: d / "none.yaml", {}, "not found"),
    (lambda d: d, {}, "is a folder"),
    (lambda d: (d / "a.png").write_bytes(b"x") and d / "a.png", {}, "give its metres per pixel with --resolution"),
    (lambda d: (d / "a.tiff").write_bytes(b"x") and d / "a.tiff", {}, "cannot import"),
])
def test_bad_files(tmp_path, make, kwargs, message):
    with pytest.raises(AutosearchError, match=message):
        import_world(make(tmp_path), **kwargs)


def test_start_is_refused_for_subt(shared_dir):
    with pytest.raises(AutosearchError, match="--start is not used for SubT worlds"):
        import_world(shared_dir / "subt/worlds/urban_circuit_01.sdf", start=(0.0, 0.0, 0.0))
