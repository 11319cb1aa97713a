"""Pictures of episodes in the style of the paper's Figure 6: the world, the searched
area (magenta), the last LiDAR scan (green), the path (blue) and the robot (red), and
the world's artifacts (amber discs with a dark rim once found, i.e. once their cell is
searched; dark discs before).

Frames are composed as RGB rasters on the world grid (one pixel per cell, upscaled), so
a GIF of hundreds of frames takes seconds; PNGs add a title and a scale bar with
matplotlib. Extra polylines (a planner's path, waypoints) can be drawn over any frame.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image
from skimage.draw import disk, line

from toolkit.rundir import atomic_path
from toolkit.errors import AutosearchError
from toolkit.sim.config import SimConfig
from toolkit.worldgen.world import World

WALL = (43, 43, 43)
FREE = (255, 255, 255)
SEARCHED = (230, 80, 230)
SCAN = (40, 180, 60)
PATH = (31, 119, 180)
ROBOT = (214, 39, 40)
FOUND = (255, 191, 0)
MISSED = (90, 50, 0)


@dataclasses.dataclass
class Overlay:
    """A polyline in world metres (N, 2) drawn in ``colour``; ``points`` marks its
    vertices with small discs instead of joining them."""

    xy: np.ndarray
    colour: tuple[int, int, int] = (255, 140, 0)
    points: bool = False


@dataclasses.dataclass
class Recording:
    """One episode on ``world``, for drawing.

    Attributes:
        poses: float64 (T + 1, 3) pose after reset and after each step.
        lidar_m: float32 (T + 1, beams) ranges in metres.
        searched: bool (F, H, W) searched layer at the steps in ``frame_steps``.
        frame_steps: int (F,) step index of each snapshot (0 = after reset).
        rewards: float32 (T,).
        terminated: whether the episode ended in a collision.
        overlays: per snapshot, what the policy wants drawn (its path and waypoint).
    """

    world: World
    config: SimConfig
    poses: np.ndarray
    lidar_m: np.ndarray
    searched: np.ndarray
    frame_steps: np.ndarray
    rewards: np.ndarray
    terminated: bool
    overlays: list[list[Overlay]] = dataclasses.field(default_factory=list)

    @property
    def beam_angles(self) -> np.ndarray:
        b = self.config.lidar_beams
        return 2 * np.pi * np.arange(b) / b

    @property
    def artifacts_found(self) -> int:
        """Artifacts of the world whose cells the last snapshot holds as searched."""
        return found_artifacts(self.world, self.searched[-1]).count(True)

    @property
    def searched_m2(self) -> float:
        return float(self.searched[-1].sum()) * self.world.resolution**2


def _to_cells(world: World, xy: np.ndarray) -> np.ndarray:
    """(N, 2) metres -> (N, 2) float (row, col) cell coordinates."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return np.stack([(xy[:, 1] - world.origin[1]) / world.resolution, (xy[:, 0] - world.origin[0]) / world.resolution], 1)


def found_artifacts(world: World, searched: np.ndarray) -> list[bool]:
    """Per artifact of ``world``: is its cell searched in the bool (H, W) layer (the
    simulator's rule for found)?"""
    return [bool(searched[world.cell_of(a.x, a.y)]) for a in world.artifacts]


def _polyline(img: np.ndarray, rc: np.ndarray, colour) -> None:
    h, w = img.shape[:2]
    for (r0, c0), (r1, c1) in zip(rc[:-1], rc[1:]):
        rr, cc = line(int(r0), int(c0), int(r1), int(c1))
        keep = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        img[rr[keep], cc[keep]] = colour


def compose_frame(
    world: World,
    searched: np.ndarray,
    pose: Sequence[float],
    lidar_m: np.ndarray | None = None,
    beam_angles: np.ndarray | None = None,
    path_xy: np.ndarray | None = None,
    overlays: Sequence[Overlay] = (),
    robot_radius: float = 0.35,
) -> np.ndarray:
    """uint8 (H, W, 3) image of one moment, top row = highest y."""
    img = np.empty(world.shape + (3,), np.uint8)
    img[:] = WALL
    img[world.grid == 0] = FREE
    img[searched & (world.grid == 0)] = SEARCHED
    x, y, yaw = pose
    (rc0,) = _to_cells(world, [[x, y]])
    if lidar_m is not None and beam_angles is not None:
        ends = np.stack([x + lidar_m * np.cos(yaw + beam_angles), y + lidar_m * np.sin(yaw + beam_angles)], 1)
        for end in _to_cells(world, ends):
            _polyline(img, np.stack([rc0, end]), SCAN)
    if path_xy is not None and len(path_xy) > 1:
        _polyline(img, _to_cells(world, path_xy), PATH)
    for a, found in zip(world.artifacts, found_artifacts(world, searched)):
        r, c = world.cell_of(a.x, a.y)
        rr, cc = disk((r, c), 2.5, shape=world.shape)  # pixel (r, c) is cell (r, c)
        img[rr, cc] = MISSED
        if found:
            rr, cc = disk((r, c), 1.8, shape=world.shape)
            img[rr, cc] = FOUND
    rr, cc = disk(tuple(rc0), max(robot_radius / world.resolution, 1.0), shape=world.shape)
    img[rr, cc] = ROBOT
    head = rc0 + 2.5 * max(robot_radius / world.resolution, 1.0) * np.array([math.sin(yaw), math.cos(yaw)])
    _polyline(img, np.stack([rc0, head]), ROBOT)
    # Overlays last: a planner's path starts under the robot and runs along its heading.
    for ov in overlays:
        rc = _to_cells(world, ov.xy)
        if ov.points:
            for r, c in rc:
                rr, cc = disk((r, c), 1.5, shape=world.shape)
                img[rr, cc] = ov.colour
        else:
            _polyline(img, rc, ov.colour)
    return np.flipud(img)  # the one flip: grid row 0 is the lowest y


def _upscale(img: np.ndarray, target: int = 700) -> Image.Image:
    k = max(1, target // max(img.shape[:2]))
    return Image.fromarray(img).resize((img.shape[1] * k, img.shape[0] * k), Image.NEAREST)


def recording_frames(rec: Recording) -> list[np.ndarray]:
    """One frame per searched-layer snapshot of ``rec``, with the policy's overlays."""
    frames = []
    for j, (snap, step) in enumerate(zip(rec.searched, rec.frame_steps)):
        extra = rec.overlays[j] if rec.overlays else []
        frames.append(compose_frame(rec.world, snap, rec.poses[step], rec.lidar_m[step], rec.beam_angles,
                                    rec.poses[: step + 1, :2], extra, rec.config.robot_radius))
    return frames


def save_png(path: str | os.PathLike, frame: np.ndarray, world: World, title: str = "") -> None:
    """A PNG of ``frame`` with axes in metres, a title and a scale bar."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from toolkit.worldgen.preview import scale_bar

    x0, y0 = world.origin
    w, h = world.size_m
    fig, ax = plt.subplots(figsize=(7, 7 * h / w + 0.5))
    ax.imshow(frame, extent=(x0, x0 + w, y0, y0 + h), interpolation="nearest")
    scale_bar(ax, world)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)


def save_gif(path: str | os.PathLike, frames: Sequence[np.ndarray], fps: float = 10.0) -> None:
    """An animated GIF of ``frames``."""
    images = [_upscale(f) for f in frames]
    with atomic_path(path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)


def save_recording(path: str | os.PathLike, rec: Recording, title: str = "") -> None:
    """``.png``: the last moment of ``rec``; ``.gif``: every snapshot."""
    suffix = Path(path).suffix.lower()
    if suffix not in (".png", ".gif"):
        raise AutosearchError(f"cannot write {str(path)!r}: give a .png (last frame) or .gif (animation) file")
    frames = recording_frames(rec)
    if suffix == ".png":
        save_png(path, frames[-1], rec.world, title)
    else:
        save_gif(path, frames)
