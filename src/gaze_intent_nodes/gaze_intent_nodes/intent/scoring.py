"""Offline scoring: every intent's window log-likelihood at chosen samples of a stream.

The window at sample k is the valid samples with stamps in (t_k - Δt, t_k]
(`features.window_bounds`, the skip rule), exactly what the live estimator
scores. Features are built once per stream by the one `FeatureBuilder`; the
valid samples form one sequence per intent arrangement, and
`engine.window_logliks` gives, for every window start, the log-likelihood of
every window length in one vectorised forward pass, so the Δt sweep of Fig. 12
is a table look-up per window size.
"""
import numpy as np

from . import engine
from .decision import winners
from .features import window_bounds


class StreamScores:
    """Tables of one (model, stream) over the samples `ks`, reusable for every Δt <= max_window_s."""

    def __init__(self, model, stream, ks, max_window_s):
        ks = np.asarray(ks, dtype=int)
        layout = stream.layout
        model.check_layout(layout)
        self.model = model
        self.intents = layout.intent_names()
        # only the part of the stream the windows can reach (exact: windows are cut by stamps)
        lo = int(np.searchsorted(stream.t, stream.t[ks.min()] - max_window_s, side="right")) if len(ks) else 0
        hi = int(ks.max()) + 1 if len(ks) else 0
        self.t, self.valid = stream.t[lo:hi], stream.valid[lo:hi]
        self.ks = ks - lo
        valid = self.valid
        feats = model.builder.build(stream.likelihoods[lo:hi][valid], stream.grasp[lo:hi][valid], layout)
        s0, e0 = window_bounds(self.t, valid, max_window_s)
        starts_needed = np.arange(s0[self.ks].min(), e0[self.ks].max()) if len(self.ks) else np.arange(0)
        self.start_offset = int(starts_needed[0]) if len(starts_needed) else 0
        self.max_len = int((e0[self.ks] - s0[self.ks]).max()) if len(self.ks) else 0
        self.tables = {}
        for name in self.intents:
            self.tables[name] = engine.window_logliks(model.hmm_for(name), feats[name], starts_needed,
                                                      self.max_len)

    def logliks(self, window_s):
        """(log-likelihoods (len(ks), K), valid samples per window (len(ks),)) for a window Δt."""
        s, e = window_bounds(self.t, self.valid, window_s)
        s, e = s[self.ks], e[self.ks]
        n = e - s
        if n.max(initial=0) > self.max_len:
            raise ValueError("window %.2f s is longer than the tables (%d samples)" % (window_s, self.max_len))
        LL = np.full((len(self.ks), len(self.intents)), -np.inf)
        rows = s - self.start_offset
        ok = n > 0
        for j, name in enumerate(self.intents):
            LL[ok, j] = self.tables[name][rows[ok], n[ok]]
        return LL, n

    def predictions(self, window_s, kappa):
        LL, n = self.logliks(window_s)
        return winners(LL, n, kappa), LL, n


def score_stream(model, stream, window_s, ks=None):
    """(intent names, log-likelihoods (T', K), samples per window) at samples ks (default all)."""
    ks = np.arange(len(stream)) if ks is None else np.asarray(ks)
    sc = StreamScores(model, stream, ks, window_s)
    LL, n = sc.logliks(window_s)
    return sc.intents, LL, n
