"""The live intent estimator core, no rclpy (paper §4.1 Fig. 9, §4.3 Fig. 14).

For every AoI sample at time t: push it (if valid) into one sliding window per
intent, drop the samples with stamps <= t - window_s (the skip rule of
`features`), and score every intent's window under its GHMM
(`engine.SlidingWindowScorer`: exact, per-sample cost independent of the
window length). The decision is `decision.decide` (the winner above kappa,
softmax confidence of per-sample log-likelihoods). Offline evaluation
(`scoring`) computes the same numbers for the same samples; a test holds the
two together.

The grasp state of a sample is the latest controller trigger state with stamp
at or before the AoI stamp (the same rule as `dataset.grasp_at`); Joy messages
arriving with later stamps than the AoI being scored are kept for the next
samples. Intent names come from the AoI message layout (pick_0..pick_{n-1},
place_0..place_{m-1}); a change of layout (a new scene) restarts the windows.
"""
import bisect
from collections import deque
from dataclasses import dataclass

import numpy as np

from .decision import NONE, decide
from .engine import SlidingWindowScorer
from .features import AoiLayout


@dataclass
class Estimate:
    t: float
    intent_names: list
    log_likelihoods: np.ndarray
    probabilities: np.ndarray
    winner: int
    confidence: float
    window_samples: int
    kappa: float
    window_s: float
    model_kind: str
    model_id: str

    @property
    def winner_name(self):
        return self.intent_names[self.winner] if self.winner != NONE else ""


class IntentEstimator:
    def __init__(self, model, window_s=0.9, kappa=0.0, joy_history_s=5.0):
        if not window_s > 0:
            raise ValueError("window_s must be > 0, got %r" % (window_s,))
        self.model = model
        self.window_s = float(window_s)
        self.kappa = float(kappa)
        self.joy_history_s = joy_history_s
        self._joy_t, self._joy_p = [], []
        self.n_joy = 0          # Joy states received (diagnostics, tests)
        self._layout_key = None
        self.layout = None
        self._scorers = {}
        self._times = deque()   # stamps of the valid samples in the window

    # -- inputs ------------------------------------------------------------
    def on_joy(self, t, pressed):
        """Controller trigger state with its stamp (kept sorted by stamp)."""
        self.n_joy += 1
        k = bisect.bisect_right(self._joy_t, t)
        self._joy_t.insert(k, t)
        self._joy_p.insert(k, 1.0 if pressed else 0.0)
        # forget states older than the history, but keep the latest one before it
        cut = bisect.bisect_left(self._joy_t, self._joy_t[-1] - self.joy_history_s) - 1
        if cut > 0:
            del self._joy_t[:cut], self._joy_p[:cut]

    def grasp_at(self, t):
        k = bisect.bisect_right(self._joy_t, t) - 1
        return self._joy_p[k] if k >= 0 else 0.0

    def set_layout(self, layout):
        """Refuse a scene the model cannot score (ValueError); restart the windows on a new layout."""
        self.model.check_layout(layout)
        self.layout = layout
        self._scorers = {name: SlidingWindowScorer(self.model.hmm_for(name)) for name in layout.intent_names()}
        self._times.clear()

    def step(self, t, names, kinds, indices, likelihoods, valid):
        """One AoI sample (the message's fields) -> Estimate."""
        key = (tuple(names), tuple(kinds), tuple(indices))
        if key != self._layout_key:
            self.set_layout(AoiLayout.from_fields(names, kinds, indices))
            self._layout_key = key
        layout = self.layout
        if valid and len(likelihoods) == layout.width:
            feats = self.model.builder.build(np.asarray(likelihoods, dtype=float)[None, :],
                                             [self.grasp_at(t)], layout)
            for name, sc in self._scorers.items():
                sc.push(feats[name][0])
            self._times.append(t)
        cut = t - self.window_s
        while self._times and self._times[0] <= cut:
            self._times.popleft()
            for sc in self._scorers.values():
                sc.pop()
        intents = list(self._scorers)
        n = len(self._times)
        ll = np.array([self._scorers[i].log_likelihood() for i in intents]) if n else np.full(len(intents), -np.inf)
        winner, probs, conf = decide(ll, n, self.kappa)
        return Estimate(t, intents, ll, probs, winner, conf, n, self.kappa, self.window_s,
                        self.model.kind, self.model.model_id)
