"""Sliding-window log-likelihoods of a bank of HMMs, one sample at a time.

The online estimator of Fuchs & Belardinelli (2021, sections 4.1, 4.3)
scores, at every gaze sample, the last window (0.9 s in the paper) under every
HMM of a bank and predicts the best one. hmmlearn re-runs the forward pass
over the whole window for every model at every sample; here each new sample
costs a fixed number of numpy calls whatever the window length.

Algorithm. Every window starts from ``startprob_``, so each window start s
needs its own forward recursion. The scorer keeps a ring of W forward
vectors per channel (one per window start; the columns of a
(channels, K, W) array), each with a log-scale L[s], and a per-channel
running sum M of the emission shifts; the forward vector of window s is
``ring[:, s] * exp(L[s] + M)``. A new sample x_t:

1. scores x_t under every state of every channel with one matmul
   (:class:`GaussianTable`, the code the batch methods use), and shifts each
   channel's log-densities by their maximum m_t (M += m_t);
2. advances all W vectors of all channels at once, ``ring = G @ ring`` with
   ``G = A^T * exp(log p(x_t | state) - m_t)``, one batched
   (channels, K, K) @ (channels, K, W) matmul;
3. overwrites the expired column with the window that starts at x_t,
   computed in the log domain because startprob_ may be 0 exactly where x_t
   is likely (a fitted startprob_ is often one-hot);
4. returns, for the oldest window (now W long), log(sum of its column) + L + M.

No normalisation per step: a column's sum only shrinks (the shifted
densities are <= 1), and the columns are rescaled to sum 1 (M folded into L)
when a sum falls below 1e-8, and at least every W samples. The threshold is
that high because a column's small entries must stay representable: with the
sum at 1e-200, a state 1e-108 below the column's best would underflow to 0
although score() keeps it (to 1e-308 relative), and such a state can later
dominate the window (measured on trained gaze models: 32 % error in a naive
window's log-likelihood at 1e-200; agreement to 1e-13 at 1e-8). So the
per-sample work is the advance matmul and one column-sum matmul, whatever W.
A step that leaves a column below 1e-300 (it shrank it by 1e100 or more at
once: a sample at least 230 nats less likely under every state the window
can be in than under the channel's best state) is redone for that channel
in the log domain, log(A^T ring) + log p. Either way the result is
:meth:`GaussianHMM.score` of the same window up to rounding (the tests hold
it to 1e-9 relative; about 1e-13 is typical), with the same truncation of
states below 1e-308 of the most probable one. A non-finite sample takes the
log-domain path too and raises ValueError, leaving the state as it was.

Before W samples have arrived, ``update`` returns the log-likelihood of all
samples so far (the window is shorter, not padded); ``n_seen`` tells how
many there are. :func:`score_windows` gives the same numbers offline.
"""

from collections.abc import Mapping
from typing import Optional, Sequence, Union

import numpy as np

from ._emissions import GaussianTable
from .gaussian_hmm import GaussianHMM

# one model, a sequence of models or a mapping name -> model: one channel each
Models = Union[GaussianHMM, Sequence[GaussianHMM], Mapping]

# Columns are rescaled once a sum falls below _RESCALE (see the module docstring). A step that
# takes a
# column below _FAIL (a single step shrinking it by more than 1e100) is redone
# in the log domain: below 1e-300 the subnormal spacing (5e-324) would cost
# more than 1e-23 relative precision per step.
_RESCALE = 1e-8
_FAIL = 1e-300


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

    def __init__(self, models: Models, window: int):
        self.names, models = _channels(models)
        if not isinstance(window, (int, np.integer)) or window < 1:
            raise ValueError(f"window must be a positive integer number of samples, got "
                             f"{window!r}")
        compiled = [m._compiled() for m in models]
        n_features = {c.n_features for c in compiled}
        if len(n_features) != 1:
            raise ValueError(f"all models must have the same n_features, got {sorted(n_features)}")
        self.window = w = int(window)
        self.n_channels = n_ch = len(models)
        self.n_features = n_features.pop()
        k = max(m.n_components for m in models)
        self._table = table = GaussianTable([(m.means_, m._covars_, m.covariance_type)
                                             for m in models])
        # States are padded to the largest n_components: a padded state has
        # log-density -inf and no transitions, so it never holds mass.
        cols = np.full((n_ch, k), -1)
        log_pi = np.full((n_ch, k), -np.inf)
        trans = np.zeros((n_ch, k, k))
        first = 0
        for i, (m, c) in enumerate(zip(models, compiled)):
            n = m.n_components
            cols[i, :n] = np.arange(first, first + n)
            first += n
            log_pi[i, :n] = c.log_startprob
            trans[i, :n, :n] = c.transmat
        self._real = cols >= 0
        # One matmul gives both log p(x | state) and log startprob + log p(x | state):
        # the second block is the first with log startprob_ added to the constant term.
        weights = np.hstack([table.weights, np.zeros((table.n_phi, 1))])
        weights[-1, -1] = -np.inf                           # column -1: the padding state
        both = np.stack([weights[:, cols], weights[:, cols]])   # (2, n_phi, channels, k)
        both[1, -1] += log_pi
        # both layouts give (channels, 2, k) contiguous
        self._w_shared = np.ascontiguousarray(both.transpose(1, 2, 0, 3).reshape(table.n_phi, -1))
        self._w_chan = np.ascontiguousarray(both.transpose(2, 1, 0, 3).reshape(n_ch, table.n_phi,
                                                                               2 * k))
        self._lp_chan = np.empty((n_ch, 1, 2 * k))
        self._phi_shared, self._fill_shared = table.feature_writer(1)
        self._phi_chan, self._fill_chan = table.feature_writer(n_ch)
        self._phi_chan3 = self._phi_chan[:, None, :]
        self._shape_shared, self._shape_chan = (self.n_features,), (n_ch, self.n_features)
        self._lp_shared = np.empty(2 * n_ch * k)
        self._lp_views = (self._lp_shared.reshape(n_ch, 2, k), self._lp_chan.reshape(n_ch, 2, k))
        self._mx = np.empty((n_ch, 2))
        self._e = np.empty((n_ch, 2, k))
        # views made once (each costs as much as a small numpy call)
        self._m, self._mf, self._mx_col = self._mx[:, 0], self._mx[:, 1], self._mx[:, :, None]
        self._e0_col, self._e1 = self._e[:, 0, :, None], self._e[:, 1]
        self._trans_t = np.ascontiguousarray(trans.transpose(0, 2, 1))   # A^T
        self._g = np.empty_like(trans)
        self._ring = np.empty((n_ch, k, w))
        self._next = np.empty_like(self._ring)
        self._sums = np.empty((n_ch, 1, w))
        self._sums_next = np.empty_like(self._sums)
        self._ones = np.ones((n_ch, 1, k))
        self._log_scale = np.empty((n_ch, w))
        self._shift = np.empty(n_ch)
        self.reset()

    def reset(self) -> None:
        """Forget all samples (e.g. at the start of a new trial)."""
        # Unused columns hold any valid distribution; each is overwritten
        # by its window's start before it is read.
        self._ring[:] = (self._real / self._real.sum(axis=1, keepdims=True))[:, :, None]
        self._sums[:] = 1.0
        self._log_scale[:] = 0.0
        self._shift[:] = 0.0
        self.n_seen = 0

    def update(self, x: np.ndarray) -> np.ndarray:
        """Add sample ``x``; log-likelihood of the last min(n_seen, window) samples per channel."""
        # Buffers are preallocated and calls write in place: at W = 90 the
        # cost is the number of numpy calls, not their arithmetic (so
        # _log_densities is inlined here).
        x = np.asarray(x, dtype=float)
        if x.shape == self._shape_shared:
            self._fill_shared(x)
            np.matmul(self._phi_shared[0], self._w_shared, out=self._lp_shared)
            lp = self._lp_views[0]
        elif x.shape == self._shape_chan:
            self._fill_chan(x)
            np.matmul(self._phi_chan3, self._w_chan, out=self._lp_chan)
            lp = self._lp_views[1]
        else:
            raise ValueError(f"sample must have shape {self._shape_shared} or {self._shape_chan}, "
                             f"got {x.shape}")
        m, mf, e = self._m, self._mf, self._e
        np.maximum.reduce(lp, axis=2, out=self._mx)         # m (the shift) and mf (new window)
        np.subtract(lp, self._mx_col, out=e)
        np.exp(e, out=e)
        np.multiply(self._trans_t, self._e0_col, out=self._g)   # g[c, j, i] = A_ij p(x | j) / e^m
        nxt, sums = self._next, self._sums_next
        np.matmul(self._g, self._ring, out=nxt)
        slot = self.n_seen % self.window
        nxt[:, :, slot] = self._e1                          # the window starting now
        np.matmul(self._ones, nxt, out=sums)
        low = np.minimum.reduce(sums, axis=None)
        redo = None if low >= _FAIL else self._careful_step(x, lp[:, 0], m, slot)   # may raise
        # commit
        self._shift += m
        np.subtract(mf, self._shift, out=self._log_scale[:, slot])
        if redo is not None:
            self._log_scale += redo
        self._ring, self._next = nxt, self._ring
        self._sums, self._sums_next = sums, self._sums
        if not low >= _RESCALE or slot == self.window - 1:
            self._rescale()
        self.n_seen += 1
        oldest = max(self.n_seen - self.window, 0) % self.window
        out = np.log(self._sums[:, 0, oldest])
        out += self._log_scale[:, oldest]
        out += self._shift
        return out

    def _rescale(self):
        """Columns to sum 1; the running shift folded into the log-scales."""
        self._ring /= self._sums
        self._log_scale += np.log(self._sums[:, 0, :]) + self._shift[:, None]
        self._shift[:] = 0.0
        self._sums[:] = 1.0

    def _careful_step(self, x, lp, m, slot):
        """Redo the advance in the log domain for channels whose column sums underflowed.

        Fixes ``_next`` and ``_sums_next`` for those channels (columns
        normalised to sum 1) and returns the change of their log-scales.
        """
        if not np.isfinite(x).all():
            raise ValueError(f"sample contains NaN or inf: {x}")
        d_scale = np.zeros_like(self._log_scale)
        nxt, sums = self._next, self._sums_next
        with np.errstate(divide="ignore", under="ignore"):
            for c in np.flatnonzero(~(sums[:, 0, :].min(axis=1) >= _FAIL)):
                prev = self._ring[c] / self._sums[c]          # columns of sum 1
                la = np.log(self._trans_t[c] @ prev) + (lp[c] - m[c])[:, None]
                la[:, slot] = np.log(nxt[c, :, slot])          # the new window is exact already
                top = la.max(axis=0)
                e = np.exp(la - top)
                total = e.sum(axis=0)
                nxt[c] = e / total
                sums[c] = 1.0
                d_scale[c] = top + np.log(total) + np.log(self._sums[c, 0])
                d_scale[c, slot] = top[slot] + np.log(total[slot])
        return d_scale


def score_windows(models: Models, X: np.ndarray, window: int,
                  lengths: Optional[Sequence[int]] = None) -> np.ndarray:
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
