"""Procedural town: streets, buildings, street furniture and vegetation as class-labelled meshes.

The static layout (``build_town``) is a pure function of the seed and the size; what changes
between traversals (``build_scene``) is a pure function of the town, the seed and the run index.
Local frame: x = east, y = north, metres, origin at the town's south-west corner.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from model_export.layout import CLASS_NAMES

logger = logging.getLogger(__name__)

CLS = {name: np.uint8(i) for i, name in enumerate(CLASS_NAMES)}
GROUND, BUILDING, POLE, VEG, VEHICLE, PEDESTRIAN, OTHER = (CLS[n] for n in CLASS_NAMES)


@dataclass(frozen=True)
class TownParams:
    """Size and street-layout parameters of a town."""

    width_m: float = 560.0  # east extent
    height_m: float = 480.0  # north extent
    margin_m: float = 35.0  # outer streets sit this far inside the extent
    block_min_m: float = 55.0
    block_max_m: float = 110.0
    road_half_width_m: float = 6.0  # two lanes + a parking lane each side
    sidewalk_m: float = 3.5
    diagonal: bool = True
    n_prototypes: int = 8  # shared building designs (repeated designs = similar-looking blocks)
    ground_step_m: float = 4.0
    # Vegetation density: street-tree lines, their spacing and yard trees scale with it. 1.0 is
    # the original town (same bytes); ~3 gives Oxford-like streets, where DH3D's submaps hold about
    # half as many wall points as the town's (model_export/LEARNING.md section 6).
    greenery: float = 1.0
    # Storeys of a building are drawn from 2..max_floors (3 m each). 7 is the original town; DH3D's
    # Oxford submaps reach about 10 m above the road (98th percentile), the town's walls 22 m.
    max_floors: int = 7
    # Seasonal change of vegetation between runs, 0..1. 0 is the original town (same bytes): every
    # run keeps 97 % of the crowns at +-15 %, so vegetation is as stable as a wall and nothing
    # teaches attention to distrust it. S > 0: each run draws a foliage level f in [1 - S, 1];
    # crowns shrink by (1 + f) / 2 and +-20 % per tree, 60 % (1 - f) of them are bare (trunk only)
    # and hedges are cut back, as between Oxford's March and November runs.
    seasons: float = 0.0


# ------------------------------------------------------------------------------------------------
# Primitive geometry, vectorised over many objects
# ------------------------------------------------------------------------------------------------
def _unit_box() -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Unit box, x/y centred, z from 0 to 1 -> (vertices (8, 3), faces (12, 3))."""
    m = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    return np.asarray(m.vertices) + [0.0, 0.0, 0.5], np.asarray(m.faces, dtype=np.int64)


def _unit_cylinder() -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Unit-radius cylinder, z from 0 to 1, 8 sections -> (vertices (V, 3), faces (F, 3))."""
    m = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=8)
    return np.asarray(m.vertices) + [0.0, 0.0, 0.5], np.asarray(m.faces, dtype=np.int64)


def _unit_sphere() -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Unit icosphere (80 faces) -> (vertices (42, 3), faces (80, 3))."""
    m = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    return np.asarray(m.vertices), np.asarray(m.faces, dtype=np.int64)


_PRIMS: dict[str, tuple[NDArray[np.float64], NDArray[np.int64]]] = {}


def _prim(name: str) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Cached unit primitive by name (box, cylinder, sphere)."""
    if name not in _PRIMS:
        _PRIMS[name] = {"box": _unit_box, "cylinder": _unit_cylinder, "sphere": _unit_sphere}[
            name
        ]()
    return _PRIMS[name]


def _instances(
    name: str, params: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.uint8]]:
    """Instances (N, 8) [cx, cy, z0, sx, sy, sz, yaw, cls] -> (verts, faces, face classes).

    Boxes and cylinders are scaled (sx, sy, sz) then yawed, base at z0; spheres are centred at z0.
    """
    uv, uf = _prim(name)
    if len(params) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0, np.uint8)
    p = np.asarray(params, dtype=np.float64)
    v = uv[None, :, :] * p[:, None, 3:6]
    c, s = np.cos(p[:, 6])[:, None], np.sin(p[:, 6])[:, None]
    x = c * v[:, :, 0] - s * v[:, :, 1] + p[:, None, 0]
    y = s * v[:, :, 0] + c * v[:, :, 1] + p[:, None, 1]
    z = v[:, :, 2] + p[:, None, 2]
    verts = np.stack([x, y, z], axis=2).reshape(-1, 3)
    faces = (uf[None, :, :] + (np.arange(len(p)) * len(uv))[:, None, None]).reshape(-1, 3)
    cls = np.repeat(p[:, 7].astype(np.uint8), len(uf))
    return verts, faces, cls


def _row(cx, cy, z0, sx, sy, sz, yaw, cls) -> list[float]:
    """One instance row [cx, cy, z0, sx, sy, sz, yaw, cls]."""
    return [float(cx), float(cy), float(z0), float(sx), float(sy), float(sz), float(yaw), cls]


# ------------------------------------------------------------------------------------------------
# Ground
# ------------------------------------------------------------------------------------------------
@dataclass
class Ground:
    """Gently sloped, undulating terrain: z = slope . xy + a few long waves."""

    slope: NDArray[np.float64]  # (2,)
    waves: NDArray[np.float64]  # (K, 4) amplitude, kx, ky, phase

    @classmethod
    def random(cls, rng: np.random.Generator) -> Ground:
        """Random terrain with ~1 % slope and ~0.5 m waves of 150-350 m wavelength."""
        k = 3
        lam = rng.uniform(150.0, 350.0, k)
        ang = rng.uniform(0.0, np.pi, k)
        waves = np.stack(
            [
                rng.uniform(0.2, 0.6, k),
                2 * np.pi / lam * np.cos(ang),
                2 * np.pi / lam * np.sin(ang),
                rng.uniform(0, 2 * np.pi, k),
            ],
            axis=1,
        )
        return cls(slope=rng.normal(0.0, 0.008, 2), waves=waves)

    def height(self, x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        """Terrain height at (x, y) of any matching shape."""
        x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
        z = self.slope[0] * x + self.slope[1] * y
        for a, kx, ky, ph in self.waves:
            z = z + a * np.sin(kx * x + ky * y + ph)
        return z


# ------------------------------------------------------------------------------------------------
# The town
# ------------------------------------------------------------------------------------------------
@dataclass
class Building:
    """A building: its boxes (B, 8) in world coordinates and its footprint rectangles for plots."""

    boxes: NDArray[np.float64]
    footprint: NDArray[np.float64]  # (4, 2) corners of the main footprint rectangle
    centre: NDArray[np.float64]  # (2,)
    front: NDArray[np.float64]  # (2,) point on the street frontage
    yaw: float
    width: float
    depth: float


@dataclass
class Town:
    """Static layout of a town; per-run content is derived from it by ``build_scene``."""

    params: TownParams
    ground: Ground
    roads: list[NDArray[np.float64]]  # polylines (K, 2)
    intersections: NDArray[np.float64]  # (I, 2)
    route: NDArray[np.float64]  # (K, 2) the traversal's reference line (road centre)
    buildings: list[Building]
    trees: NDArray[np.float64]  # (T, 6) x, y, trunk radius, trunk height, crown radius, crown h
    static_boxes: NDArray[np.float64]  # (N, 8) poles' arms, signs, walls, fences, hedges
    static_cylinders: NDArray[np.float64]  # (N, 8) poles
    hedges: NDArray[np.float64]  # (H, 8) boxes (jittered per run)
    parking: NDArray[np.float64]  # (P, 4) x, y, yaw, occupancy probability
    sidewalk_points: NDArray[np.float64]  # (S, 2) candidate pedestrian positions
    ground_mesh: tuple[NDArray[np.float64], NDArray[np.int64]] = field(repr=False, default=None)


def _polyline(points: NDArray[np.float64], step: float = 2.0) -> NDArray[np.float64]:
    """Resample a polyline (K, 2) at about ``step`` spacing -> (M, 2)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    n = max(2, int(np.ceil(s[-1] / step)) + 1)
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, points[:, 0]), np.interp(t, s, points[:, 1])], axis=1)


def _street_positions(rng: np.random.Generator, extent: float, p: TownParams) -> list[float]:
    """Street offsets along one axis with varied block sizes."""
    out = [p.margin_m + rng.uniform(-5.0, 5.0)]
    while True:
        nxt = out[-1] + rng.uniform(p.block_min_m, p.block_max_m)
        if nxt > extent - p.margin_m + 5.0:
            return out
        out.append(nxt)


def _streets(rng: np.random.Generator, p: TownParams) -> tuple[list, list, list]:
    """Curved east-west and slightly tilted north-south streets as callables and polylines."""
    W, H = p.width_m, p.height_m
    xs = _street_positions(rng, W, p)
    ys = _street_positions(rng, H, p)
    ew = []  # y = f(x)
    for y0 in ys:
        amp = 0.0 if rng.random() < 0.5 else rng.uniform(4.0, 10.0)
        lam, ph = rng.uniform(250.0, 500.0), rng.uniform(0, 2 * np.pi)
        ew.append(lambda x, y0=y0, a=amp, k=2 * np.pi / lam, ph=ph: y0 + a * np.sin(k * x + ph))
    ns = []  # x = g(y)
    for x0 in xs:
        tilt = 0.0 if rng.random() < 0.6 else rng.uniform(-0.035, 0.035)
        ns.append(lambda y, x0=x0, t=tilt: x0 + t * (y - H / 2))
    return xs, ew, ns


def _crossing(f, g) -> NDArray[np.float64]:
    """Intersection of an east-west street y=f(x) with a north-south street x=g(y)."""
    x = g(0.0)
    for _ in range(30):
        x = g(f(x))
    return np.array([x, f(x)])


def _route(ew: list, ns: list) -> NDArray[np.float64]:
    """Lawnmower route over every east-west street, linked along the outer north-south streets."""
    pts = []
    for j, f in enumerate(ew):
        a, b = _crossing(f, ns[0]), _crossing(f, ns[-1])
        xx = np.linspace(a[0], b[0], max(2, int(abs(b[0] - a[0]) / 2.0)))
        leg = np.stack([xx, f(xx)], axis=1)
        if j % 2 == 1:
            leg = leg[::-1]
        pts.append(leg)
        if j + 1 < len(ew):
            g = ns[-1] if j % 2 == 0 else ns[0]
            y0, y1 = _crossing(f, g)[1], _crossing(ew[j + 1], g)[1]
            yy = np.linspace(y0, y1, max(2, int(abs(y1 - y0) / 2.0)))[1:-1]
            pts.append(np.stack([g(yy), yy], axis=1))
    return _polyline(np.concatenate(pts), 1.0)


class _Occupancy:
    """1 m raster of what is taken: 0 free, 1 road corridor, 2 building, 3 other."""

    def __init__(self, p: TownParams, road_tree: cKDTree) -> None:
        self.nx, self.ny = int(p.width_m) + 1, int(p.height_m) + 1
        gx, gy = np.meshgrid(np.arange(self.nx) + 0.5, np.arange(self.ny) + 0.5, indexing="ij")
        d, _ = road_tree.query(np.stack([gx.ravel(), gy.ravel()], axis=1))
        corridor = d.reshape(self.nx, self.ny) < p.road_half_width_m + p.sidewalk_m - 0.3
        self.grid = np.where(corridor, 1, 0).astype(np.int8)

    def cells(self, pts: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """(N, 2) points -> clipped cell indices (ix, iy)."""
        ix = np.clip(np.floor(pts[:, 0]).astype(np.int64), 0, self.nx - 1)
        iy = np.clip(np.floor(pts[:, 1]).astype(np.int64), 0, self.ny - 1)
        return ix, iy

    def inside(self, pts: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(N, 2) -> (N,) inside the raster."""
        return (pts[:, 0] >= 0) & (pts[:, 1] >= 0) & (pts[:, 0] < self.nx) & (pts[:, 1] < self.ny)

    def free(self, pts: NDArray[np.float64]) -> bool:
        """True when every point (N, 2) is inside the raster on a free cell."""
        if not self.inside(pts).all():
            return False
        ix, iy = self.cells(pts)
        return bool((self.grid[ix, iy] == 0).all())

    def unbuilt(self, pts: NDArray[np.float64]) -> bool:
        """True when every point (N, 2) is inside the raster and not on a building."""
        if not self.inside(pts).all():
            return False
        ix, iy = self.cells(pts)
        return bool((self.grid[ix, iy] != 2).all())

    def mark(self, pts: NDArray[np.float64], value: int) -> None:
        """Mark the cells of (N, 2) points."""
        pts = pts[self.inside(pts)]
        ix, iy = self.cells(pts)
        self.grid[ix, iy] = value


def _rect_samples(cx: float, cy: float, sx: float, sy: float, yaw: float) -> NDArray[np.float64]:
    """Points (N, 2) every ~0.7 m over a yawed rectangle."""
    u = np.linspace(-sx / 2, sx / 2, max(2, int(sx / 0.7) + 2))
    v = np.linspace(-sy / 2, sy / 2, max(2, int(sy / 0.7) + 2))
    uu, vv = np.meshgrid(u, v)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([cx + c * uu.ravel() - s * vv.ravel(), cy + s * uu.ravel() + c * vv.ravel()], 1)


def _prototype(rng: np.random.Generator, max_floors: int = 7) -> list[list[float]]:
    """A building design: boxes in its local frame (x along the street, y back from the front).

    Rows are [lx, ly, lz0, sx, sy, sz, local yaw 0, cls]; the main block is the first row.
    """
    w = rng.uniform(9.0, 30.0)
    d = rng.uniform(10.0, 22.0)
    floors = int(rng.integers(2, max_floors + 1))
    h = floors * 3.0 + rng.uniform(0.0, 1.5)
    boxes = [_row(0, d / 2, 0, w, d, h, 0, BUILDING)]
    if rng.random() < 0.35:  # L-shape: a wing at one end reaching back
        ww, dw = rng.uniform(0.3, 0.5) * w, rng.uniform(6.0, 14.0)
        side = rng.choice([-1.0, 1.0])
        boxes.append(
            _row(side * (w - ww) / 2, d + dw / 2, 0, ww, dw, h * rng.uniform(0.5, 1), 0, 1)
        )
    if floors >= 3 and rng.random() < 0.45:  # setback upper storeys
        sb = rng.uniform(1.5, 3.5)
        boxes.append(_row(0, d / 2 + sb / 2, h, w - 2 * sb, d - sb, 3.0 * rng.integers(1, 3), 0, 1))
    if rng.random() < 0.5:  # pilasters along the facade
        n = max(2, int(w / rng.uniform(3.0, 5.0)))
        for lx in np.linspace(-w / 2 + 0.3, w / 2 - 0.3, n):
            boxes.append(_row(lx, -0.2, 0, 0.5, 0.5, h, 0, BUILDING))
    if floors >= 3 and rng.random() < 0.4:  # balconies on every floor, alternating bays
        bays = np.linspace(-w / 2 + 2, w / 2 - 2, max(1, int(w / 5)))
        for f in range(1, floors):
            for lx in bays[f % 2 :: 2]:
                boxes.append(_row(lx, -0.6, f * 3.0, 2.4, 1.2, 0.2, 0, BUILDING))
                boxes.append(_row(lx, -1.15, f * 3.0 + 0.2, 2.4, 0.1, 1.0, 0, BUILDING))
    if rng.random() < 0.3:  # shop awning
        boxes.append(_row(0, -1.0, 2.8, w * 0.8, 2.0, 0.15, 0, OTHER))
    for _ in range(int(rng.integers(0, 3))):  # roof units
        boxes.append(
            _row(
                rng.uniform(-w / 3, w / 3),
                rng.uniform(d / 4, 3 * d / 4),
                h,
                rng.uniform(1.5, 4),
                rng.uniform(1.5, 4),
                rng.uniform(1, 2.5),
                0,
                BUILDING,
            )
        )
    return boxes


def _place(
    proto: list[list[float]], front: NDArray, yaw: float, base: float, hscale: float
) -> NDArray[np.float64]:
    """Local prototype boxes -> world boxes (B, 8) at a frontage point with the street's yaw."""
    b = np.asarray(proto, dtype=np.float64).copy()
    c, s = np.cos(yaw), np.sin(yaw)
    # local x along the street (t), local y away from the street (n = t rotated by -90 deg)
    t, n = np.array([c, s]), np.array([s, -c])
    xy = front[None, :] + b[:, 0:1] * t[None, :] + b[:, 1:2] * n[None, :]
    out = b.copy()
    out[:, 0:2] = xy
    out[:, 6] = yaw
    tall = b[:, 5] > 2.0  # scale the storeys, not the details' thickness
    out[tall, 5] *= hscale
    out[:, 2] = np.where(b[:, 2] > 0, b[:, 2] * hscale, b[:, 2]) + base
    ground_level = b[:, 2] == 0
    out[ground_level, 2] -= 1.0  # sink into the terrain
    out[ground_level, 5] += 1.0
    return out


def _frontages(road: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
    """Road polyline (K, 2) -> (points (K, 2), arc length (K,), tangent yaw (K,))."""
    d = np.gradient(road, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0])
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(road, axis=0), axis=1))]
    return road, s, yaw


def build_town(seed: int, params: TownParams) -> Town:
    """Build the static town layout from a seed."""
    rng = np.random.default_rng([seed, 0])
    p = params
    hw = p.road_half_width_m
    ground = Ground.random(rng)

    # 1. streets and the route
    xs, ew, ns = _streets(rng, p)
    W, H = p.width_m, p.height_m
    roads = [
        _polyline(np.stack([np.linspace(0, W, 200), f(np.linspace(0, W, 200))], 1)) for f in ew
    ]
    roads += [_polyline(np.stack([g(np.linspace(0, H, 50)), np.linspace(0, H, 50)], 1)) for g in ns]
    if p.diagonal and len(xs) >= 3:
        a = np.array([xs[1] + rng.uniform(-10, 10), 0.0])
        ang = rng.uniform(np.deg2rad(35), np.deg2rad(60))
        L = np.hypot(W, H)
        roads.append(_polyline(np.stack([a, a + L * np.array([np.cos(ang), np.sin(ang)])])))
        roads[-1] = roads[-1][(roads[-1][:, 0] <= W) & (roads[-1][:, 1] <= H)]
    crossings = np.array([_crossing(f, g) for f in ew for g in ns])
    route = _route(ew, ns)
    road_pts = np.concatenate(roads)
    road_tree = cKDTree(road_pts)
    occ = _Occupancy(p, road_tree)

    # 2. buildings along every street frontage, from shared prototypes and some unique designs
    protos = [_prototype(rng, p.max_floors) for _ in range(p.n_prototypes)]
    buildings: list[Building] = []
    walls: list[list[float]] = []
    hedges: list[list[float]] = []
    for road in roads:
        pts, s, yaw = _frontages(road)
        for side in (1.0, -1.0):
            if rng.random() < 0.12:  # a park or an empty lot along this side
                continue
            pos = rng.uniform(0, 10)
            while pos < s[-1]:
                # try a few designs here, narrowest last, before moving on
                for attempt in range(3):
                    if attempt < 2:
                        proto = protos[rng.integers(len(protos))]
                        if rng.random() < 0.3:
                            proto = _prototype(rng, p.max_floors)
                    else:
                        proto = min(protos, key=lambda b: b[0][3] * max(r[1] + r[4] / 2 for r in b))
                    main = proto[0]
                    w, d = main[3], max(b[1] + b[4] / 2 for b in proto)
                    frame = _frame(pts, s, yaw, pos + w / 2, side)
                    yw, nrm = frame[1], frame[2]
                    setback = 0.0 if rng.random() < 0.5 else rng.uniform(0.5, 4.0)
                    front = frame[0] + nrm * (hw + p.sidewalk_m + setback)
                    centre = front + nrm * d / 2
                    # neighbours may touch: check a slightly shrunk footprint
                    if occ.free(_rect_samples(*centre, w - 1.0, d - 1.0, yw)):
                        break
                samples = _rect_samples(*centre, w, d, yw)
                if occ.free(_rect_samples(*centre, w - 1.0, d - 1.0, yw)):
                    base = float(ground.height(centre[0], centre[1]))
                    boxes = _place(proto, front, yw, base, rng.uniform(0.9, 1.12))
                    mc = front + nrm * main[4] / 2
                    buildings.append(
                        Building(
                            boxes=boxes,
                            footprint=_corners(mc, w, main[4], yw),
                            centre=centre,
                            front=front,
                            yaw=float(yw),
                            width=w,
                            depth=d,
                        )
                    )
                    occ.mark(samples, 2)
                    gap = 0.0 if rng.random() < 0.55 else rng.uniform(3.0, 12.0)
                    if gap > 0:
                        g0, gyw, gn = _frame(pts, s, yaw, pos + w + gap / 2, side)
                        gc = g0 + gn * (hw + p.sidewalk_m)
                        _gap_filler(rng, gc, gap, gyw, gn, ground, walls, hedges, occ)
                    pos += w + gap
                else:
                    pos += 3.0

    # 3. street furniture: lamp posts, signs near crossings, parking slots, street trees
    cyl: list[list[float]] = []
    trees: list[list[float]] = []
    parking: list[list[float]] = []
    sidewalk: list[NDArray] = []
    cross_tree = cKDTree(crossings)
    for road in roads:
        pts, s, yaw = _frontages(road)
        lined = rng.random(2) < min(1.0, 0.6 * p.greenery)
        for si, side in enumerate((1.0, -1.0)):
            # lamp posts on one side
            if si == 0:
                for pos in np.arange(rng.uniform(0, 30), s[-1], rng.uniform(25, 35)):
                    pt, yw, n = _frame(pts, s, yaw, pos, side)
                    xy = pt + n * (hw + 0.4)
                    if _clear(road_tree, xy, hw + 0.3) and occ.inside(xy[None])[0]:
                        z = float(ground.height(*xy))
                        ph = rng.uniform(6.0, 8.5)
                        cyl.append(_row(*xy, z - 0.5, 0.12, 0.12, ph + 0.5, 0, POLE))
                        walls.append(_row(*(xy - n * 0.9), z + ph - 0.2, 0.15, 1.8, 0.15, yw, POLE))
            # parking slots in the parking lane, away from crossings
            for pos in np.arange(rng.uniform(0, 6), s[-1], 6.0):
                # regular spots (usually taken) and occasional ones (usually free)
                slot_p = 0.85 if rng.random() < 0.4 else 0.1
                pt, yw, n = _frame(pts, s, yaw, pos, side)
                xy = pt + n * (hw - 1.2)
                if cross_tree.query(xy)[0] > hw + 10.0 and occ.inside(xy[None])[0]:
                    parking.append([xy[0], xy[1], yw, slot_p])
            # street trees
            if lined[si]:
                for pos in np.arange(rng.uniform(0, 8), s[-1], rng.uniform(8, 14) / p.greenery):
                    pt, _, n = _frame(pts, s, yaw, pos, side)
                    xy = pt + n * (hw + p.sidewalk_m * 0.65 + rng.normal(0, 0.2))
                    if _clear(road_tree, xy, hw + 1.0) and occ.unbuilt(xy[None]):
                        trees.append(_tree(rng, xy))
            nrm = np.stack([np.sin(yaw), -np.cos(yaw)], 1) * side
            sidewalk.append(pts + nrm * (hw + 1.5))
    for c in crossings:  # signs at the corners
        for _ in range(int(rng.integers(1, 3))):
            ang = rng.uniform(0, 2 * np.pi)
            xy = c + (hw + 1.0) * np.sqrt(2) * np.array([np.cos(ang), np.sin(ang)])
            if _clear(road_tree, xy, hw + 0.3) and occ.inside(xy[None])[0]:
                z = float(ground.height(*xy))
                cyl.append(_row(*xy, z - 0.5, 0.05, 0.05, 3.0, 0, POLE))
                walls.append(_row(*xy, z + 2.0, 0.8, 0.06, 0.6, ang, POLE))

    # 4. yard and park trees, and bushes, on free cells
    n_free = int((occ.grid == 0).sum())
    for _ in range(int(n_free / 250 * p.greenery)):
        xy = rng.uniform([0, 0], [W, H])
        if occ.free(xy[None]):
            trees.append(_tree(rng, xy))
            occ.mark(xy[None], 3)

    # 5. the terrain mesh (static, with fine noise)
    gx = np.arange(-60.0, W + 60.0 + 1e-9, p.ground_step_m)
    gy = np.arange(-60.0, H + 60.0 + 1e-9, p.ground_step_m)
    XX, YY = np.meshgrid(gx, gy, indexing="ij")
    ZZ = ground.height(XX, YY) + rng.normal(0, 0.04, XX.shape)
    verts = np.stack([XX.ravel(), YY.ravel(), ZZ.ravel()], 1)
    i, j = np.meshgrid(np.arange(len(gx) - 1), np.arange(len(gy) - 1), indexing="ij")
    v00 = (i * len(gy) + j).ravel()
    v10, v01, v11 = v00 + len(gy), v00 + 1, v00 + len(gy) + 1
    faces = np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)])

    town = Town(
        params=p,
        ground=ground,
        roads=roads,
        intersections=crossings,
        route=route,
        buildings=buildings,
        trees=np.asarray(trees, np.float64).reshape(-1, 6),
        static_boxes=np.asarray(walls, np.float64).reshape(-1, 8),
        static_cylinders=np.asarray(cyl, np.float64).reshape(-1, 8),
        hedges=np.asarray(hedges, np.float64).reshape(-1, 8),
        parking=np.asarray(parking, np.float64).reshape(-1, 4),
        sidewalk_points=np.concatenate(sidewalk),
        ground_mesh=(verts, faces.astype(np.int64)),
    )
    logger.debug(
        "town seed %d: %d buildings, %d trees, %d parking slots, route %.0f m",
        seed,
        len(buildings),
        len(town.trees),
        len(town.parking),
        route_length(route),
    )
    return town


def _frame(
    pts: NDArray, s: NDArray, yaw: NDArray, pos: float, side: float
) -> tuple[NDArray[np.float64], float, NDArray[np.float64]]:
    """Road point at arc length ``pos`` -> (point (2,), frontage yaw, unit normal away (2,))."""
    k = min(int(np.searchsorted(s, pos)), len(s) - 1)
    yw = float(yaw[k] if side > 0 else yaw[k] + np.pi)
    return pts[k], yw, np.array([np.sin(yw), -np.cos(yw)])


def _corners(c: NDArray, sx: float, sy: float, yaw: float) -> NDArray[np.float64]:
    """Corners (4, 2) of a yawed rectangle."""
    u = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * [sx / 2, sy / 2]
    co, si = np.cos(yaw), np.sin(yaw)
    return c + np.stack([co * u[:, 0] - si * u[:, 1], si * u[:, 0] + co * u[:, 1]], 1)


def _clear(tree: cKDTree, xy: NDArray, dist: float) -> bool:
    """True when xy is at least ``dist`` from every road centreline."""
    return bool(tree.query(xy)[0] >= dist)


def _tree(rng: np.random.Generator, xy: NDArray) -> list[float]:
    """A tree row [x, y, trunk radius, trunk height, crown radius, crown height]."""
    crown = rng.uniform(1.5, 4.0)
    return [
        float(xy[0]),
        float(xy[1]),
        rng.uniform(0.12, 0.3),
        rng.uniform(2.0, 4.0),
        crown,
        crown * rng.uniform(0.8, 1.6),
    ]


def _gap_filler(
    rng: np.random.Generator,
    centre: NDArray,
    gap: float,
    yaw: float,
    nrm: NDArray,
    ground: Ground,
    walls: list,
    hedges: list,
    occ: _Occupancy,
) -> None:
    """A wall, a fence or a hedge along the frontage between two buildings (or nothing)."""
    xy = centre + nrm * 0.3
    z = float(ground.height(*xy))
    r = rng.random()
    if r < 0.3:  # wall
        walls.append(_row(*xy, z - 0.5, gap, 0.3, rng.uniform(1.8, 2.8), yaw, OTHER))
    elif r < 0.55:  # fence: posts and two rails
        t = np.array([np.cos(yaw), np.sin(yaw)])
        for u in np.arange(-gap / 2, gap / 2 + 1e-6, 2.0):
            walls.append(_row(*(xy + u * t), z - 0.3, 0.08, 0.08, 1.6, yaw, OTHER))
        for hz in (0.5, 1.2):
            walls.append(_row(*xy, z + hz, gap, 0.05, 0.08, yaw, OTHER))
    elif r < 0.8:  # hedge
        hedges.append(_row(*xy, z - 0.3, gap, rng.uniform(0.8, 1.4), rng.uniform(1.3, 2.0), yaw, 3))
    occ.mark(_rect_samples(*xy, gap, 1.0, yaw), 3)


def route_length(route: NDArray[np.float64]) -> float:
    """Length of a polyline (K, 2) in metres."""
    return float(np.linalg.norm(np.diff(route, axis=0), axis=1).sum())


# ------------------------------------------------------------------------------------------------
# Per-run scene: what changes between traversals
# ------------------------------------------------------------------------------------------------
@dataclass
class Scene:
    """One run's world: a mesh with per-face class ids, plus what was placed for plotting."""

    mesh: trimesh.Trimesh
    face_class: NDArray[np.uint8]  # (F,)
    removed_buildings: NDArray[np.int64]
    cars: NDArray[np.float64]  # (C, 3) x, y, yaw


_CAR_MODELS = np.array(
    [  # length, width, body height, cabin length, cabin height
        [4.3, 1.8, 0.8, 2.2, 0.6],
        [3.8, 1.7, 0.8, 2.0, 0.65],
        [4.8, 1.9, 0.9, 2.6, 0.75],
        [5.2, 2.0, 1.5, 3.2, 0.6],
    ]
)


def _cars(rng: np.random.Generator, xy: NDArray, yaw: NDArray, ground: Ground) -> list[list]:
    """Car boxes (body + cabin) at positions (N, 2) with headings (N,)."""
    rows = []
    for (x, y), yw in zip(xy, yaw, strict=True):
        L, Wd, bh, cl, ch = _CAR_MODELS[rng.integers(len(_CAR_MODELS))]
        z = float(ground.height(x, y))
        rows.append(_row(x, y, z + 0.3, L, Wd, bh, yw, VEHICLE))
        off = rng.uniform(-0.3, 0.2) * L
        cx, cy = x + off * np.cos(yw), y + off * np.sin(yw)
        rows.append(_row(cx, cy, z + 0.3 + bh, cl, Wd * 0.9, ch, yw, VEHICLE))
    return rows


def _season(
    strength: float, seed: int, run: int, crowns: NDArray[np.float64], hedges: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One run's foliage: crowns (C, 8) and hedges (H, 8) boxes -> the same, shrunk or dropped.

    Its own random stream, so towns without seasons keep their bytes."""
    srng = np.random.default_rng([seed, 9, run])
    leaf = 1.0 - strength * float(srng.uniform(0.0, 1.0))  # this run's foliage level
    crowns = crowns.copy()
    # half of a crown's size is its leaves; each tree also changes on its own, run to run
    crowns[:, 3:6] *= (0.5 + 0.5 * leaf) * srng.uniform(0.8, 1.2, (len(crowns), 1))
    bare = srng.random(len(crowns)) < 0.6 * (1.0 - leaf)
    hedges = hedges.copy()
    if len(hedges):
        hedges[:, 4:6] *= srng.uniform(1.0 - 0.4 * strength, 1.0, (len(hedges), 1))
    return crowns[~bare], hedges


def build_scene(town: Town, seed: int, run: int, route_xy: NDArray, route_yaw: NDArray) -> Scene:
    """The town as seen on one run; ``route_xy`` (K, 2) / ``route_yaw`` (K,) is that run's path."""
    rng = np.random.default_rng([seed, 1, run])
    boxes: list[NDArray] = [town.static_boxes]
    # 1. construction: some buildings demolished and fenced off, some scaffolded
    n_b = len(town.buildings)
    removed = np.flatnonzero(rng.random(n_b) < 0.03)
    scaffold = rng.random(n_b) < 0.02
    extra: list[list[float]] = []
    for bi, b in enumerate(town.buildings):
        if bi in removed:
            c, yw = b.centre, b.yaw
            z = float(town.ground.height(*c))
            t, n = np.array([np.cos(yw), np.sin(yw)]), np.array([np.sin(yw), -np.cos(yw)])
            for sgn in (-1, 1):  # site fence (solid hoarding) on the four sides
                extra.append(_row(*(c + sgn * n * b.depth / 2), z - 0.3, b.width, 0.1, 2.3, yw, 6))
                extra.append(
                    _row(
                        *(c + sgn * t * b.width / 2), z - 0.3, b.depth, 0.1, 2.3, yw + np.pi / 2, 6
                    )
                )
            for _ in range(int(rng.integers(1, 4))):  # containers and spoil heaps
                u, v = rng.uniform(-0.35, 0.35, 2) * [b.width, b.depth]
                extra.append(_row(*(c + u * t + v * n), z, 6.0, 2.4, 2.6, yw, OTHER))
            continue
        boxes.append(b.boxes)
        if scaffold[bi]:
            top = float(b.boxes[0, 2] + b.boxes[0, 5])
            f = b.front - np.array([np.sin(b.yaw), -np.cos(b.yaw)]) * 1.0
            extra.append(_row(*f, b.boxes[0, 2], b.width + 1, 0.8, top - b.boxes[0, 2], b.yaw, 6))
    # 2. vegetation: crowns change shape and position a little, hedges are trimmed differently
    tr = town.trees
    keep = rng.random(len(tr)) > 0.03
    tr = tr[keep]
    z = town.ground.height(tr[:, 0], tr[:, 1])
    jit = rng.normal(0, 0.25, (len(tr), 2))
    scale = rng.uniform(0.85, 1.15, (len(tr), 3))
    trunks = np.stack(
        [tr[:, 0], tr[:, 1], z - 0.3, tr[:, 2], tr[:, 2], tr[:, 3] + 0.3 + tr[:, 5]], 1
    )
    trunks = np.c_[trunks, np.zeros(len(tr)), np.full(len(tr), VEG)]
    crowns = np.stack(
        [
            tr[:, 0] + jit[:, 0],
            tr[:, 1] + jit[:, 1],
            z + tr[:, 3] + tr[:, 5] / 2,
            tr[:, 4] * scale[:, 0],
            tr[:, 4] * scale[:, 1],
            tr[:, 5] / 2 * scale[:, 2],
            rng.uniform(0, np.pi, len(tr)),
            np.full(len(tr), VEG),
        ],
        1,
    )
    hedges = town.hedges.copy()
    if len(hedges):
        hedges[:, 4] *= rng.uniform(0.85, 1.15, len(hedges))
        hedges[:, 5] *= rng.uniform(0.85, 1.15, len(hedges))
    if town.params.seasons > 0:
        crowns, hedges = _season(town.params.seasons, seed, run, crowns, hedges)
    boxes.append(hedges)
    # 3. parked cars come and go; traffic in the oncoming lane; new pedestrians
    pk = town.parking
    occ = rng.random(len(pk)) < pk[:, 3]
    pk = pk[occ]
    along = rng.uniform(-0.8, 0.8, len(pk))
    car_xy = pk[:, :2] + along[:, None] * np.stack([np.cos(pk[:, 2]), np.sin(pk[:, 2])], 1)
    car_xy += rng.normal(0, 0.15, car_xy.shape)
    car_yaw = (
        pk[:, 2] + rng.normal(0, 0.03, len(pk)) + np.where(rng.random(len(pk)) < 0.3, np.pi, 0)
    )
    extra += _cars(rng, car_xy, car_yaw, town.ground)
    n_tr = max(1, int(route_length(route_xy) / 150.0))  # oncoming traffic
    k = rng.integers(0, len(route_xy), n_tr)
    last = len(route_yaw) - 1
    turn = route_yaw[np.clip(k + 15, 0, last)] - route_yaw[np.clip(k - 15, 0, last)]
    k = k[np.abs(np.angle(np.exp(1j * turn))) < 0.2]  # only where the route runs straight
    left = np.stack([-np.sin(route_yaw[k]), np.cos(route_yaw[k])], 1)
    extra += _cars(rng, route_xy[k] + 3.6 * left, route_yaw[k] + np.pi, town.ground)
    sw = town.sidewalk_points
    ped = sw[rng.integers(0, len(sw), max(1, int(route_length(route_xy) / 25.0)))]
    ped = ped + rng.normal(0, 0.8, ped.shape)
    zp = town.ground.height(ped[:, 0], ped[:, 1])
    hp = rng.uniform(1.5, 1.9, len(ped))
    peds = np.stack(
        [ped[:, 0], ped[:, 1], zp - 0.1, np.full(len(ped), 0.5), np.full(len(ped), 0.35)], 1
    )
    peds = np.c_[peds, hp + 0.1, rng.uniform(0, np.pi, len(ped)), np.full(len(ped), PEDESTRIAN)]
    boxes.append(peds)
    boxes.append(np.asarray(extra, np.float64).reshape(-1, 8))

    # 4. one mesh with per-face classes
    parts = [
        (town.ground_mesh[0], town.ground_mesh[1], np.full(len(town.ground_mesh[1]), GROUND)),
        _instances("box", np.concatenate(boxes)),
        _instances("cylinder", np.concatenate([town.static_cylinders, trunks])),
        _instances("sphere", crowns),
    ]
    verts, faces, cls, off = [], [], [], 0
    for v, f, c in parts:
        verts.append(v)
        faces.append(f + off)
        cls.append(c)
        off += len(v)
    mesh = trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)
    return Scene(
        mesh=mesh,
        face_class=np.concatenate(cls).astype(np.uint8),
        removed_buildings=removed,
        cars=np.c_[car_xy, car_yaw],
    )
