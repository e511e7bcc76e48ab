"""Rasterisation of one object's silhouette onto the view grid: which pixels it may cover.

Only triangles facing the viewer count (back-face culling); their projections are
filled with cv2 (pixel centres, fixed point). cv2 fills inclusively (a pixel whose
centre lies within half a pixel of an edge is filled), which would grow a 4 px wide
cylinder by a quarter, so the raster only proposes pixels: the ray tests (rays.py)
decide which are the object's. Hence a silhouette may be drawn a hair too large.

- convex body: the hull of its facing vertices (its facing faces tile that convex
  polygon: one fill instead of one per triangle, the same pixels);
- union of closed convex parts (mesh.ConvexParts, the gripper's four boxes): one
  hull per part;
- any other mesh: each facing triangle on its own (they may overlap).
Triangles straddling the eye plane are clipped to x >= NEAR_M first.
"""
from dataclasses import dataclass
from typing import List, Optional, Tuple

import cv2
import numpy as np

from .grid import (GRID_HI_COL, GRID_HI_ROW, GRID_LO, HEIGHT, SUBPIXEL_BITS, WIDTH, GridContext,
                   project_fixed)
from .mesh import ConvexParts
from .object_geometry import ObjectGeometry
from .rays import parts_active

NEAR_M = 1e-4                    # triangles are clipped to x >= NEAR_M (in front of the eye)
_NO_POINTS = np.zeros((0, 1, 2), np.int32)


class _Shared(dict):
    """(n, dtype, value) -> a read-only np.full(n, value, dtype), the same object for every caller
    (never written); bounded."""

    def __missing__(self, key):
        if len(self) >= 4096:
            self.clear()
        n, dtype, value = key
        a = self[key] = np.full(n, value, dtype)
        a.flags.writeable = False
        return a


_SHARED = _Shared()


def all_true(n: int) -> np.ndarray:
    """A read-only all-True bool array of length n (shared)."""
    return _SHARED[n, bool, True]


def single_bin(n: int) -> np.ndarray:
    """A read-only np.zeros(n, np.intp) (shared): the one bin of np.bincount over n pixels.

    np.bincount sums a bin's weights in their order; the analysis sums each object's
    pixels with it so that every sum is taken in the same order everywhere.
    """
    return _SHARED[n, np.intp, 0]


def clip_polygon_near(poly: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman clip of a 3-D polygon (k,3) to the half-space x >= NEAR_M."""
    out = []
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        ina, inb = a[0] >= NEAR_M, b[0] >= NEAR_M
        if ina:
            out.append(a)
        if ina != inb:
            s = (NEAR_M - a[0]) / (b[0] - a[0])
            out.append(a + s * (b - a))
    return np.array(out)


def clipped_polygons(v: np.ndarray, tris: np.ndarray) -> List[np.ndarray]:
    """Triangles straddling the eye plane, clipped to x >= NEAR_M and projected (fixed point)."""
    out = []
    for t in tris:
        p = clip_polygon_near(v[t])
        if len(p) >= 3:
            out.append(project_fixed(p))
    return out


@dataclass
class Culling:
    """One object's triangles and vertices at one viewer-frame pose, as the raster needs them."""

    v: np.ndarray                    # (N, 3) viewer-frame vertices
    tris: np.ndarray                 # (K, 3) vertex indices
    facing: np.ndarray               # (K,) the triangle faces the eye
    front: np.ndarray                # (N,) the vertex lies at x >= NEAR_M
    projected: np.ndarray            # (N, 2) int32 fixed-point pixel coordinates (project_fixed)
    tri_front: np.ndarray            # (K,) all three vertices in front
    straddling: Optional[np.ndarray]  # (K,) facing and not tri_front; None: all in front
    simple: bool                     # no facing triangle straddles the eye plane

    @classmethod
    def of(cls, v: np.ndarray, tris: np.ndarray, facing: np.ndarray) -> "Culling":
        """The culling of vertices v with triangles tris, facing flags given."""
        front = v[:, 0] >= NEAR_M
        projected = project_fixed(v)
        if np.logical_and.reduce(front):   # (nearly always) every triangle in front of the eye
            return cls(v, tris, facing, front, projected, all_true(len(tris)), None, True)
        tri_front = front[tris[:, 0]] & front[tris[:, 1]] & front[tris[:, 2]]
        straddling = facing & ~tri_front
        return cls(v, tris, facing, front, projected, tri_front, straddling,
                   not np.logical_or.reduce(straddling))

    def same_raster_inputs(self, other: "Culling") -> bool:
        """Whether `other` (of the same geometry) gives the same raster: the rasterisation is a
        function of the projections and the culling and near-plane flags."""
        return (self.simple and other.simple and self.projected.shape == other.projected.shape
                and self.projected.tobytes() == other.projected.tobytes()
                and self.facing.tobytes() == other.facing.tobytes()
                and self.front.tobytes() == other.front.tobytes())


def parts_hulls(parts: ConvexParts, active: Optional[np.ndarray],
                cull: Culling) -> List[np.ndarray]:
    """The silhouette of each part of a union of convex parts (mesh.ConvexParts) at one pose, as
    for a convex object: [hull (cv2 fixed point)] of the parts that show anything.

    The hull of a part wholly in front of the eye is that of all its vertices'
    projections (its back vertices project into its silhouette: the same hull, or a
    hair larger where the straight raster edges cut the curved projected ones, which
    only proposes more pixels to the exact ray test); of any other part, that of its
    facing triangles' projected vertices and near-clipped polygons. `active`:
    rays.parts_active.
    """
    tris, facing, front, tri_front = cull.tris, cull.facing, cull.front, cull.tri_front
    projected = cull.projected
    hulls = []
    whole = (all_true(parts.n_parts) if np.logical_and.reduce(front)
             else np.logical_and.reduceat(front[parts.vert_order], parts.vert_start))
    drawn = None
    for k in range(parts.n_parts):
        if active is not None and not active[k]:
            continue                       # the eye is inside it: nothing of it faces the eye
        if whole[k]:
            sl = parts.part_slices[k]
            pts = projected[sl[0]:sl[1]] if sl is not None else projected[parts.part_vertices[k]]
        else:
            if drawn is None:              # vertices of a facing triangle in front of the eye
                drawn = np.zeros(len(cull.v), bool)
                drawn[tris[facing & tri_front].ravel()] = True
            vi = parts.part_vertices[k]
            pts = projected[vi[drawn[vi]]]
            if not cull.simple:
                tq = parts.tri_order[parts.tri_start[k]:parts.tri_end[k]]
                extra = clipped_polygons(cull.v, tris[tq[facing[tq] & ~tri_front[tq]]])
                if extra:
                    pts = np.vstack([pts] + extra)
        if len(pts) >= 3:
            hulls.append(cv2.convexHull(pts))
    return hulls


class Raster:
    """The pixels one object's silhouette proposes at one pose (row-major order), with what the
    ray tests and the integration need of them."""

    __slots__ = ("rows", "cols", "flat", "rays", "n", "box", "pixel_sr", "bins", "all_in",
                 "active")

    def __init__(self, pixels: Optional[Tuple[np.ndarray, np.ndarray, tuple]], all_in: bool,
                 active: Optional[np.ndarray], ctx: GridContext):
        if pixels is None:
            rows = cols = np.zeros(0, np.intp)
            box = None
        else:
            rows, cols, box = pixels
        self.rows, self.cols = rows, cols
        self.n = n = len(rows)
        # a box around the pixels (the window filled): only used to skip the depth test among
        # AoI objects whose pixels cannot overlap, so any superset will do
        self.box = box if n else None
        self.flat = flat = rows * WIDTH + cols
        self.rays = ctx.pixel_dirs[flat]
        self.pixel_sr = ctx.row_solid_angle[rows]
        self.bins = single_bin(n)
        self.all_in = all_in          # every facing triangle lies on the heatmap
        self.active = active          # rays.parts_active of a union of convex parts


def rasterise(geom: ObjectGeometry, cull: Culling, ctx: GridContext) -> Raster:
    """The Raster of an object (object_geometry.ObjectGeometry) at the pose `cull` describes."""
    x, y, bw, bh = bound = cv2.boundingRect(cull.projected)
    # (nearly always) every vertex in front and on the heatmap, which implies _facing_in_grid
    all_in = ((cull.straddling is None and x >= GRID_LO and y >= GRID_LO
               and x + bw - 1 <= GRID_HI_COL and y + bh - 1 <= GRID_HI_ROW)
              or _facing_in_grid(cull))
    active = parts_active(geom.parts, cull.facing) if geom.parts is not None else None
    polygons, bound = _silhouette(geom, cull, active, bound)
    pixels = _fill(polygons, bound, ctx.mask) if polygons is not None else None
    return Raster(pixels, all_in, active, ctx)


def _facing_in_grid(cull):
    """Whether every vertex of a facing triangle is in front of the eye and on the heatmap."""
    p, tris = cull.projected, cull.tris
    in_grid = (cull.front & (p[:, 0] >= GRID_LO) & (p[:, 0] <= GRID_HI_COL)
               & (p[:, 1] >= GRID_LO) & (p[:, 1] <= GRID_HI_ROW))
    return bool(np.logical_and.reduce(
        ~cull.facing | (in_grid[tris[:, 0]] & in_grid[tris[:, 1]] & in_grid[tris[:, 2]])))


def _silhouette(geom, cull, active, bound):
    """(polygons to fill, their fixed-point bounding rect), or (None, None) when nothing of the
    object faces the eye in front of it. `bound`: the bounding rect of all the vertices."""
    tris, facing, projected = cull.tris, cull.facing, cull.projected
    parts = geom.parts
    if geom.convex:                   # silhouette = hull of the facing vertices
        drawn = np.zeros(len(cull.v), bool)
        drawn[tris[facing & cull.tri_front].ravel()] = True
        pts = projected[drawn]
    elif parts is not None:           # the union of the parts' silhouettes
        hulls = parts_hulls(parts, active, cull)
        if (active is None and cull.straddling is None and geom.cover
                and sum([len(h) for h in hulls]) >= 3):
            # every part drawn whole: the hulls' bounding box is that of all the vertices (the
            # extreme points are hull vertices)
            return hulls, bound
        pts = np.concatenate(hulls) if hulls else _NO_POINTS     # (k, 1, 2) each
    else:
        polys = projected[tris[facing & cull.tri_front]]
        pts = polys.reshape(-1, 2)
    extra = []
    if not cull.simple and parts is None:
        extra = clipped_polygons(cull.v, tris[cull.straddling])
    if extra:
        pts = np.vstack([pts] + extra)
    if len(pts) < 3:
        return None, None
    if geom.convex:
        hull = cv2.convexHull(pts)
        return [hull], cv2.boundingRect(hull)
    # of a mesh only the bounding box is needed, which is the points' own
    if parts is not None:
        return hulls, cv2.boundingRect(pts)
    return list(polys) + extra, cv2.boundingRect(pts)


def _fill(polygons, bound, mask):
    """(rows, cols, box) of the pixels the convex polygons cover, or None off the heatmap."""
    x, y, bw, bh = bound
    c0, r0 = max(x >> SUBPIXEL_BITS, 0), max(y >> SUBPIXEL_BITS, 0)
    c1 = min(((x + bw) >> SUBPIXEL_BITS) + 2, WIDTH)
    r1 = min(((y + bh) >> SUBPIXEL_BITS) + 2, HEIGHT)
    if c0 >= c1 or r0 >= r1:
        return None
    for p in polygons:
        cv2.fillConvexPoly(mask, p, 1, cv2.LINE_8, SUBPIXEL_BITS)
    rows, cols = mask[r0:r1, c0:c1].nonzero()
    mask[r0:r1, c0:c1] = 0
    rows += r0
    cols += c0
    return rows, cols, (r0, r1 - 1, c0, c1 - 1)
