"""Saliency metrics of the seed's Table I, after the MIT saliency benchmark's definitions.

A prediction is a non-negative map `s` (H, W) over the image; the ground truth of one
image is the set of gaze points recorded around it, as a binary fixation map
(`fixation_map`) for the location-based metrics (AUC-Judd, NSS) and as a fixation
density (the points blurred by a Gaussian of about the eye tracker's accuracy,
`fixation_density`) for the distribution-based ones (CC, SIM, KL). Higher is better
for all but KL.

- AUC-Judd: every fixated pixel's saliency is a threshold; the true positive rate is
  the share of fixated pixels at or above it, the false positive rate the share of
  the other pixels at or above it; the area under that curve (0.5 = chance; ties are
  counted, not jittered, so a flat map scores exactly 0.5).
- NSS: the mean of the standardised map at the fixated pixels (0 = chance).
- CC: Pearson's correlation of the map and the fixation density.
- SIM: the sum of the pixel-wise minimum of both, each normalised to sum 1.
- KL: sum g log(eps + g / (s + eps)) of both normalised to sum 1 (eps as the
  benchmark's MATLAB code, 2.2204e-16).
"""
from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike

EPS = 2.2204e-16
METRICS = ("AUC-Judd", "CC", "NSS", "SIM", "KL")
HIGHER_IS_BETTER = {"AUC-Judd": True, "CC": True, "NSS": True, "SIM": True, "KL": False}


def fixation_map(points: ArrayLike, shape: Tuple[int, int]) -> np.ndarray:
    """Binary (H, W) map with the pixels of the points (u, v) inside the image set."""
    h, w = shape
    m = np.zeros((h, w), bool)
    p = np.asarray(points, float).reshape(-1, 2)
    p = p[np.isfinite(p).all(axis=1)]
    u, v = np.floor(p[:, 0]).astype(int), np.floor(p[:, 1]).astype(int)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    m[v[inside], u[inside]] = True
    return m


def gaussian_map(points: ArrayLike, shape: Tuple[int, int], sigma_px: float) -> np.ndarray:
    """Sum of isotropic Gaussians (sd sigma_px) at the points, on pixel centres; not normalised."""
    h, w = shape
    p = np.asarray(points, float).reshape(-1, 2)
    p = p[np.isfinite(p).all(axis=1)]
    uu = np.arange(w) + 0.5
    vv = np.arange(h) + 0.5
    gu = np.exp(-0.5 * ((uu[None, :] - p[:, :1]) / sigma_px) ** 2)      # (N, W)
    gv = np.exp(-0.5 * ((vv[None, :] - p[:, 1:]) / sigma_px) ** 2)      # (N, H)
    return gv.T @ gu


def fixation_density(points: ArrayLike, shape: Tuple[int, int], sigma_px: float) -> np.ndarray:
    """The gaze points blurred by a Gaussian of sd sigma_px, normalised to sum 1."""
    g = gaussian_map(points, shape, sigma_px)
    total = g.sum()
    return g / total if total > 0 else np.full(shape, 1.0 / (shape[0] * shape[1]))


def _check(s, name="saliency map"):
    s = np.asarray(s, float)
    if s.ndim != 2 or not np.isfinite(s).all():
        raise ValueError("%s must be a finite 2-D array, got shape %s" % (name, s.shape))
    return s


def auc_judd(s: np.ndarray, fix: np.ndarray) -> float:
    s, fix = _check(s), np.asarray(fix, bool)
    n_fix = int(fix.sum())
    if n_fix == 0:
        return float("nan")
    # thresholds at the fixated values; ties count as above (a flat map gives the diagonal: 0.5)
    fix_vals = np.sort(s[fix])
    all_vals = np.sort(s.ravel())
    thresholds = np.unique(fix_vals)[::-1]
    n_pix = s.size
    tp_n = n_fix - np.searchsorted(fix_vals, thresholds, side="left")
    all_n = n_pix - np.searchsorted(all_vals, thresholds, side="left")
    tp = np.concatenate([[0.0], tp_n / n_fix, [1.0]])
    fp = np.concatenate([[0.0], (all_n - tp_n) / max(1, n_pix - n_fix), [1.0]])
    return float(np.trapezoid(tp, fp))


def nss(s: np.ndarray, fix: np.ndarray) -> float:
    s, fix = _check(s), np.asarray(fix, bool)
    if not fix.any():
        return float("nan")
    sd = s.std()
    if sd == 0:
        return 0.0
    return float(((s - s.mean()) / sd)[fix].mean())


def cc(s: np.ndarray, g: np.ndarray) -> float:
    s, g = _check(s), _check(g, "fixation density")
    a, b = s - s.mean(), g - g.mean()
    den = np.sqrt((a * a).sum() * (b * b).sum())
    return float((a * b).sum() / den) if den > 0 else 0.0


def _normalised(m):
    total = m.sum()
    return m / total if total > 0 else np.full(m.shape, 1.0 / m.size)


def sim(s: np.ndarray, g: np.ndarray) -> float:
    s, g = _normalised(_check(s)), _normalised(_check(g, "fixation density"))
    return float(np.minimum(s, g).sum())


def kl(s: np.ndarray, g: np.ndarray) -> float:
    s, g = _normalised(_check(s)), _normalised(_check(g, "fixation density"))
    return float((g * np.log(EPS + g / (s + EPS))).sum())


def all_metrics(s: np.ndarray, points: ArrayLike, sigma_px: float) -> dict:
    """Every metric of one map against the gaze points of its image."""
    s = _check(s)
    fix = fixation_map(points, s.shape)
    g = fixation_density(points, s.shape, sigma_px)
    return {"AUC-Judd": auc_judd(s, fix), "CC": cc(s, g), "NSS": nss(s, fix), "SIM": sim(s, g),
            "KL": kl(s, g)}
