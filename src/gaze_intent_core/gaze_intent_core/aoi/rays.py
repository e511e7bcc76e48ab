"""Ray and depth tests of the AoI analysis: where the ray through a pixel centre enters a body.

All rays start at the eye (the viewer-frame origin). Convex bodies are given by
their face planes n . x = offset (outward unit n): a ray enters at the largest
plane distance among the planes it runs against and leaves at the smallest among
those it runs along. Other meshes are hit triangle by triangle (Moeller-Trumbore).
Distances are inf where a ray misses. Callers hold np.errstate(divide="ignore",
invalid="ignore"): rays parallel to a plane divide by zero, which the comparisons
then treat correctly.

The reductions are the ufuncs' own (np.minimum.reduce, ...), which ndarray.min and
friends call through a Python layer; they run per sample on small arrays.
"""
from typing import TYPE_CHECKING, Optional, Tuple

import numpy as np

if TYPE_CHECKING:                 # mesh.py imports cross from here
    from .mesh import ConvexParts

_HIT_TOL = 1 + 1e-9              # a ray grazing an edge (entry == exit up to rounding) still hits


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.cross of (..., 3) arrays: the same arithmetic without its axis handling."""
    out = np.empty(a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    np.multiply(a1, b2, out=out[..., 0])
    out[..., 0] -= a2 * b1
    np.multiply(a2, b0, out=out[..., 1])
    out[..., 1] -= a0 * b2
    np.multiply(a0, b1, out=out[..., 2])
    out[..., 2] -= a1 * b0
    return out


def solid_angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Solid angle (sr) of triangles (k,3) each seen from the origin (Van Oosterom & Strackee)."""
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.abs(np.einsum("ij,ij->i", a, cross(b, c)))
    den = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", a, c) * lb
           + np.einsum("ij,ij->i", b, c) * la)
    return 2.0 * np.arctan2(num, den)


def slab_entry(rays: np.ndarray, normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Entry distance of rays (N,3) into one convex body with planes normals (P,3), offsets (P,).

    Zero-padded planes (n = 0) never bind.
    """
    den = rays @ normals.T
    t = offsets / den
    enter = np.maximum.reduce(np.where(den < 0, t, -np.inf), axis=1)
    leave = np.minimum.reduce(np.where(den > 0, t, np.inf), axis=1)
    hit = (enter <= leave * _HIT_TOL) & (leave > 0)
    return np.where(hit, np.maximum(enter, 0.0), np.inf)


def convex_entry(plane_dot_ray: np.ndarray, entering: np.ndarray, leaving: np.ndarray,
                 offsets: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(depth, hit) of rays in one convex body, slab_entry's arithmetic with the planes along the
    first axis: plane_dot_ray (P, N) normals . rays, entering / leaving its signs (< 0 / > 0),
    offsets (P,).

    The reductions run over the selected planes only: the maxima / minima of
    np.where(entering, t, -inf) / np.where(leaving, t, inf), but for the sign of a zero,
    which no comparison sees.
    """
    t = offsets[:, None] / plane_dot_ray
    enter = np.maximum.reduce(t, axis=0, where=entering, initial=-np.inf)
    leave = np.minimum.reduce(t, axis=0, where=leaving, initial=np.inf)
    hit = (enter <= leave * _HIT_TOL) & (leave > 0)
    return np.where(hit, np.maximum(enter, 0.0), np.inf), hit


def parts_active(parts: "ConvexParts", facing: np.ndarray) -> Optional[np.ndarray]:
    """Parts of a mesh.ConvexParts with a facing triangle (None: all). A closed convex part has
    none only when the eye is inside it (or on it); its triangles then hide nothing, as in the
    per-triangle test."""
    act = np.logical_or.reduceat(facing[parts.tri_order], parts.tri_start)
    return None if np.logical_and.reduce(act) else act


def parts_entry(plane_dot_ray: np.ndarray, entering: np.ndarray, leaving: np.ndarray,
                offsets: np.ndarray, parts: "ConvexParts",
                active: Optional[np.ndarray]) -> np.ndarray:
    """Union of convex parts (mesh.ConvexParts): per ray the smallest entry distance over the
    parts it hits (inf: none), each part's as in convex_entry. plane_dot_ray (Q*P, N), entering /
    leaving its signs, offsets (Q*P,), active: parts_active.

    The planes lie along the first axis so that the reductions run over it with the rays
    contiguous (5x faster than along the last).
    """
    q, p, n = parts.n_parts, parts.n_planes, plane_dot_ray.shape[1]
    t = (offsets[:, None] / plane_dot_ray).reshape(q, p, n)
    enter = np.maximum.reduce(t, axis=1, where=entering.reshape(q, p, n), initial=-np.inf)
    leave = np.minimum.reduce(t, axis=1, where=leaving.reshape(q, p, n), initial=np.inf)
    hit = (enter <= leave * _HIT_TOL) & (leave > 0)
    if active is not None:
        hit &= active[:, None]
    return np.minimum.reduce(np.maximum(enter, 0.0), axis=0, where=hit, initial=np.inf)


def triangle_entry(rays: np.ndarray, v0: np.ndarray, v1: np.ndarray, v2: np.ndarray) -> np.ndarray:
    """Nearest hit distance of rays (N,3) with triangles (T,3) each (Moeller-Trumbore)."""
    e1, e2 = v1 - v0, v2 - v0
    m0 = -v0
    pv = cross(rays[:, None, :], e2[None])                   # (N, T, 3)
    inv = 1.0 / np.einsum("ntk,tk->nt", pv, e1)
    u = np.einsum("ntk,tk->nt", pv, m0) * inv
    q = cross(m0, e1)                                         # (T, 3), the same for every ray
    w = (rays @ q.T) * inv
    t = np.einsum("tk,tk->t", e2, q)[None] * inv
    ok = (u >= 0) & (w >= 0) & (u + w <= 1) & (t > 0) & np.isfinite(t)
    if not t.shape[1]:
        return np.full(len(rays), np.inf)
    return np.minimum.reduce(np.where(ok, t, np.inf), axis=1)
