"""ROS map_server and plain-image importers: pixel rules, flips, conservative
resampling against a slow reference, the shared real maps' known sizes, bad input."""

import math

import numpy as np
import pytest
from PIL import Image

from toolkit.errors import AutosearchError
from toolkit.worldgen import rosmap
from toolkit.worldgen.rosmap import import_image, import_ros_map, resample_conservative

YAML = """image: {image}
resolution: {res}
origin: [{ox}, {oy}, 0.0]
negate: {negate}
occupied_thresh: 0.65
free_thresh: 0.196
{extra}"""


def write_map(tmp_path, pixels, res=0.5, negate=0, extra="", origin=(0.0, 0.0), suffix=".pgm", name="m"):
    image = tmp_path / f"{name}{suffix}"
    Image.fromarray(np.asarray(pixels, np.uint8)).save(image)
    y = tmp_path / f"{name}.yaml"
    y.write_text(YAML.format(image=image.name, res=res, ox=origin[0], oy=origin[1], negate=negate, extra=extra))
    return y


def arena(h=12, w=16):
    """A free 254 interior in a 0 border; one unknown (205) pixel at image row 2, col 3."""
    px = np.full((h, w), 254, np.uint8)
    px[0, :] = px[-1, :] = px[:, 0] = px[:, -1] = 0
    px[2, 3] = 205
    return px


def test_trinary_pixels_and_the_flip(tmp_path):
    world = import_ros_map(write_map(tmp_path, arena()), resolution=None, start=(3.0, 3.0, 0.0))
    assert world.shape == (12, 16)
    # Unknown counts as occupied; image row 2 is grid row 12 - 1 - 2 = 9.
    assert world.grid[9, 3] == 1 and world.grid[2, 3] == 0
    assert np.count_nonzero(world.grid == 0) == 10 * 14 - 1
    assert world.start == (3.0, 3.0, 0.0)


def test_negate_inverts(tmp_path):
    px = 255 - arena()
    world = import_ros_map(write_map(tmp_path, px, negate=1), resolution=None, start=(3.0, 3.0, 0.0))
    # 255 - 205 = 50 -> p = 50/255 = 0.196... not below free_thresh -> occupied
    assert np.count_nonzero(world.grid == 0) == 10 * 14 - 1


def test_raw_mode_reads_percent(tmp_path):
    px = np.zeros((10, 10), np.uint8)  # 0 % occupied: free
    px[0, :] = px[-1, :] = px[:, 0] = px[:, -1] = 100
    px[5, 5] = 255  # unknown
    px[4, 4] = 19  # 0.19 < 0.196: free
    px[3, 3] = 20  # 0.20: not free
    world = import_ros_map(write_map(tmp_path, px, extra="mode: raw"), resolution=None, start=(1.75, 1.25, 0))
    assert world.grid[10 - 1 - 5, 5] == 1 and world.grid[10 - 1 - 3, 3] == 1 and world.grid[10 - 1 - 4, 4] == 0


def test_scale_mode_alpha_is_unknown(tmp_path):
    rgba = np.zeros((10, 10, 4), np.uint8)
    rgba[..., :3] = 254
    rgba[..., 3] = 255
    rgba[0, :, :3] = 0
    rgba[7, 7, 3] = 0  # transparent
    image = tmp_path / "a.png"
    Image.fromarray(rgba, "RGBA").save(image)
    y = tmp_path / "a.yaml"
    y.write_text(YAML.format(image="a.png", res=0.5, ox=0, oy=0, negate=0, extra="mode: scale"))
    world = import_ros_map(y, resolution=None, start=(2.25, 2.25, 0))
    assert world.grid[2, 7] == 1 and world.grid[9, 0] == 1 and world.grid[2, 6] == 0


def slow_resample(occ, src, dst):
    rows = math.ceil(occ.shape[0] * src / dst - 1e-9)
    cols = math.ceil(occ.shape[1] * src / dst - 1e-9)
    out = np.zeros((rows, cols), bool)
    for r in range(rows):
        for c in range(cols):
            y0, y1, x0, x1 = r * dst, (r + 1) * dst, c * dst, (c + 1) * dst
            if y1 > occ.shape[0] * src + 1e-9 or x1 > occ.shape[1] * src + 1e-9:
                out[r, c] = True  # reaches past the map: unknown
                continue
            for i in range(occ.shape[0]):
                for j in range(occ.shape[1]):
                    # overlap of open intervals: touching edges do not count
                    if occ[i, j] and i * src < y1 - 1e-9 and (i + 1) * src > y0 + 1e-9 and j * src < x1 - 1e-9 and (j + 1) * src > x0 + 1e-9:
                        out[r, c] = True
    return out


@pytest.mark.parametrize("src, dst", [(0.1, 0.5), (0.03, 0.5), (0.05, 0.15), (0.5, 0.2)])
def test_resampling_matches_slow_reference(src, dst):
    rng = np.random.default_rng(3)
    occ = rng.random((23, 31)) < 0.05
    assert np.array_equal(resample_conservative(occ, src, dst), slow_resample(occ, src, dst))


def test_resampling_by_hand():
    # 4x4 at 0.1 m -> 0.2 m: each target cell is a 2x2 block; one occupied source cell
    # makes exactly its block occupied.
    occ = np.zeros((4, 4), bool)
    occ[1, 2] = True
    assert resample_conservative(occ, 0.1, 0.2).tolist() == [[False, True], [False, False]]


SHARED_MAPS = [
    # (yaml, native shape (rows, cols), shape at 0.5 m)
    ("nav2_depot/depot.yaml", (307, 604), (31, 61)),
    ("nav2_warehouse/warehouse.yaml", (1674, 1006), (101, 61)),
    ("turtlebot3_world/map.yaml", (384, 384), None),  # a 4 m arena: no start at 0.5 m
    ("explorebench/room_with_corner.yaml", (250, 250), (50, 50)),
    ("explorebench/loop.yaml", (250, 250), (50, 50)),
]


@pytest.mark.parametrize("rel, native, coarse", SHARED_MAPS)
def test_shared_maps_known_sizes(shared_dir, rel, native, coarse):
    y = shared_dir / "maps" / rel
    world = import_ros_map(y, resolution=None)
    assert world.shape == native
    assert world.reachable[world.cell_of(*world.start[:2])]
    assert world.provenance["source_shape"] == list(native)
    if coarse is None:
        with pytest.raises(AutosearchError, match="no free start"):
            import_ros_map(y, resolution=0.5)
        return
    small = import_ros_map(y, resolution=0.5)
    assert small.shape == coarse
    # Conservative: the coarse free area never exceeds the native one.
    assert small.free_area_m2 <= world.free_area_m2


def test_depot_frame(shared_dir):
    world = import_ros_map(shared_dir / "maps/nav2_depot/depot.yaml", resolution=None)
    assert world.origin == (0.0, 0.0)
    assert world.size_m == pytest.approx((604 * 0.05, 307 * 0.05))


def test_plain_image_keeps_its_resolution(tmp_path):
    image = tmp_path / "plain.png"
    Image.fromarray(arena(20, 30)).save(image)
    world = import_image(image, resolution=0.25)
    assert world.shape == (20, 30) and world.resolution == 0.25
    assert world.free_area_m2 == pytest.approx((18 * 28 - 1) * 0.0625)
    assert world.kind == "image"


@pytest.mark.parametrize(
    "yaml_text, message",
    [
        ("image: m.pgm\nresolution: 0.5\norigin: [0, 0, 0]\nnegate: 0\nfree_thresh: 0.2\n", "lacks the key\\(s\\) occupied_thresh"),
        ("image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.6\nfree_thresh: 0.2\n", "'resolution' must be between"),
        ("image: m.pgm\nresolution: 0\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.6\nfree_thresh: 0.2\n", "'resolution' must be between"),
        ("image: [unclosed\n", "not valid YAML"),
        ("just a string\n", "not a map_server YAML"),
        ("image: gone.pgm\nresolution: 0.5\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.6\nfree_thresh: 0.2\n", "not found"),
        ("image: m.pgm\nresolution: 0.5\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.6\nfree_thresh: 0.2\nmode: fuzzy\n", "unknown mode"),
    ],
)
def test_bad_yaml(tmp_path, yaml_text, message):
    Image.fromarray(arena()).save(tmp_path / "m.pgm")
    y = tmp_path / "m.yaml"
    y.write_text(yaml_text)
    with pytest.raises(AutosearchError, match=message):
        import_ros_map(y)


def test_missing_yaml(tmp_path):
    with pytest.raises(AutosearchError, match="not found"):
        import_ros_map(tmp_path / "none.yaml")


def test_truncated_image(tmp_path):
    y = write_map(tmp_path, arena(40, 40), suffix=".png")
    png = tmp_path / "m.png"
    png.write_bytes(png.read_bytes()[:60])
    with pytest.raises(AutosearchError, match="cannot read image"):
        import_ros_map(y)


def test_large_image_refused_before_decoding(tmp_path, monkeypatch):
    y = write_map(tmp_path, arena(40, 40))
    monkeypatch.setattr(rosmap, "MAX_IMAGE_PIXELS", 1000)

    def no_decode(self):
        raise AssertionError("pixels were decoded")

    monkeypatch.setattr(Image.Image, "load", no_decode)
    with pytest.raises(AutosearchError, match="over the limit of 1,000"):
        import_ros_map(y)


def test_grid_too_large_refused_before_decoding(tmp_path, monkeypatch):
    y = write_map(tmp_path, arena(100, 100), res=0.05)  # 5 m: 5000 cells a side at 1 mm
    monkeypatch.setattr(Image.Image, "load", lambda self: (_ for _ in ()).throw(AssertionError("decoded")))
    with pytest.raises(AutosearchError, match="exceeds the limit"):
        import_ros_map(y, resolution=0.001)


def test_map_with_no_free_space(tmp_path):
    y = write_map(tmp_path, np.zeros((10, 10), np.uint8))
    with pytest.raises(AutosearchError, match="no free start"):
        import_ros_map(y, resolution=None)


def pocket_and_hall():
    """0.1 m pixels, image 40 x 120 (4 m x 12 m): a 1.5 x 1.5 m pocket at the map
    origin (lower-left, x 0.2..1.7 m, y 0.2..1.7 m) walled off from a 9 x 3.6 m hall
    (x 2.8..11.8 m, y 0.2..3.8 m)."""
    px = np.zeros((40, 120), np.uint8)
    px[40 - 17:40 - 2, 2:17] = 254  # image rows count from the top
    px[2:38, 28:118] = 254
    return px


def test_default_start_is_in_the_largest_region_nearest_the_origin(tmp_path):
    # Regression (SLAM maps): the default start, the map origin moved to the nearest
    # cell with room for the robot, landed in the pocket; the robot could search 2 m².
    # The largest region is the hall; its allowed cell nearest the origin (0, 0) is its
    # lower-left one: x = 2.8 + 0.5 = 3.3 m (0.5 m clearance: robot radius plus start
    # margin), y = 0.2 + 0.5 = 0.7 m, centres at 3.35, 0.75.
    y = write_map(tmp_path, pocket_and_hall(), res=0.1)
    world = import_ros_map(y)
    assert world.start[:2] == pytest.approx((3.35, 0.75))
    assert world.reachable_area_m2 == pytest.approx(9.0 * 3.6)
    from toolkit.worldgen.world import reachable_warning

    assert reachable_warning(world) is None
    # --start wins: the pocket, and a warning that it holds under half of the free area
    pocket = import_ros_map(y, start=(1.0, 1.0, 0.0))
    assert pocket.start == (1.0, 1.0, 0.0)
    assert pocket.reachable_area_m2 == pytest.approx(1.5 * 1.5)
    warning = reachable_warning(pocket)
    # 2.25 and 34.65 m² (sums of 0.01 m² cells, a hair over: printed 2.3 and 34.7)
    assert warning.startswith("warning: the robot reaches 2.3 m² of 34.7 m² free (6 %)") and "--start" in warning


def test_default_start_prefers_the_region_nearest_the_origin_among_equals(tmp_path):
    # Two halls of the same size: the one nearer the preferred point wins.
    px = np.zeros((40, 120), np.uint8)
    px[2:38, 2:56] = 254  # x 0.2..5.6 m
    px[2:38, 64:118] = 254  # x 6.4..11.8 m
    world = import_ros_map(write_map(tmp_path, px, res=0.1, origin=(-9.0, 0.0)))
    assert world.start[0] > -9.0 + 6.4  # the origin (0, 0) is at x = 9 m in the image: the east hall
