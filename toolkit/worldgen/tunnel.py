"""Procedural tunnel and cave worlds, like the SubT tunnel and cave circuits.

A network of long, narrow tunnels (2–6 m wide) grows from an entrance adit on the west
edge over a jittered lattice of junctions: mostly straight runs that branch, join into
loops, and end in blind headings. Tunnels meander, their width varies along the run,
their walls are rough (smooth noise on the wall distance), junctions open into
irregular caverns, and at higher difficulty boulders clutter the caverns and the widest
tunnels. The robot starts in the adit, facing into the mine.

How it is drawn: centreline points of every tunnel carry a half-width; a Euclidean
distance transform gives each cell its nearest centreline point, and a cell is free when
its distance is below that point's half-width plus wall noise. The noise never narrows a
tunnel below 1.8 m, so the robot disc (0.7 m) passes everywhere and the network stays
one connected region; caverns are star-shaped polygons. ``finalise`` then keeps only
what the robot can reach from the start.

Every world of ``from_difficulty`` (40–300 m) lies in ``REACHABLE_FRACTION_RANGE``
(6–14 %) of the square as reachable area (the World's ``reachable_area_m2``): the
network grows until its estimated floor area reaches ``fill_fraction`` (8–10 %) of the
square, and a layout outside the range is redrawn from the next attempt's stream (at
most ``MAX_ATTEMPTS``). The measured shares per size, how often a redraw was needed and
the generation time are in docs/results/2026-12-13-world-generator-statistics.md.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar, NamedTuple

import numpy as np
from scipy import ndimage
from skimage import draw

from toolkit.worldgen.constants import DEFAULT_RESOLUTION
from toolkit.worldgen.procedural import ProceduralGenerator, check_between, grid_side, lerp, ramp, smooth_noise

#: Accepted reachable area / size_m² of a tunnel world (worlds of ``from_difficulty``).
REACHABLE_FRACTION_RANGE = (0.06, 0.14)

#: Narrowest free half-width the wall noise may leave, metres (1.8 m tunnels: the
#: 0.7 m robot passes with room on both sides at 0.5 m cells, even diagonally).
_MIN_HALF_WIDTH = 0.9
#: Widest free half-width a tunnel may have, metres (6 m tunnels).
_MAX_HALF_WIDTH = 3.0
#: Free gap a boulder leaves on each side, metres.
_BOULDER_GAP = 1.6
# Lattice steps (d_row, d_col): north, east, south, west.
_STEPS = ((1, 0), (0, 1), (-1, 0), (0, -1))


@dataclasses.dataclass(frozen=True)
class TunnelGenerator(ProceduralGenerator):
    """Knobs of a tunnel world; ``generate(seed)`` draws one (deterministic per seed)."""

    kind: ClassVar[str] = "tunnel"
    REACHABLE_FRACTION_RANGE: ClassVar[tuple[float, float]] = REACHABLE_FRACTION_RANGE

    size_m: float = 300.0
    """Side of the square world, metres (40–300)."""
    resolution: float = DEFAULT_RESOLUTION
    """Metres per grid cell, in (0, 1]."""
    width_min_m: float = 2.5
    """Narrowest nominal tunnel width, metres (at least 2)."""
    width_max_m: float = 5.0
    """Widest nominal tunnel width, metres (at most 6); each tunnel draws a width in
    [width_min_m, width_max_m] that varies along it within the same bounds."""
    node_spacing_m: float = 30.0
    """Mean distance between neighbouring junction sites of the lattice, metres: smaller
    means more junctions and shorter runs."""
    straightness: float = 0.6
    """Probability that a growing tunnel carries on in the direction it came (long runs)."""
    branching: float = 0.3
    """Probability that growth resumes from a random earlier junction instead of the newest
    tunnel end: more branches and side tunnels."""
    loop_probability: float = 0.15
    """Probability, per new junction, of also tunnelling to an already dug neighbour (a loop)."""
    dead_end_probability: float = 0.2
    """Probability, per new junction, of a blind side heading (a dead end of 0.3–0.45 spacings)."""
    wiggle: float = 0.08
    """Meander amplitude as a fraction of a tunnel's length."""
    roughness_m: float = 0.4
    """Amplitude of the wall noise, metres (uneven walls)."""
    cavern_probability: float = 0.5
    """Probability that a junction of three or more tunnels opens into a cavern."""
    cavern_radius_m: float = 7.0
    """Mean cavern radius, metres (each draws 0.75–1.25 of it)."""
    rubble_density: float = 0.0
    """Boulders per 1000 m² of tunnel floor (clutter), placed only where they leave 1.6 m
    free on each side."""
    fill_fraction: float = 0.09
    """Target tunnel floor area as a fraction of the square: the network grows until its
    estimated area reaches it."""
    difficulty: float = 0.0
    """Difficulty label stored on the world ([0, 1]); ``from_difficulty`` sets it with the knobs."""

    def _check_knobs(self, size: float) -> None:
        check_between("width_min_m", self.width_min_m, 2.0, 6.0)
        check_between("width_max_m", self.width_max_m, self.width_min_m, 6.0)
        check_between("node_spacing_m", self.node_spacing_m, max(12.0, 2 * self.width_max_m + 2), size / 2)
        self._check_units("straightness", "branching", "loop_probability", "dead_end_probability", "cavern_probability")
        check_between("wiggle", self.wiggle, 0.0, 0.2, unit="")
        check_between("roughness_m", self.roughness_m, 0.0, 1.0)
        check_between("cavern_radius_m", self.cavern_radius_m, 3.0, max(3.0, 0.35 * self.node_spacing_m))
        check_between("rubble_density", self.rubble_density, 0.0, 50.0, unit="per 1000 m²")
        check_between("fill_fraction", self.fill_fraction, 0.01, 0.3, unit="")

    # --- knobs of a difficulty (``from_difficulty``: ProceduralGenerator) ---------
    @staticmethod
    def _knobs_for(d: float, size: float) -> dict[str, Any]:
        """Knobs for difficulty ``d`` in [0, 1] on a square of ``size`` metres.

        Harder means narrower tunnels (3–6 m at 0 down to 2–4 m at 1), denser junctions
        (34 m down to 24 m apart, and at most a quarter of the size), more branching
        (0.1 → 0.6), loops (0.05 → 0.3) and dead ends (0.05 → 0.45), less straight runs,
        stronger meander and wall roughness, and boulders (0 → 10 per 1000 m²). The target
        floor area grows a little (8 → 10 % of the square).
        """
        spacing = min(lerp(34.0, 24.0, d), max(size / 4.0, 14.0))
        width_max = min(lerp(6.0, 4.0, d), (spacing - 2.0) / 2.0)
        width_min = min(lerp(3.0, 2.0, d), width_max)
        return dict(
            width_min_m=round(width_min, 3),
            width_max_m=round(width_max, 3),
            node_spacing_m=round(spacing, 3),
            straightness=ramp(0.75, 0.4, d),
            branching=ramp(0.1, 0.6, d),
            loop_probability=ramp(0.05, 0.3, d),
            dead_end_probability=ramp(0.05, 0.45, d),
            wiggle=ramp(0.05, 0.12, d),
            roughness_m=ramp(0.25, 0.6, d),
            cavern_probability=0.5,
            cavern_radius_m=round(min(lerp(6.0, 7.5, d), 0.24 * spacing), 3),
            rubble_density=ramp(0.0, 10.0, d),
            fill_fraction=ramp(0.08, 0.10, d, digits=4),
        )

    # --- generation (``generate`` and ``params``: ProceduralGenerator) -------------
    def layout(self, seed: int, attempt: int = 0) -> "TunnelLayout":
        """The tunnel network (in metres) of layout attempt ``attempt`` of ``seed``."""
        return _grow_network(self, self._layout_rng(seed, attempt))

    def _draw(self, rng: np.random.Generator) -> tuple[np.ndarray, tuple[float, float], float]:
        net = _grow_network(self, rng)
        return _rasterise(self, net, rng), net.start, 0.0


@dataclasses.dataclass
class TunnelLayout:
    """A tunnel network in world metres.

    Attributes:
        tunnels: one float64 (n, 3) array per tunnel: centreline x, y and free half-width.
        caverns: float64 (m, 2) polygon vertices (x, y) per cavern chamber.
        cavern_centres: (x, y, mean radius) of each junction cavern's main chamber.
        boulders: (x, y, radius) of each boulder, metres (filled in when rasterised).
        junctions: float64 (k, 2) dug junction sites.
        start: where the robot starts, (x, y) in the entrance adit.
        est_area_m2: floor area the growth estimated.
    """

    tunnels: list[np.ndarray]
    caverns: list[np.ndarray]
    cavern_centres: list[tuple[float, float, float]]
    boulders: list[tuple[float, float, float]]
    junctions: np.ndarray
    start: tuple[float, float]
    est_area_m2: float


def _centreline(p0: np.ndarray, p1: np.ndarray, wiggle: float, step: float, rng: np.random.Generator) -> np.ndarray:
    """float64 (n, 2) meandering polyline from p0 to p1 (offset vanishes at both ends)."""
    seg = p1 - p0
    length = float(np.hypot(*seg))
    n = max(int(math.ceil(length / step)) + 1, 3)
    t = np.linspace(0.0, 1.0, n)
    k = np.arange(1, 4)
    amp = rng.normal(0.0, wiggle * length, 3) / k**1.5
    off = np.sin(np.pi * np.outer(t, k)) @ amp
    normal = np.array([-seg[1], seg[0]]) / max(length, 1e-9)
    return p0 + np.outer(t, seg) + np.outer(off, normal)


def _arc_length(pts: np.ndarray) -> np.ndarray:
    """float64 (n,) distance along the polyline ``pts`` (float64 (n, 2)) from its first point."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])


def _half_widths(pts: np.ndarray, base: float, lo: float, hi: float, rng: np.random.Generator) -> np.ndarray:
    """float64 (n,) half-width along a polyline: ``base`` varied by two slow waves."""
    arc = _arc_length(pts)
    wave = np.zeros_like(arc)
    for _ in range(2):
        period = rng.uniform(12.0, 40.0)
        wave += np.sin(2 * np.pi * arc / period + rng.uniform(0, 2 * np.pi))
    return np.clip(base + 0.25 * (hi - lo) * wave, lo, hi)


def _cavern_polygon(centre: np.ndarray, radius: float, rng: np.random.Generator) -> np.ndarray:
    """float64 (48, 2) star-shaped blob of mean ``radius`` around ``centre``."""
    theta = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    r = np.ones_like(theta)
    for k in (2, 3, 5):
        r += rng.uniform(-0.09, 0.09) * np.cos(k * theta + rng.uniform(0, 2 * np.pi))
    return centre + radius * np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1)


@dataclasses.dataclass(frozen=True)
class _Lattice:
    """The jittered square lattice of junction sites a network grows over.

    Site ``k`` is lattice row ``k // n``, column ``k % n``; rows run north (+y), columns
    east (+x), so ``_STEPS`` moves between neighbouring sites.

    Attributes:
        n: sites per side.
        pos: float64 (n * n, 2) site positions (x, y), metres, at least ``margin`` from
            every edge of the square.
        margin: metres kept clear along the edges, so that the widest meandering tunnel
            or cavern at a site stays inside the square.
    """

    n: int
    pos: np.ndarray
    margin: float

    def neighbours(self, k: int) -> list[tuple[int, int]]:
        """``(direction, site)`` of each lattice neighbour of site ``k``, in ``_STEPS`` order."""
        ki, kj = divmod(k, self.n)
        return [
            (d, (ki + di) * self.n + kj + dj)
            for d, (di, dj) in enumerate(_STEPS)
            if 0 <= ki + di < self.n and 0 <= kj + dj < self.n
        ]


def _junction_lattice(gen: TunnelGenerator, rng: np.random.Generator) -> _Lattice:
    """Junction sites ``node_spacing_m`` apart, centred in the square, each moved by up to
    0.3 spacings in x and y so that the tunnels do not run on a visible grid."""
    size, s = gen.size_m, gen.node_spacing_m
    hi_r = gen.width_max_m / 2
    margin = max(gen.cavern_radius_m * 1.3, hi_r + gen.wiggle * s) + 2.0
    n = max(int((size - 2 * margin) // s) + 1, 2)
    span = (n - 1) * s
    off = (size - span) / 2
    jit = 0.3 * s
    ij = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), axis=-1).reshape(-1, 2)
    pos = off + ij[:, ::-1] * s + rng.uniform(-jit, jit, (n * n, 2))  # (x, y) per node
    return _Lattice(n=n, pos=np.clip(pos, margin, size - margin), margin=margin)


class _Edge(NamedTuple):
    """One dug tunnel: from site ``u`` to site ``v`` (-1: the west edge for the adit, a
    blind end for a dead end), float64 (m, 2) centreline ``pts`` from ``u``'s end, and the
    base half-width ``base`` (metres) its half-widths vary around."""

    u: int
    v: int
    pts: np.ndarray
    base: float


class _Dig:
    """A tunnel network while it is dug over a lattice: which sites are dug, the tunnels
    so far, the caverns chosen, and the floor area they are estimated to cover.

    Every random draw comes from ``rng`` in the order the methods make them; that order
    is part of what a seed means, so the methods keep it.
    """

    def __init__(self, gen: TunnelGenerator, lattice: _Lattice, rng: np.random.Generator) -> None:
        self.gen, self.lattice, self.rng = gen, lattice, rng
        nn = lattice.n * lattice.n
        self.lo_r, self.hi_r = gen.width_min_m / 2, gen.width_max_m / 2
        # Centreline points a fraction of a cell apart, so the rasterised tunnel has no gaps.
        self.step = 0.6 * min(gen.resolution, 0.5)
        self.connected = np.zeros((nn, nn), dtype=bool)  # (n*n, n*n): a tunnel joins the two sites
        self.visited = np.zeros(nn, dtype=bool)  # (n*n,): the site is dug
        self.degree = np.zeros(nn, dtype=np.int64)  # (n*n,): tunnels meeting at the site
        self.came = np.full(nn, -1, dtype=np.int64)  # (n*n,): _STEPS direction the site was reached in
        self.edges: list[_Edge] = []
        self.caverns: dict[int, float] = {}  # site -> cavern radius, metres
        self.area = 0.0
        self.active: list[int] = []  # dug sites growth may resume from

    def open_adit(self) -> np.ndarray:
        """Dig the entrance adit, straight from the west edge to a random site of the
        first lattice column, and return its portal (x, y), where the robot starts."""
        pos, rng = self.lattice.pos, self.rng
        entrance = int(rng.integers(self.lattice.n)) * self.lattice.n
        self.visited[entrance] = True
        portal = np.array([self.hi_r + 1.5, pos[entrance, 1]])
        pts = _centreline(portal, pos[entrance], 0.0, self.step, rng)
        base = self.hi_r
        self.edges.append(_Edge(-1, entrance, pts, base))
        self.degree[entrance] += 1
        self.area += 2 * base * float(np.hypot(*(pos[entrance] - portal)))
        self.came[entrance] = 1  # arrived heading east
        self.active = [entrance]
        return portal

    def grow(self) -> None:
        """Dig until the estimated floor area reaches ``fill_fraction`` of the square or
        no dug site has an undug neighbour left."""
        gen, rng = self.gen, self.rng
        target = gen.fill_fraction * gen.size_m * gen.size_m
        while self.active and self.area < target:
            k = int(rng.integers(len(self.active))) if rng.random() < gen.branching else len(self.active) - 1
            u = self.active[k]
            ahead = {d: w for d, w in self.lattice.neighbours(u) if not self.visited[w]}
            if not ahead:
                self.active.pop(k)
                continue
            d = self._heading(u, list(ahead))
            v = ahead[d]
            self._tunnel(u, v, self.lattice.pos[v])
            self.visited[v] = True
            self.came[v] = d
            self.active.append(v)
            self._maybe_loop(v, u)
            self._maybe_dead_end(v)

    def _heading(self, u: int, options: list[int]) -> int:
        """The ``_STEPS`` direction to dig on from site ``u``: straight on with
        ``straightness`` when that is open, else a random one of ``options``."""
        if self.came[u] in options and self.rng.random() < self.gen.straightness:
            return int(self.came[u])
        return options[int(self.rng.integers(len(options)))]

    def _tunnel(self, u: int, v: int, end: np.ndarray) -> None:
        """Dig a meandering tunnel from site ``u`` to ``end`` (site ``v``'s position, or a
        blind end for ``v = -1``); a site that becomes a three-way junction may open into
        a cavern. Adds both to the estimated area."""
        gen, rng = self.gen, self.rng
        pts = _centreline(self.lattice.pos[u], end, gen.wiggle, self.step, rng)
        base = rng.uniform(self.lo_r, self.hi_r)
        length = float(np.hypot(*np.diff(pts, axis=0).T).sum())
        self.edges.append(_Edge(u, v, pts, base))
        self.area += 2 * base * length
        for node in (u, v):
            if node < 0:
                continue
            self.degree[node] += 1
            if self.degree[node] == 3 and rng.random() < gen.cavern_probability:
                self.caverns[node] = gen.cavern_radius_m * rng.uniform(0.75, 1.25)
                self.area += 0.8 * math.pi * self.caverns[node] ** 2
        if v >= 0:
            self.connected[u, v] = self.connected[v, u] = True

    def _maybe_loop(self, v: int, u: int) -> None:
        """With ``loop_probability``, also tunnel from the new site ``v`` to a dug
        neighbour other than ``u`` (where it came from) that it is not yet joined to."""
        rng = self.rng
        if rng.random() < self.gen.loop_probability:
            dug = [
                w for _, w in self.lattice.neighbours(v)
                if self.visited[w] and w != u and not self.connected[v, w]
            ]
            if dug:
                w = dug[int(rng.integers(len(dug)))]
                self._tunnel(v, w, self.lattice.pos[w])

    def _maybe_dead_end(self, v: int) -> None:
        """With ``dead_end_probability``, dig a blind heading of 0.3–0.45 spacings from
        site ``v`` on a diagonal, which no lattice tunnel runs along."""
        rng, margin, size = self.rng, self.lattice.margin, self.gen.size_m
        if rng.random() < self.gen.dead_end_probability:
            ang = math.pi / 4 + math.pi / 2 * int(rng.integers(4))
            length = self.gen.node_spacing_m * rng.uniform(0.3, 0.45)
            direction = np.array([math.cos(ang), math.sin(ang)])
            end = np.clip(self.lattice.pos[v] + length * direction, margin, size - margin)
            self._tunnel(v, -1, end)


def _widen_towards(r: np.ndarray, dist: np.ndarray, junction_r: float) -> np.ndarray:
    """float64 (n,) half-widths ``r`` (float64 (n,)) raised towards ``junction_r`` near a
    junction, ``dist`` (float64 (n,)) metres along the tunnel from it: fully at the
    junction, fading linearly to nothing at ``2 * junction_r + 2`` m. Never narrows."""
    w = np.clip(1.0 - dist / (2 * junction_r + 2.0), 0.0, 1.0)
    return np.maximum(r, r + (junction_r - r) * w)


def _tunnel_profiles(dig: _Dig) -> list[np.ndarray]:
    """float64 (m, 3) centreline x, y and half-width of each tunnel of ``dig``, in the
    order dug. Half-widths vary along the tunnel and widen near each junction to the
    widest tunnel meeting there, so a narrow tunnel does not bite into a wide one where
    they join."""
    junction_r = np.zeros(len(dig.lattice.pos))  # per site: widest base half-width meeting there
    for edge in dig.edges:
        for node in (edge.u, edge.v):
            if node >= 0:
                junction_r[node] = max(junction_r[node], edge.base)
    tunnels = []
    for u, v, pts, base in dig.edges:
        r = _half_widths(pts, base, dig.lo_r, dig.hi_r, dig.rng)
        arc = _arc_length(pts)
        for node, dist in ((u, arc), (v, arc[-1] - arc)):
            if node >= 0:
                r = _widen_towards(r, dist, junction_r[node])
        tunnels.append(np.column_stack([pts, r]))
    return tunnels


def _cavern_chambers(
    caverns: dict[int, float], pos: np.ndarray, size: float, rng: np.random.Generator
) -> tuple[list[np.ndarray], list[tuple[float, float, float]]]:
    """``(polygons, centres)`` of the caverns (site -> radius) at sites ``pos`` (float64
    (k, 2)): each a main chamber plus one to three side chambers, which make it lumpy
    rather than round; the centres are the main chambers' (x, y, radius)."""
    polys = []
    centres = []
    for node, radius in caverns.items():
        polys.append(_cavern_polygon(pos[node], radius, rng))
        centres.append((float(pos[node, 0]), float(pos[node, 1]), float(radius)))
        for _ in range(int(rng.integers(1, 4))):
            ang = rng.uniform(0, 2 * np.pi)
            sub = radius * rng.uniform(0.4, 0.65)
            at = pos[node] + radius * rng.uniform(0.5, 0.8) * np.array([math.cos(ang), math.sin(ang)])
            polys.append(_cavern_polygon(np.clip(at, sub + 1.0, size - sub - 1.0), sub, rng))
    return polys, centres


def _grow_network(gen: TunnelGenerator, rng: np.random.Generator) -> TunnelLayout:
    """Grow the tunnel graph over a jittered lattice until it reaches the target area.

    In order (each step draws from ``rng`` after the one before): junction sites, the
    entrance adit, growth (tunnels to undug neighbours, loops, dead ends, caverns at
    three-way junctions), half-widths along each tunnel, cavern chambers.
    """
    lattice = _junction_lattice(gen, rng)
    dig = _Dig(gen, lattice, rng)
    portal = dig.open_adit()
    dig.grow()
    tunnels = _tunnel_profiles(dig)
    polys, centres = _cavern_chambers(dig.caverns, lattice.pos, gen.size_m, rng)
    return TunnelLayout(
        tunnels=tunnels,
        caverns=polys,
        cavern_centres=centres,
        boulders=[],
        junctions=lattice.pos[dig.visited],
        start=(float(portal[0]), float(portal[1])),
        est_area_m2=dig.area,
    )


def _rasterise(gen: TunnelGenerator, net: TunnelLayout, rng: np.random.Generator) -> np.ndarray:
    """Bool (H, W) free mask of ``net`` (records the boulders it places in ``net``)."""
    res = gen.resolution
    side = grid_side(gen.size_m, res)
    seeds = np.concatenate(net.tunnels, axis=0)
    rows = np.clip((seeds[:, 1] / res).astype(np.int64), 0, side - 1)
    cols = np.clip((seeds[:, 0] / res).astype(np.int64), 0, side - 1)
    radius = np.zeros((side, side), dtype=np.float32)
    np.maximum.at(radius, (rows, cols), seeds[:, 2].astype(np.float32))
    dist, (ir, ic) = ndimage.distance_transform_edt(radius == 0, return_indices=True)
    near_r = radius[ir, ic]
    # Wall noise: a coarse and a fine octave; it may widen a tunnel by roughness_m but
    # narrows it no further than _MIN_HALF_WIDTH.
    noise = 0.7 * smooth_noise(rng, (side, side), 2.0 / res) + 0.5 * smooth_noise(rng, (side, side), 0.7 / res)
    noise = np.clip(noise / 1.2, -1.0, 1.0)
    shrink = np.clip(near_r - _MIN_HALF_WIDTH, 0.0, gen.roughness_m)
    reach = near_r + np.where(noise >= 0, noise * gen.roughness_m, noise * shrink)
    free = dist * res <= np.minimum(reach, _MAX_HALF_WIDTH)
    for poly in net.caverns:
        rr, cc = draw.polygon(poly[:, 1] / res - 0.5, poly[:, 0] / res - 0.5, shape=free.shape)
        free[rr, cc] = True

    # Boulders: on tunnel centrelines where the narrowest wall leaves _BOULDER_GAP beside
    # them, and inside caverns near the centre.
    floor_m2 = float(np.count_nonzero(free)) * res * res
    count = int(rng.poisson(gen.rubble_density * floor_m2 / 1000.0)) if gen.rubble_density > 0 else 0
    if count:
        radii = rng.uniform(0.3, 0.9, count)
        narrow = seeds[:, 2] - gen.roughness_m
        for rb in radii:
            ok = np.flatnonzero(narrow >= rb + _BOULDER_GAP)
            if len(ok) == 0 and not net.cavern_centres:
                break
            use_cavern = bool(net.cavern_centres) and (len(ok) == 0 or rng.random() < 0.5)
            if use_cavern:
                cx, cy, rc = net.cavern_centres[int(rng.integers(len(net.cavern_centres)))]
                # The main chamber's wall is at least 0.73 rc from its centre.
                reach_c = 0.73 * rc - rb - _BOULDER_GAP
                if reach_c <= 0:
                    continue
                ang = rng.uniform(0, 2 * np.pi)
                x, y = np.array([cx, cy]) + rng.uniform(0, reach_c) * np.array([math.cos(ang), math.sin(ang)])
            else:
                x, y = seeds[ok[int(rng.integers(len(ok)))], :2]
            rr, cc = draw.disk((y / res - 0.5, x / res - 0.5), rb / res, shape=free.shape)
            free[rr, cc] = False
            net.boulders.append((float(x), float(y), float(rb)))
    return free


__all__ = ["REACHABLE_FRACTION_RANGE", "TunnelGenerator", "TunnelLayout"]
