"""Offline scoring: every intent's window log-likelihood at chosen samples of a stream.

The window at sample k is the last W = `features.window_length(window_s,
rate_hz)` valid samples at or before k, fewer before W have arrived since the
stream start (`features.window_bounds`, the rule of the `features`
docstring), exactly what the live estimator scores. Features are built once
per stream by the one `FeatureBuilder` from its valid samples, which form one
sequence; `hmm.score_windows` gives the log-likelihood of the window ending at
every valid sample, one channel per intent (the semantic model's two GHMMs
each serve several candidates), the same numbers as the live
`hmm.SlidingWindowScorer`. A sample's window is the one ending at the last
valid sample at or before it (an invalid sample repeats it).

`StreamScores` keeps the features of one (model, stream) and scores every Δt
of the Fig. 12 sweep from them, one `score_windows` pass per window length.
"""
from typing import TYPE_CHECKING, List, Optional, Protocol, Sequence, Tuple

import numpy as np

from ..hmm import score_windows
from .decision import winners
from .features import AoiLayout, window_bounds, window_length

if TYPE_CHECKING:
    from .models import IntentModel


class Stream(Protocol):
    """What scoring reads of a recorded AoI stream (the dataset reader's AoiStream)."""

    layout: AoiLayout
    valid: np.ndarray          # (T,) bool
    likelihoods: np.ndarray    # (T, n_aoi)
    grasp: np.ndarray          # (T,)

    def __len__(self) -> int:
        ...


class StreamScores:
    """One (model, stream) at the samples `ks`, reusable for every Δt <= max_window_s at
    `rate_hz`."""

    def __init__(self, model: "IntentModel", stream: Stream, ks: Sequence[int],
                 max_window_s: float, rate_hz: float):
        ks = np.asarray(ks, dtype=int)
        layout = stream.layout
        model.check_layout(layout)
        self.model = model
        self.rate_hz = float(rate_hz)
        self.intents = layout.intent_names()
        self.max_window = window_length(max_window_s, rate_hz)
        self.ks = ks
        self.valid = np.asarray(stream.valid, dtype=bool)
        # valid samples at or before each k
        _, self.end = window_bounds(self.valid, self.max_window)
        # Only the valid samples the windows at ks can reach. A window is cut by the sample count
        # since the stream start, so the part kept starts either at the stream start or at least
        # max_window valid samples before the first window end: every window in it is then the
        # same as in the whole stream.
        e = self.end[ks] if len(ks) else np.zeros(0, dtype=int)
        self.v0 = int(max(e.min() - self.max_window, 0)) if len(e) else 0
        self.v1 = int(e.max()) if len(e) else 0
        idx = np.flatnonzero(self.valid)[self.v0:self.v1]
        self.n_valid = len(idx)
        if self.n_valid:
            # naive (n, features) for every intent; semantic (n, channels, features)
            self.X = model.builder.stacked(stream.likelihoods[idx], stream.grasp[idx], layout)
        self.hmms = [model.hmm_for(name) for name in self.intents]
        self._tables = {}

    def window(self, window_s: float) -> int:
        """W, the window in valid samples, for a Δt (ValueError if longer than the tables)."""
        w = window_length(window_s, self.rate_hz)
        if w > self.max_window:
            raise ValueError("window %.2f s (%d samples) is longer than the tables (%d samples)"
                             % (window_s, w, self.max_window))
        return w

    def _table(self, w):
        """(n_valid, K): log-likelihood of the window of w ending at each kept valid sample."""
        if w not in self._tables:
            self._tables[w] = score_windows(self.hmms, self.X, w)
        return self._tables[w]

    def logliks(self, window_s: float) -> Tuple[np.ndarray, np.ndarray]:
        """(log-likelihoods (len(ks), K), valid samples per window (len(ks),)) for a window Δt."""
        w = self.window(window_s)
        e = self.end[self.ks]
        n = np.minimum(e, w)
        LL = np.full((len(self.ks), len(self.intents)), -np.inf)
        ok = n > 0
        if ok.any():
            LL[ok] = self._table(w)[e[ok] - 1 - self.v0]
        return LL, n

    def predictions(self, window_s: float,
                    kappa: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        LL, n = self.logliks(window_s)
        return winners(LL, n, kappa), LL, n


def score_stream(model: "IntentModel", stream: Stream, window_s: float, rate_hz: float,
                 ks: Optional[Sequence[int]] = None) -> Tuple[List[str], np.ndarray, np.ndarray]:
    """(intent names, log-likelihoods (T', K), samples per window) at samples ks (default all)."""
    ks = np.arange(len(stream)) if ks is None else np.asarray(ks)
    sc = StreamScores(model, stream, ks, window_s, rate_hz)
    LL, n = sc.logliks(window_s)
    return sc.intents, LL, n
