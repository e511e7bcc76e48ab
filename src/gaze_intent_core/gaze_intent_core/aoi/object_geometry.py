"""Pose-independent data of the scene objects, built once per object geometry and kept.

A scene's geometry changes rarely (a gripper's mesh changes with its opening); an
analyzer keeps the ObjectGeometry of each object geometry it has seen (keyed by the
SceneDesc.geometry_key entry) in a GeometryCache.
"""
from typing import Optional

import numpy as np

from .mesh import (MIN_TRIANGLE_AREA_M2, ConvexParts, Mesh, MeshTopology, convex_parts,
                   mesh_topology, object_mesh)
from .rays import cross
from .scene import SHAPE_MESH, ObjectDesc

GEOMETRY_CACHE_SIZE = 64  # geometries kept per analyzer (a gripper mesh changes with its opening)
_PARAMETRIC = {}          # (shape, dimensions, sides) -> Mesh of the parametric shapes, bounded


def shared_mesh(obj: ObjectDesc, sides: int) -> Mesh:
    """object_mesh, shared between objects and analyzers for boxes and prisms (read-only)."""
    if obj.shape == SHAPE_MESH:
        return object_mesh(obj, sides)
    key = (int(obj.shape), tuple(float(d) for d in obj.dimensions), int(sides))
    m = _PARAMETRIC.get(key)
    if m is None:
        m = object_mesh(obj, sides)
        for a in (m.vertices, m.triangles, m.plane_normals, m.plane_offsets):
            if a is not None:
                a.flags.writeable = False
        if len(_PARAMETRIC) >= 256:
            _PARAMETRIC.clear()
        _PARAMETRIC[key] = m
    return m


class ObjectGeometry:
    """One object's mesh in its own frame with its triangle planes (normals `tri_normals`, not
    unit, and offsets `tri_offsets`: back-face culling) and its face planes (`plane_normals`,
    `plane_offsets`: the ray tests) of a convex mesh, or of the parts of a union of convex parts
    (`parts`, mesh.convex_parts; `topo`: the mesh_topology it was found with)."""

    __slots__ = ("convex", "vertices", "tris", "tri_normals", "tri_offsets", "plane_normals",
                 "plane_offsets", "parts", "topo", "cover")

    def __init__(self, mesh: Mesh, tri_normals: Optional[np.ndarray] = None,
                 topo: Optional[MeshTopology] = None, parts: Optional[ConvexParts] = None):
        """`tri_normals`, `topo`, `parts`: of a SHAPE_MESH known to the caller, else found here."""
        self.convex = mesh.convex
        self.vertices, self.tris = v, t = mesh.vertices, mesh.triangles
        ta = v[t[:, 0]]
        known = tri_normals is not None
        if not known:
            tri_normals = cross(v[t[:, 1]] - ta, v[t[:, 2]] - ta)
        self.tri_normals = tri_normals
        self.tri_offsets = np.einsum("ij,ij->i", self.tri_normals, ta)
        self.topo, self.parts = topo, parts
        if not mesh.convex and not known:
            self.topo = mesh_topology(t, len(v))
            self.parts = convex_parts(v, t, self.topo) if self.topo is not None else None
        # every vertex in some part: the parts' silhouettes, all drawn whole, span the vertices'
        # bounding box
        self.cover = (self.parts is not None and len(v) > 0
                      and len(np.unique(np.concatenate(self.parts.part_vertices))) == len(v))
        if self.convex:
            self.plane_normals, self.plane_offsets = mesh.plane_normals, mesh.plane_offsets
        elif self.parts is not None:
            self.plane_normals, self.plane_offsets = self.parts.normals, self.parts.offsets
        else:
            self.plane_normals, self.plane_offsets = np.zeros((1, 3)), np.zeros(1)


class GeometryCache:
    """The ObjectGeometry of each object geometry an analyzer has seen (bounded, oldest out).

    A gripper whose fingers move sends new vertices with the same triangle array: the
    triangles' validation and topology are taken over from the last mesh with that array.
    """

    def __init__(self, sides: int):
        self.sides = sides
        self._geoms = {}             # geometry key -> ObjectGeometry
        self._tris_checked = None  # (triangle array, vertex count, int64 copy, topology) accepted

    def get(self, key: tuple, obj: ObjectDesc) -> ObjectGeometry:
        """The ObjectGeometry of scene object `obj` whose geometry key is `key`."""
        g = self._geoms.get(key)
        if g is None:
            g = ((self._moved_mesh(obj) if obj.shape == SHAPE_MESH else None)
                 or ObjectGeometry(shared_mesh(obj, self.sides)))
            if len(self._geoms) >= GEOMETRY_CACHE_SIZE:
                del self._geoms[next(iter(self._geoms))]
            self._geoms[key] = g
        return g

    def _moved_mesh(self, obj) -> Optional[ObjectGeometry]:
        """ObjectGeometry(given_mesh(...)) of a SHAPE_MESH whose triangles were checked before
        (the same array), sharing the degenerate-triangle test's cross products with the
        triangle normals; None: take the long way (which names any problem)."""
        v, t = obj.mesh_vertices, obj.mesh_triangles
        tc = self._tris_checked
        if (tc is None or tc[0] is not t or not isinstance(v, np.ndarray) or v.dtype != np.float64
                or v.size != 3 * tc[1] or v.ndim not in (1, 2) or v.ndim == 2 and v.shape[1] != 3):
            g = ObjectGeometry(shared_mesh(obj, self.sides))   # raises AoiInputError on a bad mesh
            if isinstance(t, np.ndarray):
                self._tris_checked = (t, len(g.vertices), g.tris, g.topo)
            return g
        v = v.reshape(-1, 3)
        if not np.isfinite(v).all():
            return None
        t64, topo = tc[2], tc[3]
        ta = v[t64[:, 0]]
        tn = cross(v[t64[:, 1]] - ta, v[t64[:, 2]] - ta)
        if (0.5 * np.linalg.norm(tn, axis=1) < MIN_TRIANGLE_AREA_M2).any():
            return None
        parts = convex_parts(v, t64, topo) if topo is not None else None
        return ObjectGeometry(Mesh(v, t64), tn, topo, parts)
