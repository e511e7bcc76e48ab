"""The operating point κ: scored sample sets, the accuracy-predictability curve, and κ
chosen on calibration data (paper §4.1, §4.2).

The paper predicts the intention whose window log-likelihood is highest if it
exceeds κ = 0. Its feature units are not given, so κ = 0 on our scale is not its
operating point (our window log-likelihoods are far above 0 almost always).
The like-for-like comparison instead fixes the *predictability*: κ is chosen,
per model and configuration, on the calibration set (the training operators'
clean trials that are neither training nor test, `dataset.split_trials`) so
that the share of samples with a prediction equals the paper's (Table 2); the
test set is then scored at that κ. Nothing here sees a test trial unless the
caller passes one.

`ScoredSet` holds, for one model and a list of trials, every action sample's
best intent and its window log-likelihood (the top score) per Δt: accuracy and
predictability at any κ follow without rescoring.
"""
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np

from .decision import NONE
from .metrics import Tally, ratio
from .scoring import StreamScores

if TYPE_CHECKING:
    from .models import IntentModel

CURVE_POINTS = 41      # κ values of a curve: quantiles of the top scores, 0 ... 100 %


def trial_indices(trial: Any) -> np.ndarray:
    return np.concatenate([np.arange(p.i0, p.i1) for p in trial.phases])


@dataclass
class ScoredSet:
    """Best intent and top log-likelihood per action sample of `trials`, per window Δt."""

    intents: list
    truth: np.ndarray                  # (N,) index of the true intention in `intents`
    seq: np.ndarray                    # (N,) index of the action (sequence)
    seq_label: list                    # per action: its label
    seq_group: list                    # per action: "seen" | "unseen" (training operator or not)
    best: dict = field(default_factory=dict)   # window_s -> (N,) int
    top: dict = field(default_factory=dict)    # window_s -> (N,) float (-inf: empty window)
    traces: list = field(default_factory=list)

    def __len__(self):
        return len(self.truth)

    def predictions(self, window_s: float, kappa: float) -> np.ndarray:
        top = self.top[window_s]
        return np.where(top > kappa, self.best[window_s], NONE)

    def rates(self, window_s: float, kappa: float) -> Tuple[float, float]:
        """(accuracy, predictability) pooled over every sample (§4.2)."""
        return rates(self.top[window_s], self.best[window_s] == self.truth, kappa)

    def tallies(self, window_s: float, kappa: float) -> Dict[str, Optional[Tally]]:
        """{"all", "seen", "unseen": Tally or None} at κ (the full metrics.json blocks)."""
        pred = self.predictions(window_s, kappa)
        out = {g: None for g in ("all", "seen", "unseen")}
        bounds = np.flatnonzero(np.diff(self.seq)) + 1
        starts = np.concatenate([[0], bounds]) if len(self.seq) else np.zeros(0, int)
        ends = np.concatenate([bounds, [len(self.seq)]]) if len(self.seq) else np.zeros(0, int)
        for a, b in zip(starts, ends):
            s = int(self.seq[a])
            names = [self.intents[p] if p >= 0 else None for p in pred[a:b]]
            for g in ("all", self.seq_group[s]):
                if out[g] is None:
                    out[g] = Tally(self.intents)
                out[g].add(self.seq_label[s], names)
        return out


def score_set(model: "IntentModel", trials: Sequence[Any], windows: Iterable[float],
              rate_hz: float, training_operators: Iterable[str] = (),
              keep_traces: int = 0) -> Optional["ScoredSet"]:
    """`ScoredSet` of `model` on `trials` at every Δt of `windows`; None if the model cannot score
    their scene (layout). Every sample of an action is scored with the window ending at it."""
    windows = sorted({float(w) for w in windows})
    intents, truth, seq, labels, groups = None, [], [], [], []
    best = {w: [] for w in windows}
    top = {w: [] for w in windows}
    traces = []
    for tr in trials:
        try:
            model.check_layout(tr.stream.layout)
        except ValueError:
            return None
        ks = trial_indices(tr)
        sc = StreamScores(model, tr.stream, ks, max(windows), rate_hz)
        if intents is None:
            intents = list(sc.intents)
        elif list(sc.intents) != intents:
            raise ValueError("trials with different intentions in one set (%s vs %s)"
                             % (sc.intents, intents))
        index = {n: i for i, n in enumerate(intents)}
        for ph in tr.phases:
            truth.append(np.full(ph.n_samples, index[ph.label]))
            seq.append(np.full(ph.n_samples, len(labels)))
            labels.append(ph.label)
            groups.append("seen" if tr.participant in training_operators else "unseen")
        for w in windows:
            LL, n = sc.logliks(w)
            safe = np.where(np.isfinite(LL), LL, -np.inf)
            b = np.argmax(safe, axis=1) if LL.size else np.zeros(0, int)
            t = safe[np.arange(len(safe)), b] if LL.size else np.zeros(0)
            t = np.where(n > 0, t, -np.inf)
            best[w].append(b)
            top[w].append(t)
            if w == windows[0] and len(traces) < keep_traces:
                traces.append(dict(trial=tr.key, t=(tr.stream.t[ks] - tr.t_start).tolist(),
                                   intents=intents,
                                   ll=LL.tolist(), t_grasp=tr.t_grasp - tr.t_start,
                                   labels=[p.label for p in tr.phases], window_s=w,
                                   window_samples=sc.window(w)))
    if intents is None:
        return None
    cat = lambda xs, dt: np.concatenate(xs).astype(dt) if xs else np.zeros(0, dt)  # noqa: E731
    return ScoredSet(intents, cat(truth, int), cat(seq, int), labels, groups,
                     {w: cat(best[w], int) for w in windows},
                     {w: cat(top[w], float) for w in windows}, traces)


def rates(top: np.ndarray, correct: np.ndarray, kappa: float) -> Tuple[float, float]:
    """(accuracy, predictability) of samples with top scores `top` at κ."""
    top = np.asarray(top, dtype=float)
    d = top > kappa
    return ratio(int(np.sum(correct & d)), int(d.sum())), ratio(int(d.sum()), len(top))


def kappa_for_predictability(top: np.ndarray, target: float) -> float:
    """The κ at which a share `target` of these samples has a prediction (top > κ): the midpoint
    between the round(target N)-th and the next highest top score. +inf-free: with no finite
    score κ is 0."""
    top = np.asarray(top, dtype=float)
    fin = np.sort(top[np.isfinite(top)])[::-1]
    if not len(fin):
        return 0.0
    d = int(round(float(target) * len(top)))
    if d <= 0:
        return float(fin[0] + 1.0)
    if d >= len(fin):
        return float(fin[-1] - 1.0)
    return float(0.5 * (fin[d - 1] + fin[d]))


def curve(top: np.ndarray, correct: np.ndarray, extra: Iterable[float] = (),
          points: int = CURVE_POINTS) -> List[Dict[str, Optional[float]]]:
    """[{kappa, accuracy, predictability}] over κ = quantiles of the finite top scores (and
    `extra`), sorted by κ."""
    top = np.asarray(top, dtype=float)
    fin = top[np.isfinite(top)]
    ks = list(np.quantile(fin, np.linspace(0.0, 1.0, points))) if len(fin) else []
    ks = sorted(set(float(k) for k in ks) | set(float(k) for k in extra))
    out = []
    for k in ks:
        a, p = rates(top, correct, k)
        out.append({"kappa": k, "accuracy": a, "predictability": p})
    return out


def calibrate(model: "IntentModel", trials: Sequence[Any], window_s: float, target: float,
              rate_hz: float) -> Optional[dict]:
    """`κ` of `model` at Δt such that the predictability on `trials` (calibration data) is
    `target`: {"kappa", "window_s", "target_predictability", "calibration_predictability",
    "calibration_accuracy", "calibration_trials", "calibration_samples"}, or None."""
    s = score_set(model, trials, [window_s], rate_hz)
    if s is None or not len(s):
        return None
    w = float(window_s)
    k = kappa_for_predictability(s.top[w], target)
    acc, pred = s.rates(w, k)
    return {"kappa": k, "window_s": w, "target_predictability": float(target),
            "calibration_predictability": pred,
            "calibration_accuracy": acc, "calibration_trials": len(trials),
            "calibration_samples": len(s)}
