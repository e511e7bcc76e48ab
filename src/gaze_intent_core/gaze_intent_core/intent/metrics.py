"""Accuracy, predictability and confusion matrices as defined in the paper (§4.2).

Per sample of an action (a labelled pick or place phase) an estimator either
delivers a prediction (an intention above kappa) or none.

- accuracy = correct predictions / delivered predictions
  ("the proportion of correct predictions over the overall number of delivered
  predictions");
- predictability = samples with a prediction above kappa / samples of the action
  ("the ratio between the number of action samples for which an intention
  estimation is over the threshold kappa and the overall number of samples in
  the action"), right or wrong.

Both are pooled over the samples of all evaluated actions (the paper's
"overall number"); `per_sequence` gives the per-action values whose spread the
paper's box plots (Figs. 11, 15) show. Accuracy is NaN (JSON null) when nothing
was delivered: a metric of zero predictions is undefined, not 0.

Predictions are indices into a list of intent names, NONE (-1) for no prediction.
"""
from typing import Iterable, Optional, Sequence, Tuple

import numpy as np

NONE = -1


class Tally:
    """Counts of one group of actions: samples, delivered, correct, confusion."""

    def __init__(self, labels: Iterable[str]):
        self.labels = list(labels)
        self.index = {n: i for i, n in enumerate(self.labels)}
        k = len(self.labels)
        self.confusion = np.zeros((k, k), dtype=np.int64)   # rows true, columns predicted
        # samples of each true label with no prediction
        self.no_prediction = np.zeros(k, dtype=np.int64)
        # (label, accuracy, predictability) per action
        self.sequences = []

    def add(self, true_label: str, predicted_names: Sequence[Optional[str]]) -> None:
        """One action: its label and, per sample, the predicted intent name or None."""
        r = self.index[true_label]
        n = len(predicted_names)
        delivered = correct = 0
        for p in predicted_names:
            if p is None:
                self.no_prediction[r] += 1
                continue
            # an intent this evaluation does not list (e.g. pick_4): count as wrong
            if p not in self.index:
                self._grow(p)
            self.confusion[r, self.index[p]] += 1
            delivered += 1
            correct += p == true_label
        self.sequences.append((true_label, correct / delivered if delivered else float("nan"),
                               delivered / n if n else float("nan")))

    def _grow(self, name):
        self.labels.append(name)
        self.index[name] = len(self.labels) - 1
        c = np.zeros((len(self.labels), len(self.labels)), dtype=np.int64)
        c[:-1, :-1] = self.confusion
        self.confusion = c
        self.no_prediction = np.append(self.no_prediction, 0)

    def rows(self, mask: Optional[np.ndarray] = None) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        c, none = self.confusion, self.no_prediction
        if mask is not None:
            c, none = c[mask], none[mask]
        delivered = int(c.sum())
        correct = int(np.trace(self.confusion) if mask is None else
                      sum(self.confusion[i, i] for i in np.flatnonzero(mask)))
        samples = delivered + int(none.sum())
        return samples, delivered, correct

    def summary(self) -> dict:
        """The metrics.json block of one model and configuration."""
        samples, delivered, correct = self.rows()
        per = {}
        for i, name in enumerate(self.labels):
            mask = np.zeros(len(self.labels), dtype=bool)
            mask[i] = True
            s, d, c = self.rows(mask)
            if s == 0:
                continue
            seqs = [x for x in self.sequences if x[0] == name]
            per[name] = {"accuracy": ratio(c, d), "predictability": ratio(d, s), "samples": s,
                         "delivered": d, "correct": c, "sequences": len(seqs)}
        return {
            "accuracy": ratio(correct, delivered),
            "predictability": ratio(delivered, samples),
            "samples": samples, "delivered": delivered, "correct": correct,
            "sequences": len(self.sequences),
            "per_intention": per,
            "labels": list(self.labels),
            "confusion": self.confusion.tolist(),
            "no_prediction": self.no_prediction.tolist(),
            "per_sequence": {
                "mean_accuracy": nanmean([x[1] for x in self.sequences]),
                "mean_predictability": nanmean([x[2] for x in self.sequences]),
            },
        }


def ratio(a: float, b: float) -> float:
    return float(a) / float(b) if b else float("nan")


def nanmean(xs: Sequence[float]) -> float:
    xs = np.asarray(xs, dtype=float)
    xs = xs[np.isfinite(xs)]
    return float(xs.mean()) if len(xs) else float("nan")


def accuracy_predictability(true_label: str,
                            predicted_names: Sequence[Optional[str]]) -> Tuple[float, float]:
    """The two §4.2 numbers of a single action (for tests and quick checks)."""
    t = Tally([true_label])
    t.add(true_label, predicted_names)
    s = t.summary()
    return s["accuracy"], s["predictability"]


def normalized_confusion(confusion: np.ndarray) -> np.ndarray:
    """Row-normalised confusion (Figs. 13, 16): each true label's delivered predictions sum to
    1."""
    c = np.asarray(confusion, dtype=float)
    s = c.sum(axis=1, keepdims=True)
    return np.divide(c, s, out=np.zeros_like(c), where=s > 0)
