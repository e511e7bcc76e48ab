"""AoI analysis of one gaze sample (paper §3.3, Fig. 3, eq. 1). ROS-free (numpy, cv2).

What the paper does, and where it is done:

- Field of view: a hemispherical heatmap at 1 deg, 180 x 90 px about the viewer's +x
  (grid.py).
- Gaze: a 2-D normal density centred on the gaze direction, sigma = 2 deg, integrated
  exactly over each pixel (integration.py).
- Objects: triangle meshes (mesh.py) moved into the viewer frame (object_view.py).
  Only triangles facing the viewer count; their projections are rasterised with cv2
  (raster.py), which proposes pixels; the ray through a pixel centre decides whether
  it is the object's, and its entry distance is the pixel's depth (rays.py): the
  entry into a convex mesh (boxes, prisms) from its face planes, the smallest entry
  over the parts of a union of closed convex bodies (mesh.convex_parts: the gripper's
  four boxes), or the nearest facing triangle of any other mesh.
- Occlusion (occlusion.py): static scenery (the table, KIND_STATIC) occludes and has
  no AoI; objects with visible = false (a place position without its disk) get an
  AoI value for a place target but do not occlude; AoI objects hide each other where
  their pixels coincide.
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

The analyzer keeps each object's view (object_view.ObjectView) until its pose
changes: a sample redoes the objects that moved, the depth test among AoI objects
whose pixels may overlap, and the integration of the new gaze (bench/bench_aoi.py).
"""
# annotations stay unevaluated: _likelihoods defines its make_view once per sample
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Sequence, Tuple

import numpy as np

from .grid import HEIGHT, WIDTH, GridContext  # noqa: F401  (the heatmap's size, for callers)
from .integration import DEFAULT_SIGMA_DEG, PixelConcat, gaussian_profiles, heatmap  # noqa: F401
from .mesh import DEFAULT_SIDES
from .object_geometry import GeometryCache
from .object_view import ObjectView
from .occlusion import occlude_each_other
from .scene import AOI_KINDS, KIND_PLACE_TARGET, KIND_STATIC, AoiInputError, ObjectDesc, SceneDesc

ROLE_NONE, ROLE_RASTER, ROLE_STATIC = 0, 1, 2


def _clip01(x: np.ndarray) -> np.ndarray:
    """np.clip(x, 0.0, 1.0) from two ufunc calls, byte for byte (NaN and signed zeros included):
    on a handful of AoIs np.clip's Python layer costs more than the arithmetic."""
    return np.minimum(1.0, np.maximum(0.0, x))


@dataclass
class AoiResult:
    """The AoI feature vector of one gaze sample, in the scene's AoI order."""

    names: Tuple[str, ...]           # "a0".., "b0".., "R"
    object_names: Tuple[str, ...]
    kinds: Tuple[int, ...]
    indices: Tuple[int, ...]
    likelihoods: np.ndarray          # (n_aoi,) in [0, 1], see module docstring
    visible_fraction: np.ndarray     # (n_aoi,) in [0, 1]
    azimuth: float                   # of the gaze, rad
    elevation: float


def object_roles(objs: Sequence[ObjectDesc]) -> list:
    """ROLE_RASTER: AoI objects on the screen, and place targets even when not drawn;
    ROLE_STATIC: visible static scenery (occludes only); ROLE_NONE: neither."""
    return [ROLE_RASTER if o.kind in AOI_KINDS and (o.visible or o.kind == KIND_PLACE_TARGET)
            else ROLE_STATIC if o.kind == KIND_STATIC and o.visible else ROLE_NONE for o in objs]


class SceneLayout:
    """One scene geometry (SceneDesc.geometry_key): each object's role and its ObjectView at
    its last pose. Views of objects whose geometry is unchanged come over from the previous
    layout (a new gripper mesh does not redo the cylinders)."""

    def __init__(self, scene: SceneDesc, old: Optional["SceneLayout"] = None):
        objs = scene.objects
        n = len(objs)
        self.gkeys = scene.geometry_key
        self.role = object_roles(objs)
        self.raster = [k for k in range(n) if self.role[k] == ROLE_RASTER]
        self.static = [k for k in range(n) if self.role[k] == ROLE_STATIC]
        self.writes = np.array([o.visible for o in objs], bool)   # writes the depth buffer
        self.views = [None] * n
        self.rot = np.full((n, 3, 3), np.nan)  # NaN: no view yet, built on the first sample
        self.trans = np.full((n, 3), np.nan)
        self.concat = self.statics = self.static_key = None
        self.pair_tests = {}                   # occlusion.occlude_each_other's last results
        if old is not None:
            prev = {o.name: i for i, o in enumerate(old.objects)}
            for k, o in enumerate(objs):
                i = prev.get(o.name)
                if (i is not None and old.views[i] is not None and old.role[i] == self.role[k]
                        and old.gkeys[i] == self.gkeys[k]):
                    self.views[k] = old.views[i]
                    self.rot[k], self.trans[k] = old.rot[i], old.trans[i]
        self.objects = objs

    def retarget(self, scene: SceneDesc) -> bool:
        """Take a new geometry of the same objects in place (same names, order and roles):
        only the objects whose geometry changed lose their view. False if not possible."""
        objs, old = scene.objects, self.objects
        new, keys = scene.geometry_key, self.gkeys
        if len(objs) != len(old):
            return False
        changed = [k for k, (a, b) in enumerate(zip(new, keys)) if a is not b and a != b]
        for k in changed:        # the others kept name, kind and visibility (in the key)
            if objs[k].name != old[k].name or object_roles((objs[k],)) != [self.role[k]]:
                return False
        for k in changed:
            self.views[k] = None
            self.rot[k] = np.nan  # rows of the last sample's arrays: no view holds them now
            self.trans[k] = np.nan
            self.writes[k] = objs[k].visible
        self.gkeys, self.objects = new, objs
        self.pair_tests = {}
        return True

    def move(self, rot: np.ndarray, trans: np.ndarray,
             make_view: Callable[[int, Optional[ObjectView]], ObjectView]) -> dict:
        """Replace the views of the objects whose viewer-frame pose changed: make_view(k, prev).
        Returns {object index: its previous view} of those replaced."""
        n_obj = len(rot)
        moved = (np.logical_or.reduce((rot != self.rot).reshape(n_obj, 9), axis=1)
                 | np.logical_or.reduce(trans != self.trans, axis=1)).nonzero()[0]
        prevs = {}
        if len(moved):
            for k in moved.tolist():
                if self.role[k]:
                    prevs[k] = prev = self.views[k]
                    self.views[k] = make_view(k, prev)
            self.rot, self.trans = rot, trans
        if self.statics is None or any(self.role[k] == ROLE_STATIC for k in prevs):
            self.statics = [self.views[k] for k in self.static]
            self.static_key = tuple(view.serial for view in self.statics)
        return prevs


class AoiAnalyzer:
    """The §3.3 AoI analysis. `analyze(gaze_dir, scene)` is a pure function of its
    arguments; the analyzer only keeps per-object geometry (keyed by
    SceneDesc.geometry_key) and each object's view at its last pose, so a new pose
    redoes only what moved and a new scene geometry rebuilds transparently.
    """

    def __init__(self, sigma_deg: float = DEFAULT_SIGMA_DEG, sides: int = DEFAULT_SIDES):
        if not (np.isfinite(sigma_deg) and sigma_deg > 0):
            raise AoiInputError("sigma_deg must be finite and > 0, got %r" % (sigma_deg,))
        self.sigma_deg = float(sigma_deg)
        self.sides = int(sides)
        self._geoms = GeometryCache(self.sides)
        self._layout = None              # SceneLayout of the last scene geometry
        self._ctx = GridContext.create()

    def analyze(self, gaze_dir: Sequence[float], scene: SceneDesc) -> AoiResult:
        """`AoI` likelihoods of one gaze direction (viewer frame, any length > 0)."""
        if (type(gaze_dir) is tuple and len(gaze_dir) == 3
                and all(type(c) is float for c in gaze_dir)):
            x, y, z = gaze_dir
        else:
            x, y, z = (float(c) for c in np.asarray(gaze_dir, float).reshape(3))
        n = math.sqrt(x * x + y * y + z * z)
        if not math.isfinite(n) or n < 1e-9:
            raise AoiInputError("gaze direction %s is not a finite non-zero vector" % ([x, y, z],))
        az, el = math.atan2(y, x), math.atan2(z, math.hypot(x, y))
        with np.errstate(divide="ignore", invalid="ignore"):
            lik_o, frac_o = self._likelihoods(scene, az, el)
        order = scene.aoi_order
        # both rows in AoI order in one array: a handful of numbers, so the numpy calls are
        # the cost
        both = _clip01(np.array(([lik_o[k] for k in order], [frac_o[k] for k in order])))
        return AoiResult(scene.aoi_names, scene.aoi_object_names, scene.aoi_kinds,
                         scene.aoi_indices, both[0], both[1], az, el)

    def _layout_of(self, scene) -> SceneLayout:
        """The layout of the scene's geometry: the last one, retargeted or built anew."""
        lay = self._layout
        key = scene.geometry_key
        if lay is None or (lay.gkeys is not key and lay.gkeys != key):
            if lay is None or not lay.retarget(scene):
                lay = self._layout = SceneLayout(scene, lay)
        return lay

    def _likelihoods(self, scene, az, el):
        """(likelihood, visible fraction) per scene object (lists, not yet in AoI order)."""
        objs = scene.objects
        n_obj = len(objs)
        lik_o, frac_o = [0.0] * n_obj, [0.0] * n_obj
        if not objs:
            return lik_o, frac_o
        lay = self._layout_of(scene)
        # the viewer-frame pose of every object: x_viewer = Rv^T Ro x + Rv^T (po - pv)
        rv = scene.viewer_rotation
        rot = rv.T @ scene.rotations
        trans = (scene.positions - scene.viewer_position) @ rv

        def make_view(k: int, prev: Optional[ObjectView]) -> ObjectView:
            """Object k's view at this sample's pose."""
            geom = self._geoms.get(lay.gkeys[k], objs[k])
            return ObjectView(geom, rot[k], trans[k], self._ctx, lay.role[k] == ROLE_RASTER, prev)

        try:
            prevs = lay.move(rot, trans, make_view)
        except Exception:
            self._layout = None                # views and poses would disagree
            raise
        drawn = []                             # (object index, view) of the objects with pixels
        for k in lay.raster:
            view = lay.views[k]
            if view.n:
                if view.static_key != lay.static_key:
                    view.occlude_static(lay.statics, lay.static_key, prevs.get(k))
                drawn.append((k, view))
        if not drawn:
            return lik_o, frac_o
        visible_sr = [view.visible_sr for _, view in drawn]
        area = [view.visible_area for _, view in drawn]
        if len(drawn) > 1:
            lay.pair_tests = occlude_each_other(drawn, lay.writes, lay.pair_tests, visible_sr,
                                                area)
        gaz, gel = gaussian_profiles(math.degrees(az), math.degrees(el), self.sigma_deg)
        concat = lay.concat
        if concat is None or not concat.update(drawn, visible_sr):
            concat = lay.concat = PixelConcat(drawn, visible_sr)
        num = concat.integrate(gaz, gel, n_obj)
        for (k, view), a in zip(drawn, area):
            if a > 0:
                lik_o[k] = num[k] / a
                frac_o[k] = a / view.hit_area * view.in_view
        return lik_o, frac_o


def compute_aoi(gaze_dir: Sequence[float], scene: SceneDesc, sigma_deg: float = DEFAULT_SIGMA_DEG,
                sides: int = DEFAULT_SIDES) -> AoiResult:
    """`AoI` likelihoods of a gaze direction, building the geometry anew (one-shot convenience)."""
    return AoiAnalyzer(sigma_deg, sides).analyze(gaze_dir, scene)
