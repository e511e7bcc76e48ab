"""The HMM operations intent/ needs, in one adapter module.

STAND-IN: the project's numpy HMM library (gaze_intent_nodes/hmm/) was not
yet importable when this was written (only hmm/_emissions.py existed). Every
use of an HMM in intent/ goes through this module, so switching to the library
is a change here only. What intent/ needs from it (the interface below):

- `GaussianHMM(n_components, covariance_type="diag", n_iter, tol,
  random_state, min_covar)` with hmmlearn's `fit(X, lengths)`,
  `score(X, lengths)` and attributes `startprob_`, `transmat_`, `means_`,
  `covars_` (diag compact form, variances floored at `min_covar`);
- `window_logliks(hmm, X, starts, max_len)`: for each start s, the
  log-likelihood of X[s:s+L] for every L = 0..max_len in one forward pass per
  start (vectorised over starts), so every window of every length Δt of the
  Fig. 12 sweep is a table look-up;
- `SlidingWindowScorer(hmm)`: push a sample at the back, pop at the front, the
  exact window log-likelihood at amortised O(S^3) per sample independent of the
  window length (a two-stack queue of scaled matrix products);
- `save_bank(path, hmms, metadata)` / `load_bank(path)`: .npz arrays + JSON
  metadata (no pickle), validated at load.

Variances are floored (1e-3, features in [0, 1]) and transition rows of unvisited
states are kept at their previous value instead of 0/0 (hmmlearn #101, #110, #285).
"""
import json
import os

import numpy as np

LOG_2PI = np.log(2.0 * np.pi)
EMISSION_FLOOR = 1e-200


class GaussianHMM:
    """Diagonal-covariance Gaussian HMM, fitted by Baum-Welch (scaled forward-backward)."""

    def __init__(self, n_components=1, covariance_type="diag", n_iter=100, tol=1e-3,
                 random_state=None, min_covar=1e-3):
        if covariance_type != "diag":
            raise ValueError("only covariance_type='diag' is supported here, got %r" % covariance_type)
        self.n_components = int(n_components)
        self.covariance_type = covariance_type
        self.n_iter, self.tol, self.min_covar = int(n_iter), float(tol), float(min_covar)
        self.random_state = random_state
        self.monitor_history = []

    # -- emissions ---------------------------------------------------------
    def _log_emission(self, X):
        var = self.covars_
        d = X[:, None, :] - self.means_[None, :, :]
        return -0.5 * (LOG_2PI * X.shape[1] + np.log(var).sum(1)[None, :] + (d * d / var[None]).sum(2))

    def emission(self, X):
        """Per-sample emission densities scaled per row: (B (T,S), log scale (T,))."""
        lb = self._log_emission(np.asarray(X, dtype=float))
        m = lb.max(axis=1)
        # floor each state at e^-460 of the sample's best state: a sample far off every state
        # costs at most 460 nats more than under its best state, and the scaled forward never
        # underflows to 0/0 (the window stays finite, offline and streaming alike)
        return np.maximum(np.exp(lb - m[:, None]), EMISSION_FLOOR), m

    # -- fit / score -------------------------------------------------------
    def _init(self, X, rng):
        S, D = self.n_components, X.shape[1]
        self.startprob_ = np.full(S, 1.0 / S)
        T = np.full((S, S), 0.1 / max(S - 1, 1)) + np.eye(S) * (0.9 - 0.1 / max(S - 1, 1))
        self.transmat_ = T / T.sum(1, keepdims=True)
        self.means_ = X[rng.choice(len(X), S, replace=len(X) < S)] + rng.normal(0, 1e-3, (S, D))
        self.covars_ = np.maximum(np.tile(X.var(axis=0), (S, 1)), self.min_covar)

    def _forward_backward(self, X):
        B, m = self.emission(X)
        T, S = B.shape
        alpha = np.empty((T, S))
        c = np.empty(T)
        a = self.startprob_ * B[0]
        c[0] = a.sum()
        alpha[0] = a / c[0]
        A = self.transmat_
        for t in range(1, T):
            a = (alpha[t - 1] @ A) * B[t]
            c[t] = a.sum()
            alpha[t] = a / c[t]
        beta = np.empty((T, S))
        beta[-1] = 1.0
        for t in range(T - 2, -1, -1):
            beta[t] = (A @ (B[t + 1] * beta[t + 1])) / c[t + 1]
        ll = np.log(c).sum() + m.sum()
        gamma = alpha * beta
        xi = (alpha[:-1, :, None] * A[None] * (B[1:] * beta[1:])[:, None, :] / c[1:, None, None]).sum(0)
        return ll, gamma, xi

    def _batch_stats(self, X, bounds):
        """Forward-backward of all sequences at once (padded, masked): ll and the EM statistics."""
        S, D = self.n_components, X.shape[1]
        lens = np.diff(bounds)
        N, Tm = len(lens), int(lens.max())
        B, m = self.emission(X)
        Bp = np.ones((N, Tm, S))
        mask = np.arange(Tm)[None, :] < lens[:, None]
        Bp[mask] = B
        A = self.transmat_
        alpha = np.empty((N, Tm, S))
        c = np.ones((N, Tm))
        a = self.startprob_[None] * Bp[:, 0]
        c[:, 0] = a.sum(1)
        alpha[:, 0] = a / c[:, :1]
        for t in range(1, Tm):
            a = (alpha[:, t - 1] @ A) * Bp[:, t]
            on = mask[:, t]
            c[on, t] = a[on].sum(1)
            alpha[:, t] = np.where(on[:, None], a / c[:, t:t + 1], alpha[:, t - 1])
        beta = np.ones((N, Tm, S))
        for t in range(Tm - 2, -1, -1):
            on = mask[:, t + 1]
            b = (Bp[:, t + 1] * beta[:, t + 1]) @ A.T / c[:, t + 1:t + 2]
            beta[:, t] = np.where(on[:, None], b, 1.0)
        ll = np.log(c).sum() + m.sum()
        gamma = (alpha * beta)[mask]
        pair = mask[:, 1:]
        xi = (alpha[:, :-1, :, None] * A[None, None] * (Bp[:, 1:] * beta[:, 1:])[:, :, None, :]
              / c[:, 1:, None, None])[pair].sum(0)
        return ll, gamma, xi, (alpha[:, 0] * beta[:, 0])

    def fit(self, X, lengths=None):
        X = np.asarray(X, dtype=float)
        lengths = [len(X)] if lengths is None else list(lengths)
        rng = np.random.default_rng(self.random_state)
        self._init(X, rng)
        bounds = np.cumsum([0] + lengths)
        prev = -np.inf
        self.monitor_history = []
        for _ in range(self.n_iter):
            total, gamma, trans, start = self._batch_stats(X, bounds)
            self.monitor_history.append(total)
            self.startprob_ = start.sum(0) / start.sum()
            rows = trans.sum(1)
            visited = rows > 0
            self.transmat_[visited] = trans[visited] / rows[visited, None]   # unvisited rows kept
            g_sum = gamma.sum(0)
            used = g_sum > 1e-10
            gx, gxx = gamma.T @ X, gamma.T @ (X * X)
            self.means_[used] = gx[used] / g_sum[used, None]
            var = gxx[used] / g_sum[used, None] - self.means_[used] ** 2
            self.covars_[used] = np.maximum(var, self.min_covar)
            if total - prev < self.tol:
                break
            prev = total
        return self

    def score(self, X, lengths=None):
        X = np.asarray(X, dtype=float)
        lengths = [len(X)] if lengths is None else list(lengths)
        bounds = np.cumsum([0] + lengths)
        return float(self._batch_stats(X, bounds)[0])

    def validate(self, name="model"):
        S = self.n_components
        for attr, shape in (("startprob_", (S,)), ("transmat_", (S, S)), ("means_", (S, None)),
                            ("covars_", (S, None))):
            v = getattr(self, attr)
            if v.ndim != len(shape) or v.shape[0] != S or (len(shape) == 2 and shape[1] and v.shape[1] != shape[1]):
                raise ValueError("%s: %s has shape %s, expected %s" % (name, attr, v.shape, shape))
            if not np.all(np.isfinite(v)):
                raise ValueError("%s: %s has non-finite values" % (name, attr))
        if abs(self.startprob_.sum() - 1) > 1e-6:
            raise ValueError("%s: startprob_ sums to %g" % (name, self.startprob_.sum()))
        rs = self.transmat_.sum(1)
        bad = np.flatnonzero(np.abs(rs - 1) > 1e-6)
        if len(bad):
            raise ValueError("%s: transmat_ row %d sums to %g" % (name, bad[0], rs[bad[0]]))
        if self.means_.shape != self.covars_.shape:
            raise ValueError("%s: means_ %s and covars_ %s differ in shape" % (name, self.means_.shape,
                                                                               self.covars_.shape))
        if np.any(self.covars_ <= 0):
            raise ValueError("%s: covars_ has non-positive variances" % name)

    @property
    def n_features(self):
        return self.means_.shape[1]


def window_logliks(hmm, X, starts, max_len):
    """C (len(starts), max_len + 1): C[k, L] = log p(X[s_k : s_k + L]) (NaN past the end; C[:, 0] = 0)."""
    X = np.asarray(X, dtype=float)
    starts = np.asarray(starts, dtype=int)
    C = np.full((len(starts), max_len + 1), np.nan)
    C[:, 0] = 0.0
    if len(starts) == 0 or len(X) == 0:
        return C
    with np.errstate(divide="ignore", invalid="ignore"):
        C = _window_logliks(hmm, X, starts, max_len, C)
    # an underflowed window (every state impossible) is -inf, as in SlidingWindowScorer
    C[:, 1:][np.isnan(C[:, 1:]) & _inside(starts, len(X), max_len)] = -np.inf
    return C


def _inside(starts, n, max_len):
    return (starts[:, None] + np.arange(1, max_len + 1)[None, :]) <= n


def _window_logliks(hmm, X, starts, max_len, C):
    B, m = hmm.emission(X)
    A = hmm.transmat_
    active = starts < len(X)
    idx = np.clip(starts, 0, len(X) - 1)
    alpha = hmm.startprob_[None, :] * B[idx]
    c = alpha.sum(1)
    alpha /= c[:, None]
    acc = np.log(c) + m[idx]
    C[active, 1] = acc[active]
    for L in range(2, max_len + 1):
        pos = starts + L - 1
        active &= pos < len(X)
        if not active.any():
            break
        pc = np.clip(pos, 0, len(X) - 1)
        alpha = (alpha @ A) * B[pc]
        c = alpha.sum(1)
        c = np.where(active, c, 1.0)
        alpha /= c[:, None]
        acc = acc + np.log(c) + m[pc]
        C[active, L] = acc[active]
    return C


class SlidingWindowScorer:
    """Exact log p(window) under one HMM while samples are pushed at the back and popped at the front.

    p = (pi * b_s)^T  G_{s+1} ... G_e  1  with  G_t = A diag(b_t). A two-stack
    queue keeps suffix products of the front part and the running product of
    the back part, each as (normalised matrix, log scale), so a push or a pop
    costs amortised O(S^3) whatever the window length.
    """

    def __init__(self, hmm):
        self.hmm = hmm
        self.S = hmm.n_components
        self.clear()

    def clear(self):
        # A matrix product is kept as (M, r): true = diag(exp(r)) M, every row of M with max 1, so
        # no row underflows relative to another (a global scale would zero the improbable rows).
        # front: (b, product of the elements after this one, sum of the log emission scales from
        # this element to the end of the front part); last = queue head
        self._front = []
        self._back = []                            # (b, log emission scale)
        self._back_prod = self._identity()
        self._back_lm = 0.0

    def _identity(self):
        return np.eye(self.S), np.zeros(self.S)

    def __len__(self):
        return len(self._front) + len(self._back)

    def _g(self, b):
        return self.hmm.transmat_ * b[None, :], np.zeros(self.S)

    @staticmethod
    def _mul(P, Q):
        (Pm, pr), (Qm, qr) = P, Q
        qmax = qr.max()
        with np.errstate(divide="ignore", invalid="ignore"):
            W = (Pm * np.exp(qr - qmax)[None, :]) @ Qm
            rmax = W.max(axis=1)
            M = np.where(rmax[:, None] > 0, W / rmax[:, None], 0.0)
            return M, pr + qmax + np.log(rmax)

    def push(self, x):
        B, m = self.hmm.emission(np.asarray(x, dtype=float)[None, :])
        b, lm = B[0], float(m[0])
        self._back.append((b, lm))
        self._back_prod = self._mul(self._back_prod, self._g(b))
        self._back_lm += lm

    def pop(self):
        """Drop the oldest sample."""
        if not self._front:
            self._refill()
        self._front.pop()

    def _refill(self):
        # move the back stack to the front, computing the suffix products once (amortised O(S^3))
        prod, lm_sum = self._identity(), 0.0
        items = []
        for b, lm in reversed(self._back):
            lm_sum += lm
            items.append((b, prod, lm_sum))
            prod = self._mul(self._g(b), prod)
        self._front = items
        self._back = []
        self._back_prod = self._identity()
        self._back_lm = 0.0

    def log_likelihood(self):
        """log p(window) of the samples now in the queue; -inf if empty."""
        if len(self) == 0:
            return -np.inf
        if not self._front:
            self._refill()
        b, after, front_lm = self._front[-1]
        M, r = self._mul(after, self._back_prod)
        with np.errstate(divide="ignore"):
            terms = np.log(self.hmm.startprob_ * b) + r + np.log(M.sum(axis=1))
        top = terms.max()
        if not np.isfinite(top):
            return -np.inf
        return float(top + np.log(np.exp(terms - top).sum()) + front_lm + self._back_lm)


def save_bank(path, hmms, metadata):
    """hmms {name: GaussianHMM} + JSON metadata -> one .npz (arrays) with the JSON in a string field."""
    arrays = {"__metadata__": np.array(json.dumps(metadata, sort_keys=True))}
    for name, h in hmms.items():
        for attr in ("startprob_", "transmat_", "means_", "covars_"):
            arrays["%s/%s" % (name, attr)] = getattr(h, attr)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    np.savez(path, **arrays)
    with open(os.path.splitext(path)[0] + ".json", "w", encoding="utf-8") as f:
        json.dump(metadata, f, indent=2, sort_keys=True)


def load_bank(path):
    """-> ({name: GaussianHMM}, metadata). ValueError naming the file and what is wrong."""
    if not os.path.exists(path):
        raise FileNotFoundError("model file %s does not exist" % path)
    try:
        z = np.load(path, allow_pickle=False)
        files = set(z.files)
    except Exception as exc:  # noqa: BLE001  (zip, header, pickle refusal: all mean a bad file)
        raise ValueError("model file %s: not a readable .npz (%s)" % (path, exc)) from None
    if "__metadata__" not in files:
        raise ValueError("model file %s: no __metadata__ entry" % path)
    try:
        meta = json.loads(str(z["__metadata__"]))
    except json.JSONDecodeError as exc:
        raise ValueError("model file %s: metadata is not JSON (%s)" % (path, exc)) from None
    names = sorted({f.split("/", 1)[0] for f in files if "/" in f})
    hmms = {}
    for name in names:
        try:
            sp, tm, mu, cv = (np.asarray(z["%s/%s" % (name, a)], dtype=float)
                              for a in ("startprob_", "transmat_", "means_", "covars_"))
        except KeyError as exc:
            raise ValueError("model file %s: HMM %s lacks %s" % (path, name, exc)) from None
        h = GaussianHMM(n_components=len(sp))
        h.startprob_, h.transmat_, h.means_, h.covars_ = sp, tm, mu, cv
        h.validate("model file %s: HMM %s" % (path, name))
        hmms[name] = h
    return hmms, meta
