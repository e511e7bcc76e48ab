"""AoI analysis of one gaze sample (paper §3.3, Fig. 3, eq. 1). ROS-free (numpy, cv2).

What the paper does, and how it is done here:

- Field of view: a hemispherical heatmap at 1 deg, 180 x 90 px, azimuth -90..90 and
  elevation -45..45 deg about the viewer's +x (azimuth = atan2(y, x), positive to
  the left; elevation = asin(z)). Row 0 is the top (el 44.5 deg), column 0 the far
  left (az 89.5 deg), so the heatmap reads like the operator's view.
- Gaze: a 2-D normal density centred on the gaze direction, sigma = 2 deg ("in
  accordance with the size of the human fovea"). It is separable on the grid
  (outer product of an azimuth and an elevation profile); each profile is the
  exact integral over the pixel (erf), not a point sample, since sigma is only two
  pixels. The azimuth profile is widened by 1/cos(el_gaze) so that the density is
  isotropic on the sphere, not on the map (a no-op straight ahead, 6 % at 20 deg).
- Objects: triangle meshes (mesh.py) moved into the viewer frame. Only triangles
  facing the viewer count (back-face culling); their projections are rasterised
  with cv2.fillPoly (pixel centres). Occlusion: a depth buffer on the grid. For
  convex meshes (boxes, prisms) the depth of a pixel is the ray's entry distance
  into the object (max over the facing face planes), and pixels whose ray misses
  the object are dropped (this also removes the rasterised chords of curved
  projected edges). A mesh made of closed convex bodies (its connected
  components; the gripper's four boxes) is the union of those: each part's
  silhouette is rasterised as one hull and a pixel's depth is the smallest entry
  distance over the parts its ray hits (mesh.convex_parts). Other non-convex
  meshes are depth-tested per facing triangle.
  Objects with visible = false (a place position without its disk) get an AoI
  value for a place target but do not occlude; the table (KIND_STATIC) occludes
  and has no AoI.
- Likelihood (eq. 1) = surface integral of the density over the object's visible
  pixels (solid-angle weighted), normalised by the visible solid angle ("in order
  to not overemphasize large objects"). The scale, stated explicitly because a
  Gaussian HMM (variance floor 1e-3) consumes it:

      L = 2 pi sigma^2 * (integral_vis N(g, sigma) dOmega) / Omega_vis
        = mean over the visible area of exp(-theta^2 / (2 sigma^2))

  with theta the angle from the gaze direction: in [0, 1], near 1 when the whole
  visible object lies within a fraction of sigma of the gaze, ~0 beyond 3 sigma,
  0 for an object with nothing visible. The paper's P(AoI | g) are these values
  (it does not renormalise them across AoIs, nor do we).
- visible_fraction = visible / facing solid angle (occlusion and leaving the
  heatmap both lower it).

Per-scene work (meshes, face planes, the grid's ray directions and pixel solid
angles) is done once; a sample costs one batched transform of all vertices and a
handful of numpy/cv2 calls per object (bench/bench_aoi.py).
"""
import itertools
import math
from dataclasses import dataclass
from typing import Tuple

import cv2
import numpy as np
from scipy.special import erf

from .mesh import DEFAULT_SIDES, MIN_TRIANGLE_AREA_M2, convex_parts, mesh_topology, object_mesh
from .scene import AOI_KINDS, KIND_PLACE_TARGET, KIND_STATIC, SHAPE_MESH, AoiInputError, SceneDesc

WIDTH, HEIGHT = 180, 90          # px at RES_DEG: the paper's 180 x 90 hemispherical heatmap
RES_DEG = 1.0
DEFAULT_SIGMA_DEG = 2.0          # paper §3.3
NEAR_M = 1e-4                    # triangles are clipped to x >= NEAR_M (in front of the eye)
_SHIFT = 4                       # cv2 fixed-point bits: 1/16 px vertex precision
_SCALE = float(1 << _SHIFT)


@dataclass
class AoiResult:
    names: Tuple[str, ...]           # "a0".., "b0".., "R"
    object_names: Tuple[str, ...]
    kinds: Tuple[int, ...]
    indices: Tuple[int, ...]
    likelihoods: np.ndarray          # (n_aoi,) in [0, 1], see module docstring
    visible_fraction: np.ndarray     # (n_aoi,) in [0, 1]
    azimuth: float                   # of the gaze, rad
    elevation: float


def direction_to_az_el(d):
    """Azimuth atan2(y, x), elevation asin(z) (radians) of a direction (any length > 0)."""
    x, y, z = d
    return float(np.arctan2(y, x)), float(np.arctan2(z, np.hypot(x, y)))


class _Grid:
    """Heatmap geometry: pixel ray directions, solid angles, bin edges (degrees)."""

    def __init__(self):
        self.az_edges = 90.0 - RES_DEG * np.arange(WIDTH + 1)        # column c spans [edge c+1, edge c]
        self.el_edges = 45.0 - RES_DEG * np.arange(HEIGHT + 1)
        az = np.radians(0.5 * (self.az_edges[:-1] + self.az_edges[1:]))
        el = np.radians(0.5 * (self.el_edges[:-1] + self.el_edges[1:]))
        ce = np.cos(el)[:, None]
        self.dirs = np.stack([ce * np.cos(az)[None, :], ce * np.sin(az)[None, :],
                              np.broadcast_to(np.sin(el)[:, None], (HEIGHT, WIDTH))], -1)
        # exact solid angle of a pixel row: d_az * (sin el_top - sin el_bottom), steradians
        self.row_sr = np.radians(RES_DEG) * -np.diff(np.sin(np.radians(self.el_edges)))


_GRID = None


def _grid():
    global _GRID
    if _GRID is None:
        _GRID = _Grid()
    return _GRID


def gaussian_profiles(az_deg, el_deg, sigma_deg):
    """Pixel-averaged peak-normalised Gaussian along columns and rows (outer product = heatmap)."""
    g = _grid()
    s_az = sigma_deg / max(math.cos(math.radians(el_deg)), 0.05)
    # edges run from +90 (left) / +45 (top) down, so erf falls along them
    ea = erf((g.az_edges - az_deg) * (1.0 / (math.sqrt(2.0) * s_az)))
    ee = erf((g.el_edges - el_deg) * (1.0 / (math.sqrt(2.0) * sigma_deg)))
    return ((ea[:-1] - ea[1:]) * (math.sqrt(math.pi / 2.0) * s_az / RES_DEG),
            (ee[:-1] - ee[1:]) * (math.sqrt(math.pi / 2.0) * sigma_deg / RES_DEG))


def heatmap(az_deg, el_deg, sigma_deg=DEFAULT_SIGMA_DEG):
    """The gaze density on the 180 x 90 grid, peak-normalised (for figures and tests)."""
    gaz, gel = gaussian_profiles(az_deg, el_deg, sigma_deg)
    return np.outer(gel, gaz)


def _clip_polygon_near(poly):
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


def _project(v):
    """Viewer-frame points (k,3), x > 0 -> heatmap pixel coordinates (k,2) (col, row)."""
    az = np.degrees(np.arctan2(v[:, 1], v[:, 0]))
    el = np.degrees(np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1])))
    return np.column_stack([(90.0 - 0.5 * RES_DEG - az) / RES_DEG, (45.0 - 0.5 * RES_DEG - el) / RES_DEG])


_LO, _HI_X, _HI_Y = -0.5 * _SCALE, (WIDTH - 0.5) * _SCALE, (HEIGHT - 0.5) * _SCALE
_K = _SCALE * 180.0 / np.pi / RES_DEG


def _project_fixed(v):
    """Viewer-frame points (k,3) -> heatmap pixel coordinates (col, row) in cv2 fixed point."""
    out = np.empty((len(v), 2))
    x = v[:, 0]
    np.arctan2(v[:, 1], x, out=out[:, 0])
    np.arctan2(v[:, 2], np.hypot(x, v[:, 1]), out=out[:, 1])
    out *= -_K
    out += _OFS
    return np.rint(out, out=out).astype(np.int32)


_OFS = np.array(((90.0 - 0.5 * RES_DEG) / RES_DEG * _SCALE, (45.0 - 0.5 * RES_DEG) / RES_DEG * _SCALE))


def _cross(a, b):
    """np.cross of (..., 3) arrays, the same arithmetic without its axis handling (10x less overhead)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    sa, sb = a.shape, b.shape
    out = np.empty(sa if sa == sb else tuple(y if x == 1 else x for x, y in zip(sa, sb)) if len(sa) == len(sb)
                   else np.broadcast_shapes(sa, sb))  # (the operands broadcast: checked by the ufuncs)
    np.multiply(a1, b2, out=out[..., 0])
    out[..., 0] -= a2 * b1
    np.multiply(a2, b0, out=out[..., 1])
    out[..., 1] -= a0 * b2
    np.multiply(a0, b1, out=out[..., 2])
    out[..., 2] -= a1 * b0
    return out


def _solid_angle(a, b, c):
    """Solid angle (sr) of triangles (k,3) each seen from the origin (Van Oosterom & Strackee)."""
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.abs(_einsum("ij,ij->i", a, _cross(b, c)))
    den = (la * lb * lc + _einsum("ij,ij->i", a, b) * lc + _einsum("ij,ij->i", a, c) * lb
           + _einsum("ij,ij->i", b, c) * la)
    return 2.0 * np.arctan2(num, den)


def _slab(rays, normals, offsets):
    """Ray entry distance into convex bodies given by face planes n . x = off (outward n).

    rays (N,3) unit, from the eye (origin); normals (N,P,3) / offsets (N,P) per ray, or
    (P,3) / (P,) shared. Zero-padded planes (n = 0) never bind. inf where the ray misses.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return _slab_ne(rays, normals, offsets)


def _slab_ne(rays, normals, offsets):
    """_slab without its np.errstate (the caller holds one)."""
    if normals.ndim == 2:
        den = rays @ normals.T
    else:
        den = _einsum("nk,npk->np", rays, normals)
    t = offsets / den
    enter = _max(np.where(den < 0, t, -np.inf), axis=1)
    leave = _min(np.where(den > 0, t, np.inf), axis=1)
    hit = (enter <= leave * (1 + 1e-9)) & (leave > 0)
    return np.where(hit, np.maximum(enter, 0.0), np.inf)


def _moeller_trumbore(rays, v0, v1, v2):
    """Nearest hit distance of rays (N,3) from the origin with triangles (T,3) each; inf: miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _mt(rays, v0, v1, v2)


def _mt(rays, v0, v1, v2):
    """_moeller_trumbore without its np.errstate (the caller holds one)."""
    e1, e2 = v1 - v0, v2 - v0
    m0 = -v0
    pv = _cross(rays[:, None, :], e2[None])                  # (N, T, 3)
    inv = 1.0 / _einsum("ntk,tk->nt", pv, e1)
    u = _einsum("ntk,tk->nt", pv, m0) * inv
    q = _cross(m0, e1)                                        # (T, 3), the same for every ray
    w = (rays @ q.T) * inv
    t = _einsum("tk,tk->t", e2, q)[None] * inv
    ok = (u >= 0) & (w >= 0) & (u + w <= 1) & (t > 0) & np.isfinite(t)
    return _min(np.where(ok, t, np.inf), axis=1) if t.shape[1] else np.full(len(rays), np.inf)


def _clipped(v, tris):
    """Triangles straddling the eye plane, clipped to x >= NEAR_M and projected (fixed point)."""
    out = []
    for t in tris:
        p = _clip_polygon_near(v[t])
        if len(p) >= 3:
            out.append(_project_fixed(p))
    return out


def _parts_hulls(parts, active, tris, v, pfix, facing, front, tri_front, simple):
    """The silhouette of each part of a union of convex parts (mesh.ConvexParts) at one pose,
    as for a convex object: [hull (cv2 fixed point)] of the parts that show anything. The hull
    of a part wholly in front of the eye is that of all its vertices' projections (its back
    vertices project into its silhouette: the same hull, or a hair larger where the straight
    raster edges cut the curved projected ones, which only proposes more pixels to the exact
    ray test); of any other part, that of its facing triangles' projected vertices and
    near-clipped polygons. `active`: _parts_active."""
    hulls = []
    whole = (_true(parts.n_parts) if _all(front)
             else np.logical_and.reduceat(front[parts.vert_order], parts.vert_start))
    vdraw = None
    for k in range(parts.n_parts):
        if active is not None and not active[k]:
            continue                       # the eye is inside it: nothing of it faces the eye
        if whole[k]:
            sl = parts.part_slices[k]
            pts = pfix[sl[0]:sl[1]] if sl is not None else pfix[parts.part_vertices[k]]
        else:
            if vdraw is None:
                vdraw = np.zeros(len(v), bool)
                vdraw[tris[facing & tri_front].ravel()] = True
            vi = parts.part_vertices[k]
            pts = pfix[vi[vdraw[vi]]]
            if not simple:
                tq = parts.tri_order[parts.tri_start[k]:parts.tri_end[k]]
                extra = _clipped(v, tris[tq[facing[tq] & ~tri_front[tq]]])
                if extra:
                    pts = np.vstack([pts] + extra)
        if len(pts) >= 3:
            hulls.append(cv2.convexHull(pts))
    return hulls


def _convex_depth(den, neg, pos, off):
    """(depth, hit) of rays in one convex body, the arithmetic of _slab with the planes along the
    first axis: den (P, N) plane normals . rays, neg / pos its signs, off (P,) plane offsets."""
    t = off[:, None] / den
    # (the reductions over the selected planes only: the maxima / minima of np.where(neg, t, -inf) /
    # np.where(pos, t, inf), but for the sign of a zero, which no comparison sees)
    enter = _max(t, axis=0, where=neg, initial=-np.inf)
    leave = _min(t, axis=0, where=pos, initial=np.inf)
    hit = (enter <= leave * (1 + 1e-9)) & (leave > 0)
    return np.where(hit, np.maximum(enter, 0.0), np.inf), hit


def _parts_active(parts, facing):
    """Parts with a facing triangle (None: all). A closed convex part has none only when the eye
    is inside it (or on it); its triangles then hide nothing, as in the per-triangle test."""
    act = np.logical_or.reduceat(facing[parts.tri_order], parts.tri_start)
    return None if _all(act) else act


def _parts_depth(den, neg, pos, off, parts, active):
    """Union of convex parts: per ray the smallest entry distance over the parts it hits (inf:
    none), each part's as in _slab. den (Q*P, N) plane normals (viewer frame) . rays, neg /
    pos its signs, off (Q*P,) plane offsets, active: _parts_active. (Planes along the first
    axis: the reductions run over it with the rays contiguous, 5x faster than along the last.)"""
    q, p, n = parts.n_parts, parts.n_planes, den.shape[1]
    t = (off[:, None] / den).reshape(q, p, n)
    # (masked reductions, as in _convex_depth)
    enter = _max(t, axis=1, where=neg.reshape(q, p, n), initial=-np.inf)
    leave = _min(t, axis=1, where=pos.reshape(q, p, n), initial=np.inf)
    hit = (enter <= leave * (1 + 1e-9)) & (leave > 0)
    if active is not None:
        hit &= active[:, None]
    return _min(np.maximum(enter, 0.0), axis=0, where=hit, initial=np.inf)


try:                                   # what np.einsum calls (optimize=False), without its Python wrappers
    from numpy._core._multiarray_umath import c_einsum as _einsum
except ImportError:                    # numpy < 2
    _einsum = np.einsum
_min = np.minimum.reduce               # ndarray.min / .max / .any / .all call these reductions
_max = np.maximum.reduce
_any = np.logical_or.reduce
_all = np.logical_and.reduce


def _clip01(x):
    """np.clip(x, 0.0, 1.0): the ufunc np.clip calls, without its wrappers."""
    return _uclip(x, 0.0, 1.0)


_uclip = getattr(np, "_core", np.core).umath.clip if hasattr(getattr(np, "_core", np.core), "umath") else np.clip
_GEOM_CACHE = 64                 # geometries kept per analyzer (a gripper mesh changes with its opening)
_MESHES = {}                     # (shape, dimensions, sides) -> Mesh of the parametric shapes


def _cached_mesh(obj, sides):
    """object_mesh, shared between objects and analyzers for boxes and prisms (immutable)."""
    if obj.shape == SHAPE_MESH:
        return object_mesh(obj, sides)
    key = (int(obj.shape), tuple(float(d) for d in obj.dimensions), int(sides))
    m = _MESHES.get(key)
    if m is None:
        m = object_mesh(obj, sides)
        for a in (m.vertices, m.triangles, m.plane_normals, m.plane_offsets):
            if a is not None:
                a.flags.writeable = False
        if len(_MESHES) >= 256:
            _MESHES.clear()
        _MESHES[key] = m
    return m


class _Geom:
    """Pose-independent data of one object: its mesh, object-frame triangle normals/offsets, face
    planes (of a convex mesh, or of the parts of a union of convex parts: `parts`, see
    mesh.convex_parts; `topo`: the mesh_topology it was found with)."""
    __slots__ = ("convex", "vloc", "tris", "tn", "td", "pn", "po", "parts", "topo", "cover")

    def __init__(self, mesh):
        self.convex = mesh.convex
        self.vloc, self.tris = mesh.vertices, mesh.triangles
        ta = self.vloc[self.tris[:, 0]]
        self.tn = _cross(self.vloc[self.tris[:, 1]] - ta, self.vloc[self.tris[:, 2]] - ta)
        self.td = _einsum("ij,ij->i", self.tn, ta)
        self.topo = self.parts = None
        if not mesh.convex:
            self.topo = mesh_topology(self.tris, len(self.vloc))
            self.parts = convex_parts(self.vloc, self.tris, self.topo) if self.topo is not None else None
        self._planes(mesh.plane_normals, mesh.plane_offsets)

    def _planes(self, normals=None, offsets=None):
        # every vertex in some part: the parts' silhouettes, all drawn whole, span the vertices' bounding box
        self.cover = (self.parts is not None and len(self.vloc) > 0
                      and len(np.unique(np.concatenate(self.parts.part_vertices))) == len(self.vloc))
        if self.convex:
            self.pn, self.po = normals, offsets
        elif self.parts is not None:
            self.pn, self.po = self.parts.normals, self.parts.offsets
        else:
            self.pn, self.po = np.zeros((1, 3)), np.zeros(1)


def _mesh_parts(mesh):
    """mesh.convex_parts of a (non-convex) Mesh, or None."""
    topo = mesh_topology(mesh.triangles, len(mesh.vertices))
    return convex_parts(mesh.vertices, mesh.triangles, topo) if topo is not None else None


class _State:
    """One object at one viewer-frame pose (rot, trans): AoiAnalyzer._visible_pixels for it alone.

    `prev`: the same object's state at its previous pose (same _Geom). When the move
    leaves the rasterisation's inputs unchanged (the same fixed-point vertex
    projections, culling and near-plane flags; e.g. a cylinder resting on the
    table that the physics nudges by 1e-9 m), its pixels, rays and pixel solid
    angles are taken over and, for the same rotation, also the ray/plane
    denominators; everything that depends on the exact pose (depths, hits,
    occlusion, in-view fraction) is recomputed with the same arithmetic.
    """
    __slots__ = ("serial", "g", "rot", "v", "facing", "nv", "off", "n", "rows", "cols", "flat", "rays", "depth",
                 "hit", "in_view", "box", "static_key", "vis_static", "pfix", "front", "simple", "all_in", "den",
                 "neg", "pos", "sr", "zero", "own", "srv", "area", "outer", "active", "tslab", "srh")

    def __init__(self, serial, g, rot, trans, raster, dirs, row_sr, buf, prev=None):
        self.serial, self.g, self.rot = serial, g, rot
        self.static_key = self.vis_static = self.srv = self.outer = self.active = self.tslab = None
        self.v = v = _einsum("ij,nj->ni", rot, g.vloc) + trans
        eye_local = -_einsum("ji,j->i", rot, trans)
        self.facing = g.tn @ eye_local > g.td
        if prev is not None and (prev.g is not g or prev.rot.tobytes() != rot.tobytes()):
            prev_rot = None
        else:
            prev_rot = prev
        self.nv = nv = prev_rot.nv if prev_rot is not None else _einsum("ij,pj->pi", rot, g.pn)
        self.off = g.po + _einsum("pi,i->p", nv, trans)
        self.n, self.in_view = 0, 1.0
        self.pfix = None
        if raster:
            self._raster(dirs, row_sr, buf, prev if prev is not None and prev.g is g else None, prev_rot)

    def _raster(self, dirs, row_sr, buf, prev, prev_rot):
        g, v, facing = self.g, self.v, self.facing
        tris = g.tris
        self.front = front = v[:, 0] >= NEAR_M
        self.pfix = pfix = _project_fixed(v)
        if _all(front):                        # (nearly always) every triangle in front of the eye
            tri_front, strad, simple = _true(len(tris)), None, True
        else:
            tri_front = front[tris[:, 0]] & front[tris[:, 1]] & front[tris[:, 2]]
            strad = facing & ~tri_front
            simple = not _any(strad)
        self.simple = simple
        if (simple and prev is not None and prev.pfix is not None and prev.simple
                and pfix.shape == prev.pfix.shape and pfix.tobytes() == prev.pfix.tobytes()
                and facing.tobytes() == prev.facing.tobytes() and front.tobytes() == prev.front.tobytes()):
            # the same pixels as before (the rasterisation is a function of these inputs)
            for name in ("rows", "cols", "flat", "rays", "n", "box", "sr", "zero", "all_in", "active"):
                setattr(self, name, getattr(prev, name))
        else:
            prev_rot = None
            self._fill(tris, facing, front, pfix, tri_front, strad, dirs, row_sr, buf)
        rays, n = self.rays, self.n
        if g.convex or g.parts is not None:
            # per-ray face planes (of each part), as in _visible_pixels (the same arithmetic, bit for
            # bit: _convex_depth / _parts_depth)
            if prev_rot is not None:
                den, neg, pos = prev_rot.den, prev_rot.neg, prev_rot.pos
            else:
                den = self.nv @ rays.T
                neg, pos = den < 0, den > 0
            self.den, self.neg, self.pos = den, neg, pos
            if g.convex:
                self.depth, self.hit = _convex_depth(den, neg, pos, self.off)
            else:
                self.depth = _parts_depth(den, neg, pos, self.off, g.parts, self.active)
                self.hit = self.depth < np.inf
        else:
            t = tris[facing]
            self.depth = _mt(rays, v[t[:, 0]], v[t[:, 1]], v[t[:, 2]])
            self.hit = np.isfinite(self.depth)
        # sum over the object's pixels in pixel order, as np.bincount over all objects does per object
        self.srh = srh = self.sr * self.hit
        self.own = float(np.bincount(self.zero, srh, 1)[0]) if n else 0.0
        if not self.all_in:
            t = tris[facing]
            if len(t) == 0:
                self.in_view = 0.0
            else:
                total = _solid_angle(v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]).sum()
                own_sr = row_sr[self.rows] @ self.hit
                self.in_view = min(1.0, own_sr / total) if total > 0 else 0.0

    def _fill(self, tris, facing, front, pfix, tri_front, strad, dirs, row_sr, buf):
        g, v = self.g, self.v
        draw = facing & tri_front
        x, y, bw, bh = cv2.boundingRect(pfix)
        if x >= _LO and y >= _LO and x + bw - 1 <= _HI_X and y + bh - 1 <= _HI_Y and _all(front):
            self.all_in = True                 # every vertex on the heatmap (implies the test below)
        else:
            in_grid = front & (pfix[:, 0] >= _LO) & (pfix[:, 0] <= _HI_X) & (pfix[:, 1] >= _LO) & (pfix[:, 1] <= _HI_Y)
            self.all_in = bool(_all(~facing | (in_grid[tris[:, 0]] & in_grid[tris[:, 1]] & in_grid[tris[:, 2]])))
        parts = g.parts
        if g.convex:                           # silhouette = hull of the facing vertices
            vdraw = np.zeros(len(v), bool)
            vdraw[tris[draw].ravel()] = True
            pts = pfix[vdraw]
        elif parts is not None:                # the union of the parts' silhouettes
            self.active = _parts_active(parts, facing)
            hulls = _parts_hulls(parts, self.active, tris, v, pfix, facing, front, tri_front, self.simple)
            if self.active is None and strad is None and g.cover and sum([len(h) for h in hulls]) >= 3:
                # every part drawn whole: the hulls' bounding box is that of all the vertices (the
                # extreme points are hull vertices), taken above
                pts = None
            else:
                pts = np.concatenate(hulls) if hulls else np.zeros((0, 1, 2), np.int32)   # (k, 1, 2) each
        else:
            polys = pfix[tris[draw]]
            pts = polys.reshape(-1, 2)
        extra = _clipped(v, tris[strad]) if not self.simple and parts is None else []
        if extra:
            pts = np.vstack([pts] + extra)
        rows = None
        if pts is None or len(pts) >= 3:
            # the hull is the silhouette of a convex body; of a mesh only its bounding box is needed,
            # which is the points' own
            if pts is not None:
                hull = cv2.convexHull(pts) if g.convex else pts
                x, y, bw, bh = cv2.boundingRect(hull)
            c0, r0 = max(x >> _SHIFT, 0), max(y >> _SHIFT, 0)
            c1, r1 = min(((x + bw) >> _SHIFT) + 2, WIDTH), min(((y + bh) >> _SHIFT) + 2, HEIGHT)
            if c0 < c1 and r0 < r1:
                if g.convex:
                    cv2.fillConvexPoly(buf, hull, 1, cv2.LINE_8, _SHIFT)
                elif parts is not None:
                    for h in hulls:
                        cv2.fillConvexPoly(buf, h, 1, cv2.LINE_8, _SHIFT)
                else:
                    for p in list(polys) + extra:
                        cv2.fillConvexPoly(buf, p, 1, cv2.LINE_8, _SHIFT)
                rows, cols = buf[r0:r1, c0:c1].nonzero()
                buf[r0:r1, c0:c1] = 0
                rows += r0
                cols += c0
                # a box around the pixels (the window filled): only used to skip the depth test
                # among AoI objects whose pixels cannot overlap, so any superset will do
                self.box = (r0, r1 - 1, c0, c1 - 1)
        if rows is None:
            rows = cols = np.zeros(0, np.intp)
            self.box = None
        self.rows, self.cols = rows, cols
        self.n = len(rows)
        if not self.n:
            self.box = None
        self.flat = flat = rows * WIDTH + cols
        self.rays = dirs[flat]
        self.sr = row_sr[rows]
        self.zero = _zeros(self.n)

    def occlude_static(self, statics, static_key, prev=None):
        """vis_static: the pixels whose ray hits this object before any static body (the table)."""
        vis = self.hit                         # (copied before any pixel is cleared)
        if statics:
            cleared = True
            for st in statics:
                if not st.g.convex:
                    cleared = False
                    break
            for st in statics:
                if not cleared:
                    break
                nvo, offo = st.outer_planes()  # planes with the eye on their outer side
                side = self.v @ nvo >= offo
                cleared = bool(_any(_all(side, axis=0)))
            if not cleared:
                idx = self.hit.nonzero()[0]
                if len(idx):
                    vis = vis.copy()
                    # a convex static body's entry distances along all this state's rays, per ray as
                    # _slab does them (the same rays and bodies as the previous state's: the same values)
                    tslab = prev.tslab if prev is not None and prev.tslab is not None else None
                    if tslab is None or tslab[0] != static_key or tslab[1] is not self.rays:
                        tslab = (static_key, self.rays, [_slab_ne(self.rays, st.nv, st.off) if st.g.convex
                                                         else None for st in statics])
                    self.tslab = tslab
                    depth = self.depth
                    for sl in tslab[2]:
                        if sl is not None:
                            vis &= depth < sl  # (inf, a missed ray, is never nearer)
                    rays, depth = self.rays[idx], depth[idx]
                    for st in statics:
                        if not st.g.convex:
                            t = st.g.tris[st.facing]
                            vis[idx] &= depth < _mt(rays, st.v[t[:, 0]], st.v[t[:, 1]], st.v[t[:, 2]])
        if (prev is not None and prev.srv is not None and prev.sr is self.sr
                and prev.vis_static.tobytes() == vis.tobytes()):
            self.static_key, self.vis_static, self.srv, self.area = static_key, prev.vis_static, prev.srv, prev.area
            return
        self.static_key, self.vis_static = static_key, vis
        if vis is self.hit:                    # the sums over the hit pixels, as _raster took them
            self.srv, self.area = self.srh, self.own
            return
        self.srv = srv = self.sr * vis
        self.area = float(np.bincount(self.zero, srv, 1)[0]) if self.n else 0.0

    def outer_planes(self):
        """(normals.T, offsets - 1e-9) of the face planes with the eye on their outer side (per pose)."""
        if self.outer is None:
            outer = self.off < 0
            self.outer = (self.nv[outer].T, self.off[outer] - 1e-9)
        return self.outer


_SERIAL = itertools.count()
_SHARED = {}                          # (n, dtype, value) -> read-only array, bounded


def _shared(n, dtype, value):
    """A read-only np.full(n, value, dtype), the same object for every caller (never written)."""
    key = (n, dtype, value)
    a = _SHARED.get(key)
    if a is None:
        if len(_SHARED) >= 4096:
            _SHARED.clear()
        a = _SHARED[key] = np.full(n, value, dtype)
        a.flags.writeable = False
    return a


def _true(n):
    """A read-only all-True bool array of length n (shared)."""
    return _shared(n, bool, True)


def _zeros(n):
    """A read-only np.zeros(n, np.intp) (shared): the one bin of np.bincount over n pixels."""
    return _shared(n, np.intp, 0)


def _pair_depth_test(a, b, wa, wb):
    """The depth test between two AoI objects' states where their pixels coincide: (pixels of a
    hidden by b, of b hidden by a) as index arrays into each one's pixels, or None. A pixel is
    hidden when it is visible (vis_static) and a visible pixel of an object that writes the
    depth buffer (wa / wb: visible = true; an invisible place target hides nothing) lies
    nearer: over all pairs, what a depth buffer of the nearest visible writer per pixel does
    (vis &= depth <= zbuf), as _visible_pixels does it."""
    fa, fb = a.flat, b.flat                     # each ascending (row-major raster)
    pos = fa.searchsorted(fb)
    jb = (fa.take(pos, mode="clip") == fb).nonzero()[0]
    if not len(jb):
        return None, None
    ia = pos[jb]
    da, db = a.depth[ia], b.depth[jb]
    both = a.vis_static[ia] & b.vis_static[jb]
    ha = ia[both & (db < da)] if wb else ia[:0]
    hb = jb[both & (da < db)] if wa else jb[:0]
    return (ha if len(ha) else None), (hb if len(hb) else None)


class _Cat:
    """The rasterised objects' pixels (rows, cols, srv, object) end to end, for one np.bincount over
    them all. The objects may lie in any order (a bin's sum runs over its own pixels in their
    order, whatever lies between), so those whose pixels or weights change go last and only the
    tail from the first changed object on is rewritten (in place, in buffers with spare room)."""
    __slots__ = ("keys", "rows_of", "srv_of", "pos", "order", "start", "total", "rows", "cols", "srv", "oid")

    def __init__(self, parts, srv):
        n = sum(st.n for _, st in parts)
        cap = max(2 * n, 1024)
        self.rows, self.cols = np.empty(cap, np.intp), np.empty(cap, np.intp)
        self.srv, self.oid = np.empty(cap), np.empty(cap, np.intp)
        self.keys = [k for k, _ in parts]
        self.rows_of, self.srv_of = [None] * len(parts), [None] * len(parts)
        self.pos, self.order, self.start, self.total = [0] * len(parts), [], [], 0
        self._write(0, range(len(parts)), parts, srv)

    def _write(self, p, items, parts, srv):
        """The objects parts[i] for i in items, from position p of the order on."""
        o = self.start[p] if p < len(self.start) else self.total
        del self.order[p:], self.start[p:]
        for i in items:
            k, st = parts[i]
            s = srv[i]
            e = o + st.n
            self.rows[o:e] = st.rows
            self.cols[o:e] = st.cols
            self.srv[o:e] = s
            self.oid[o:e] = k
            self.rows_of[i], self.srv_of[i] = st.rows, s
            self.pos[i] = len(self.order)
            self.order.append(i)
            self.start.append(o)
            o = e
        self.total = o

    def update(self, parts, srv):
        """Take this sample's objects (False: not the same objects, or no room: build anew)."""
        if len(parts) != len(self.keys) or any(k != q for (k, _), q in zip(parts, self.keys)):
            return False
        ro, so = self.rows_of, self.srv_of
        chg = [i for i, ((_, st), s, r, t) in enumerate(zip(parts, srv, ro, so)) if st.rows is not r or s is not t]
        if not chg:
            return True
        p = min([self.pos[i] for i in chg])
        tail = [i for i in self.order[p:] if i not in chg] + chg
        if self.start[p] + sum([parts[i][1].n for i in tail]) > len(self.rows):
            return False
        self._write(p, tail, parts, srv)
        return True


class _Layout:
    """One scene geometry (SceneDesc.geometry_key): each object's role and its _State at
    its last pose. States of objects whose geometry is unchanged come over from the
    previous layout (a new gripper mesh does not redo the cylinders)."""

    def __init__(self, scene, old=None):
        objs = scene.objects
        n = len(objs)
        self.gkeys = scene.geometry_key
        # role: 1 rasterised (AoI objects, and place targets even when not drawn), 2 static scenery, 0 neither
        self.role = _roles(objs)
        self.raster = [k for k in range(n) if self.role[k] == 1]
        self.static = [k for k in range(n) if self.role[k] == 2]
        self.writes = np.array([o.visible for o in objs], bool)
        self.states = [None] * n
        self.rot = np.full((n, 3, 3), np.nan)  # NaN: no state yet, rebuilt on the first sample
        self.trans = np.full((n, 3), np.nan)
        self.cat = self.statics = self.static_key = None
        self.ztest = {}                        # depth test among AoI objects, per pair of states
        if old is not None:
            prev = {o.name: i for i, o in enumerate(old.objects)}
            for k, o in enumerate(objs):
                i = prev.get(o.name)
                if (i is not None and old.states[i] is not None and old.role[i] == self.role[k]
                        and old.gkeys[i] == self.gkeys[k]):
                    self.states[k] = old.states[i]
                    self.rot[k], self.trans[k] = old.rot[i], old.trans[i]
        self.objects = objs

    def retarget(self, scene):
        """Take a new geometry of the same objects in place (same names, order and roles):
        only the objects whose geometry changed lose their state. False if not possible."""
        objs, old = scene.objects, self.objects
        new, keys = scene.geometry_key, self.gkeys
        if len(objs) != len(old):
            return False
        changed = [k for k, (a, b) in enumerate(zip(new, keys)) if a is not b and a != b]
        for k in changed:                      # the others kept name, kind and visibility (in the key)
            if objs[k].name != old[k].name or _roles((objs[k],)) != [self.role[k]]:
                return False
        for k in changed:
            self.states[k] = None
            self.rot[k] = np.nan               # rows of the last sample's arrays: no state views them now
            self.trans[k] = np.nan
            self.writes[k] = objs[k].visible
        self.gkeys, self.objects = new, objs
        self.ztest = {}
        return True


def _roles(objs):
    return [1 if o.kind in AOI_KINDS and (o.visible or o.kind == KIND_PLACE_TARGET)
            else 2 if o.kind == KIND_STATIC and o.visible else 0 for o in objs]


class AoiAnalyzer:
    """The §3.3 AoI analysis. `analyze(gaze_dir, scene)` is a pure function of its
    arguments; the analyzer only caches the per-scene geometry (keyed by
    SceneDesc.geometry_key), so a new pose needs no rebuild and a new scene
    geometry rebuilds transparently.

    Per sample: all vertices are moved into the viewer frame in one batch and the
    facing triangles of each AoI object are rasterised (one cv2.fillPoly per
    object). Depth is then ray-cast for the rasterised pixels only, in one batch:
    each pixel against its own object (face planes; a ray that misses drops the
    pixel), against the static scenery (which is never rasterised: it has no AoI
    and only hides what lies behind it) and, through a depth buffer, against the
    other AoI objects.
    """

    def __init__(self, sigma_deg=DEFAULT_SIGMA_DEG, sides=DEFAULT_SIDES, cache=True):
        if not (np.isfinite(sigma_deg) and sigma_deg > 0):
            raise AoiInputError("sigma_deg must be finite and > 0, got %r" % (sigma_deg,))
        self.sigma_deg = float(sigma_deg)
        self.sides = int(sides)
        self.cache = bool(cache)
        self._key = None
        self._geoms = {}                 # geometry key -> _Geom (pose-independent, bounded)
        self._layout = None              # _Layout of the last scene geometry
        self._tris_checked = None        # (triangle array, vertex count, int64 copy) that given_mesh accepted
        self._grid = _grid()
        self._dirs = self._grid.dirs.reshape(-1, 3)
        self._mask = np.zeros((HEIGHT, WIDTH), np.uint8)
        self._zbuf = np.empty(HEIGHT * WIDTH)

    # ---- per scene -------------------------------------------------------------
    def _prepare(self, scene: SceneDesc):
        objs = scene.objects
        meshes = [object_mesh(o, self.sides) for o in objs]
        self.aoi_objects = np.array(scene.aoi_order, int)
        self.names, self.object_names = scene.aoi_names, scene.aoi_object_names
        self.kinds, self.indices = scene.aoi_kinds, scene.aoi_indices
        self._meshes = meshes
        # stacked vertices and triangles, one contiguous slice per object
        nv = np.cumsum([0] + [len(m.vertices) for m in meshes])
        nt = np.cumsum([0] + [len(m.triangles) for m in meshes])
        self._vloc = np.vstack([m.vertices for m in meshes]) if meshes else np.zeros((0, 3))
        self._vobj = np.repeat(np.arange(len(meshes)), np.diff(nv))
        self._tris = (np.vstack([m.triangles + nv[k] for k, m in enumerate(meshes)])
                      if meshes else np.zeros((0, 3), int))
        self._tslice = [(int(nt[k]), int(nt[k + 1])) for k in range(len(meshes))]
        self._tstart = nt[:-1]
        self._vstart = nv[:-1]
        self._vslice = [(int(nv[k]), int(nv[k + 1])) for k in range(len(meshes))]
        self._tobj = np.repeat(np.arange(len(meshes)), np.diff(nt))
        self._tidx = np.arange(len(self._tobj))
        # object-frame face normals and offsets of every triangle (for back-face culling)
        ta = self._vloc[self._tris[:, 0]]
        self._tn = _cross(self._vloc[self._tris[:, 1]] - ta, self._vloc[self._tris[:, 2]] - ta)
        self._td = _einsum("ij,ij->i", self._tn, ta)
        # face planes of the convex bodies, zero-padded to a common count (never bind)
        pmax = max([len(m.plane_offsets) for m in meshes if m.convex] + [1])
        self._pn = np.zeros((len(meshes), pmax, 3))
        self._po = np.zeros((len(meshes), pmax))
        for k, m in enumerate(meshes):
            if m.convex:
                self._pn[k, :len(m.plane_offsets)] = m.plane_normals
                self._po[k, :len(m.plane_offsets)] = m.plane_offsets
        # rasterised: AoI objects on the screen, and place targets even when not drawn
        self._raster = [k for k, o in enumerate(objs) if o.kind in AOI_KINDS
                        and (o.visible or o.kind == KIND_PLACE_TARGET)]
        # meshes that are a union of convex parts (as _Geom finds them), the others per triangle
        self._parts = [None if m.convex else _mesh_parts(m) for m in meshes]
        self._raster_parts = [k for k in self._raster if self._parts[k] is not None]
        self._raster_mesh = [k for k in self._raster if not meshes[k].convex and self._parts[k] is None]
        self._static = [k for k, o in enumerate(objs) if o.kind == KIND_STATIC and o.visible]
        self._static_convex = [k for k in self._static if meshes[k].convex]
        self._static_mesh = [k for k in self._static if not meshes[k].convex]
        self._writes_depth = np.array([o.visible for o in objs], bool)
        self._key = scene.geometry_key

    # ---- per sample ------------------------------------------------------------
    def analyze(self, gaze_dir, scene: SceneDesc) -> AoiResult:
        """AoI likelihoods of one gaze direction (viewer frame, any length > 0)."""
        if type(gaze_dir) is tuple and len(gaze_dir) == 3 and all(type(c) is float for c in gaze_dir):
            x, y, z = gaze_dir
        else:
            x, y, z = (float(c) for c in np.asarray(gaze_dir, float).reshape(3))
        n = math.sqrt(x * x + y * y + z * z)
        if not math.isfinite(n) or n < 1e-9:
            raise AoiInputError("gaze direction %s is not a finite non-zero vector" % [x, y, z])
        az, el = math.atan2(y, x), math.atan2(z, math.hypot(x, y))
        n_obj = len(scene.objects)
        if self.cache:
            with np.errstate(divide="ignore", invalid="ignore"):
                lik_o, frac_o = self._likelihoods_cached(scene, az, el)
            k = scene.aoi_order
            return AoiResult(scene.aoi_names, scene.aoi_object_names, scene.aoi_kinds, scene.aoi_indices,
                             _clip01(lik_o[k]), _clip01(frac_o[k]), az, el)
        if scene.geometry_key != self._key:
            self._prepare(scene)
        px = self._visible_pixels(scene) if self._raster else None
        names = (self.names, self.object_names, self.kinds, self.indices)
        k = self.aoi_objects
        lik_o = np.zeros(n_obj)
        frac_o = np.zeros(n_obj)
        if px is not None:
            rows, cols, oid, vis, hit, in_view = px
            gaz, gel = gaussian_profiles(np.degrees(az), np.degrees(el), self.sigma_deg)
            sr = self._grid.row_sr[rows]
            area = np.bincount(oid, sr * vis, n_obj)
            num = np.bincount(oid, sr * vis * gel[rows] * gaz[cols], n_obj)
            own = np.bincount(oid, sr * hit, n_obj)
            ok = area > 0
            lik_o[ok] = num[ok] / area[ok]
            frac_o[ok] = area[ok] / own[ok] * in_view[ok]
        return AoiResult(*names, np.clip(lik_o[k], 0.0, 1.0), np.clip(frac_o[k], 0.0, 1.0), az, el)

    # ---- per sample, cached per object ---------------------------------------------
    # The same computation as _prepare + _visible_pixels + the integration in analyze,
    # split by object: what depends only on one object's geometry (_Geom) and on its
    # pose relative to the viewer (_State: vertices, culling, raster, ray depths,
    # in-view fraction, occlusion by the static scenery, its sums over its own pixels)
    # is kept until that object's geometry or pose changes. A sample then redoes only
    # the objects that moved (the gripper, a held cylinder), the depth test among AoI
    # objects whose pixels may overlap and the integration of the new gaze. Sums are
    # taken per object in pixel order, as np.bincount does per bin, so the results are
    # the uncached path's bit for bit (tests/test_aoi_cache.py).
    def _geom(self, key, obj):
        g = self._geoms.get(key)
        if g is None:
            g = (self._mesh_geom(obj) if obj.shape == SHAPE_MESH else None) or _Geom(_cached_mesh(obj, self.sides))
            if len(self._geoms) >= _GEOM_CACHE:
                del self._geoms[next(iter(self._geoms))]
            self._geoms[key] = g
        return g

    def _mesh_geom(self, obj):
        """_Geom(given_mesh(...)) of a SHAPE_MESH whose triangles were checked before (the same
        array: a gripper whose fingers moved), sharing the degenerate-triangle test's cross
        products with the face normals; None: take the long way (which names any problem)."""
        v, t = obj.mesh_vertices, obj.mesh_triangles
        tc = self._tris_checked
        if (tc is None or tc[0] is not t or not isinstance(v, np.ndarray) or v.dtype != np.float64
                or v.size != 3 * tc[1] or v.ndim not in (1, 2) or v.ndim == 2 and v.shape[1] != 3):
            g = _Geom(_cached_mesh(obj, self.sides))          # raises AoiInputError on a bad mesh
            if isinstance(t, np.ndarray):
                self._tris_checked = (t, len(g.vloc), g.tris, g.topo)
            return g
        v = v.reshape(-1, 3)
        if not np.isfinite(v).all():
            return None
        t64 = tc[2]
        ta = v[t64[:, 0]]
        tn = _cross(v[t64[:, 1]] - ta, v[t64[:, 2]] - ta)
        if (0.5 * np.linalg.norm(tn, axis=1) < MIN_TRIANGLE_AREA_M2).any():
            return None
        g = object.__new__(_Geom)
        g.convex, g.vloc, g.tris, g.tn = False, v, t64, tn
        g.td = _einsum("ij,ij->i", tn, ta)
        g.topo = topo = tc[3]
        g.parts = convex_parts(v, t64, topo) if topo is not None else None
        g._planes()
        return g

    def _likelihoods_cached(self, scene, az, el):
        """(likelihood, visible fraction) per scene object (not yet in AoI order)."""
        objs = scene.objects
        n_obj = len(objs)
        lik_o, frac_o = np.zeros(n_obj), np.zeros(n_obj)
        if not objs:
            return lik_o, frac_o
        lay = self._layout
        if lay is None or (lay.gkeys is not scene.geometry_key and lay.gkeys != scene.geometry_key):
            if lay is None or not lay.retarget(scene):
                lay = self._layout = _Layout(scene, lay)
        # the viewer-frame pose of every object, computed exactly as in _visible_pixels
        rv = scene.viewer_rotation
        rot = rv.T @ scene.rotations
        trans = (scene.positions - scene.viewer_position) @ rv
        moved = (_any((rot != lay.rot).reshape(n_obj, 9), axis=1) | _any(trans != lay.trans, axis=1)).nonzero()[0]
        prevs = {}
        if len(moved):
            try:
                for k in moved.tolist():
                    if lay.role[k]:
                        prevs[k] = prev = lay.states[k]
                        lay.states[k] = _State(next(_SERIAL), self._geom(lay.gkeys[k], objs[k]), rot[k], trans[k],
                                               lay.role[k] == 1, self._dirs, self._grid.row_sr, self._mask, prev)
            except Exception:
                self._layout = None            # states and poses would disagree
                raise
            lay.rot, lay.trans = rot, trans
        if lay.statics is None or any(lay.role[k] == 2 for k in prevs):
            lay.statics = [lay.states[k] for k in lay.static]
            lay.static_key = tuple(st.serial for st in lay.statics)
        statics, static_key = lay.statics, lay.static_key
        parts = []
        for k in lay.raster:
            st = lay.states[k]
            if st.n:
                if st.static_key != static_key:
                    st.occlude_static(statics, static_key, prevs.get(k))
                parts.append((k, st))
        if not parts:
            return lik_o, frac_o
        srv = [st.srv for _, st in parts]
        area = [st.area for _, st in parts]
        if len(parts) > 1:
            self._depth_tests(lay, parts, srv, area)
        # integration of the gaze density over each object's visible pixels
        gaz, gel = gaussian_profiles(math.degrees(az), math.degrees(el), self.sigma_deg)  # (= np.degrees)
        cat = lay.cat
        if cat is None or not cat.update(parts, srv):
            cat = lay.cat = _Cat(parts, srv)
        t = cat.total
        num = np.bincount(cat.oid[:t], cat.srv[:t] * gel[cat.rows[:t]] * gaz[cat.cols[:t]], n_obj).tolist()
        for (k, st), a in zip(parts, area):
            if a > 0:
                lik_o[k] = num[k] / a
                frac_o[k] = a / st.own * st.in_view
        return lik_o, frac_o

    @staticmethod
    def _depth_tests(lay, parts, srv, area):
        """The depth test among AoI objects, pair by pair of objects whose pixel boxes overlap
        (_pair_depth_test); a pair of unchanged states keeps its result, and an object whose
        hidden pixels come from the same results keeps its sums. Updates srv / area of the
        objects that lose pixels."""
        n = len(parts)
        writes = lay.writes
        old, new = lay.ztest, {}
        hidden = [None] * n
        boxes = [st.box for _, st in parts]
        for i in range(n):
            r0, r1, c0, c1 = boxes[i]
            for j in range(i + 1, n):
                bj = boxes[j]
                if not (r0 <= bj[1] and bj[0] <= r1 and c0 <= bj[3] and bj[2] <= c1):
                    continue                   # no pixel in common
                ki, a = parts[i]
                kj, b = parts[j]
                wa, wb = writes[ki], writes[kj]
                if not (wa or wb):
                    continue
                key = (a, b)
                res = old.get(key)
                if res is None:
                    res = _pair_depth_test(a, b, wa, wb)
                new[key] = res
                ha, hb = res
                if ha is not None:
                    hidden[i] = [ha] if hidden[i] is None else hidden[i] + [ha]
                if hb is not None:
                    hidden[j] = [hb] if hidden[j] is None else hidden[j] + [hb]
        for i in range(n):
            hs = hidden[i]
            if hs is None:
                continue
            st = parts[i][1]
            key = (st,) + tuple(map(id, hs))   # the same result arrays (kept alive in new)
            res = old.get(key)
            if res is None:
                vis = st.vis_static.copy()
                for h in hs:
                    vis[h] = False
                s = st.sr * vis
                res = (s, float(np.bincount(st.zero, s, 1)[0]))
            new[key] = res
            srv[i], area[i] = res
        lay.ztest = new

    def _visible_pixels(self, scene):
        """Heatmap pixels of the AoI objects: (rows, cols, object, visible, hit, in_view) or None."""
        tris, starts = self._tris, self._tstart
        # every vertex into the viewer frame in one batch: R = Rv^T Ro, t = Rv^T (po - pv)
        rv = scene.viewer_rotation
        rot = rv.T @ scene.rotations
        trans = (scene.positions - scene.viewer_position) @ rv
        v = _einsum("nij,nj->ni", rot[self._vobj], self._vloc) + trans[self._vobj]
        # back-face culling in each object's own frame: the eye sees the outer side of a face
        eye_local = -_einsum("nji,nj->ni", rot, trans)
        facing = (self._tn @ eye_local.T)[self._tidx, self._tobj] > self._td
        front = v[:, 0] >= NEAR_M
        pfix = _project_fixed(v)               # behind-eye vertices are meaningless here, clipped below
        tri_front = front[tris[:, 0]] & front[tris[:, 1]] & front[tris[:, 2]]
        draw = facing & tri_front
        vdraw = np.zeros(len(v), bool)         # vertices of a drawn triangle
        vdraw[tris[draw].ravel()] = True
        straddle = np.logical_or.reduceat(facing & ~tri_front, starts)
        in_grid = front & (pfix[:, 0] >= _LO) & (pfix[:, 0] <= _HI_X) & (pfix[:, 1] >= _LO) & (pfix[:, 1] <= _HI_Y)
        all_in = np.logical_and.reduceat(~facing | (in_grid[tris[:, 0]] & in_grid[tris[:, 1]] & in_grid[tris[:, 2]]), starts)

        buf = self._mask
        rs, cs, ks, r0s, c0s, lens = [], [], [], [], [], []
        for k in self._raster:
            s, e = self._tslice[k]
            convex = self._meshes[k].convex
            parts = self._parts[k]
            if convex:                         # silhouette = hull of the facing vertices
                vs, ve = self._vslice[k]
                pts = pfix[vs:ve][vdraw[vs:ve]]
            elif parts is not None:            # the union of the parts' silhouettes
                vs, ve = self._vslice[k]
                hulls = _parts_hulls(parts, _parts_active(parts, facing[s:e]), self._meshes[k].triangles, v[vs:ve],
                                     pfix[vs:ve], facing[s:e], front[vs:ve], tri_front[s:e], not straddle[k])
                pts = np.vstack(hulls) if hulls else np.zeros((0, 1, 2), np.int32)
            else:
                polys = pfix[tris[s:e][draw[s:e]]]
                pts = polys.reshape(-1, 2)
            extra = (self._clipped(v, tris[s:e][facing[s:e] & ~tri_front[s:e]])
                     if straddle[k] and parts is None else [])
            if extra:
                pts = np.vstack([pts] + extra)
            if len(pts) < 3:
                continue                       # nothing of it faces the viewer in front of the eye
            hull = cv2.convexHull(pts) if parts is None else pts
            x, y, bw, bh = cv2.boundingRect(hull)
            c0, r0 = max(x >> _SHIFT, 0), max(y >> _SHIFT, 0)
            c1, r1 = min(((x + bw) >> _SHIFT) + 2, WIDTH), min(((y + bh) >> _SHIFT) + 2, HEIGHT)
            if c0 >= c1 or r0 >= r1:
                continue                       # off the heatmap
            if convex:
                # the facing faces of a convex body tile its silhouette, a convex polygon:
                # one hull instead of one polygon per triangle (same pixels, 10x cheaper)
                cv2.fillConvexPoly(buf, hull, 1, cv2.LINE_8, _SHIFT)
            elif parts is not None:
                for h in hulls:
                    cv2.fillConvexPoly(buf, h, 1, cv2.LINE_8, _SHIFT)
            else:                              # possibly overlapping faces: one by one
                for p in list(polys) + extra:
                    cv2.fillConvexPoly(buf, p, 1, cv2.LINE_8, _SHIFT)
            r, c = np.nonzero(buf[r0:r1, c0:c1])
            buf[r0:r1, c0:c1] = 0
            rs.append(r)
            cs.append(c)
            ks.append(k)
            r0s.append(r0)
            c0s.append(c0)
            lens.append(len(r))
        if not ks:
            return None
        oid = np.repeat(ks, lens)
        rows = np.concatenate(rs) + np.repeat(r0s, lens)
        cols = np.concatenate(cs) + np.repeat(c0s, lens)
        flat = rows * WIDTH + cols
        rays = self._dirs[flat]

        # cv2 fills inclusively (a pixel whose centre lies within half a pixel of an edge
        # is filled), which would grow a 4 px wide cylinder by a quarter. The exact ray
        # test decides instead: the raster only proposes pixels, a pixel is the object's
        # if the ray through its centre hits it; its depth is the entry distance.
        nv = _einsum("oij,opj->opi", rot, self._pn)
        off = self._po + _einsum("opi,oi->op", nv, trans)
        depth = np.full(len(rays), np.inf)
        ends = np.cumsum(lens)
        with np.errstate(divide="ignore", invalid="ignore"):
            for k, e, ln in zip(ks, ends.tolist(), lens):
                if self._meshes[k].convex:     # each convex object's own planes (not the padding)
                    p = len(self._meshes[k].plane_offsets)
                    den = nv[k, :p] @ rays[e - ln:e].T
                    depth[e - ln:e] = _convex_depth(den, den < 0, den > 0, off[k, :p])[0]
        for k in self._raster_mesh:
            sel = oid == k
            s, e = self._tslice[k]
            t = tris[s:e][facing[s:e]]
            depth[sel] = _moeller_trumbore(rays[sel], v[t[:, 0]], v[t[:, 1]], v[t[:, 2]])
        for k in self._raster_parts:
            sel = oid == k
            s, e = self._tslice[k]
            parts = self._parts[k]
            nvk = _einsum("ij,pj->pi", rot[k], parts.normals)
            offk = parts.offsets + _einsum("pi,i->p", nvk, trans[k])
            den = nvk @ rays[sel].T
            with np.errstate(divide="ignore", invalid="ignore"):
                depth[sel] = _parts_depth(den, den < 0, den > 0, offk, parts, _parts_active(parts, facing[s:e]))
        hit = np.isfinite(depth)
        vis = hit.copy()
        # static scenery (the table) hides what lies behind it. An object is cleared of a
        # convex static body when all its vertices lie on the eye's side of one of the
        # body's face planes (the table top, for everything standing on the table).
        if self._static:
            cleared = np.zeros(len(scene.objects), bool)
            if not self._static_mesh:
                cleared[:] = True
                for k in self._static_convex:
                    outer = off[k] < 0         # planes with the eye on their outer side
                    side = v @ nv[k][outer].T >= off[k][outer] - 1e-9
                    cleared &= np.logical_and.reduceat(side, self._vstart, axis=0).any(1)
            idx = np.flatnonzero(hit & ~cleared[oid])
            if len(idx):
                for k in self._static_convex:
                    vis[idx] &= depth[idx] < _slab(rays[idx], nv[k], off[k])
                for k in self._static_mesh:
                    s, e = self._tslice[k]
                    t = tris[s:e][facing[s:e]]
                    vis[idx] &= depth[idx] < _moeller_trumbore(rays[idx], v[t[:, 0]], v[t[:, 1]], v[t[:, 2]])
        # AoI objects among themselves, where they overlap: a depth buffer written by the
        # visible ones (an invisible place target is tested but hides nothing)
        idx = np.flatnonzero(hit & (np.bincount(flat[hit], minlength=HEIGHT * WIDTH)[flat] >= 2))
        if len(idx):
            zbuf = self._zbuf
            zbuf.fill(np.inf)
            w = idx[vis[idx] & self._writes_depth[oid[idx]]]
            np.minimum.at(zbuf, flat[w], depth[w])
            vis[idx] &= depth[idx] <= zbuf[flat[idx]]
        in_view = np.ones(len(scene.objects))
        for k in np.flatnonzero(~all_in):
            in_view[k] = self._in_view(k, facing, v, self._grid.row_sr[rows[oid == k]] @ hit[oid == k])
        return rows, cols, oid, vis, hit, in_view

    def _clipped(self, v, tris):
        return _clipped(v, tris)

    def _in_view(self, k, facing, v, own_sr):
        """Fraction of object k's facing solid angle that falls on the heatmap."""
        s, e = self._tslice[k]
        tr = self._tris[s:e][facing[s:e]]
        if len(tr) == 0:
            return 0.0
        total = _solid_angle(v[tr[:, 0]], v[tr[:, 1]], v[tr[:, 2]]).sum()
        return min(1.0, own_sr / total) if total > 0 else 0.0


def compute_aoi(gaze_dir, scene: SceneDesc, sigma_deg=DEFAULT_SIGMA_DEG, sides=DEFAULT_SIDES) -> AoiResult:
    """One-shot convenience (builds the geometry every call): AoI likelihoods of a gaze direction."""
    return AoiAnalyzer(sigma_deg, sides).analyze(gaze_dir, scene)
