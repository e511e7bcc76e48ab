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
AoI streams; Joy messages with later stamps are kept for the next samples. Intent names come from
the AoI message layout (pick_0..pick_{n-1}, place_0..place_{m-1}); a change of layout (a new scene)
restarts the window, as a new stream does offline.

Input checks (what the message documents is what is scored; nothing else
enters the window): a sample whose likelihoods are not one per AoI
(INPUT_BAD_SHAPE), a valid sample with a likelihood outside [0,
LIKELIHOOD_MAX] or not finite (INPUT_OUT_OF_RANGE), names/kinds/indices that
form no layout the model can score (INPUT_BAD_LAYOUT), and, when the caller
gives its clock (`now`), a stamp more than STAMP_AHEAD_S ahead of it
(INPUT_BAD_STAMP) are refused: the window and the grasp history stay as
they were, and `step` returns an estimate that says so (`input_status`) and
carries no scores (every log-likelihood -inf, probabilities 0, no winner,
window_samples 0), never the last estimate again under the new stamp. Only
stamps ahead of the clock are refused: they are what can lie (a Joy state
from the future would be the grasp state of every sample until then, an
estimate from the future never looks old to the arbitration); a late stamp
only makes an old estimate, which the arbitration treats as stale, and a
node on the wall clock may legitimately score recorded stamps. Without a
clock (the in-process loop, offline) nothing is refused by stamp, and the
Joy history is trimmed against the stream's own time (the last sample's
query), so a Joy or AoI stamp far off costs at most the grasp state of a
few samples and the estimator recovers by itself.
"""
import bisect
from dataclasses import dataclass
from typing import TYPE_CHECKING, Optional, Sequence

import numpy as np

from ..hmm import SlidingWindowScorer
from .decision import NONE, decide
from .features import GRASP_LAG_S, AoiLayout, window_length

if TYPE_CHECKING:
    from .models import IntentModel

# IntentEstimate.input_status (msgs/msg/IntentEstimate.msg documents each value)
INPUT_OK = 0
INPUT_BAD_SHAPE = 1
INPUT_OUT_OF_RANGE = 2
INPUT_BAD_LAYOUT = 3
INPUT_BAD_STAMP = 4
INPUT_STATUS_NAMES = {INPUT_OK: "ok", INPUT_BAD_SHAPE: "bad_shape",
                      INPUT_OUT_OF_RANGE: "out_of_range",
                      INPUT_BAD_LAYOUT: "bad_layout", INPUT_BAD_STAMP: "bad_stamp"}
# AoI likelihoods are the mean over an object's visible area of exp(-theta^2 / 2 sigma^2)
# (aoi/analysis.py, msgs/msg/AoiLikelihoods.msg): in [0, 1]
LIKELIHOOD_MAX = 1.0
# A stamp this far ahead of the node's clock is refused. The node's clock can lag the stamps: sim
# time
# (/clock at 100 Hz) moves only when the node handles a /clock message, and after a stall of the
# node
# that comes after the queued samples it serves first. A stamp within this window harms nothing
# (the
# grasp history keeps joy_history_s = 5 s before the stream's time), so it is wide.
STAMP_AHEAD_S = 3.0
# the grasp history's bound whatever the stamps (110 s of the 90 Hz controller)
MAX_JOY_STATES = 10000


class InputError(ValueError):
    """A refused input: `status` is one of INPUT_*, the text says what was wrong."""

    def __init__(self, status: int, text: str):
        super().__init__(text)
        self.status = status


def check_stamp(t: float, now: Optional[float], what: str) -> None:
    """`InputError` (INPUT_BAD_STAMP) if stamp t is more than STAMP_AHEAD_S ahead of the clock
    `now` (None: no clock to compare with, nothing refused)."""
    if now is not None and t > now + STAMP_AHEAD_S:
        raise InputError(INPUT_BAD_STAMP,
                         "%s stamp %.3f s is %.3f s ahead of the node's clock (%.3f s; at most "
                         "%.1f s allowed)" % (what, t, t - now, now, STAMP_AHEAD_S))


def check_likelihoods(likelihoods: Sequence[float], width: int, valid: bool) -> np.ndarray:
    """The likelihoods as a float array, or InputError: one per AoI always; finite and in
    [0, LIKELIHOOD_MAX] when the sample is valid (an invalid sample's values are never read)."""
    L = np.asarray(likelihoods, dtype=float)
    if L.shape != (width,):
        raise InputError(INPUT_BAD_SHAPE, "%d likelihoods for %d AoIs" % (L.size, width))
    if valid:
        bad = ~((L >= 0.0) & (L <= LIKELIHOOD_MAX))      # NaN fails both
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise InputError(INPUT_OUT_OF_RANGE,
                             "likelihood %d is %r, outside [0, %g] (%d of %d out of range)"
                             % (k, float(L[k]), LIKELIHOOD_MAX, int(bad.sum()), width))
    return L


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
    # INPUT_*: not OK = the sample was refused and nothing is scored
    input_status: int = INPUT_OK
    error: str = ""                 # why it was refused (for the node's log)

    @property
    def winner_name(self) -> str:
        return self.intent_names[self.winner] if self.winner != NONE else ""


class IntentEstimator:
    """`step` one AoI sample at a time; `window` = W valid samples (window_s at rate_hz)."""

    def __init__(self, model: "IntentModel", window_s: float = 0.9, kappa: float = 0.0,
                 rate_hz: float = 100.0, joy_history_s: float = 5.0):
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
        self._t_query = None    # the stream's time: the last grasp_at time (trims the history)

    # -- inputs ------------------------------------------------------------
    def on_joy(self, t: float, pressed: bool, now: Optional[float] = None) -> None:
        """Controller trigger state with its stamp (kept sorted by stamp); InputError (nothing
        kept) for a stamp ahead of the clock `now` (see check_stamp)."""
        check_stamp(t, now, "Joy")
        self.n_joy += 1
        k = bisect.bisect_right(self._joy_t, t)
        self._joy_t.insert(k, t)
        self._joy_p.insert(k, 1.0 if pressed else 0.0)
        self._trim()

    def _trim(self):
        # Forget states older than the history before the stream's time (not before the newest
        # stamp:
        # one stamp from the future would then cut every real state), but keep the latest one
        # before it.
        if self._t_query is not None:
            cut = bisect.bisect_left(self._joy_t, self._t_query - self.joy_history_s) - 1
            if cut > 0:
                del self._joy_t[:cut], self._joy_p[:cut]
        if len(self._joy_t) > MAX_JOY_STATES:
            del self._joy_t[:-MAX_JOY_STATES], self._joy_p[:-MAX_JOY_STATES]

    def grasp_at(self, t: float) -> float:
        self._t_query = t
        self._trim()
        k = bisect.bisect_right(self._joy_t, t) - 1
        return self._joy_p[k] if k >= 0 else 0.0

    def set_layout(self, layout: AoiLayout) -> None:
        """Refuse a scene the model cannot score (ValueError); restart the window on a new
        layout."""
        self.model.check_layout(layout)
        intents = layout.intent_names()
        self._scorer = SlidingWindowScorer([self.model.hmm_for(name) for name in intents],
                                           self.window)
        self.layout = layout
        self.intents = intents
        self._ll = np.full(len(intents), -np.inf)

    @property
    def window_samples(self) -> int:
        return min(self._scorer.n_seen, self.window) if self._scorer is not None else 0

    def step(self, t: float, names: Sequence[str], kinds: Sequence[int], indices: Sequence[int],
             likelihoods: Sequence[float], valid: bool, now: Optional[float] = None) -> "Estimate":
        """One AoI sample (the message's fields; `now`: the node's clock, None for none) ->
        Estimate.

        A refused sample (module docstring: Input checks) leaves the state as
        it was and gives an estimate with its input_status and no scores.
        """
        try:
            check_stamp(t, now, "AoI")
            key = (tuple(names), tuple(kinds), tuple(indices))
            if key != self._layout_key:
                try:
                    layout = AoiLayout.from_fields(names, kinds, indices)
                    self.set_layout(layout)
                except ValueError as exc:
                    raise InputError(INPUT_BAD_LAYOUT, str(exc))
                self._layout_key = key
            L = check_likelihoods(likelihoods, self.layout.width, valid)
        except InputError as exc:
            return self.refused(t, exc.status, str(exc))
        if valid:
            X = self.model.builder.stacked(L[None, :], [self.grasp_at(t - GRASP_LAG_S)],
                                           self.layout)
            # naive: one vector shared by every intent's HMM; semantic: one row per candidate
            x = X[0]
            ll = self._scorer.update(x)
            if np.isnan(ll).any():
                # no sample the checks pass can do this; if one did, the window's state is lost:
                # start
                # it again rather than let NaN out for the next W samples
                self._scorer.reset()
                self._ll = np.full(len(self.intents), -np.inf)
                return self.refused(t, INPUT_OUT_OF_RANGE,
                                    "the window's scores became NaN; window restarted")
            self._ll = ll
        n = self.window_samples
        ll = self._ll.copy()
        winner, probs, conf = decide(ll, n, self.kappa)
        return Estimate(t, list(self.intents), ll, probs, winner, conf, n, self.kappa,
                        self.window_s,
                        self.model.kind, self.model.model_id)

    def refused(self, t: float, status: int, error: str) -> "Estimate":
        """The estimate of a refused sample: its status, no scores (the current intents, -inf, 0,
        none)."""
        k = len(self.intents)
        return Estimate(t, list(self.intents), np.full(k, -np.inf), np.zeros(k), NONE, 0.0, 0,
                        self.kappa,
                        self.window_s, self.model.kind, self.model.model_id, input_status=status,
                        error=error)
