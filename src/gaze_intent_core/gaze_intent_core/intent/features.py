"""The one feature builder of the intent estimator (paper §4.1, §4.3 eqs. 2-3).

Training (`intent.train`), offline evaluation (`intent.evaluate`) and the live
node (`nodes.intent_estimator`, via `intent.estimator`) all turn AoI
likelihoods + grasp state into GHMM observations here and nowhere else.

Two arrangements:

- naive (§4.1): one 8-D vector per sample, the seven AoI likelihoods
  a0 a1 a2 b0 b1 b2 R and the grasp (trigger) state, the same vector for every
  intention's HMM. Only defined for n = m = 3 (the model has one HMM per
  object/position of the training scene).
- semantic (§4.3): for pick candidate i,
  [a_i, sum_{j!=i} a_j, sum_k b_k, R, grasp]   (eq. 2)
  and for place candidate i,
  [b_i, sum_{j!=i} b_j, sum_k a_k, R, grasp]   (eq. 3),
  for any n pickables and m place targets; the pick GHMM scores the n pick
  arrangements, the place GHMM the m place arrangements.

"no_gs" variants (§4.4, Tables 1-2) drop the grasp column.

Which column is a0 or b2 comes from the AoI message's `kinds` and `indices`
(SceneObject.KIND_*), never from the position in the arrays, so a device that
orders its AoIs differently still feeds the right features.

The window rule (one definition for training-time evaluation, offline scoring
and the live node). The window at an AoI sample is the last W *valid* AoI
samples up to and including it, W = `window_length(window_s, rate_hz)` =
round(window_s x rate_hz) (halves up), with rate_hz the eye-tracker rate
(config/eye_tracker.yaml, 100 Hz): Δt = 0.9 s is W = 90 samples. Invalid
samples (AoiLikelihoods.valid false: blink, low confidence, lost, no scene)
are skipped: they never enter a window and are not counted, so a window holds
W valid samples however long the blinks in between were, and an invalid
sample's window is the one of the last valid sample before it. Stamps do not
enter the rule. Before W valid samples have arrived since the stream started
(a new AoI layout starts a new stream) the window is all the valid samples so
far; before the first one it is empty (no prediction). This is exactly a
fixed-length `hmm.SlidingWindowScorer` fed the valid samples:
`intent.estimator` (live) and `intent.scoring` (offline, `hmm.score_windows`)
both apply it, through `window_length` and `window_bounds`.
"""
from dataclasses import dataclass
from typing import Any, Dict, List, Sequence, Tuple

import numpy as np

KIND_PICKABLE = 0        # SceneObject.KIND_PICKABLE
KIND_PLACE_TARGET = 1    # SceneObject.KIND_PLACE_TARGET
KIND_EFFECTOR = 2        # SceneObject.KIND_EFFECTOR

MODEL_KINDS = ("naive", "semantic")

NAIVE_AOIS = ("a0", "a1", "a2", "b0", "b1", "b2", "R")
SEMANTIC_COLUMNS = ("target", "same_kind_others", "other_kind_sum", "R")
GRASP_COLUMN = "grasp"

# The grasp state of an AoI sample stamped t is the controller trigger state at
# t - GRASP_LAG_S (the latest Joy stamped at or before that). Live, the Joy for
# t - 0.05 s was published some 30 ms before the AoI sample for t (the
# controller reports 20 ms after capture), so it has arrived when that AoI
# sample is scored, whatever order the two DDS streams are delivered in: live
# estimation, replay and offline evaluation see the same grasp state. The pick
# and place phases are cut at the grasp event + GRASP_LAG_S accordingly
# (dataset.trials_from_events), so that, as without a lag, the pick phase has the
# trigger released and the place phase pressed: with a variance floor on a binary
# feature, a few mislabelled samples at the cut would teach the place model to
# explain released-trigger windows (measured on synthetic data: semantic accuracy
# 0.94 -> 0.54 with a 0.1 s lag and an unshifted cut).
GRASP_LAG_S = 0.05


def feature_names(kind: str, grasp_state: bool = True) -> List[str]:
    """Column names of the observation vector of a model kind (stored in model metadata)."""
    if kind == "naive":
        names = list(NAIVE_AOIS)
    elif kind == "semantic":
        names = list(SEMANTIC_COLUMNS)
    else:
        raise ValueError("model kind %r unknown (one of %s)" % (kind, ", ".join(MODEL_KINDS)))
    return names + ([GRASP_COLUMN] if grasp_state else [])


def pick_name(i: int) -> str:
    return "pick_%d" % i


def place_name(j: int) -> str:
    return "place_%d" % j


@dataclass(frozen=True)
class AoiLayout:
    """Where each AoI of an AoiLikelihoods message sits in its arrays.

    `pick[i]` is the column of a_i, `place[j]` the column of b_j, `effector` the column of R.
    """

    pick: tuple
    place: tuple
    effector: int
    names: tuple

    @property
    def n_pick(self) -> int:
        return len(self.pick)

    @property
    def n_place(self) -> int:
        return len(self.place)

    @property
    def width(self) -> int:
        return len(self.names)

    @classmethod
    def from_fields(cls, names: Sequence[str], kinds: Sequence[int],
                    indices: Sequence[int]) -> "AoiLayout":
        """Build from the message's `names`, `kinds`, `indices`; ValueError names what is wrong."""
        names, kinds, indices = tuple(names), [int(k) for k in kinds], [int(i) for i in indices]
        if not (len(names) == len(kinds) == len(indices)):
            raise ValueError("AoI message: names/kinds/indices have lengths %d/%d/%d"
                             % (len(names), len(kinds), len(indices)))
        by_kind = {KIND_PICKABLE: {}, KIND_PLACE_TARGET: {}, KIND_EFFECTOR: {}}
        for col, (k, i) in enumerate(zip(kinds, indices)):
            if k not in by_kind:
                continue  # static scenery is not an AoI of the model
            if i in by_kind[k]:
                raise ValueError("AoI message: two AoIs of kind %d with index %d (%s, %s)"
                                 % (k, i, names[by_kind[k][i]], names[col]))
            by_kind[k][i] = col
        for k, label in ((KIND_PICKABLE, "pickable"), (KIND_PLACE_TARGET, "place target")):
            idx = sorted(by_kind[k])
            if not idx:
                raise ValueError("AoI message has no %s AoI" % label)
            if idx != list(range(len(idx))):
                raise ValueError("AoI message: %s indices %s are not 0..%d"
                                 % (label, idx, len(idx) - 1))
        if len(by_kind[KIND_EFFECTOR]) != 1:
            raise ValueError("AoI message: expected exactly one effector AoI (R), got %d"
                             % len(by_kind[KIND_EFFECTOR]))
        pick = tuple(by_kind[KIND_PICKABLE][i] for i in range(len(by_kind[KIND_PICKABLE])))
        place = tuple(by_kind[KIND_PLACE_TARGET][i]
                      for i in range(len(by_kind[KIND_PLACE_TARGET])))
        return cls(pick=pick, place=place, effector=next(iter(by_kind[KIND_EFFECTOR].values())),
                   names=names)

    @classmethod
    def from_msg(cls, msg: Any) -> "AoiLayout":
        return cls.from_fields(msg.names, msg.kinds, msg.indices)

    def intent_names(self) -> List[str]:
        """pick_0..pick_{n-1}, place_0..place_{m-1}: the intentions this scene offers."""
        return [pick_name(i) for i in range(self.n_pick)] + [place_name(j)
                                                             for j in range(self.n_place)]


def _as_inputs(likelihoods, grasp, layout):
    L = np.asarray(likelihoods, dtype=float)
    if L.ndim == 1:
        L = L[None, :]
    if L.ndim != 2 or L.shape[1] != layout.width:
        raise ValueError("AoI likelihoods have shape %s, the layout has %d AoIs"
                         % (L.shape, layout.width))
    g = np.asarray(grasp, dtype=float).reshape(-1)
    if g.shape[0] != L.shape[0]:
        raise ValueError("grasp state has %d samples, likelihoods %d" % (g.shape[0], L.shape[0]))
    return L, g


def naive_features(likelihoods: np.ndarray, grasp: np.ndarray, layout: AoiLayout,
                   grasp_state: bool = True) -> np.ndarray:
    """(T, 8) [a0 a1 a2 b0 b1 b2 R grasp] (or (T, 7) without grasp); n = m = 3 only."""
    if layout.n_pick != 3 or layout.n_place != 3:
        raise ValueError("the naive model needs 3 pickables and 3 place targets, the scene has %d "
                         "and %d (use the semantic model)" % (layout.n_pick, layout.n_place))
    L, g = _as_inputs(likelihoods, grasp, layout)
    cols = list(layout.pick) + list(layout.place) + [layout.effector]
    X = L[:, cols]
    return np.column_stack([X, g]) if grasp_state else X.copy()


def semantic_features(likelihoods: np.ndarray, grasp: np.ndarray, layout: AoiLayout,
                      grasp_state: bool = True) -> Dict[str, np.ndarray]:
    """{intent name: (T, 5)} eq. 2 for pick_i, eq. 3 for place_i ((T, 4) without grasp)."""
    X = semantic_stacked(likelihoods, grasp, layout, grasp_state)
    return {name: X[:, c] for c, name in enumerate(layout.intent_names())}


def semantic_stacked(likelihoods: np.ndarray, grasp: np.ndarray, layout: AoiLayout,
                     grasp_state: bool = True) -> np.ndarray:
    """(T, n + m, 5): the arrangements of `semantic_features`, in layout.intent_names() order.

    Pick candidates first (eq. 2), then place candidates (eq. 3); the same
    element-wise arithmetic whatever T, so one sample (the live estimator)
    and a whole recording (training, evaluation) give the same numbers.
    """
    L, g = _as_inputs(likelihoods, grasp, layout)
    n, m = layout.n_pick, layout.n_place
    A = L[:, layout.pick]
    B = L[:, layout.place]
    sa, sb = A.sum(axis=1)[:, None], B.sum(axis=1)[:, None]
    X = np.empty((L.shape[0], n + m, 5 if grasp_state else 4))
    X[:, :n, 0] = A
    np.subtract(sa, A, out=X[:, :n, 1])
    X[:, :n, 2] = sb
    X[:, n:, 0] = B
    np.subtract(sb, B, out=X[:, n:, 1])
    X[:, n:, 2] = sa
    X[:, :, 3] = L[:, layout.effector, None]
    if grasp_state:
        X[:, :, 4] = g[:, None]
    return X


def model_of_intent(kind: str, intent: str) -> str:
    """Which HMM of a model scores an intent: itself (naive) or its action's GHMM (semantic)."""
    if kind == "naive":
        return intent
    return intent.split("_", 1)[0]


class FeatureBuilder:
    """kind + grasp_state -> observations per intent for a layout (the one place features are
    made)."""

    def __init__(self, kind: str, grasp_state: bool = True):
        if kind not in MODEL_KINDS:
            raise ValueError("model kind %r unknown (one of %s)" % (kind, ", ".join(MODEL_KINDS)))
        self.kind = kind
        self.grasp_state = bool(grasp_state)
        self.names = feature_names(kind, grasp_state)

    @property
    def dim(self) -> int:
        return len(self.names)

    def check_layout(self, layout: AoiLayout) -> None:
        """Raise ValueError if this arrangement cannot be built for the layout."""
        if self.kind == "naive" and (layout.n_pick != 3 or layout.n_place != 3):
            raise ValueError("the naive model needs 3 pickables and 3 place targets, the scene "
                             "has %d and %d (use the semantic model)"
                             % (layout.n_pick, layout.n_place))

    def build(self, likelihoods: np.ndarray, grasp: np.ndarray,
              layout: AoiLayout) -> Dict[str, np.ndarray]:
        """{intent name: (T, dim)} in layout.intent_names() order.

        Naive: every intent gets the same array (one vector per sample, §4.1).
        """
        X = self.stacked(likelihoods, grasp, layout)
        if self.kind == "naive":
            return {name: X for name in layout.intent_names()}
        return {name: X[:, c] for c, name in enumerate(layout.intent_names())}

    def stacked(self, likelihoods: np.ndarray, grasp: np.ndarray, layout: AoiLayout) -> np.ndarray:
        """The observations as one array: naive (T, dim), shared by every intent's HMM;
        semantic (T, n + m, dim), one arrangement per intent in layout.intent_names() order.
        The layout of `hmm.SlidingWindowScorer.update` / `hmm.score_windows` input.
        """
        if self.kind == "naive":
            return naive_features(likelihoods, grasp, layout, self.grasp_state)
        return semantic_stacked(likelihoods, grasp, layout, self.grasp_state)

    def for_intent(self, likelihoods: np.ndarray, grasp: np.ndarray, layout: AoiLayout,
                   intent: str) -> np.ndarray:
        """(T, dim) observations of one intent (training: the labelled intention's arrangement)."""
        return self.build(likelihoods, grasp, layout)[intent]


def window_length(window_s: float, rate_hz: float) -> int:
    """W, the window in valid samples: round(window_s x rate_hz), halves rounded up.

    ValueError unless both are positive and W >= 1.
    """
    window_s, rate_hz = float(window_s), float(rate_hz)
    if not (window_s > 0 and np.isfinite(window_s)):
        raise ValueError("window_s must be a positive number of seconds, got %r" % (window_s,))
    if not (rate_hz > 0 and np.isfinite(rate_hz)):
        raise ValueError("rate_hz must be a positive number of Hz, got %r" % (rate_hz,))
    w = int(np.floor(window_s * rate_hz + 0.5))
    if w < 1:
        raise ValueError("window %g s at %g Hz is less than one sample" % (window_s, rate_hz))
    return w


def window_bounds(valid: np.ndarray, window: int) -> Tuple[np.ndarray, np.ndarray]:
    """For each sample k, the half-open range [start_k, end_k) into the *valid* samples
    (in stream order) that forms its window: the last `window` (W) valid samples at or
    before k, fewer while fewer have arrived (end_k - start_k = min(end_k, W)).

    The rule of the module docstring, vectorised; `estimator.IntentEstimator` gets
    the same windows from a `hmm.SlidingWindowScorer` fed the valid samples.
    """
    valid = np.asarray(valid, dtype=bool)
    if not isinstance(window, (int, np.integer)) or window < 1:
        raise ValueError("window must be a positive integer number of samples, got %r" % (window,))
    end = np.cumsum(valid)
    return np.maximum(end - int(window), 0), end
