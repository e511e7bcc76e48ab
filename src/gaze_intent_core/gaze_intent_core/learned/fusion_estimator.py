"""The fused estimator live: one estimate per AoI sample (model_kind `fused`).

`FusedCore` (no ROS types; duck-typed messages) runs the naive GHMM's live
core (`intent.estimator.IntentEstimator`: the same window, grasp state and
input checks) for the gaze likelihood, and adds the hand and the candidates
by the offline rules of `intent.fusion_data`:

- the AoI terms' windows are the last `aoi_window_s` and AOI_MEMORY_S x
  rate_hz valid samples, restarted with the GHMM's window on a new layout;
- the hand at an AoI sample stamped t is the latest /teleop/controller/pose
  with stamp at or before t; the hand `horizon_s` before is the hand of the
  latest scored AoI sample stamped at or before t - horizon_s (as offline,
  where it is read from the stream's samples);
- the candidates are those of the first /world/scene message of each trial
  id (the cue's scene: a picked cylinder keeps its pick position);
- the prior is the operator prior file's (`prior.OperatorPrior`), uniform
  without one.

Before the first pose or scene the hand terms are 0 for every goal (the
posterior is the gaze's and the prior's alone). A refused AoI sample gives the
GHMM core's refusal (input_status, no scores), never the last posterior
again. `gaze_intent_nodes.fusion_estimator.FusedEstimator` is the node's
message-level estimator (`learned.api`) around it.
"""
import bisect
from collections import deque
from typing import Any, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..intent.decision import NONE
from ..intent.estimator import INPUT_OK, Estimate, IntentEstimator
from ..intent.features import GRASP_LAG_S
from ..intent.models import load_model
from .fusion import (AOI_EPS, AOI_MEMORY_S, Candidates, FusionModel, aoi_columns,
                     candidates_from_scene, gaze_features, hand_features, log_posterior,
                     stack_features)
from .prior import OperatorPrior

HISTORY_MARGIN_S = 1.0      # hand history kept beyond the horizon
MAX_HAND_STATES = 20000     # the hand history's bound whatever the stamps


class _WindowMean:
    """The mean of the last `n` rows appended, kept as a running sum (a window of 200 rows
    averaged anew at every sample would cost more than the rest of the estimate)."""

    def __init__(self, n):
        self.rows = deque()
        self.n = int(n)
        self.sum = None

    def clear(self):
        self.rows.clear()
        self.sum = None

    def append(self, row):
        self.rows.append(row)
        self.sum = row.copy() if self.sum is None else self.sum + row
        if len(self.rows) > self.n:
            self.sum -= self.rows.popleft()

    def mean(self, k):
        return self.sum / len(self.rows) if self.rows else np.zeros(k)


class FusedCore:
    """step() one AoI sample at a time; on_joy / on_hand / on_scene buffer the other inputs."""

    kind = "fused"

    def __init__(self, fusion: FusionModel, gaze_model: Any, prior: Optional[OperatorPrior] = None,
                 window_s: Optional[float] = None, rate_hz: float = 100.0,
                 kappa: Optional[float] = None, model_id: str = "fused"):
        self.fusion = fusion
        self.kappa = float(fusion.kappa if kappa is None or kappa != kappa else kappa)
        self.window_s = float(fusion.window_s if window_s is None else window_s)
        self.gaze = IntentEstimator(gaze_model, window_s=self.window_s, kappa=-np.inf,
                                    rate_hz=rate_hz)
        self.prior = prior if prior is not None else OperatorPrior()
        self.model_id = model_id
        self._hand_t, self._hand_p = [], []
        self._hist = deque()             # (AoI stamp, hand then) of scored samples
        self._trial_id = None
        self._scene = None
        self._cands = None
        self._cands_key = None
        self._log_prior = None
        # the AoI term's window and the memory terms' (AOI_MEMORY_S), in valid samples
        self._aoi = [_WindowMean(max(1, int(round(w * float(rate_hz)))))
                     for w in (fusion.aoi_window_s,) + AOI_MEMORY_S]
        self._aoi_key = None
        self._aoi_cols = None

    def on_joy(self, t: float, pressed: bool, now: Optional[float] = None) -> None:
        self.gaze.on_joy(t, pressed, now)

    def on_hand(self, t: float, xyz: ArrayLike) -> None:
        k = bisect.bisect_right(self._hand_t, t)
        self._hand_t.insert(k, float(t))
        self._hand_p.insert(k, np.asarray(xyz, float))
        if len(self._hand_t) > MAX_HAND_STATES:
            del self._hand_t[:-MAX_HAND_STATES], self._hand_p[:-MAX_HAND_STATES]

    @property
    def scene(self) -> Any:
        """The scene the current candidates come from (None before the first)."""
        return self._scene

    def on_scene(self, msg: Any) -> None:
        tid = int(msg.trial_id)
        if tid != self._trial_id:
            self._trial_id, self._scene, self._cands = tid, msg, None

    def _hand_at(self, t):
        k = bisect.bisect_right(self._hand_t, t) - 1
        if k > 0:   # older states are never asked for again (stamps of a stream only grow)
            del self._hand_t[:k - 1], self._hand_p[:k - 1]
            k = 1
        return self._hand_p[k] if k >= 0 else np.full(3, np.nan)

    def _then(self, t):
        h = self.fusion.horizon_s
        while len(self._hist) > 1 and self._hist[1][0] <= t - h:
            self._hist.popleft()
        if self._hist and self._hist[0][0] <= t - h:
            return self._hist[0][1]
        return np.full(3, np.nan)

    def candidates(self, intents: Sequence[str]) -> Optional[Candidates]:
        if self._scene is None:
            return None
        key = (self._trial_id, tuple(intents))
        if key != self._cands_key:
            try:
                self._cands = candidates_from_scene(self._scene, intents)
                # once per trial: the candidates, and so their prior, stay as they were at the cue
                self._log_prior = np.log(self.prior.probabilities(self._cands.features()))
            except ValueError:
                self._cands = None
            self._cands_key = key
        return self._cands

    def step(self, t: float, names: Sequence[str], kinds: Sequence[int], indices: Sequence[int],
             likelihoods: ArrayLike, valid: bool, now: Optional[float] = None) -> Estimate:
        """One AoI sample -> Estimate (model_kind fused)."""
        est = self.gaze.step(t, names, kinds, indices, likelihoods, valid, now)
        est.model_kind, est.model_id, est.kappa = self.kind, self.model_id, self.kappa
        if est.input_status != INPUT_OK:
            return est
        hand = self._hand_at(t)
        then = self._then(t)
        self._hist.append((t, hand))
        intents = est.intent_names
        k = len(intents)
        key = (tuple(names), tuple(kinds), tuple(indices))
        if key != self._aoi_key:
            for d in self._aoi:
                d.clear()
            self._aoi_key, self._aoi_cols = key, aoi_columns(self.gaze.layout, intents)
        if valid:
            row = np.asarray(likelihoods, float)[self._aoi_cols]
            for d in self._aoi:
                d.append(row)
        v = [np.log(AOI_EPS + d.mean(k))[None, :] for d in self._aoi]
        memory = np.stack(v[1:], axis=2)
        cands = self.candidates(intents)
        grasp = self.gaze.grasp_at(t - GRASP_LAG_S)
        g = gaze_features(est.log_likelihoods[None, :], [est.window_samples])
        if cands is None:
            X = stack_features(g, v[0], np.zeros((1, k, 3)), memory)
            lp = np.zeros(k)
        else:
            X = stack_features(g, v[0], hand_features(hand[None, :], then[None, :], [grasp], cands,
                                                      self.fusion.distance_cap_m), memory)
            lp = self._log_prior
        logp = log_posterior(X, self.fusion.weights, lp)[0]
        p = np.exp(logp)
        best = int(np.argmax(p))
        win = best if p[best] > self.kappa else NONE
        return Estimate(t, list(intents), logp, p, win, float(p[best]) if win != NONE else 0.0,
                        est.window_samples, self.kappa, self.window_s, self.kind, self.model_id)


def load_fused(model_file: str, prior_file: str = "", window_s: Optional[float] = None,
               rate_hz: float = 100.0, kappa: Optional[float] = None) -> FusedCore:
    """The FusedCore of a fusion model file (and its GHMM file beside it) and an optional prior
    file; ValueError / FileNotFoundError naming the file and field."""
    fusion = FusionModel.load(model_file)
    gaze = load_model(fusion.gaze_model_path(model_file), expect_kind="naive")
    prior = OperatorPrior.load(prior_file) if prior_file else None
    return FusedCore(fusion, gaze, prior, window_s=window_s, rate_hz=rate_hz, kappa=kappa,
                     model_id=fusion.model_id)
