"""A slow reference of the AoI analysis for tests: every object every sample, in one batch.

It recomputes the whole scene per sample (no per-object views kept), all vertices and
pixels of all objects stacked, with a depth buffer for the occlusion among AoI
objects. It shares the ray, raster and grid primitives with aoi.analysis but none of
its bookkeeping (view reuse, pair tests, the pixel concatenation), so the tests that
hold the two equal bit for bit check that bookkeeping. Its sums are np.bincount over
all objects' pixels, whose per-bin order is each object's pixel order, as in the
analyzer.
"""
import math
from types import SimpleNamespace

import cv2
import numpy as np

from gaze_intent_core.aoi.analysis import AoiResult
from gaze_intent_core.aoi.grid import (GRID_HI_COL, GRID_HI_ROW, GRID_LO, HEIGHT, SUBPIXEL_BITS,
                                        WIDTH, project_fixed, view_grid)
from gaze_intent_core.aoi.integration import DEFAULT_SIGMA_DEG, gaussian_profiles
from gaze_intent_core.aoi.mesh import DEFAULT_SIDES, convex_parts, mesh_topology, object_mesh
from gaze_intent_core.aoi.raster import NEAR_M, Culling, clipped_polygons, parts_hulls
from gaze_intent_core.aoi.rays import (convex_entry, cross, parts_active, parts_entry, slab_entry,
                                        solid_angle, triangle_entry)
from gaze_intent_core.aoi.scene import AOI_KINDS, KIND_PLACE_TARGET, KIND_STATIC, AoiInputError


def _mesh_parts(mesh):
    topo = mesh_topology(mesh.triangles, len(mesh.vertices))
    return convex_parts(mesh.vertices, mesh.triangles, topo) if topo is not None else None


class ReferenceAoiAnalyzer:
    """analyze(gaze_dir, scene) as aoi.analysis.AoiAnalyzer, recomputing everything."""

    def __init__(self, sigma_deg=DEFAULT_SIGMA_DEG, sides=DEFAULT_SIDES):
        self.sigma_deg, self.sides = float(sigma_deg), int(sides)
        self._key = None
        self._grid = view_grid()
        self._mask = np.zeros((HEIGHT, WIDTH), np.uint8)
        self._zbuf = np.empty(HEIGHT * WIDTH)

    def _prepare(self, scene):
        objs = scene.objects
        meshes = [object_mesh(o, self.sides) for o in objs]
        self._meshes = meshes
        nv = np.cumsum([0] + [len(m.vertices) for m in meshes])
        nt = np.cumsum([0] + [len(m.triangles) for m in meshes])
        self._vloc = np.vstack([m.vertices for m in meshes]) if meshes else np.zeros((0, 3))
        self._vobj = np.repeat(np.arange(len(meshes)), np.diff(nv))
        self._tris = (np.vstack([m.triangles + nv[k] for k, m in enumerate(meshes)])
                      if meshes else np.zeros((0, 3), int))
        self._tslice = [(int(nt[k]), int(nt[k + 1])) for k in range(len(meshes))]
        self._vslice = [(int(nv[k]), int(nv[k + 1])) for k in range(len(meshes))]
        self._tstart, self._vstart = nt[:-1], nv[:-1]
        self._tobj = np.repeat(np.arange(len(meshes)), np.diff(nt))
        self._tidx = np.arange(len(self._tobj))
        ta = self._vloc[self._tris[:, 0]]
        self._tn = cross(self._vloc[self._tris[:, 1]] - ta, self._vloc[self._tris[:, 2]] - ta)
        self._td = np.einsum("ij,ij->i", self._tn, ta)
        pmax = max([len(m.plane_offsets) for m in meshes if m.convex] + [1])
        self._pn = np.zeros((len(meshes), pmax, 3))
        self._po = np.zeros((len(meshes), pmax))
        for k, m in enumerate(meshes):
            if m.convex:
                self._pn[k, :len(m.plane_offsets)] = m.plane_normals
                self._po[k, :len(m.plane_offsets)] = m.plane_offsets
        self._raster = [k for k, o in enumerate(objs) if o.kind in AOI_KINDS
                        and (o.visible or o.kind == KIND_PLACE_TARGET)]
        self._parts = [None if m.convex else _mesh_parts(m) for m in meshes]
        self._raster_parts = [k for k in self._raster if self._parts[k] is not None]
        self._raster_mesh = [k for k in self._raster
                             if not meshes[k].convex and self._parts[k] is None]
        self._static = [k for k, o in enumerate(objs) if o.kind == KIND_STATIC and o.visible]
        self._static_convex = [k for k in self._static if meshes[k].convex]
        self._static_mesh = [k for k in self._static if not meshes[k].convex]
        self._writes_depth = np.array([o.visible for o in objs], bool)
        self._key = scene.geometry_key

    def analyze(self, gaze_dir, scene):
        x, y, z = (float(c) for c in np.asarray(gaze_dir, float).reshape(3))
        n = math.sqrt(x * x + y * y + z * z)
        if not math.isfinite(n) or n < 1e-9:
            raise AoiInputError("gaze direction %s is not a finite non-zero vector" % [x, y, z])
        az, el = math.atan2(y, x), math.atan2(z, math.hypot(x, y))
        if scene.geometry_key != self._key:
            self._prepare(scene)
        n_obj = len(scene.objects)
        lik_o, frac_o = np.zeros(n_obj), np.zeros(n_obj)
        with np.errstate(divide="ignore", invalid="ignore"):
            px = self._visible_pixels(scene) if self._raster else None
        if px is not None:
            rows, cols, oid, vis, hit, in_view = px
            gaz, gel = gaussian_profiles(np.degrees(az), np.degrees(el), self.sigma_deg)
            sr = self._grid.row_solid_angle[rows]
            area = np.bincount(oid, sr * vis, n_obj)
            num = np.bincount(oid, sr * vis * gel[rows] * gaz[cols], n_obj)
            own = np.bincount(oid, sr * hit, n_obj)
            ok = area > 0
            lik_o[ok] = num[ok] / area[ok]
            frac_o[ok] = area[ok] / own[ok] * in_view[ok]
        k = np.array(scene.aoi_order, int)
        return AoiResult(scene.aoi_names, scene.aoi_object_names, scene.aoi_kinds,
                         scene.aoi_indices, np.clip(lik_o[k], 0.0, 1.0),
                         np.clip(frac_o[k], 0.0, 1.0), az, el)

    def _pose(self, scene):
        """Every vertex into the viewer frame in one batch, culled and projected."""
        tris, starts = self._tris, self._tstart
        rv = scene.viewer_rotation
        rot = rv.T @ scene.rotations
        trans = (scene.positions - scene.viewer_position) @ rv
        v = np.einsum("nij,nj->ni", rot[self._vobj], self._vloc) + trans[self._vobj]
        eye_local = -np.einsum("nji,nj->ni", rot, trans)
        facing = (self._tn @ eye_local.T)[self._tidx, self._tobj] > self._td
        front = v[:, 0] >= NEAR_M
        projected = project_fixed(v)
        tri_front = front[tris[:, 0]] & front[tris[:, 1]] & front[tris[:, 2]]
        draw = facing & tri_front
        vdraw = np.zeros(len(v), bool)
        vdraw[tris[draw].ravel()] = True
        in_grid = (front & (projected[:, 0] >= GRID_LO) & (projected[:, 0] <= GRID_HI_COL)
                   & (projected[:, 1] >= GRID_LO) & (projected[:, 1] <= GRID_HI_ROW))
        tri_in = in_grid[tris[:, 0]] & in_grid[tris[:, 1]] & in_grid[tris[:, 2]]
        return SimpleNamespace(
            rot=rot, trans=trans, v=v, facing=facing, front=front, projected=projected,
            tri_front=tri_front, draw=draw, vdraw=vdraw,
            straddle=np.logical_or.reduceat(facing & ~tri_front, starts),
            all_in=np.logical_and.reduceat(~facing | tri_in, starts))

    def _polygons(self, k, p):
        """(polygons to fill, the rect to fill them in) of object k, or None."""
        tris, v, projected, facing, tri_front = self._tris, p.v, p.projected, p.facing, p.tri_front
        s, e = self._tslice[k]
        vs, ve = self._vslice[k]
        convex, parts = self._meshes[k].convex, self._parts[k]
        if convex:
            pts = projected[vs:ve][p.vdraw[vs:ve]]
        elif parts is not None:
            cull = Culling(v[vs:ve], self._meshes[k].triangles, facing[s:e], p.front[vs:ve],
                           projected[vs:ve], tri_front[s:e], None, not p.straddle[k])
            hulls = parts_hulls(parts, parts_active(parts, facing[s:e]), cull)
            pts = np.vstack(hulls) if hulls else np.zeros((0, 1, 2), np.int32)
        else:
            polys = projected[tris[s:e][p.draw[s:e]]]
            pts = polys.reshape(-1, 2)
        extra = (clipped_polygons(v, tris[s:e][facing[s:e] & ~tri_front[s:e]])
                 if p.straddle[k] and parts is None else [])
        if extra:
            pts = np.vstack([pts] + extra)
        if len(pts) < 3:
            return None
        hull = cv2.convexHull(pts) if parts is None else pts
        fills = [hull] if convex else hulls if parts is not None else list(polys) + extra
        return fills, cv2.boundingRect(hull)

    def _raster_pixels(self, p):
        """(rows, cols, object, pixels per object, objects) of all AoI objects' pixels, or None."""
        buf = self._mask
        rs, cs, ks, r0s, c0s, lens = [], [], [], [], [], []
        for k in self._raster:
            polygons = self._polygons(k, p)
            if polygons is None:
                continue
            fills, (x, y, bw, bh) = polygons
            c0, r0 = max(x >> SUBPIXEL_BITS, 0), max(y >> SUBPIXEL_BITS, 0)
            c1 = min(((x + bw) >> SUBPIXEL_BITS) + 2, WIDTH)
            r1 = min(((y + bh) >> SUBPIXEL_BITS) + 2, HEIGHT)
            if c0 >= c1 or r0 >= r1:
                continue
            for poly in fills:
                cv2.fillConvexPoly(buf, poly, 1, cv2.LINE_8, SUBPIXEL_BITS)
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
        return rows, cols, oid, lens, ks

    def _depths(self, p, rays, oid, lens, ks, nv, off):
        """Each pixel's entry distance into its own object (inf: the ray misses it)."""
        tris, v, facing = self._tris, p.v, p.facing
        depth = np.full(len(rays), np.inf)
        for k, e, ln in zip(ks, np.cumsum(lens).tolist(), lens):
            if self._meshes[k].convex:
                n_planes = len(self._meshes[k].plane_offsets)
                den = nv[k, :n_planes] @ rays[e - ln:e].T
                depth[e - ln:e] = convex_entry(den, den < 0, den > 0, off[k, :n_planes])[0]
        for k in self._raster_mesh:
            sel = oid == k
            s, e = self._tslice[k]
            t = tris[s:e][facing[s:e]]
            depth[sel] = triangle_entry(rays[sel], v[t[:, 0]], v[t[:, 1]], v[t[:, 2]])
        for k in self._raster_parts:
            sel = oid == k
            s, e = self._tslice[k]
            parts = self._parts[k]
            nvk = np.einsum("ij,pj->pi", p.rot[k], parts.normals)
            offk = parts.offsets + np.einsum("pi,i->p", nvk, p.trans[k])
            den = nvk @ rays[sel].T
            depth[sel] = parts_entry(den, den < 0, den > 0, offk, parts,
                                     parts_active(parts, facing[s:e]))
        return depth

    def _static_visible(self, p, rays, oid, depth, hit, nv, off):
        """Hit pixels not hidden by the static scenery."""
        tris, v, facing = self._tris, p.v, p.facing
        vis = hit.copy()
        if not self._static:
            return vis
        cleared = np.zeros(len(self._meshes), bool)
        if not self._static_mesh:
            cleared[:] = True
            for k in self._static_convex:
                outer = off[k] < 0
                side = v @ nv[k][outer].T >= off[k][outer] - 1e-9
                cleared &= np.logical_and.reduceat(side, self._vstart, axis=0).any(1)
        idx = np.flatnonzero(hit & ~cleared[oid])
        if len(idx):
            for k in self._static_convex:
                vis[idx] &= depth[idx] < slab_entry(rays[idx], nv[k], off[k])
            for k in self._static_mesh:
                s, e = self._tslice[k]
                t = tris[s:e][facing[s:e]]
                vis[idx] &= depth[idx] < triangle_entry(rays[idx], v[t[:, 0]], v[t[:, 1]],
                                                        v[t[:, 2]])
        return vis

    def _visible_pixels(self, scene):
        """(rows, cols, object, visible, hit, in_view) of the AoI objects' pixels, or None."""
        p = self._pose(scene)
        raster = self._raster_pixels(p)
        if raster is None:
            return None
        rows, cols, oid, lens, ks = raster
        flat = rows * WIDTH + cols
        rays = self._grid.pixel_dirs[flat]
        nv = np.einsum("oij,opj->opi", p.rot, self._pn)
        off = self._po + np.einsum("opi,oi->op", nv, p.trans)
        depth = self._depths(p, rays, oid, lens, ks, nv, off)
        hit = np.isfinite(depth)
        vis = self._static_visible(p, rays, oid, depth, hit, nv, off)
        # AoI objects among themselves: a depth buffer of the visible writers
        idx = np.flatnonzero(hit & (np.bincount(flat[hit], minlength=HEIGHT * WIDTH)[flat] >= 2))
        if len(idx):
            zbuf = self._zbuf
            zbuf.fill(np.inf)
            w = idx[vis[idx] & self._writes_depth[oid[idx]]]
            np.minimum.at(zbuf, flat[w], depth[w])
            vis[idx] &= depth[idx] <= zbuf[flat[idx]]
        in_view = np.ones(len(scene.objects))
        for k in np.flatnonzero(~p.all_in):
            s, e = self._tslice[k]
            tr = self._tris[s:e][p.facing[s:e]]
            if len(tr) == 0:
                in_view[k] = 0.0
                continue
            v = p.v
            total = solid_angle(v[tr[:, 0]], v[tr[:, 1]], v[tr[:, 2]]).sum()
            own_sr = self._grid.row_solid_angle[rows[oid == k]] @ hit[oid == k]
            in_view[k] = min(1.0, own_sr / total) if total > 0 else 0.0
        return rows, cols, oid, vis, hit, in_view
