"""One object seen from the eye at one viewer-frame pose: what the AoI analysis keeps per object.

An ObjectView holds everything that depends only on the object's geometry and its
pose relative to the viewer: viewer-frame vertices, back-face culling, its raster,
the ray depths of its pixels, its in-view fraction, its occlusion by the static
scenery and its sums over its own pixels. The analyzer keeps it until that pose
changes, so that a sample redoes only the objects that moved (the gripper, a held
cylinder).

Sums over an object's pixels are taken with np.bincount into one bin
(raster.single_bin), in pixel order, as the analyzer's integration over all
objects takes each bin's: every sum has one order, so results do not depend on
which views were reused.
"""
import itertools
from typing import List, Optional, Tuple

import numpy as np

from .grid import GridContext
from .object_geometry import ObjectGeometry
from .occlusion import visible_past_statics
from .raster import Culling, rasterise
from .rays import convex_entry, parts_entry, solid_angle, triangle_entry

_SERIAL = itertools.count()      # tells views apart in the analyzer's keys of static scenery


class ObjectView:
    """One object (ObjectGeometry) at one viewer-frame pose x_viewer = rot x_object + trans.

    `prev`: the same object's view at its previous pose. When the move leaves the
    rasterisation's inputs unchanged (the same fixed-point vertex projections,
    culling and near-plane flags; e.g. a cylinder resting on the table that the
    physics nudges by 1e-9 m), its raster is taken over and, for the same rotation,
    also the ray/plane products; everything that depends on the exact pose (depths,
    hits, occlusion, in-view fraction) is recomputed with the same arithmetic.
    Static scenery is not rasterised (`rasterised` False): it only occludes.
    """

    __slots__ = ("serial", "geom", "rot", "v", "facing", "plane_normals", "plane_offsets", "cull",
                 "raster", "n", "plane_dot_ray", "entering", "leaving", "depth", "hit", "hit_sr",
                 "hit_area", "in_view", "static_key", "vis_static", "visible_sr", "visible_area",
                 "outer", "static_entry")

    def __init__(self, geom: ObjectGeometry, rot: np.ndarray, trans: np.ndarray, ctx: GridContext,
                 rasterised: bool, prev: Optional["ObjectView"] = None):
        self.serial, self.geom, self.rot = next(_SERIAL), geom, rot
        self.static_key = self.vis_static = self.visible_sr = self.outer = None
        self.static_entry = self.cull = self.raster = None
        self.v = np.einsum("ij,nj->ni", rot, geom.vertices) + trans
        eye_local = -np.einsum("ji,j->i", rot, trans)     # the eye in the object's frame
        self.facing = geom.tri_normals @ eye_local > geom.tri_offsets
        same_geom = prev if prev is not None and prev.geom is geom else None
        same_rot = (same_geom if same_geom is not None and prev.rot.tobytes() == rot.tobytes()
                    else None)
        self.plane_normals = nv = (same_rot.plane_normals if same_rot is not None
                                   else np.einsum("ij,pj->pi", rot, geom.plane_normals))
        self.plane_offsets = geom.plane_offsets + np.einsum("pi,i->p", nv, trans)
        self.in_view = 1.0
        self.n = 0                       # pixels of the raster (none for static scenery)
        if rasterised:
            self._rasterise(ctx, same_geom, same_rot)

    def _rasterise(self, ctx, prev, prev_rot):
        """Raster, ray depths, hits and in-view fraction. prev / prev_rot: the previous view of
        the same geometry / also of the same rotation, or None."""
        geom = self.geom
        self.cull = cull = Culling.of(self.v, geom.tris, self.facing)
        if prev is not None and prev.cull is not None and cull.same_raster_inputs(prev.cull):
            self.raster = raster = prev.raster
        else:
            self.raster = raster = rasterise(geom, cull, ctx)
            prev_rot = None
        self.n = raster.n
        self.depth, self.hit = self._ray_depths(raster, prev_rot)
        self.hit_sr = hit_sr = raster.pixel_sr * self.hit
        self.hit_area = float(np.bincount(raster.bins, hit_sr, 1)[0]) if raster.n else 0.0
        if not raster.all_in:
            self.in_view = self._in_view_fraction(raster)

    def _ray_depths(self, raster, prev_rot):
        """(depth, hit) of the raster's pixel rays in this object."""
        geom, rays = self.geom, raster.rays
        if geom.convex or geom.parts is not None:
            if prev_rot is not None:     # the same rays and plane normals
                den = prev_rot.plane_dot_ray
                entering, leaving = prev_rot.entering, prev_rot.leaving
            else:
                den = self.plane_normals @ rays.T
                entering, leaving = den < 0, den > 0
            self.plane_dot_ray, self.entering, self.leaving = den, entering, leaving
            if geom.convex:
                return convex_entry(den, entering, leaving, self.plane_offsets)
            depth = parts_entry(den, entering, leaving, self.plane_offsets, geom.parts,
                                raster.active)
            return depth, depth < np.inf
        v, t = self.v, geom.tris[self.facing]
        depth = triangle_entry(rays, v[t[:, 0]], v[t[:, 1]], v[t[:, 2]])
        return depth, np.isfinite(depth)

    def _in_view_fraction(self, raster):
        """Fraction of the object's facing solid angle that its hit pixels cover."""
        v, t = self.v, self.geom.tris[self.facing]
        if len(t) == 0:
            return 0.0
        total = solid_angle(v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]).sum()
        own_sr = raster.pixel_sr @ self.hit
        return min(1.0, own_sr / total) if total > 0 else 0.0

    def occlude_static(self, statics: List["ObjectView"], static_key: tuple,
                       prev: Optional["ObjectView"] = None) -> None:
        """Set vis_static (the pixels whose ray hits this object before any static body) and the
        visible sums (visible_sr, visible_area) for the static views `statics` (their identity:
        static_key). `prev`: this object's previous view, whose results are taken over when
        equal."""
        vis, self.static_entry = visible_past_statics(self, statics, static_key, prev)
        if (prev is not None and prev.visible_sr is not None and prev.raster is self.raster
                and prev.vis_static.tobytes() == vis.tobytes()):
            self.static_key, self.vis_static = static_key, prev.vis_static
            self.visible_sr, self.visible_area = prev.visible_sr, prev.visible_area
            return
        self.static_key, self.vis_static = static_key, vis
        if vis is self.hit:              # the sums over the hit pixels, as _rasterise took them
            self.visible_sr, self.visible_area = self.hit_sr, self.hit_area
            return
        self.visible_sr = s = self.raster.pixel_sr * vis
        self.visible_area = float(np.bincount(self.raster.bins, s, 1)[0]) if self.raster.n else 0.0

    def outer_planes(self) -> Tuple[np.ndarray, np.ndarray]:
        """(normals.T, offsets - 1e-9) of the face planes with the eye on their outer side."""
        if self.outer is None:
            outer = self.plane_offsets < 0
            self.outer = (self.plane_normals[outer].T, self.plane_offsets[outer] - 1e-9)
        return self.outer
