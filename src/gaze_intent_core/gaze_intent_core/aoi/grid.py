"""The view grid of the AoI analysis (paper §3.3): the 180 x 90 px hemispherical heatmap.

Azimuth -90..90 and elevation -45..45 deg about the viewer's +x at 1 deg per pixel
(azimuth = atan2(y, x), positive to the left; elevation = asin(z)). Row 0 is the top
(el 44.5 deg), column 0 the far left (az 89.5 deg), so that the heatmap reads like the
operator's view. Vertices are projected onto it in cv2's fixed point (SUBPIXEL_BITS),
which is what the rasteriser consumes.
"""
from dataclasses import dataclass

import numpy as np

WIDTH, HEIGHT = 180, 90          # px at RES_DEG: the paper's 180 x 90 hemispherical heatmap
RES_DEG = 1.0
SUBPIXEL_BITS = 4                # cv2 fixed-point bits: 1/16 px vertex precision
SUBPIXEL_SCALE = float(1 << SUBPIXEL_BITS)
# the fixed-point extent of the pixel centres' grid, half a pixel beyond the outer centres
GRID_LO = -0.5 * SUBPIXEL_SCALE
GRID_HI_COL = (WIDTH - 0.5) * SUBPIXEL_SCALE
GRID_HI_ROW = (HEIGHT - 0.5) * SUBPIXEL_SCALE
_RAD_TO_FIXED = SUBPIXEL_SCALE * 180.0 / np.pi / RES_DEG
_FIXED_ORIGIN = np.array(((90.0 - 0.5 * RES_DEG) / RES_DEG * SUBPIXEL_SCALE,
                          (45.0 - 0.5 * RES_DEG) / RES_DEG * SUBPIXEL_SCALE))


class ViewGrid:
    """Heatmap geometry: bin edges (degrees), pixel ray directions, pixel solid angles."""

    def __init__(self):
        # column c spans azimuths [edge c+1, edge c]; the edges run from the left / top down
        self.az_edges = 90.0 - RES_DEG * np.arange(WIDTH + 1)
        self.el_edges = 45.0 - RES_DEG * np.arange(HEIGHT + 1)
        az = np.radians(0.5 * (self.az_edges[:-1] + self.az_edges[1:]))
        el = np.radians(0.5 * (self.el_edges[:-1] + self.el_edges[1:]))
        ce = np.cos(el)[:, None]
        self.dirs = np.stack([ce * np.cos(az)[None, :], ce * np.sin(az)[None, :],
                              np.broadcast_to(np.sin(el)[:, None], (HEIGHT, WIDTH))], -1)
        self.pixel_dirs = self.dirs.reshape(-1, 3)  # unit ray through each pixel centre, row-major
        # exact solid angle of a pixel of each row: d_az * (sin el_top - sin el_bottom), steradians
        self.row_solid_angle = np.radians(RES_DEG) * -np.diff(np.sin(np.radians(self.el_edges)))


_VIEW_GRID = None


def view_grid() -> ViewGrid:
    """The one ViewGrid (read-only by convention), built on first use."""
    global _VIEW_GRID
    if _VIEW_GRID is None:
        _VIEW_GRID = ViewGrid()
    return _VIEW_GRID


@dataclass(frozen=True)
class GridContext:
    """What the rasterisation of one analyzer needs of the grid: the pixels' rays and solid
    angles, and a scratch mask the size of the heatmap (one per analyzer: it is written)."""

    pixel_dirs: np.ndarray           # (HEIGHT * WIDTH, 3)
    row_solid_angle: np.ndarray      # (HEIGHT,) sr
    mask: np.ndarray                 # (HEIGHT, WIDTH) uint8, all zero between uses

    @classmethod
    def create(cls) -> "GridContext":
        """A context on the shared ViewGrid with a fresh mask."""
        g = view_grid()
        return cls(g.pixel_dirs, g.row_solid_angle, np.zeros((HEIGHT, WIDTH), np.uint8))


def project_fixed(v: np.ndarray) -> np.ndarray:
    """Viewer-frame points (k,3) -> heatmap pixel coordinates (col, row) in cv2 fixed point.

    Points behind the eye get meaningless coordinates; the rasteriser clips those
    triangles at the near plane first.
    """
    out = np.empty((len(v), 2))
    x = v[:, 0]
    np.arctan2(v[:, 1], x, out=out[:, 0])
    np.arctan2(v[:, 2], np.hypot(x, v[:, 1]), out=out[:, 1])
    out *= -_RAD_TO_FIXED
    out += _FIXED_ORIGIN
    return np.rint(out, out=out).astype(np.int32)
