"""Gaussian HMM with hmmlearn's API and EM estimator, in numpy.

The intent estimator (Fuchs & Belardinelli 2021, sections 4.1 and 4.3)
trains one Gaussian HMM per intention offline and scores the last window of
gaze features online. The paper used hmmlearn; this class keeps hmmlearn's
names, shapes and M-step formulas (priors included) so code moves over
unchanged, and fixes what breaks on this project's data, where degenerate
features are the normal case (AoI likelihoods near 0 or constant, the 0/1
grasp button):

* ``min_covar`` floors every variance (every eigenvalue, for full
  covariances) after each M-step. hmmlearn 0.3.3 documents it as a floor but
  adds it only at initialisation, so a constant column sends a variance to
  covars_prior / n_samples and a full covariance to singular.
* A state that no sample reaches keeps its means and covariances, and a state
  with no expected outgoing transition keeps its ``transmat_`` row
  (hmmlearn: NaN means and all-zero rows; its issues #101, #110, #285).
  "No" means below 1e-10 expected samples (transitions): the likelihood does
  not depend on these parameters, so EM stays monotone.
* Parameters are validated when set (construction, assignment, fit, load) and
  compiled once (log probabilities, emission weights); ``score`` does not
  re-validate (hmmlearn re-checks on every call, its #314). The arrays may be
  edited in place, as hmmlearn users do (``model.means_[0, 0] = 1``): the
  compiled form keeps the bytes it was built from, and a call that finds them
  changed validates and compiles again (a byte comparison of the four small
  arrays, about 2 us). A :class:`SlidingWindowScorer` copies the parameters
  when it is built.

Numerics. Forward and backward run in the log domain, shifted by the running
maximum at each step, ``log(exp(a - max a) @ A) + max a``, vectorised over
all sequences of a batch (sorted longest first, so step t works on a prefix).
Nothing underflows, whatever the sequence length or however far apart the
states' log-densities are. The only truncation is of states whose forward
(backward) probability is below 1e-308 of the most probable state's at the
same step. The same forward serves fit, score, score_samples, predict_proba
and :meth:`GaussianHMM.score_windows`. Viterbi is exact max-plus in the log
domain. Cost is a few numpy calls per time step of the longest sequence, so
many short sequences are cheap; sequences longer than 1500 samples are cut
into chunks that run at once, exactly (``_chunked_lattices``), so a single
20 000-sample sequence costs some 850 steps instead of 40 000 (still slower
than hmmlearn's C loop there; see bench/bench_hmm.py).

Deliberate differences to hmmlearn 0.3.3:

* ``covars_`` returns full matrices for every type, as hmmlearn's property
  does; ``_covars_`` is the compact form. For 'spherical' after a fit,
  hmmlearn returns shape (n_components * n_features, n, n), we return
  (n_components, n, n). The setter takes the compact or the full form.
* A scalar ``covars_prior`` for 'full'/'tied' means ``covars_prior * I``.
  hmmlearn adds the scalar to every matrix entry, a rank-one prior scale.
  Pass ``covars_prior * np.eye(n_features)`` to hmmlearn to reproduce ours.
* Initialisation: ``startprob_`` uniform, ``transmat_`` rows Dirichlet(1),
  ``means_`` by k-means++ (robust when there are fewer distinct samples than
  states). hmmlearn draws Dirichlet(1/n) rows, which start EM with
  near-zero transitions it cannot recover from.
* ``decode(algorithm='map')`` returns log P(X, path) of the path of
  per-sample most probable states, the quantity Viterbi returns for its own
  path, so the two are comparable (Viterbi's is never lower). hmmlearn
  returns the sum of the maximum posteriors, which is not a log-probability.
* ``implementation`` is accepted for compatibility; both values run the
  recursion above.
"""

import functools
import logging
import numbers
import sys
from collections import deque
from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple, Union

import numpy as np

from ._emissions import (COVARIANCE_TYPES, GaussianTable, check_covars, floor_covars,
                         full_covars, matmul_serial, n_features_of)

_log = logging.getLogger(__name__)

DECODER_ALGORITHMS = ("viterbi", "map")
_PARAM_CODES = "stmc"
_SUM_TOL = 1e-6          # probability vectors must sum to 1 within this
_MIN_OCCUPANCY = 1e-10   # expected samples (transitions) below which a state (row) is unvisited

# sequence lengths of a concatenated X (hmmlearn's `lengths`), None for one sequence
Lengths = Optional[Sequence[int]]
# hmmlearn's random_state: a seed, a RandomState, or None for numpy's global one
RandomState = Union[None, int, np.random.RandomState]


class NotFittedError(ValueError, AttributeError):
    """The model has no parameters yet: fit it or assign them."""


class ConvergenceMonitor:
    """EM progress and the stopping rule, as hmmlearn's.

    ``history`` holds the training log-likelihood at the start of each
    iteration (before its M-step), ``iter`` the iterations done.
    ``converged`` is true once ``iter == n_iter`` or the last gain is below
    ``tol``. Subclass and override ``converged`` for another rule.
    """

    def __init__(self, tol: float, n_iter: int, verbose: bool):
        self.tol = tol
        self.n_iter = n_iter
        self.verbose = verbose
        self.history = deque()
        self.iter = 0

    def __repr__(self):
        return (f"{type(self).__name__}(tol={self.tol}, n_iter={self.n_iter}, "
                f"iter={self.iter}, history={list(self.history)})")

    def _reset(self):
        self.iter = 0
        self.history.clear()

    def report(self, log_prob: float) -> None:
        if self.verbose:
            delta = log_prob - self.history[-1] if self.history else np.nan
            print(f"{self.iter + 1:>10d} {log_prob:>16.8f} {delta:>+16.8f}", file=sys.stderr)
        if self.history and log_prob - self.history[-1] < -np.sqrt(np.finfo(float).eps):
            # Only expected with priors (EM maximises the posterior, not the likelihood).
            _log.warning("EM log-likelihood decreased from %r to %r", self.history[-1], log_prob)
        self.history.append(log_prob)
        self.iter += 1

    @property
    def converged(self) -> bool:
        return (self.iter == self.n_iter
                or (len(self.history) >= 2 and self.history[-1] - self.history[-2] < self.tol))


# ---------------------------------------------------------------------------
# Recursions over a batch of sequences.
#
# Vectors are state-major, (n_states, n_sequences): the per-step maximum is
# then a reduction across rows, which numpy vectorises (a reduction along a
# short last axis is up to 20x slower). Lattices are *packed* time-major,
# like a PackedSequence: the columns of step t are the n_active[t] sequences
# still running, longest first, so every step reads and writes contiguous
# slices and nothing is gathered inside the loop.

class _Batch:
    """Sequences given as (first row, length) in one concatenated array."""

    def __init__(self, starts, lengths, packed=True):
        self.order = np.argsort(-lengths, kind="stable")
        self.starts = starts[self.order]
        self.lengths = lengths[self.order]
        self.n_active = np.searchsorted(-self.lengths, -np.arange(self.lengths[0]), side="left")
        if packed:
            self.ptr = np.concatenate([[0], np.cumsum(self.n_active)])
            step = np.repeat(np.arange(len(self.n_active)), self.n_active)
            seq = np.arange(self.ptr[-1]) - self.ptr[step]
            self.perm = self.starts[seq] + step      # packed column -> row
            self.last = self.ptr[self.lengths - 1] + np.arange(len(self.starts))
            nxt = self.n_active[1:]
            step = np.repeat(np.arange(len(nxt)), nxt)
            seq = np.arange(nxt.sum()) - np.concatenate([[0], np.cumsum(nxt)])[step]
            self.pair = (self.ptr[step] + seq, self.ptr[step + 1] + seq)  # columns (t, t + 1)

    def unsort(self, values):
        out = np.empty_like(values)
        out[self.order] = values
        return out

    def unpack(self, packed):
        out = np.empty(packed.shape[::-1], dtype=packed.dtype)
        out[self.perm] = packed.T
        return out


def _logsumexp0(a):
    m = np.maximum.reduce(a, axis=0)
    with np.errstate(under="ignore"):
        return m + np.log(np.exp(a - m).sum(axis=0))


def _forward(log_startprob, transmat, frames, batch, packed=True, prefixes=None, log_start=None,
             return_offset=False):
    """`log` P(x) of each sequence (input order), and the forward lattice if ``packed``.

    ``frames`` are the emission log-densities, packed (n_states, n_rows) if
    ``packed``; otherwise (n_rows, n_states) in row order, gathered step by
    step, which needs memory for one vector per sequence only (the batch
    window scorer runs one sequence per window). If ``prefixes`` is an
    (n_sequences, longest) array, the log-likelihood of every prefix of every
    sequence is written into it (sorted order; unpacked mode only).

    The lattice holds log alpha minus a per-sample constant (the running sum
    of the shifts): keeping the constant out keeps the values at the scale of
    one step's log-densities, so posteriors late in a long sequence, or after
    one extreme sample, keep full precision.
    """
    st, n_active, ptr = batch.starts, batch.n_active, getattr(batch, "ptr", None)
    k, n_seq = len(log_startprob), len(st)
    transmat_t = np.ascontiguousarray(transmat.T)
    out = np.empty_like(frames) if packed else np.empty((k, n_seq))
    offset = np.zeros(frames.shape[1] if packed else n_seq)
    first = frames[:, :n_seq] if packed else frames[st].T
    np.add(first, log_startprob[:, None] if log_start is None else log_start, out=out[:, :n_seq])
    tmp = np.empty((k, n_seq))
    with np.errstate(divide="ignore", under="ignore"):
        if prefixes is not None:
            prefixes[:, 0] = _logsumexp0(out)
        for t in range(1, len(n_active)):
            n = n_active[t]
            if packed:
                i, j = ptr[t - 1], ptr[t]
                prev, cur, f = out[:, i:i + n], out[:, j:j + n], frames[:, j:j + n]
                m = np.maximum.reduce(prev, axis=0)
                np.add(offset[i:i + n], m, out=offset[j:j + n])
            else:
                prev = cur = out[:, :n]
                f = frames[st[:n] + t].T
                m = np.maximum.reduce(prev, axis=0)
                offset[:n] += m
            e = tmp[:, :n]
            np.subtract(prev, m, out=e)
            np.exp(e, out=e)
            np.matmul(transmat_t, e, out=cur)
            np.log(cur, out=cur)
            cur += f
            if prefixes is not None:
                prefixes[:n, t] = _logsumexp0(cur) + offset[:n]
        if packed:
            log_prob = _logsumexp0(out[:, batch.last]) + offset[batch.last]
        else:
            log_prob = _logsumexp0(out) + offset
    log_prob = batch.unsort(log_prob)
    if return_offset:
        return log_prob, out, offset
    return (log_prob, out) if packed else log_prob


def _backward(transmat, frames, batch, log_end=None, return_offset=False):
    """`log` beta minus a per-sample constant, packed like ``frames``.

    ``log_end`` (n_states, n_sequences, sorted order) replaces log beta = 0 at
    each sequence's last sample; with ``return_offset`` the constants are
    returned too (log beta = lattice + offset).
    """
    n_active, ptr = batch.n_active, batch.ptr
    out = np.zeros_like(frames)
    if log_end is not None:
        out[:, batch.last] = log_end
    offset = np.zeros(frames.shape[1]) if return_offset else None
    tmp = np.empty((frames.shape[0], len(batch.starts)))
    with np.errstate(divide="ignore", under="ignore"):
        for t in range(len(n_active) - 2, -1, -1):
            n, i, j = n_active[t + 1], ptr[t], ptr[t + 1]
            v = tmp[:, :n]
            np.add(out[:, j:j + n], frames[:, j:j + n], out=v)
            m = np.maximum.reduce(v, axis=0)
            v -= m
            if offset is not None:
                np.add(offset[j:j + n], m, out=offset[i:i + n])
            np.exp(v, out=v)
            cur = out[:, i:i + n]
            np.matmul(transmat, v, out=cur)
            np.log(cur, out=cur)
    return (out, offset) if return_offset else out


# Long sequences. The loops above cost a few numpy calls per step of the
# longest sequence, so one sequence of 20 000 samples takes 20 000 steps
# (hmmlearn's C loop is faster there). Above _CHUNK_ABOVE samples the
# sequences are cut into chunks of about sqrt(length) samples that run at
# once, exactly. Forward: the forward vector at a chunk's end is linear in the
# one just before the chunk, so (1) every chunk runs once from every state
# (a row per state i, starting with A[i, :] * b; first chunks one row from
# startprob_), which gives each chunk's K x K transfer in the log domain;
# (2) the true vectors at the chunk ends follow chunk by chunk (a K x K
# log-sum-exp each); (3) every chunk runs again, one row, from its true start
# vector. Backward the same way from every end state. Steps: about
# 4 sqrt(length) + 2 (number of chunks) instead of 2 x length.
_CHUNK_ABOVE = 1500


def _logsumexp(a, axis):
    m = np.max(a, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(under="ignore", divide="ignore"):
        return np.squeeze(m, axis=axis) + np.log(np.exp(a - m).sum(axis=axis))


def _chunk_rows(single, k):
    """Rows of a chunk batch: one for each chunk where ``single``, else k (states 0..k-1).

    Returns (chunk of each row, state of each row or -1, row of each single chunk (-1 elsewhere),
    (n_chunks, k) row of each (chunk, state) of the others (-1 elsewhere)).
    """
    one, many = np.flatnonzero(single), np.flatnonzero(~single)
    chunk = np.concatenate([one, np.repeat(many, k)])
    state = np.concatenate([np.full(len(one), -1), np.tile(np.arange(k), len(many))])
    row_single = np.full(len(single), -1)
    row_single[one] = np.arange(len(one))
    row_state = np.full((len(single), k), -1)
    row_state[many] = len(one) + np.arange(len(many) * k).reshape(-1, k)
    return chunk, state, row_single, row_state


def _at(values, offset, batch, cols):
    """True log values (n_states, n_sequences, input order) at packed columns ``cols`` (sorted
    order)."""
    inv = np.empty_like(batch.order)
    inv[batch.order] = np.arange(len(inv))
    c = cols[inv]
    return values[:, c] + offset[c]


def _chunked_lattices(log_startprob, transmat, rows, starts, lengths, backward=True):
    """(log P per sequence, log alpha, log beta or None), in row order (n_states, n_rows).

    ``rows`` are the emission log-densities (n_states, n_rows) in row order;
    the sequences, (starts, lengths) into it, must cover every row once. See
    the comment above.
    """
    k = len(log_startprob)
    width = max(16, int(np.ceil(np.sqrt(lengths.max()))))
    nc = -(-lengths // width)
    seq = np.repeat(np.arange(len(starts)), nc)
    c = np.arange(nc.sum()) - np.repeat(np.cumsum(nc) - nc, nc)
    a = starts[seq] + c * width
    ln = np.minimum(width, lengths[seq] - c * width)
    first, last = c == 0, c == nc[seq] - 1
    with np.errstate(divide="ignore"):
        log_a = np.log(transmat)
    zeros = np.zeros(k)
    n_ch = len(a)

    # forward (1): every chunk from every previous state (first chunks: from startprob_)
    f_chunk, f_state, f_single, f_rows = _chunk_rows(first, k)
    fb = _Batch(a[f_chunk], ln[f_chunk])
    # (rows, k)
    start = np.where(f_state[:, None] < 0, log_startprob[None, :], log_a[np.maximum(f_state, 0)])
    _, lat, off = _forward(zeros, transmat, rows[:, fb.perm], fb, log_start=start[fb.order].T,
                           return_offset=True)
    at_end = _at(lat, off, fb, fb.last)                                 # (k, rows)
    # (2) the true forward vector at every chunk's last sample
    end = np.empty((n_ch, k))
    end[first] = at_end[:, f_single[first]].T
    for cc in range(1, int(nc.max())):
        chs = np.flatnonzero(c == cc)
        # (k state, chunks, k previous)
        loc = at_end[:, f_rows[chs]]
        end[chs] = _logsumexp(loc + end[chs - 1][None, :, :], axis=2).T
    log_prob = _logsumexp(end[last], axis=1)
    # (3) every chunk once more, from its true start
    start = np.tile(log_startprob, (n_ch, 1))
    oth = np.flatnonzero(~first)
    start[oth] = _logsumexp(end[oth - 1][:, :, None] + log_a[None, :, :], axis=1)
    fb = _Batch(a, ln)
    _, lat, off = _forward(zeros, transmat, rows[:, fb.perm], fb, log_start=start[fb.order].T,
                           return_offset=True)
    alpha = np.ascontiguousarray(fb.unpack(lat + off).T)
    if not backward:
        return log_prob, alpha, None

    # backward (1): every chunk to every end state (last chunks: to beta = 1)
    b_chunk, b_state, b_single, b_rows = _chunk_rows(last, k)
    bb = _Batch(a[b_chunk], ln[b_chunk])
    log_end = np.where(b_state[:, None] < 0, 0.0,
                       np.where(np.arange(k)[None, :] == b_state[:, None], 0.0, -np.inf))
    lat, off = _backward(transmat, rows[:, bb.perm], bb, log_end=log_end[bb.order].T,
                         return_offset=True)
    # (k, rows): beta at each row's first sample
    at_first = _at(lat, off, bb, np.arange(len(bb.starts)))
    # one step back: beta at the sample before each chunk
    # (k, rows)
    pre = _logsumexp(log_a[:, :, None] + (rows[:, a[b_chunk]] + at_first)[None, :, :], axis=1)
    # (2) the true backward vector at every chunk's last sample
    e_beta = np.zeros((n_ch, k))
    for cc in range(int(nc.max()) - 2, -1, -1):
        chs = np.flatnonzero((c == cc) & ~last)
        nxt = chs + 1
        nl = last[nxt]
        e_beta[chs[nl]] = pre[:, b_single[nxt[nl]]].T
        m = nxt[~nl]
        if len(m):
            e_beta[chs[~nl]] = _logsumexp(pre[:, b_rows[m]] + e_beta[m][None, :, :], axis=2).T
    # (3) every chunk once more, to its true end
    bb = _Batch(a, ln)
    lat, off = _backward(transmat, rows[:, bb.perm], bb, log_end=e_beta[bb.order].T,
                         return_offset=True)
    beta = np.ascontiguousarray(bb.unpack(lat + off).T)
    return log_prob, alpha, beta


def _lattices(log_startprob, transmat, frames, batch, backward=True):
    """(log P per sequence in input order, packed log alpha, packed log beta or None).

    Each lattice is exact up to a per-sample constant, which cancels in the
    posteriors and the expected transitions.
    """
    if batch.lengths[0] <= _CHUNK_ABOVE:
        log_prob, alpha = _forward(log_startprob, transmat, frames, batch)
        return log_prob, alpha, (_backward(transmat, frames, batch) if backward else None)
    rows = np.ascontiguousarray(batch.unpack(frames).T)
    log_prob, alpha, beta = _chunked_lattices(log_startprob, transmat, rows, batch.starts,
                                              batch.lengths, backward)
    return (batch.unsort(log_prob), alpha[:, batch.perm],
            beta[:, batch.perm] if beta is not None else None)


def _posteriors(log_alpha, log_beta):
    """P(z_t | x), packed, normalised sample by sample (the constants cancel)."""
    g = log_alpha + log_beta
    g -= np.maximum.reduce(g, axis=0)
    with np.errstate(under="ignore"):
        np.exp(g, out=g)
    g /= g.sum(axis=0)
    return g


def _xi_sum(log_alpha, log_beta, frames, transmat, batch):
    """Expected transition counts: sum over t of P(z_t = i, z_t+1 = j | x).

    xi_t is proportional to u_t(i) A_ij w_t(j) with u = exp(log alpha_t - max)
    and w = exp(log b_t+1 + log beta_t+1 - max). Normalising each t by its own
    sum (instead of subtracting log P(x)) keeps every factor in [0, 1] and
    turns the (t, i, j) sum into one (i, t) @ (t, j) matmul.
    """
    cur, nxt = batch.pair
    if len(cur) == 0:
        return np.zeros_like(transmat)
    la = log_alpha[:, cur]
    lw = frames[:, nxt] + log_beta[:, nxt]
    with np.errstate(under="ignore", divide="ignore"):
        u = np.exp(la - np.maximum.reduce(la, axis=0))
        w = np.exp(lw - np.maximum.reduce(lw, axis=0))
        norm = (matmul_serial(transmat.T, u) * w).sum(axis=0)
        w *= np.where(norm > 0, 1.0 / np.where(norm > 0, norm, 1.0), 0.0)
        # products of probabilities in [0, 1]: an underflow to 0 is a negligible count
        return transmat * matmul_serial(u, w.T)


def _viterbi(log_startprob, log_transmat, frames, batch):
    """(log P(best path, x) per sequence in input order, packed path).

    Exact max-plus in the log domain; each column is shifted to max 0 (the
    shifts summed apart) so that near-ties are resolved at full precision.
    """
    n_active, ptr, n_seq = batch.n_active, batch.ptr, len(batch.starts)
    d = np.empty_like(frames)
    offset = np.zeros(frames.shape[1])
    back = np.empty(frames.shape, dtype=np.intp)
    d[:, :n_seq] = frames[:, :n_seq] + log_startprob[:, None]
    for t in range(1, len(n_active)):
        n, i, j = n_active[t], ptr[t - 1], ptr[t]
        prev = d[:, i:i + n]
        m = np.maximum.reduce(prev, axis=0)
        s = (prev - m)[:, None, :] + log_transmat[:, :, None]     # (from, to, sequence)
        back[:, j:j + n] = s.argmax(axis=0)
        np.add(np.maximum.reduce(s, axis=0), frames[:, j:j + n], out=d[:, j:j + n])
        np.add(offset[i:i + n], m, out=offset[j:j + n])
    final = d[:, batch.last]
    state = final.argmax(axis=0)
    path = np.empty(frames.shape[1], dtype=np.intp)
    path[batch.last] = state
    for t in range(len(n_active) - 1, 0, -1):
        n, i = n_active[t], ptr[t]
        path[ptr[t - 1]:ptr[t - 1] + n] = back[path[i:i + n], np.arange(i, i + n)]
    log_prob = final[state, np.arange(n_seq)] + offset[batch.last]
    return batch.unsort(log_prob), path


# ---------------------------------------------------------------------------
# Input checks and helpers.

def _rng(random_state):
    """The generator for random_state: None is numpy's global RandomState (as in hmmlearn and
    scikit-learn, so a script that calls np.random.seed is reproducible), an int seeds a new
    Generator."""
    if isinstance(random_state, (np.random.Generator, np.random.RandomState)):
        return random_state
    if random_state is None:
        return np.random   # the module's functions draw from the global RandomState
    return np.random.default_rng(random_state)


def _sequences(n_samples, lengths):
    """(starts, lengths) of the sequences in X, checked."""
    if lengths is None:
        return np.array([0]), np.array([n_samples])
    lens = np.asarray(lengths)
    if lens.ndim != 1 or lens.size == 0:
        raise ValueError(f"lengths must be a non-empty 1-D sequence, got shape {lens.shape}")
    if not np.issubdtype(lens.dtype, np.integer):
        if not (np.issubdtype(lens.dtype, np.floating) and np.all(lens == np.round(lens))):
            raise ValueError(f"lengths must be integers, got {lengths!r}")
    lens = lens.astype(np.intp)
    if (lens < 1).any():
        i = int(np.argmax(lens < 1))
        raise ValueError(f"lengths[{i}] is {lens[i]}: every sequence needs at least one sample")
    if lens.sum() != n_samples:
        raise ValueError(f"lengths sum to {lens.sum()} but X has {n_samples} samples")
    return np.concatenate([[0], np.cumsum(lens)[:-1]]), lens


def _check_X(X, lengths, n_features):
    try:
        X = np.asarray(X, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"X is not a float array ({e})") from None
    if X.ndim != 2:
        raise ValueError(f"X must be 2-D (n_samples, n_features), got shape {X.shape}")
    if X.shape[0] == 0:
        raise ValueError("X has no samples")
    if n_features is not None and X.shape[1] != n_features:
        raise ValueError(f"X has {X.shape[1]} features, the model has {n_features}")
    bad = ~np.isfinite(X)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ValueError(f"X[{r}, {c}] is {X[r, c]}")
    return (X,) + _sequences(len(X), lengths)


def _check_stochastic(name, value, shape):
    """Probability vector(s) summing to 1 over the last axis, renormalised exactly."""
    try:
        p = np.array(value, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} is not a float array ({e})") from None
    if p.shape != shape:
        raise ValueError(f"{name} has shape {p.shape}, expected {shape}")
    bad = np.argwhere(~np.isfinite(p) | (p < 0) | (p > 1))
    if bad.size:
        raise ValueError(f"{name}{bad[0].tolist()} = {p[tuple(bad[0])]} is not a probability")
    sums = p.sum(axis=-1, keepdims=True)
    off = np.flatnonzero(np.abs(sums - 1) > _SUM_TOL)
    if off.size:
        where = f" row {off[0]}" if p.ndim == 2 else ""
        raise ValueError(f"{name}{where} sums to {round(float(sums.flat[off[0]]), 12)!r}")
    # Renormalised so the recursions see exact distributions, except where
    # already exact to rounding: then a saved model loads back bit for bit.
    return np.where(np.abs(sums - 1) > 1e-12, p / sums, p)


def _kmeans(X, k, rng, n_init=3, n_iter=50, tol=1e-4):
    """Centres by Lloyd's k-means from k-means++ seeds (best of n_init).

    Stops when the centres move less than ``tol`` times the data's spread
    (as scikit-learn does); an HMM initialisation needs no more. Handles
    fewer distinct points than k (duplicate centres) and keeps the centre of
    a cluster that empties.
    """
    n = len(X)
    still = (tol ** 2) * X.var(axis=0).sum()
    sq = (X * X).sum(axis=1)
    xt = np.ascontiguousarray(X.T)   # distances as (k, n): argmin across rows is vectorised
    best, best_cost = None, np.inf
    for _ in range(n_init):
        idx = [rng.choice(n)]
        d2 = ((X - X[idx[0]]) ** 2).sum(axis=1)
        for _ in range(1, k):
            total = d2.sum()
            i = rng.choice(n, p=d2 / total) if total > 0 else rng.choice(n)
            idx.append(i)
            d2 = np.minimum(d2, ((X - X[i]) ** 2).sum(axis=1))
        centres = X[idx].copy()
        for _ in range(n_iter):
            dist = (centres * centres).sum(axis=1)[:, None] - 2.0 * matmul_serial(centres, xt) + sq
            label = dist.argmin(axis=0)
            counts = np.bincount(label, minlength=k)
            sums = np.stack([np.bincount(label, X[:, f], minlength=k) for f in range(X.shape[1])],
                            axis=1)
            new = np.where(counts[:, None] > 0, sums / np.maximum(counts, 1)[:, None], centres)
            moved = ((new - centres) ** 2).sum(axis=1).max()
            centres = new
            if moved <= still:
                break
        cost = np.maximum(dist[label, np.arange(n)], 0).sum()
        if cost < best_cost:
            best, best_cost = centres, cost
    return best


class _Compiled(NamedTuple):
    log_startprob: np.ndarray
    transmat: np.ndarray
    log_transmat: np.ndarray
    table: GaussianTable
    n_features: int
    source: tuple      # the parameters' bytes it was built from (in-place edits are seen)


_PARAM_NAMES = ("startprob_", "transmat_", "means_", "_covars_")


def _underflow_ok(method):
    """Run ``method`` with floating-point underflow ignored, whatever np.errstate the caller set.

    Underflow here is always benign: a probability or posterior in [0, 1] that
    rounds to 0 (the log-domain recursions never need it). Callers that raise
    on underflow, as some test suites do, can still fit and score.
    """
    @functools.wraps(method)
    def wrapped(*args, **kwargs):
        with np.errstate(under="ignore"):
            return method(*args, **kwargs)
    return wrapped


def _parameter(name, doc):
    def fget(self):
        try:
            return self._params[name]
        except KeyError:
            raise AttributeError(f"{name} is not set: fit the model or assign it") from None

    def fset(self, value):
        self._set(name, self._check_parameter(name, value))

    return property(fget, fset, doc=doc)


# A long class on purpose: it is hmmlearn's GaussianHMM interface (hyperparameters, checked
# parameter properties, fit, score, decode, predict, sample, aic/bic) in one object, so that a
# reader who knows hmmlearn finds each method where it expects it; the numerics are the module's
# functions above, which the methods call.
class GaussianHMM:
    """Hidden Markov model with Gaussian emissions (hmmlearn-compatible).

    Parameters are hmmlearn's, with the same meaning and defaults
    (``min_covar`` is a floor throughout fitting, see the module docstring).
    ``params`` / ``init_params`` take any of 's' (startprob), 't' (transmat),
    'm' (means), 'c' (covars).

    Attributes: ``startprob_`` (n,), ``transmat_`` (n, n), ``means_`` (n, f),
    ``covars_`` (n, f, f) for every covariance type, ``_covars_`` compact
    (see :mod:`._emissions`), ``n_features``, ``monitor_``.
    """

    startprob_ = _parameter("startprob_", "Initial state distribution, shape (n_components,).")
    transmat_ = _parameter("transmat_", "Transition matrix, rows sum to 1, shape (n, n).")
    means_ = _parameter("means_", "State means, shape (n_components, n_features).")
    _covars_ = _parameter("_covars_", "Covariances in the compact form of covariance_type.")

    def __init__(self, n_components: int = 1, covariance_type: str = "diag",
                 min_covar: float = 1e-3, startprob_prior: Any = 1.0, transmat_prior: Any = 1.0,
                 means_prior: Any = 0, means_weight: Any = 0, covars_prior: Any = 1e-2,
                 covars_weight: Any = 1, algorithm: str = "viterbi",
                 random_state: RandomState = None, n_iter: int = 10, tol: float = 1e-2,
                 verbose: bool = False, params: str = "stmc", init_params: str = "stmc",
                 implementation: str = "log"):
        self.n_components = n_components
        self.covariance_type = covariance_type
        self.min_covar = min_covar
        self.startprob_prior = startprob_prior
        self.transmat_prior = transmat_prior
        self.means_prior = means_prior
        self.means_weight = means_weight
        self.covars_prior = covars_prior
        self.covars_weight = covars_weight
        self.algorithm = algorithm
        self.random_state = random_state
        self.n_iter = n_iter
        self.tol = tol
        self.verbose = verbose
        self.params = params
        self.init_params = init_params
        self.implementation = implementation
        self._check_hyperparameters()
        self.monitor_ = ConvergenceMonitor(tol, n_iter, verbose)
        self._params = {}
        self._trusted = {}      # name -> the bytes of the value as it was checked
        self._n_features = None
        self._compiled_cache = None

    def __repr__(self):
        return (f"{type(self).__name__}(n_components={self.n_components}, "
                f"covariance_type={self.covariance_type!r}, min_covar={self.min_covar}, "
                f"n_iter={self.n_iter}, tol={self.tol})")

    # -- parameters ---------------------------------------------------------

    @property
    def covars_(self) -> np.ndarray:
        """Covariance matrices, (n_components, n_features, n_features) for every type."""
        return full_covars(self._covars_, self.covariance_type, self.n_components, self.n_features)

    @covars_.setter
    def covars_(self, value: np.ndarray) -> None:
        self._covars_ = value

    @property
    def n_features(self) -> int:
        if "means_" in self._params:
            return self._params["means_"].shape[1]
        if "_covars_" in self._params:
            nf = n_features_of(self._params["_covars_"], self.covariance_type)
            if nf is not None:
                return nf
        if self._n_features is not None:
            return self._n_features
        raise AttributeError("n_features is not known: set means_ or fit the model")

    @n_features.setter
    def n_features(self, value: int) -> None:
        if not isinstance(value, numbers.Integral) or isinstance(value, bool) or value < 1:
            raise ValueError(f"n_features must be a positive integer, got {value!r}")
        known = self.n_features if ("means_" in self._params
                                    or "_covars_" in self._params) else None
        if known is not None and known != value and not (
                "means_" not in self._params and self.covariance_type == "spherical"):
            raise ValueError(f"n_features = {value}, but the parameters are for {known} features")
        self._n_features = int(value)

    def _check_hyperparameters(self):
        def positive_int(name, value, minimum):
            if not isinstance(value, numbers.Integral) or isinstance(value,
                                                                     bool) or value < minimum:
                raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
        positive_int("n_components", self.n_components, 1)
        positive_int("n_iter", self.n_iter, 0)
        if self.covariance_type not in COVARIANCE_TYPES:
            raise ValueError(f"covariance_type must be one of {COVARIANCE_TYPES}, "
                             f"got {self.covariance_type!r}")
        if not (isinstance(self.min_covar, numbers.Real) and np.isfinite(self.min_covar)
                and self.min_covar > 0):
            raise ValueError(f"min_covar must be a positive number, got {self.min_covar!r}")
        if not isinstance(self.tol, numbers.Real) or np.isnan(self.tol):
            raise ValueError(f"tol must be a number, got {self.tol!r}")
        for name in ("params", "init_params"):
            value = getattr(self, name)
            if not isinstance(value, str) or not set(value) <= set(_PARAM_CODES):
                raise ValueError(f"{name} may contain only the letters {_PARAM_CODES!r}, got "
                                 f"{value!r}")
        if self.algorithm not in DECODER_ALGORITHMS:
            raise ValueError(f"algorithm must be one of {DECODER_ALGORITHMS}, got "
                             f"{self.algorithm!r}")
        if self.implementation not in ("log", "scaling"):
            raise ValueError(f"implementation must be 'log' or 'scaling', got "
                             f"{self.implementation!r}")
        for name in ("startprob_prior", "transmat_prior", "means_prior", "means_weight",
                     "covars_prior", "covars_weight"):
            value = np.asarray(getattr(self, name), dtype=float)
            if not np.isfinite(value).all():
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")

    def _check_parameter(self, name, value):
        k = self.n_components
        if name == "startprob_":
            return _check_stochastic(name, value, (k,))
        if name == "transmat_":
            return _check_stochastic(name, value, (k, k))
        if name == "means_":
            try:
                m = np.array(value, dtype=float)
            except (TypeError, ValueError) as e:
                raise ValueError(f"means_ is not a float array ({e})") from None
            if m.ndim != 2 or m.shape[0] != k:
                raise ValueError(f"means_ has shape {m.shape}, expected ({k}, n_features)")
            bad = np.argwhere(~np.isfinite(m))
            if bad.size:
                raise ValueError(f"means_{bad[0].tolist()} is {m[tuple(bad[0])]}")
            return m
        return check_covars(value, self.covariance_type, k, None, name="covars_")

    def _set(self, name, value):
        """Store a checked (or internally computed) value; an in-place edit of it later is
        checked when the model is next compiled."""
        value = np.array(value, dtype=float)
        self._params[name] = value
        self._trusted[name] = value.tobytes()
        self._compiled_cache = None

    def _compiled(self):
        """Validated, precomputed parameters; rebuilt only after a parameter changes."""
        c = self._compiled_cache
        params = self._params
        if c is not None and all(params[n].tobytes() == b for n, b in zip(_PARAM_NAMES, c.source)):
            return c
        missing = [n for n in _PARAM_NAMES if n not in params]
        if missing:
            raise NotFittedError(f"{type(self).__name__} is not fitted: "
                                 f"{', '.join(n.lstrip('_') for n in missing)} not set")
        source = tuple(params[n].tobytes() for n in _PARAM_NAMES)
        # The compiled form gets arrays of its own, which later edits cannot reach; a value
        # edited in place since it was checked is checked again, as an assignment would be.
        p = {n: (params[n].copy() if b == self._trusted[n]
                 else self._check_parameter(n, params[n]))
             for n, b in zip(_PARAM_NAMES, source)}
        k, nf = self.n_components, p["means_"].shape[1]
        for name in ("startprob_", "transmat_",
                     "means_") + (("_covars_",) if self.covariance_type != "tied" else ()):
            if p[name].shape[0] != k:
                raise ValueError(f"{name.lstrip('_')} is for {p[name].shape[0]} states but "
                                 f"n_components is {k}")
        cnf = n_features_of(p["_covars_"], self.covariance_type)
        if cnf is not None and cnf != nf:
            raise ValueError(f"covars_ are for {cnf} features but means_ has {nf}")
        with np.errstate(divide="ignore"):
            c = _Compiled(np.log(p["startprob_"]), p["transmat_"], np.log(p["transmat_"]),
                          GaussianTable([(p["means_"], p["_covars_"], self.covariance_type)]), nf,
                          source)
        self._compiled_cache = c
        return c

    # -- inference ----------------------------------------------------------

    def _packed(self, X, lengths):
        """Checked X, its batch, and the packed emission log-densities."""
        c = self._compiled()
        X, starts, lens = _check_X(X, lengths, c.n_features)
        batch = _Batch(starts, lens)
        Xp = X[batch.perm]
        return c, Xp, batch, np.ascontiguousarray(c.table.log_prob(Xp).T)

    @_underflow_ok
    def score(self, X: np.ndarray, lengths: Lengths = None) -> float:
        """Log-likelihood of X (summed over its sequences)."""
        c, _, batch, frames = self._packed(X, lengths)
        return float(_lattices(c.log_startprob, c.transmat, frames, batch,
                               backward=False)[0].sum())

    @_underflow_ok
    def score_samples(self, X: np.ndarray, lengths: Lengths = None) -> Tuple[float, np.ndarray]:
        """(log-likelihood of X, posteriors (n_samples, n_components))."""
        c, _, batch, frames = self._packed(X, lengths)
        log_prob, log_alpha, log_beta = _lattices(c.log_startprob, c.transmat, frames, batch)
        post = _posteriors(log_alpha, log_beta)
        return float(log_prob.sum()), batch.unpack(post)

    def predict_proba(self, X: np.ndarray, lengths: Lengths = None) -> np.ndarray:
        return self.score_samples(X, lengths)[1]

    @_underflow_ok
    def decode(self, X: np.ndarray, lengths: Lengths = None,
               algorithm: Optional[str] = None) -> Tuple[float, np.ndarray]:
        """(log-probability, state sequence) by Viterbi or by per-sample MAP."""
        algorithm = algorithm or self.algorithm
        if algorithm not in DECODER_ALGORITHMS:
            raise ValueError(f"algorithm must be one of {DECODER_ALGORITHMS}, got {algorithm!r}")
        if algorithm == "map":
            path = self.predict_proba(X, lengths).argmax(axis=1)
            return self._path_log_prob(X, lengths, path), path
        c, _, batch, frames = self._packed(X, lengths)
        log_prob, path = _viterbi(c.log_startprob, c.log_transmat, frames, batch)
        return float(log_prob.sum()), batch.unpack(path[None])[:, 0]

    def _path_log_prob(self, X, lengths, path):
        """`log` P(X, path), summed over the sequences; -inf where the path takes an impossible
        step (per-sample MAP states need not form a possible path)."""
        c = self._compiled()
        X, starts, _ = _check_X(X, lengths, c.n_features)
        steps = c.log_transmat[path[:-1], path[1:]]
        steps[starts[1:] - 1] = 0.0           # no transition into a sequence's first sample
        emissions = c.table.log_prob(X)[np.arange(len(X)), path]
        return float(c.log_startprob[path[starts]].sum() + steps.sum() + emissions.sum())

    def predict(self, X: np.ndarray, lengths: Lengths = None) -> np.ndarray:
        return self.decode(X, lengths)[1]

    @_underflow_ok
    def score_windows(self, X: np.ndarray, window: int, lengths: Lengths = None) -> np.ndarray:
        """Log-likelihood of the window of ``window`` samples ending at each sample.

        Entry t is ``score(X[max(s, t - window + 1):t + 1])`` where s is the
        first sample of t's sequence: near a sequence start the window is
        shorter (the score of what has arrived, as the streaming scorer
        reports it). All windows run as one batch through the forward pass.
        """
        if not isinstance(window, numbers.Integral) or window < 1:
            raise ValueError(f"window must be a positive integer number of samples, got "
                             f"{window!r}")
        c = self._compiled()
        X, starts, lens = _check_X(X, lengths, c.n_features)
        t = np.arange(len(X))
        win_len = np.minimum(t - np.repeat(starts, lens) + 1, window)
        return _forward(c.log_startprob, c.transmat, c.table.log_prob(X),
                        _Batch(t - win_len + 1, win_len, packed=False), packed=False)

    @_underflow_ok
    def score_prefixes(self, X: np.ndarray, max_len: int, starts: Optional[np.ndarray] = None,
                       lengths: Lengths = None) -> np.ndarray:
        """Log-likelihood of ``X[s:s + L]`` for every start s and L = 1..max_len.

        Returns (n_starts, max_len); entry [i, L - 1] is
        ``score(X[starts[i]:starts[i] + L])``, NaN where that runs past the
        end of the sequence. ``starts`` defaults to every sample. One batched
        forward pass gives every window length at once, e.g. for a sweep of
        the window Delta t (the paper's Fig. 12).
        """
        if not isinstance(max_len, numbers.Integral) or max_len < 1:
            raise ValueError(f"max_len must be a positive integer, got {max_len!r}")
        c = self._compiled()
        X, seq_starts, lens = _check_X(X, lengths, c.n_features)
        starts = np.arange(len(X)) if starts is None else np.asarray(starts, dtype=np.intp)
        if starts.ndim != 1 or starts.size == 0 or starts.min() < 0 or starts.max() >= len(X):
            raise ValueError(f"starts must be sample indices in [0, {len(X)}), got {starts!r}")
        ends = np.repeat(seq_starts + lens, lens)[starts]
        batch = _Batch(starts, np.minimum(ends - starts, max_len), packed=False)
        table = np.full((len(starts), max_len), np.nan)
        _forward(c.log_startprob, c.transmat, c.table.log_prob(X), batch, packed=False,
                 prefixes=table[:, :batch.lengths[0]])
        return batch.unsort(table)

    @_underflow_ok
    def sample(self, n_samples: int = 1, random_state: RandomState = None,
               currstate: Optional[int] = None) -> Tuple[np.ndarray, np.ndarray]:
        """(X, states) drawn from the model; ``currstate`` fixes the first state."""
        c = self._compiled()
        rng = _rng(self.random_state if random_state is None else random_state)
        u = rng.random(n_samples)
        cdf0 = np.cumsum(self.startprob_)
        cdf = np.cumsum(self.transmat_, axis=1)
        cdf0 /= cdf0[-1]
        cdf /= cdf[:, -1:]
        states = np.empty(n_samples, dtype=np.intp)
        s = int(currstate) if currstate is not None else int(cdf0.searchsorted(u[0], side="right"))
        states[0] = s
        for t in range(1, n_samples):
            s = int(cdf[s].searchsorted(u[t], side="right"))
            states[t] = s
        chol = np.linalg.cholesky(self.covars_)
        z = rng.standard_normal((n_samples, c.n_features))
        return self.means_[states] + np.einsum("tij,tj->ti", chol[states], z), states

    def _n_fit_scalars(self, n_features=None):
        """Free scalars per parameter code ('s', 't', 'm', 'c')."""
        k, f = self.n_components, self.n_features if n_features is None else n_features
        cov = {"spherical": k, "diag": k * f, "full": k * f * (f + 1) // 2,
               "tied": f * (f + 1) // 2}[self.covariance_type]
        return {"s": k - 1, "t": k * (k - 1), "m": k * f, "c": cov}

    def _n_free_parameters(self):
        return sum(self._n_fit_scalars().values())

    def aic(self, X: np.ndarray, lengths: Lengths = None) -> float:
        return -2 * self.score(X, lengths) + 2 * self._n_free_parameters()

    def bic(self, X: np.ndarray, lengths: Lengths = None) -> float:
        return -2 * self.score(X, lengths) + self._n_free_parameters() * np.log(len(X))

    # -- training -----------------------------------------------------------

    @_underflow_ok
    def fit(self, X: np.ndarray, lengths: Lengths = None) -> "GaussianHMM":
        """Baum-Welch (MAP with hmmlearn's priors) from the parameters in init_params."""
        self._check_hyperparameters()
        X, starts, lens = _check_X(X, lengths, None)
        self._init(X, lens)
        c = self._compiled()
        if X.shape[1] != c.n_features:
            raise ValueError(f"X has {X.shape[1]} features, the model has {c.n_features}")
        batch = _Batch(starts, lens)
        Xp = X[batch.perm]   # EM runs in packed order throughout
        self.monitor_.tol, self.monitor_.n_iter = self.tol, self.n_iter
        self.monitor_.verbose = self.verbose
        self.monitor_._reset()
        for _ in range(self.n_iter):
            stats, log_prob = self._estep(Xp, batch)
            self._mstep(stats)
            self.monitor_.report(log_prob)
            if self.monitor_.converged:
                break
        return self

    def _init(self, X, lengths=None):
        """Initial parameters for fitting X: those in init_params and those not set.

        ``lengths`` is taken for hmmlearn's signature; the initialisation does not use it.
        """
        X = _check_X(X, None, None)[0]
        rng = _rng(self.random_state)
        k = self.n_components
        n_scalars = sum(v for code, v in self._n_fit_scalars(X.shape[1]).items()
                        if code in self.params)
        if X.size < n_scalars or len(X) < k:
            _log.warning("%d samples of %d features (%d values) for %d states with %d free "
                         "parameters: fitting will find a degenerate solution", len(X), X.shape[1],
                         X.size, k, n_scalars)

        def needs(code, name):
            if code in self.init_params:
                if name in self._params:
                    _log.warning("%s is set but will be overwritten during initialization, "
                                 "because init_params contains %r (remove it to keep the value)",
                                 name.strip("_"), code)
                return True
            return name not in self._params

        if needs("s", "startprob_"):
            self._set("startprob_", np.full(k, 1.0 / k))
        if needs("t", "transmat_"):
            self._set("transmat_", rng.dirichlet(np.ones(k), size=k))
        if needs("m", "means_"):
            self._set("means_", _kmeans(X, k, rng))
        if needs("c", "_covars_"):
            nf = X.shape[1]
            cv = np.atleast_2d(np.cov(X.T, bias=len(X) < 2)) + self.min_covar * np.eye(nf)
            cv = {"spherical": lambda: np.full(k, np.trace(cv) / nf),
                  "diag": lambda: np.tile(np.diag(cv), (k, 1)),
                  "full": lambda: np.tile(cv, (k, 1, 1)),
                  "tied": lambda: cv}[self.covariance_type]()
            self._set("_covars_", cv)

    def _estep(self, Xp, batch):
        c = self._compiled()
        frames = np.ascontiguousarray(c.table.log_prob(Xp).T)
        log_prob, log_alpha, log_beta = _lattices(c.log_startprob, c.transmat, frames, batch)
        stats = {}
        if "t" in self.params:
            stats["trans"] = _xi_sum(log_alpha, log_beta, frames, c.transmat, batch)
        post = _posteriors(log_alpha, log_beta)   # (n_components, n_samples), packed
        if "s" in self.params:
            stats["start"] = post[:, :len(batch.starts)].sum(axis=1)
        if "m" in self.params or "c" in self.params:
            stats["post"] = post.sum(axis=1)
            stats["obs"] = matmul_serial(post, Xp)
        if "c" in self.params:
            if self.covariance_type in ("spherical", "diag"):
                stats["obs**2"] = matmul_serial(post, Xp * Xp)
            else:
                stats["obs*obs.T"] = np.stack([matmul_serial((Xp * p[:, None]).T, Xp)
                                               for p in post])
        return stats, float(log_prob.sum())

    def _mstep(self, stats):
        # hmmlearn's MAP updates (Huang, Acero & Hon, Spoken Language Processing,
        # pp. 443-445), plus the floor and the guards for unvisited states.
        if "s" in self.params:
            sp = np.maximum(self.startprob_prior - 1 + stats["start"], 0)
            sp = np.where(self.startprob_ == 0, 0, sp)  # structural zeros stay
            if sp.sum() > 0:
                self._set("startprob_", sp / sp.sum())
        if "t" in self.params:
            tm = np.maximum(self.transmat_prior - 1 + stats["trans"], 0)
            tm = np.where(self.transmat_ == 0, 0, tm)
            rows = tm.sum(axis=1, keepdims=True)
            # (Almost) no expected transition out of a state says nothing about its row.
            seen = rows > _MIN_OCCUPANCY
            self._set("transmat_", np.where(seen, tm / np.where(seen, rows, 1.0), self.transmat_))
        if "m" not in self.params and "c" not in self.params:
            return
        post = stats["post"]
        visited = post > _MIN_OCCUPANCY
        if "m" in self.params:
            denom = self.means_weight + post[:, None]
            means = ((self.means_weight * self.means_prior + stats["obs"])
                     / np.where(visited[:, None], denom, 1.0))
            self._set("means_", np.where(visited[:, None], means, self.means_))
        if "c" in self.params:
            self._set("_covars_", self._covariance_update(stats, post, visited))

    def _covariance_update(self, stats, post, visited):
        means, obs = self.means_, stats["obs"]
        meandiff = means - self.means_prior
        old = self._covars_
        if self.covariance_type in ("spherical", "diag"):
            c_n = (self.means_weight * meandiff ** 2 + stats["obs**2"]
                   - 2 * means * obs + means ** 2 * post[:, None])
            c_d = np.maximum(self.covars_weight - 1, 0) + post[:, None]
            cv = (self.covars_prior + c_n) / np.maximum(c_d, 1e-5)
            if self.covariance_type == "spherical":
                cv = cv.mean(axis=1)
        else:
            nf = means.shape[1]
            outer = means[:, :, None] * obs[:, None, :]
            c_n = (self.means_weight * meandiff[:, :, None] * meandiff[:, None, :]
                   + stats["obs*obs.T"] - outer - np.swapaxes(outer, 1, 2)
                   + means[:, :, None] * means[:, None, :] * post[:, None, None])
            prior = self.covars_prior
            if np.ndim(prior) == 0:
                prior = prior * np.eye(nf)
            cvweight = np.maximum(self.covars_weight - nf, 0)
            if self.covariance_type == "tied":
                cv = (prior + c_n.sum(axis=0)) / (cvweight + post.sum())
            else:
                cv = (prior + c_n) / (cvweight + np.where(visited, post, 1.0)[:, None, None])
            cv = 0.5 * (cv + np.swapaxes(cv, -1, -2))
        cv = floor_covars(cv, self.covariance_type, self.min_covar)
        if self.covariance_type != "tied":
            cv[~visited] = old[~visited]
        return cv

    # -- files --------------------------------------------------------------

    def save(self, path: Any, *, feature_names: Optional[List[str]] = None,
             window_s: Optional[float] = None, metadata: Optional[Dict[str, Any]] = None) -> None:
        """Write the model to ``path`` (.npz + JSON metadata, see :mod:`.io`)."""
        from .io import ModelBank
        ModelBank({"model": self}, feature_names=feature_names, window_s=window_s,
                  metadata=metadata or {}).save(path)

    @classmethod
    def load(cls, path: Any) -> "GaussianHMM":
        """The model in a file written by :meth:`save` (or a bank with one model)."""
        from .io import ModelBank
        return ModelBank.load(path).single(path)
