"""Sliding-window log-likelihoods of a bank of HMMs, one sample at a time.

The online estimator of Fuchs & Belardinelli (2021, sections 4.1, 4.3)
scores, at every gaze sample, the last window (0.9 s in the paper) under every
HMM of a bank and predicts the best one. hmmlearn re-runs the forward pass
over the whole window for every model at every sample; here each new sample
costs a fixed number of numpy calls whatever the window length.

Algorithm. The window starting at sample s has its own forward recursion
(every window starts from ``startprob_``), so the scorer keeps a ring of W
forward vectors per channel, one per window start, each normalised to sum 1,
plus each one's accumulated log-normaliser. A new sample x_t:

1. scores x_t under every state of every channel with one matmul
   (:class:`GaussianTable`, the code the batch methods use);
2. advances all W vectors of all channels at once,
   ``P = (A * b_t)^T @ R`` with b_t = exp(log p(x_t | state) - max), one
   batched (channels, K, K) @ (channels, K, W) matmul;
3. overwrites the expired slot with the window that starts at x_t,
   computed in the log domain because startprob_ may be 0 exactly where x_t
   is likely (a fitted startprob_ is often one-hot);
4. normalises the columns and adds their log-sums to the accumulators;
5. returns the accumulator of the oldest window, which is now W long.

A column sum below 1e-250 would lose precision (or be 0 and give NaN): then
that step is redone for the affected channels in the log domain
(log(A^T R) + log p), so results stay equal to :meth:`GaussianHMM.score`
of the same window to about 1e-12 relative in every case. A non-finite
sample also takes that path and raises ValueError, leaving the state as it
was.

Before W samples have arrived, ``update`` returns the log-likelihood of all
samples so far (the window is shorter, not padded); ``n_seen`` tells how
many there are. :func:`score_windows` gives the same numbers offline.
"""

from collections.abc import Mapping

import numpy as np

from ._emissions import GaussianTable
from .gaussian_hmm import GaussianHMM

_TINY = 1e-250


def _channels(models):
    """(names or None, list of models) from a model, sequence or mapping."""
    if isinstance(models, GaussianHMM):
        return None, [models]
    if isinstance(models, Mapping):
        return list(models), list(models.values())
    models = list(models)
    if not models or not all(isinstance(m, GaussianHMM) for m in models):
        raise ValueError("models must be a non-empty sequence or mapping of GaussianHMM")
    return None, models


class SlidingWindowScorer:
    """Log-likelihood of the last ``window`` samples under each channel's HMM.

    ``models`` is a sequence (or a name -> model mapping) of fitted
    :class:`GaussianHMM`, one per channel; a model may appear in several
    channels, e.g. the semantic model scoring each candidate's arranged
    features. :meth:`update` takes one sample, either (n_features,) shared by
    all channels or (n_channels, n_features) one row per channel, and
    returns (n_channels,) log-likelihoods.

    Models are validated and compiled here, once; later changes to them are
    not seen. All channels need the same n_features; their n_components may
    differ.
    """

    def __init__(self, models, window):
        self.names, models = _channels(models)
        if not isinstance(window, (int, np.integer)) or window < 1:
            raise ValueError(f"window must be a positive integer number of samples, got {window!r}")
        compiled = [m._compiled() for m in models]
        n_features = {c.n_features for c in compiled}
        if len(n_features) != 1:
            raise ValueError(f"all models must have the same n_features, got {sorted(n_features)}")
        self.window = int(window)
        self.n_channels = m_ch = len(models)
        self.n_features = n_features.pop()
        k = max(m.n_components for m in models)
        self._table = table = GaussianTable([(m.means_, m._covars_, m.covariance_type) for m in models])
        # States are padded to the largest n_components: a padded state has
        # log-density -inf and no transitions, so it never holds mass.
        cols = np.full((m_ch, k), -1)
        log_pi = np.full((m_ch, k), -np.inf)
        trans = np.zeros((m_ch, k, k))
        first = 0
        for i, (m, c) in enumerate(zip(models, compiled)):
            n = m.n_components
            cols[i, :n] = np.arange(first, first + n)
            first += n
            log_pi[i, :n] = c.log_startprob
            trans[i, :n, :n] = c.transmat
        weights = np.hstack([table.weights, np.zeros((table.n_phi, 1))])
        weights[-1, -1] = -np.inf   # column -1, the padding state: constant term -inf
        w = weights[:, cols]        # (n_phi, channels, k)
        self._w_flat = np.ascontiguousarray(w.reshape(table.n_phi, -1))
        self._w_chan = np.ascontiguousarray(w.transpose(1, 0, 2))
        self._phi1 = table.feature_buffer(1)
        self._phi_chan = table.feature_buffer(m_ch)
        self._real = cols >= 0
        self._log_pi = log_pi
        self._trans = trans                                        # A
        self._trans_t = np.ascontiguousarray(trans.transpose(0, 2, 1))  # A^T
        self._g = np.empty_like(trans)
        self._ring = np.empty((m_ch, k, self.window))
        self._p = np.empty_like(self._ring)
        self._sums = np.empty((m_ch, 1, self.window))
        self._ones = np.ones((m_ch, 1, k))
        self._log_norm = np.empty((m_ch, self.window))
        self.reset()

    def reset(self):
        """Forget all samples (e.g. at the start of a new trial)."""
        # Unused slots hold any valid distribution; they are overwritten
        # before they are read.
        self._ring[:] = (self._real / self._real.sum(axis=1, keepdims=True))[:, :, None]
        self._log_norm[:] = 0.0
        self.n_seen = 0

    def _emission_log_prob(self, x):
        if x.shape == (self.n_features,):
            self._table.features(x[None], out=self._phi1)
            return (self._phi1[0] @ self._w_flat).reshape(self.n_channels, -1)
        if x.shape == (self.n_channels, self.n_features):
            self._table.features(x, out=self._phi_chan)
            return np.matmul(self._phi_chan[:, None, :], self._w_chan)[:, 0, :]
        raise ValueError(f"sample must have shape ({self.n_features},) or "
                         f"({self.n_channels}, {self.n_features}), got {x.shape}")

    def update(self, x):
        """Add sample ``x``; log-likelihood of the last min(n_seen, window) samples per channel."""
        x = np.asarray(x, dtype=float)
        lp = self._emission_log_prob(x)                      # (channels, k)
        m = lp.max(axis=1, keepdims=True)
        with np.errstate(under="ignore"):
            b = np.exp(lp - m)
            np.multiply(self._trans_t, b[:, :, None], out=self._g)   # g[c, j, i] = A_ij b_j
            np.matmul(self._g, self._ring, out=self._p)
            slot = self.n_seen % self.window
            lf = lp + self._log_pi
            mf = lf.max(axis=1, keepdims=True)
            np.exp(lf - mf, out=self._p[:, :, slot])
        np.matmul(self._ones, self._p, out=self._sums)
        if self._sums.min() >= _TINY:
            np.divide(self._p, self._sums, out=self._ring)
            log_s = np.log(self._sums[:, 0, :])
        else:
            log_s = self._careful_step(x, lp, m)
        log_s += m
        self._log_norm[:, slot] = (mf - m)[:, 0]
        self._log_norm += log_s
        self.n_seen += 1
        return self._log_norm[:, max(self.n_seen - self.window, 0) % self.window].copy()

    def _careful_step(self, x, lp, m):
        """The ring update for columns whose sum underflowed, in the log domain.

        Returns log column sums relative to the shift ``m`` like the fast path.
        """
        if not np.isfinite(x).all():
            raise ValueError(f"sample contains NaN or inf: {x}")
        sums = self._sums[:, 0, :]
        new = np.empty_like(self._ring)
        log_s = np.empty_like(sums)
        slot = self.n_seen % self.window
        with np.errstate(divide="ignore", under="ignore", invalid="ignore"):
            for c in range(self.n_channels):
                if sums[c].min() >= _TINY:
                    new[c] = self._p[c] / self._sums[c]
                    log_s[c] = np.log(sums[c])
                    continue
                la = np.log(self._trans_t[c] @ self._ring[c]) + (lp[c] - m[c])[:, None]
                la[:, slot] = np.log(self._p[c, :, slot])  # the new window is exact already
                top = la.max(axis=0)
                e = np.exp(la - top)
                total = e.sum(axis=0)
                new[c] = e / total
                log_s[c] = top + np.log(total)
        self._ring[:] = new
        return log_s


def score_windows(models, X, window, lengths=None):
    """Offline counterpart of :class:`SlidingWindowScorer` for recorded data.

    ``X`` is (n_samples, n_features) shared by all channels, or
    (n_samples, n_channels, n_features). Returns (n_samples, n_channels), or
    (n_samples,) for a single model: entry t is the log-likelihood of the
    window ending at t, restarted at each sequence of ``lengths``, exactly
    what the streaming scorer returns with a ``reset()`` at every sequence
    start. Each channel runs all its windows as one batch of the forward
    recursion that :meth:`GaussianHMM.score` uses.
    """
    names, chans = _channels(models)
    X = np.asarray(X, dtype=float)
    if X.ndim == 3 and X.shape[1] != len(chans):
        raise ValueError(f"X has {X.shape[1]} channels, there are {len(chans)} models")
    out = np.column_stack([m.score_windows(X if X.ndim != 3 else X[:, i], window, lengths)
                           for i, m in enumerate(chans)])
    return out[:, 0] if isinstance(models, GaussianHMM) else out
