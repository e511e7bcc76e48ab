"""The live intent estimator core, no rclpy (paper §4.1 Fig. 9, §4.3 Fig. 14).

The window rule (`features` docstring): the window at an AoI sample is the
last W = round(window_s x rate_hz) valid AoI samples, rate_hz the
eye-tracker rate (100 Hz, config/eye_tracker.yaml); invalid samples (blink,
low confidence, lost) are skipped and not counted; before W valid samples
have arrived the window is all of them. Stamps do not enter it.

For every AoI sample: if valid, its features (one row per intent) go into
one `hmm.SlidingWindowScorer` with a channel per intent (the semantic
model's pick and place GHMMs serve several candidates each), which returns
every intent's window log-likelihood, exact and at a per-sample cost
independent of W; an invalid sample changes nothing and gets the estimate of
the last valid sample's window again (empty before the first: no
prediction). The decision is `decision.decide` (the winner above kappa,
softmax confidence of per-sample log-likelihoods). Offline evaluation
(`scoring`, `hmm.score_windows`) computes the same numbers for the same
samples; a test holds the two together.

The grasp state of a sample stamped t is the latest controller trigger state
with stamp at or before t - features.GRASP_LAG_S (the same rule as
`dataset.grasp_at`), so it does not depend on the arrival order of the Joy and
AoI streams; Joy messages with later stamps are kept for the next samples. Intent names come from the AoI message layout (pick_0..pick_{n-1},
place_0..place_{m-1}); a change of layout (a new scene) restarts the window,
as a new stream does offline.
"""
import bisect
from dataclasses import dataclass

import numpy as np

from ..hmm import SlidingWindowScorer
from .decision import NONE, decide
from .features import GRASP_LAG_S, AoiLayout, window_length


@dataclass
class Estimate:
    t: float
    intent_names: list
    log_likelihoods: np.ndarray
    probabilities: np.ndarray
    winner: int
    confidence: float
    window_samples: int        # valid samples in the window: min(valid samples so far, window)
    kappa: float
    window_s: float
    model_kind: str
    model_id: str

    @property
    def winner_name(self):
        return self.intent_names[self.winner] if self.winner != NONE else ""


class IntentEstimator:
    """`step` one AoI sample at a time; `window` = W valid samples (window_s at rate_hz)."""

    def __init__(self, model, window_s=0.9, kappa=0.0, rate_hz=100.0, joy_history_s=5.0):
        self.window = window_length(window_s, rate_hz)    # ValueError unless both > 0
        self.model = model
        self.window_s = float(window_s)
        self.rate_hz = float(rate_hz)
        self.kappa = float(kappa)
        self.joy_history_s = joy_history_s
        self._joy_t, self._joy_p = [], []
        self.n_joy = 0          # Joy states received (diagnostics, tests)
        self._layout_key = None
        self.layout = None
        self.intents = []
        self._scorer = None
        self._ll = None         # the current window's log-likelihoods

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
        """Refuse a scene the model cannot score (ValueError); restart the window on a new layout."""
        self.model.check_layout(layout)
        intents = layout.intent_names()
        self._scorer = SlidingWindowScorer([self.model.hmm_for(name) for name in intents], self.window)
        self.layout = layout
        self.intents = intents
        self._ll = np.full(len(intents), -np.inf)

    @property
    def window_samples(self):
        return min(self._scorer.n_seen, self.window) if self._scorer is not None else 0

    def step(self, t, names, kinds, indices, likelihoods, valid):
        """One AoI sample (the message's fields) -> Estimate.

        ValueError (the state unchanged) for a layout the model cannot score
        or a valid sample with non-finite likelihoods.
        """
        key = (tuple(names), tuple(kinds), tuple(indices))
        if key != self._layout_key:
            self.set_layout(AoiLayout.from_fields(names, kinds, indices))
            self._layout_key = key
        layout = self.layout
        if valid and len(likelihoods) == layout.width:
            X = self.model.builder.stacked(np.asarray(likelihoods, dtype=float)[None, :],
                                           [self.grasp_at(t - GRASP_LAG_S)], layout)
            x = X[0]      # naive: one vector shared by every intent's HMM; semantic: one row per candidate
            self._ll = self._scorer.update(x)
        n = self.window_samples
        ll = self._ll.copy()
        winner, probs, conf = decide(ll, n, self.kappa)
        return Estimate(t, list(self.intents), ll, probs, winner, conf, n, self.kappa, self.window_s,
                        self.model.kind, self.model.model_id)
