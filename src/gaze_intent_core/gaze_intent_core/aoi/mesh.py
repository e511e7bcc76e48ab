"""Triangle meshes of scene objects in their own frame (paper §3.3: "all potential
scene objects are represented as triangle meshes with a bounding box made of at
least 12 triangles").

- box: 8 vertices, 12 triangles (the paper's minimum).
- cylinder / disk: a prism with `sides` faces (16 by default: the chord of a face
  deviates from the circle by r(1 - cos(pi/16)) = 1.9 % of the radius, under
  0.05 deg for a 5 cm cylinder at 1.5 m), 4*sides - 4 triangles.
- mesh: as given (SceneObject.mesh_vertices / mesh_triangles, CCW seen from outside).

Boxes and prisms are convex; they also carry their face planes so that the
analysis can ray-cast an exact depth per heatmap pixel (occlusion). Given meshes
may be non-convex and are depth-tested triangle by triangle, unless they are a
union of closed convex bodies (convex_parts: the gripper's four boxes), which
the analysis treats part by part as it does convex objects.
"""
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .rays import cross
from .scene import SHAPE_BOX, SHAPE_CYLINDER, SHAPE_DISK, SHAPE_MESH, AoiInputError, ObjectDesc

DEFAULT_SIDES = 16
MIN_TRIANGLE_AREA_M2 = 1e-12


@dataclass
class Mesh:
    """A triangle mesh in its object's frame; convex bodies also carry their face planes."""

    vertices: np.ndarray             # (N, 3) object frame
    triangles: np.ndarray            # (K, 3) int, CCW seen from outside (outward normal)
    plane_normals: Optional[np.ndarray] = None  # (P, 3) outward unit normals; None: not convex
    plane_offsets: Optional[np.ndarray] = None  # (P,) n . x on the plane

    @property
    def convex(self) -> bool:
        """Whether the face planes are known (boxes and prisms)."""
        return self.plane_normals is not None


def box_mesh(size: Sequence[float]) -> Mesh:
    """Box of the given x y z size centred on the origin: 8 vertices, 12 triangles, 6 planes."""
    hx, hy, hz = 0.5 * np.asarray(size, float)
    v = np.array([[sx * hx, sy * hy, sz * hz]
                  for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)])
    # vertex i = x bit 0, y bit 1, z bit 2
    quads = [(0, 2, 3, 1), (4, 5, 7, 6),   # -z, +z
             (0, 1, 5, 4), (2, 6, 7, 3),   # -y, +y
             (0, 4, 6, 2), (1, 3, 7, 5)]   # -x, +x
    tris = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    normals = np.array([[0, 0, -1], [0, 0, 1], [0, -1, 0], [0, 1, 0], [-1, 0, 0], [1, 0, 0]],
                       float)
    offsets = np.array([hz, hz, hy, hy, hx, hx])
    return Mesh(v, tris, normals, offsets)


def prism_mesh(rx: float, ry: float, height: float, sides: int = DEFAULT_SIDES) -> Mesh:
    """Elliptic prism about local z, centred on the origin (cylinder and disk)."""
    if sides < 3:
        raise AoiInputError("a prism needs at least 3 sides, got %d" % sides)
    a = 2 * np.pi * np.arange(sides) / sides
    ring = np.column_stack([rx * np.cos(a), ry * np.sin(a)])
    h = 0.5 * height
    v = np.vstack([np.column_stack([ring, np.full(sides, -h)]),
                   np.column_stack([ring, np.full(sides, h)])])
    i = np.arange(sides)
    j = (i + 1) % sides
    side = np.vstack([np.column_stack([i, j, j + sides]),
                      np.column_stack([i, j + sides, i + sides])])
    fan = np.arange(1, sides - 1)
    top = np.column_stack([np.full(sides - 2, sides), fan + sides, fan + 1 + sides])
    bottom = np.column_stack([np.zeros(sides - 2, int), fan + 1, fan])
    tris = np.vstack([side, top, bottom])
    edge = ring[j] - ring[i]
    n_side = np.column_stack([edge[:, 1], -edge[:, 0], np.zeros(sides)])
    n_side /= np.linalg.norm(n_side, axis=1, keepdims=True)
    normals = np.vstack([n_side, [[0, 0, 1], [0, 0, -1]]])
    offsets = np.concatenate([np.einsum("ij,ij->i", n_side[:, :2], ring), [h, h]])
    return Mesh(v, tris, normals, offsets)


def given_mesh(vertices: np.ndarray, triangles: np.ndarray, where: str = "mesh") -> Mesh:
    """Validate a SHAPE_MESH: finite (N,3) vertices, (K,3) indices in range, no zero area."""
    v = np.asarray(vertices, float)
    t = np.asarray(triangles)
    if v.ndim == 1 and v.size % 3 == 0:
        v = v.reshape(-1, 3)
    if t.ndim == 1 and t.size % 3 == 0:
        t = t.reshape(-1, 3)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 3:
        raise AoiInputError("%s: mesh_vertices must be at least 3 x y z triples, got shape %s"
                            % (where, v.shape))
    if not np.all(np.isfinite(v)):
        raise AoiInputError("%s: mesh_vertices contain non-finite values" % where)
    if t.ndim != 2 or t.shape[1] != 3 or len(t) < 1:
        raise AoiInputError("%s: mesh_triangles must be at least one index triple, got shape %s"
                            % (where, t.shape))
    if t.min() < 0 or t.max() >= len(v):
        raise AoiInputError("%s: mesh_triangles index %d outside the %d vertices"
                            % (where, int(t.max() if t.max() >= len(v) else t.min()), len(v)))
    t = t.astype(np.int64)
    area = 0.5 * np.linalg.norm(cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1)
    bad = np.flatnonzero(area < MIN_TRIANGLE_AREA_M2)
    if len(bad):
        raise AoiInputError("%s: %d degenerate (zero-area) triangles, first is #%d %s"
                            % (where, len(bad), bad[0], t[bad[0]].tolist()))
    return Mesh(v, t)


def object_mesh(obj: ObjectDesc, sides: int = DEFAULT_SIDES) -> Mesh:
    """The object-frame Mesh of an ObjectDesc."""
    d = obj.dimensions
    if obj.shape == SHAPE_BOX:
        return box_mesh(d)
    if obj.shape in (SHAPE_CYLINDER, SHAPE_DISK):
        return prism_mesh(d[0], d[1], d[2], sides)
    if obj.shape == SHAPE_MESH:
        return given_mesh(obj.mesh_vertices, obj.mesh_triangles, "scene object '%s'" % obj.name)
    raise AoiInputError("scene object '%s': unknown shape %r" % (obj.name, obj.shape))


CONVEX_TOL_M = 1e-9  # how far a vertex may lie in front of a face plane of its own convex part


@dataclass
class ConvexParts:
    """A mesh that is a union of closed convex bodies, one per connected component."""

    normals: np.ndarray              # (Q*P, 3) object-frame outward unit normals: part q's in rows
    offsets: np.ndarray              # (Q*P,)   q*P .. q*P+P-1, zero-padded (n = 0: never binds)
    n_parts: int                     # Q
    n_planes: int                    # P
    tri_order: np.ndarray            # triangle indices grouped by part
    tri_start: np.ndarray            # (Q,) where each part's triangles start in tri_order
    tri_end: np.ndarray              # (Q,) and end
    part_vertices: tuple             # (Q,) vertex indices of each part
    part_slices: tuple               # (Q,) (start, end) if those are a range, else None
    vert_order: np.ndarray           # the parts' vertices, grouped by part
    vert_start: np.ndarray           # (Q,) where each part's vertices start in vert_order


@dataclass
class MeshTopology:
    """What convex_parts needs of a mesh's triangle indices alone (found once per index array)."""

    tri_part: np.ndarray             # (K,) part of each triangle
    n_parts: int
    tri_order: np.ndarray            # as ConvexParts
    tri_start: np.ndarray
    tri_end: np.ndarray
    part_vertices: tuple
    part_slices: tuple
    vert_order: np.ndarray
    vert_start: np.ndarray
    pair_tri: np.ndarray             # (triangle, vertex of its part) pairs, grouped by triangle
    pair_vert: np.ndarray
    adj_lo: np.ndarray               # triangles sharing an edge (lower index, higher index)
    adj_hi: np.ndarray


def mesh_topology(triangles: np.ndarray, n_vertices: int) -> Optional[MeshTopology]:
    """`MeshTopology` of a mesh whose connected components (triangles sharing vertex indices)
    are closed, consistently oriented surfaces: every directed edge occurs once and its
    reverse once. None for any other mesh (open, non-manifold, inconsistently oriented)."""
    t = np.asarray(triangles, np.int64)
    n, k = int(n_vertices), len(t)
    a = t.T.ravel()              # edges a -> b of every triangle (edge e of triangle e % k)
    b = t[:, [1, 2, 0]].T.ravel()
    key = a * n + b
    order = np.argsort(key, kind="stable")
    sk = key[order]
    if k == 0 or (sk[1:] == sk[:-1]).any():
        return None
    rev = b * n + a
    pos = np.searchsorted(sk, rev)
    if (pos >= len(sk)).any() or not np.array_equal(sk[np.minimum(pos, len(sk) - 1)], rev):
        return None
    other = order[pos] % k                       # the triangle on the other side of each edge
    mine = np.arange(3 * k) % k
    lo = mine < other
    graph = coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(n, n))
    _, vlab = connected_components(graph, directed=False)
    _, tlab = np.unique(vlab[t[:, 0]], return_inverse=True)
    tlab = tlab.reshape(-1)
    q = int(tlab.max()) + 1
    vpart = np.full(n, -1)
    vpart[t.ravel()] = np.repeat(tlab, 3)
    verts = tuple(np.flatnonzero(vpart == p) for p in range(q))
    pair_tri = np.repeat(np.arange(k), [len(verts[p]) for p in tlab])
    pair_vert = np.concatenate([verts[p] for p in tlab])
    tcount = np.bincount(tlab, minlength=q)
    slices = tuple((int(x[0]), int(x[-1]) + 1) if x[-1] - x[0] + 1 == len(x) else None
                   for x in verts)
    vcount = [len(x) for x in verts]
    return MeshTopology(tlab, q, np.argsort(tlab, kind="stable"), np.cumsum(tcount) - tcount,
                        np.cumsum(tcount), verts, slices, np.concatenate(verts),
                        np.cumsum(vcount) - vcount, pair_tri, pair_vert, mine[lo], other[lo])


def convex_parts(vertices: np.ndarray, triangles: np.ndarray,
                 topology: Optional[MeshTopology] = None) -> Optional[ConvexParts]:
    """`ConvexParts` of a mesh whose every connected component is a closed convex body with
    outward (CCW) triangles: every vertex of a part lies on or behind every face plane of
    it (CONVEX_TOL_M), each plane has some vertex of its part behind it (no flat sheet),
    and the part's volume is positive. None for any other mesh. Coplanar neighbouring
    triangles of a part share one plane. `topology`: mesh_topology(triangles, len(vertices)),
    if known (it depends on the indices alone)."""
    v = np.asarray(vertices, float)
    t = np.asarray(triangles, np.int64)
    topo = mesh_topology(t, len(v)) if topology is None else topology
    if topo is None:
        return None
    tlab, q = topo.tri_part, topo.n_parts
    ta, tb, tc = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    nrm = cross(tb - ta, tc - ta)
    ln = np.sqrt(np.einsum("ij,ij->i", nrm, nrm))
    if not (ln > 0).all():
        return None
    un = nrm / ln[:, None]
    uo = np.einsum("ij,ij->i", un, ta)
    # signed distance of every vertex of a part to every face plane of the part
    s = np.einsum("ij,ij->i", un[topo.pair_tri], v[topo.pair_vert]) - uo[topo.pair_tri]
    nearest = np.minimum.reduceat(s, np.searchsorted(topo.pair_tri, np.arange(len(t))))
    if s.max() > CONVEX_TOL_M or not (nearest < -CONVEX_TOL_M).all():
        return None
    vol = np.bincount(tlab, np.einsum("ij,ij->i", ta, cross(tb, tc)), q) / 6.0
    if not (vol > 0).all():
        return None
    # one plane per coplanar neighbour triangles (a box's 12 triangles: 6 planes)
    lo, hi = topo.adj_lo, topo.adj_hi
    same = (np.abs(un[lo] - un[hi]).max(axis=1) <= 1e-9) & (np.abs(uo[lo] - uo[hi]) <= 1e-9)
    keep = np.ones(len(t), bool)
    keep[hi[same]] = False
    kept = topo.tri_order[keep[topo.tri_order]]  # grouped by part
    counts = np.bincount(tlab[kept], minlength=q)
    p = int(counts.max())
    slot = tlab[kept] * p + np.arange(len(kept)) - np.repeat(np.cumsum(counts) - counts, counts)
    normals, offsets = np.zeros((q * p, 3)), np.zeros(q * p)
    normals[slot] = un[kept]
    offsets[slot] = uo[kept]
    normals.flags.writeable = offsets.flags.writeable = False
    return ConvexParts(normals, offsets, q, p, topo.tri_order, topo.tri_start, topo.tri_end,
                       topo.part_vertices, topo.part_slices, topo.vert_order, topo.vert_start)
