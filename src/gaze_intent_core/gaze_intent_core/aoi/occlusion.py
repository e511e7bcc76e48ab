"""Occlusion in the AoI analysis: which of an object's hit pixels are the nearest thing seen.

- Static scenery (the table, KIND_STATIC) is never rasterised: it has no AoI and
  only hides what lies behind it. An object is cleared of all convex static bodies
  when, for each body, all the object's vertices lie on the eye's side of one of the
  body's face planes (the table top, for everything standing on the table); otherwise
  each hit pixel's depth is compared with the static bodies' along the same ray.
- AoI objects among themselves: where two objects' pixels coincide, the nearer one
  hides the other, as a depth buffer of the nearest visible writer per pixel would
  (an invisible place target is tested but hides nothing).

The views are object_view.ObjectView; their depth and hit arrays are per pixel of their raster.
"""
from typing import TYPE_CHECKING, List, Optional, Tuple

import numpy as np

from .rays import slab_entry, triangle_entry

if TYPE_CHECKING:                 # object_view imports this module
    from .object_view import ObjectView


def _cleared_of_statics(view, statics):
    """Whether every static body is convex and has a face plane with all of view's vertices on
    the eye's side."""
    for st in statics:
        if not st.geom.convex:
            return False
    for st in statics:
        normals_t, offsets = st.outer_planes()
        if not np.logical_or.reduce(np.logical_and.reduce(view.v @ normals_t >= offsets, axis=0)):
            return False
    return True


def visible_past_statics(view: "ObjectView", statics: List["ObjectView"], static_key: tuple,
                         prev: Optional["ObjectView"]) -> Tuple[np.ndarray, Optional[tuple]]:
    """(visible, static_entry): view's hit pixels whose ray hits it before any static body, and
    the convex static bodies' entry distances along all its rays (None if not needed), keyed
    by (static_key, rays): taken over from `prev`, view's previous pose, for the same rays.
    `visible` is view.hit itself when nothing can be hidden."""
    vis = view.hit
    if not statics or _cleared_of_statics(view, statics):
        return vis, None
    idx = view.hit.nonzero()[0]
    if not len(idx):
        return vis, None
    vis = vis.copy()
    rays = view.raster.rays
    entry = prev.static_entry if prev is not None else None
    if entry is None or entry[0] != static_key or entry[1] is not rays:
        entry = (static_key, rays, [slab_entry(rays, st.plane_normals, st.plane_offsets)
                                    if st.geom.convex else None for st in statics])
    depth = view.depth
    for static_depth in entry[2]:
        if static_depth is not None:
            vis &= depth < static_depth  # (inf, a missed ray, is never nearer)
    rays, depth = rays[idx], depth[idx]
    for st in statics:
        if not st.geom.convex:
            t = st.geom.tris[st.facing]
            vis[idx] &= depth < triangle_entry(rays, st.v[t[:, 0]], st.v[t[:, 1]], st.v[t[:, 2]])
    return vis, entry


def pair_depth_test(a: "ObjectView", b: "ObjectView", a_writes: bool,
                    b_writes: bool) -> Tuple[Optional[np.ndarray], Optional[np.ndarray]]:
    """(pixels of a hidden by b, of b hidden by a) as index arrays into each one's pixels, or None.

    A pixel is hidden when it is visible (vis_static) and a visible pixel of an object
    that writes the depth buffer (visible = true) lies nearer at the same pixel.
    """
    fa, fb = a.raster.flat, b.raster.flat        # each ascending (row-major raster)
    pos = fa.searchsorted(fb)
    jb = (fa.take(pos, mode="clip") == fb).nonzero()[0]
    if not len(jb):
        return None, None
    ia = pos[jb]
    da, db = a.depth[ia], b.depth[jb]
    both = a.vis_static[ia] & b.vis_static[jb]
    ha = ia[both & (db < da)] if b_writes else ia[:0]
    hb = jb[both & (da < db)] if a_writes else jb[:0]
    return (ha if len(ha) else None), (hb if len(hb) else None)


def occlude_each_other(drawn: List[Tuple[int, "ObjectView"]], writes: np.ndarray, previous: dict,
                       visible_sr: list, visible_area: list) -> dict:
    """The depth test among AoI objects `drawn` [(object index, view)], pair by pair of objects
    whose pixel boxes overlap. Replaces visible_sr[i] / visible_area[i] of the objects that lose
    pixels; returns the results to pass as `previous` next sample.

    `previous` holds the last sample's results: a pair of unchanged views keeps its
    result, and an object whose hidden pixels come from the same results keeps its sums.
    """
    n = len(drawn)
    new = {}
    hidden = [None] * n
    boxes = [view.raster.box for _, view in drawn]
    for i in range(n):
        r0, r1, c0, c1 = boxes[i]
        for j in range(i + 1, n):        # (inline: this runs for every pair, every sample)
            bj = boxes[j]
            if not (r0 <= bj[1] and bj[0] <= r1 and c0 <= bj[3] and bj[2] <= c1):
                continue                 # no pixel in common
            ki, a = drawn[i]
            kj, b = drawn[j]
            wa, wb = writes[ki], writes[kj]
            if not (wa or wb):
                continue
            key = (a, b)
            res = previous.get(key)
            if res is None:
                res = pair_depth_test(a, b, wa, wb)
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
        view = drawn[i][1]
        key = (view,) + tuple(map(id, hs))   # the same result arrays (kept alive in new)
        res = previous.get(key)
        if res is None:
            vis = view.vis_static.copy()
            for h in hs:
                vis[h] = False
            s = view.raster.pixel_sr * vis
            res = (s, float(np.bincount(view.raster.bins, s, 1)[0]))
        new[key] = res
        visible_sr[i], visible_area[i] = res
    return new
