"""The gaze density on the view grid and its integral over each object's visible pixels (eq. 1).

The gaze is a 2-D normal density centred on the gaze direction, sigma = 2 deg ("in
accordance with the size of the human fovea"). It is separable on the grid (the
outer product of an azimuth and an elevation profile); each profile is the exact
integral over the pixel (erf), not a point sample, since sigma is only two pixels.
The azimuth profile is widened by 1/cos(el_gaze) so that the density is isotropic
on the sphere, not on the map (a no-op straight ahead, 6 % at 20 deg).
"""
import math
from typing import List, Tuple

import numpy as np
from scipy.special import erf

from .grid import RES_DEG, view_grid
from .object_view import ObjectView

DEFAULT_SIGMA_DEG = 2.0          # paper §3.3


def gaussian_profiles(az_deg: float, el_deg: float,
                      sigma_deg: float) -> Tuple[np.ndarray, np.ndarray]:
    """Pixel-averaged peak-normalised Gaussian along columns and rows (outer product = heatmap)."""
    g = view_grid()
    s_az = sigma_deg / max(math.cos(math.radians(el_deg)), 0.05)
    # edges run from +90 (left) / +45 (top) down, so erf falls along them
    ea = erf((g.az_edges - az_deg) * (1.0 / (math.sqrt(2.0) * s_az)))
    ee = erf((g.el_edges - el_deg) * (1.0 / (math.sqrt(2.0) * sigma_deg)))
    return ((ea[:-1] - ea[1:]) * (math.sqrt(math.pi / 2.0) * s_az / RES_DEG),
            (ee[:-1] - ee[1:]) * (math.sqrt(math.pi / 2.0) * sigma_deg / RES_DEG))


def heatmap(az_deg: float, el_deg: float, sigma_deg: float = DEFAULT_SIGMA_DEG) -> np.ndarray:
    """The gaze density on the 180 x 90 grid, peak-normalised (for figures and tests)."""
    gaz, gel = gaussian_profiles(az_deg, el_deg, sigma_deg)
    return np.outer(gel, gaz)


class PixelConcat:
    """The drawn objects' pixels (rows, cols, visible solid angle, object index) end to end, for
    one np.bincount over them all.

    The objects may lie in any order (a bin's sum runs over its own pixels in their
    order, whatever lies between), so those whose pixels or weights change go last and
    only the tail from the first changed object on is rewritten, in place, in buffers
    with spare room.
    """

    __slots__ = ("keys", "raster_of", "weights_of", "pos", "order", "start", "total", "rows",
                 "cols", "weights", "obj", "filled")

    def __init__(self, drawn: List[Tuple[int, ObjectView]], visible_sr: np.ndarray):
        """drawn: [(object index, object_view.ObjectView)]; visible_sr: their pixel weights."""
        n = sum(view.n for _, view in drawn)
        cap = max(2 * n, 1024)
        self.rows, self.cols = np.empty(cap, np.intp), np.empty(cap, np.intp)
        self.weights, self.obj = np.empty(cap), np.empty(cap, np.intp)
        self.keys = [k for k, _ in drawn]
        self.raster_of, self.weights_of = [None] * len(drawn), [None] * len(drawn)
        self.pos, self.order, self.start, self.total = [0] * len(drawn), [], [], 0
        self._write(0, range(len(drawn)), drawn, visible_sr)

    def _write(self, p, items, drawn, visible_sr):
        """The objects drawn[i] for i in items, from position p of the order on."""
        o = self.start[p] if p < len(self.start) else self.total
        del self.order[p:], self.start[p:]
        for i in items:
            k, view = drawn[i]
            raster, w = view.raster, visible_sr[i]
            e = o + raster.n
            self.rows[o:e] = raster.rows
            self.cols[o:e] = raster.cols
            self.weights[o:e] = w
            self.obj[o:e] = k
            self.raster_of[i], self.weights_of[i] = raster, w
            self.pos[i] = len(self.order)
            self.order.append(i)
            self.start.append(o)
            o = e
        self.total = o
        # the filled part of each buffer, as integrate reads them every sample
        self.filled = (self.weights[:o], self.rows[:o], self.cols[:o], self.obj[:o])

    def update(self, drawn: list, visible_sr: list) -> bool:
        """Take this sample's objects (False: not the same objects, or no room: build anew)."""
        if len(drawn) != len(self.keys) or any(k != q for (k, _), q in zip(drawn, self.keys)):
            return False
        before = zip(drawn, visible_sr, self.raster_of, self.weights_of)
        changed = [i for i, ((_, view), w, r, u) in enumerate(before)
                   if view.raster is not r or w is not u]
        if not changed:
            return True
        p = min([self.pos[i] for i in changed])
        tail = [i for i in self.order[p:] if i not in changed] + changed
        if self.start[p] + sum([drawn[i][1].n for i in tail]) > len(self.rows):
            return False
        self._write(p, tail, drawn, visible_sr)
        return True

    def integrate(self, gaz: np.ndarray, gel: np.ndarray, n_obj: int) -> list:
        """Per object index: the sum of visible solid angle x gaze density over its pixels."""
        weights, rows, cols, obj = self.filled
        return np.bincount(obj, weights * gel[rows] * gaz[cols], n_obj).tolist()
