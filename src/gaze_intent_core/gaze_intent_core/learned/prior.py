"""An operator-specific prior over candidate objects, learned by EM (seed 003, §4).

Seed 003 learns, per instructor, a Gaussian mixture over the features of the
objects the instructor attended to (there: UV colour and size) and uses it as
the prior of a MAP estimate. Here the features of a candidate are its colour
(r, g, b), its size (radius, height) and its table position (x, y)
(`OBJECT_FEATURES`), standardised by fixed scales so that no feature's unit
dominates the distances. The prior of a set of candidates is

    P(o) = (1 - floor) p(f_o) / sum_o' p(f_o') + floor / K,

p the mixture density of the chosen objects' features. The density, not only
the seed's hard assignment of an object to its most likely component, so
that an object far from every component the operator chose gets a low prior;
the floor keeps every candidate possible (a new kind of object must not be
ruled out by the prior alone).

`fit_gmm` is plain EM with full covariances, a variance floor `reg` and
k-means++ starts; it is deterministic for a seed. Prior files are an .npz of
arrays plus a JSON member, loaded with allow_pickle=False; a bad file is
refused naming file and field.
"""
import json
import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .npz_file import check_format, json_member, open_npz, write_npz

OBJECT_FEATURES = ("r", "g", "b", "radius", "height", "x", "y")
# colour in [0, 1]; sizes and positions in metres: 5 cm of size or 30 cm of position count
# about as much as a clearly different colour
FEATURE_SCALE = np.array([0.25, 0.25, 0.25, 0.02, 0.05, 0.3, 0.3])
# the variance floor of the prior's mixture, in standardised units: the chosen objects' features
# are few and discrete (a palette, two sizes), and a floor much below this makes the density ratio
# between a preferred and another object far larger than the preference (prior_synthetic: 0.2
# beats 0.05 and 1e-3 at 4-20 candidates, 0.5 is no better)
PRIOR_REG = 0.2
PRIOR_FORMAT = "gaze_intent_nodes.prior"
PRIOR_FORMAT_VERSION = 1


@dataclass
class Gmm:
    """A Gaussian mixture: weights (C,), means (C, D), covariances (C, D, D)."""

    weights: np.ndarray
    means: np.ndarray
    covs: np.ndarray

    def log_component_density(self, X: ArrayLike) -> np.ndarray:
        """(N, C) log w_c N(x | mu_c, Sigma_c)."""
        X = np.atleast_2d(np.asarray(X, float))
        out = np.empty((len(X), len(self.weights)))
        d = X.shape[1]
        for c in range(len(self.weights)):
            L = np.linalg.cholesky(self.covs[c])
            z = np.linalg.solve(L, (X - self.means[c]).T)
            logdet = 2.0 * np.sum(np.log(np.diag(L)))
            out[:, c] = (math.log(self.weights[c]) - 0.5 * (d * math.log(2 * math.pi) + logdet)
                         - 0.5 * np.sum(z * z, axis=0))
        return out

    def log_density(self, X: ArrayLike) -> np.ndarray:
        """(N,) log p(x)."""
        return _logsumexp(self.log_component_density(X), axis=1)


def _logsumexp(a, axis):
    m = np.max(a, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    return np.squeeze(m, axis) + np.log(np.sum(np.exp(a - m), axis=axis))


def _kmeanspp(X, k, rng):
    centres = [X[int(rng.integers(len(X)))]]
    for _ in range(1, k):
        d2 = np.min([np.sum((X - c) ** 2, axis=1) for c in centres], axis=0)
        p = d2 / d2.sum() if d2.sum() > 0 else np.full(len(X), 1.0 / len(X))
        centres.append(X[int(rng.choice(len(X), p=p))])
    return np.array(centres)


def fit_gmm(X: ArrayLike, n_components: int, seed: int = 0, n_iter: int = 200, tol: float = 1e-6,
            reg: float = 1e-3) -> Tuple[Gmm, float]:
    """EM for a full-covariance GMM on X (N, D): (Gmm, final mean log-likelihood).

    `reg` is added to every covariance's diagonal (a variance floor: a component
    on identical points stays a proper density). Components are capped at N.
    """
    X = np.atleast_2d(np.asarray(X, float))
    if not len(X) or not np.isfinite(X).all():
        raise ValueError("fit_gmm needs finite data, got %d rows" % len(X))
    n, d = X.shape
    k = max(1, min(int(n_components), n))
    rng = np.random.default_rng(seed)
    means = _kmeanspp(X, k, rng)
    covs = np.array([np.cov(X.T, bias=True).reshape(d, d) + reg * np.eye(d)] * k)
    gmm = Gmm(np.full(k, 1.0 / k), means, covs)
    prev = -np.inf
    for _ in range(int(n_iter)):
        lp = gmm.log_component_density(X)
        ll = _logsumexp(lp, axis=1)
        resp = np.exp(lp - ll[:, None])                  # E step
        nk = resp.sum(axis=0) + 1e-12                    # M step
        means = resp.T @ X / nk[:, None]
        covs = np.empty((k, d, d))
        for c in range(k):
            D = X - means[c]
            covs[c] = (resp[:, c, None] * D).T @ D / nk[c] + reg * np.eye(d)
        gmm = Gmm(nk / nk.sum(), means, covs)
        cur = float(ll.mean())
        if cur - prev < tol:
            break
        prev = cur
    return gmm, float(gmm.log_density(X).mean())


def standardise(features: ArrayLike) -> np.ndarray:
    """Object features (N, 7) in OBJECT_FEATURES order -> the units the GMM sees."""
    F = np.atleast_2d(np.asarray(features, float))
    if F.shape[1] != len(OBJECT_FEATURES):
        raise ValueError("object features have %d columns, expected %d (%s)"
                         % (F.shape[1], len(OBJECT_FEATURES), ", ".join(OBJECT_FEATURES)))
    return F / FEATURE_SCALE


class OperatorPrior:
    """P(candidate) from a GMM over the features of the objects an operator chose."""

    def __init__(self, gmm: Optional[Gmm] = None, floor: float = 0.05, operator: str = "",
                 n_trials: int = 0, base: Optional[Gmm] = None):
        if not 0.0 < float(floor) <= 1.0:
            raise ValueError("prior floor %r must be in (0, 1]" % floor)
        self.gmm = gmm
        self.base = base        # GMM of the objects offered (None: the seed's density alone)
        self.floor = float(floor)
        self.operator = operator
        self.n_trials = int(n_trials)

    @classmethod
    def fit(cls, chosen_features: ArrayLike, n_components: int = 3, floor: float = 0.05,
            seed: int = 0, operator: str = "", reg: float = PRIOR_REG,
            offered_features: Optional[ArrayLike] = None) -> "OperatorPrior":
        """From the features (N, 7) of N chosen objects; with no data the prior is uniform.

        With `offered_features` (every candidate of the same trials) the prior is
        the density ratio p_chosen(f) / p_offered(f): the operator's preference
        itself, P(o) proportional to w(f_o) when p_chosen(f) = w(f) p_offered(f) / Z.
        Without, the seed's density of the chosen objects alone, which also
        prefers whatever the scenes merely offer often (module docstring).
        """
        F = np.atleast_2d(np.asarray(chosen_features,
                                     float)) if len(chosen_features) else np.zeros((0, 7))
        if not len(F):
            return cls(None, floor, operator, 0)
        gmm, _ = fit_gmm(standardise(F), n_components, seed=seed, reg=reg)
        base = None
        if offered_features is not None and len(offered_features):
            base, _ = fit_gmm(standardise(offered_features), n_components, seed=seed, reg=reg)
        return cls(gmm, floor, operator, len(F), base)

    def probabilities(self, candidate_features: ArrayLike) -> np.ndarray:
        """(K,) prior over K candidates (uniform without a fitted mixture)."""
        F = standardise(candidate_features)
        k = len(F)
        if self.gmm is None:
            return np.full(k, 1.0 / k)
        ld = self.gmm.log_density(F)
        if self.base is not None:
            ld = ld - self.base.log_density(F)
        p = np.exp(ld - ld.max())
        return (1.0 - self.floor) * p / p.sum() + self.floor / k

    def save(self, path: str) -> None:
        """An .npz of the mixtures' arrays and a JSON metadata member (no pickle)."""
        meta = dict(format=PRIOR_FORMAT, format_version=PRIOR_FORMAT_VERSION,
                    features=list(OBJECT_FEATURES),
                    floor=self.floor, operator=self.operator, n_trials=self.n_trials,
                    fitted=self.gmm is not None, base=self.base is not None)
        arrays = {"metadata": np.array(json.dumps(meta))}
        for prefix, g in (("", self.gmm), ("base_", self.base)):
            if g is not None:
                arrays.update({prefix + "weights": g.weights, prefix + "means": g.means,
                               prefix + "covs": g.covs})
        write_npz(path, arrays)

    @classmethod
    def load(cls, path: str) -> "OperatorPrior":
        """Read and check a prior file; ValueError "prior file <path>: <field>: <problem>"."""
        def fail(field, problem):
            raise ValueError("prior file %s: %s: %s" % (path, field, problem))
        with open_npz(path, "prior file", fail) as npz:
            meta = json_member(npz, "metadata", fail)
            check_format(meta, PRIOR_FORMAT, PRIOR_FORMAT_VERSION, fail, OBJECT_FEATURES)
            floor = meta.get("floor")
            if not isinstance(floor, (int, float)) or not 0.0 < floor <= 1.0:
                fail("floor", "%r is not in (0, 1]" % (floor,))
            if not meta.get("fitted"):
                return cls(None, floor, str(meta.get("operator", "")), 0)
            gmm = _read_gmm(npz, "", fail)
            base = _read_gmm(npz, "base_", fail) if meta.get("base") else None
        return cls(gmm, floor, str(meta.get("operator", "")), int(meta.get("n_trials", 0)), base)


def _read_gmm(npz, prefix, fail):
    """The mixture stored under `prefix` in an open prior file, every array checked."""
    arr = {}
    for key in ("weights", "means", "covs"):
        if prefix + key not in npz.files:
            fail(prefix + key, "missing")
        try:
            arr[key] = np.asarray(npz[prefix + key], float)
        except ValueError as exc:
            fail(prefix + key, str(exc))
        if not np.isfinite(arr[key]).all():
            fail(prefix + key, "not finite")
    d, w = len(OBJECT_FEATURES), arr["weights"]
    c = len(w)
    if w.ndim != 1 or not c or (w <= 0).any() or abs(w.sum() - 1.0) > 1e-6:
        fail(prefix + "weights",
             "must be C > 0 positive weights summing to 1 (sum %.6g)" % w.sum())
    if arr["means"].shape != (c, d):
        fail(prefix + "means", "shape %s, expected %s" % (arr["means"].shape, (c, d)))
    if arr["covs"].shape != (c, d, d):
        fail(prefix + "covs", "shape %s, expected %s" % (arr["covs"].shape, (c, d, d)))
    for i, S in enumerate(arr["covs"]):
        if not np.allclose(S, S.T) or np.linalg.eigvalsh(S).min() <= 0:
            fail(prefix + "covs", "component %d is not symmetric positive definite" % i)
    return Gmm(w, arr["means"], arr["covs"])
