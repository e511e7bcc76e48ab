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
may be non-convex and are depth-tested triangle by triangle.
"""
from dataclasses import dataclass
from typing import Optional

import numpy as np

from .scene import AoiInputError, SHAPE_BOX, SHAPE_CYLINDER, SHAPE_DISK, SHAPE_MESH

DEFAULT_SIDES = 16
MIN_TRIANGLE_AREA_M2 = 1e-12


@dataclass
class Mesh:
    vertices: np.ndarray             # (N, 3) object frame
    triangles: np.ndarray            # (K, 3) int, CCW seen from outside (outward normal by right hand)
    plane_normals: Optional[np.ndarray] = None  # (P, 3) outward unit normals; None: not convex
    plane_offsets: Optional[np.ndarray] = None  # (P,) n . x on the plane

    @property
    def convex(self):
        return self.plane_normals is not None


def box_mesh(size):
    hx, hy, hz = 0.5 * np.asarray(size, float)
    v = np.array([[sx * hx, sy * hy, sz * hz] for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)])
    # vertex i = x bit 0, y bit 1, z bit 2
    quads = [(0, 2, 3, 1), (4, 5, 7, 6),   # -z, +z
             (0, 1, 5, 4), (2, 6, 7, 3),   # -y, +y
             (0, 4, 6, 2), (1, 3, 7, 5)]   # -x, +x
    tris = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    normals = np.array([[0, 0, -1], [0, 0, 1], [0, -1, 0], [0, 1, 0], [-1, 0, 0], [1, 0, 0]], float)
    offsets = np.array([hz, hz, hy, hy, hx, hx])
    return Mesh(v, tris, normals, offsets)


def prism_mesh(rx, ry, height, sides=DEFAULT_SIDES):
    """Elliptic prism about local z, centred on the origin (cylinder and disk)."""
    if sides < 3:
        raise AoiInputError("a prism needs at least 3 sides, got %d" % sides)
    a = 2 * np.pi * np.arange(sides) / sides
    ring = np.column_stack([rx * np.cos(a), ry * np.sin(a)])
    h = 0.5 * height
    v = np.vstack([np.column_stack([ring, np.full(sides, -h)]), np.column_stack([ring, np.full(sides, h)])])
    i = np.arange(sides)
    j = (i + 1) % sides
    side = np.vstack([np.column_stack([i, j, j + sides]), np.column_stack([i, j + sides, i + sides])])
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


def _cross(a, b):
    """np.cross of (K, 3) arrays: the same arithmetic without its axis handling."""
    out = np.empty(a.shape)
    np.multiply(a[:, 1], b[:, 2], out=out[:, 0])
    out[:, 0] -= a[:, 2] * b[:, 1]
    np.multiply(a[:, 2], b[:, 0], out=out[:, 1])
    out[:, 1] -= a[:, 0] * b[:, 2]
    np.multiply(a[:, 0], b[:, 1], out=out[:, 2])
    out[:, 2] -= a[:, 1] * b[:, 0]
    return out


def given_mesh(vertices, triangles, where="mesh"):
    """Validate a SHAPE_MESH: finite (N,3) vertices, (K,3) indices in range, no zero-area triangle."""
    v = np.asarray(vertices, float)
    t = np.asarray(triangles)
    if v.ndim == 1 and v.size % 3 == 0:
        v = v.reshape(-1, 3)
    if t.ndim == 1 and t.size % 3 == 0:
        t = t.reshape(-1, 3)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 3:
        raise AoiInputError("%s: mesh_vertices must be at least 3 x y z triples, got shape %s" % (where, v.shape))
    if not np.all(np.isfinite(v)):
        raise AoiInputError("%s: mesh_vertices contain non-finite values" % where)
    if t.ndim != 2 or t.shape[1] != 3 or len(t) < 1:
        raise AoiInputError("%s: mesh_triangles must be at least one index triple, got shape %s" % (where, t.shape))
    if t.min() < 0 or t.max() >= len(v):
        raise AoiInputError("%s: mesh_triangles index %d outside the %d vertices"
                            % (where, int(t.max() if t.max() >= len(v) else t.min()), len(v)))
    t = t.astype(np.int64)
    area = 0.5 * np.linalg.norm(_cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1)
    bad = np.flatnonzero(area < MIN_TRIANGLE_AREA_M2)
    if len(bad):
        raise AoiInputError("%s: %d degenerate (zero-area) triangles, first is #%d %s"
                            % (where, len(bad), bad[0], t[bad[0]].tolist()))
    return Mesh(v, t)


def object_mesh(obj, sides=DEFAULT_SIDES):
    """The object-frame Mesh of an ObjectDesc."""
    d = obj.dimensions
    if obj.shape == SHAPE_BOX:
        return box_mesh(d)
    if obj.shape in (SHAPE_CYLINDER, SHAPE_DISK):
        return prism_mesh(d[0], d[1], d[2], sides)
    if obj.shape == SHAPE_MESH:
        return given_mesh(obj.mesh_vertices, obj.mesh_triangles, "scene object '%s'" % obj.name)
    raise AoiInputError("scene object '%s': unknown shape %r" % (obj.name, obj.shape))
