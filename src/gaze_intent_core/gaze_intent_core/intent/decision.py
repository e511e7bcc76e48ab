"""From window log-likelihoods to a decision: winner above kappa and a confidence (§4.1).

One function, used by the live estimator and the offline evaluation alike.

- winner: "The HMM with the highest log-probability exceeding a given
  threshold (kappa = 0) is taken as prediction"; otherwise none. An empty window
  (no valid sample yet since the stream started: `features` window rule) gives none.
- probabilities: a softmax over intents of the *per-sample* log-likelihood,
  log p(window | intent) / N with N the window's valid samples. The plain
  softmax of window log-likelihoods is 0/1 to machine precision after a few
  samples (differences of tens of nats), so it says nothing an arbitrator can
  use; dividing by N makes it the geometric mean of the per-sample likelihood
  ratios, comparable across window lengths. confidence = probabilities[winner]
  (0 when no winner). Intents that were not scored (-inf) get probability 0.
"""
from typing import Tuple

import numpy as np

NONE = -1


def decide(log_likelihoods: np.ndarray, n_samples: int,
           kappa: float) -> Tuple[int, np.ndarray, float]:
    """(winner index or NONE, probabilities, confidence) for one window."""
    ll = np.asarray(log_likelihoods, dtype=float)
    if n_samples <= 0:
        return NONE, np.zeros(len(ll)), 0.0
    finite = np.isfinite(ll)
    all_finite = finite.all()   # the usual case: no masks (the same numbers)
    if not all_finite and not finite.any():
        return NONE, np.zeros(len(ll)), 0.0
    z = (ll if all_finite else ll[finite]) / float(n_samples)
    z = np.exp(z - z.max())
    z /= z.sum()
    if all_finite:
        probs, best = z, int(np.argmax(ll))
    else:
        probs = np.zeros(len(ll))
        probs[finite] = z
        best = int(np.argmax(np.where(finite, ll, -np.inf)))
    if ll[best] > kappa:
        return best, probs, float(probs[best])
    return NONE, probs, 0.0


def winners(log_likelihoods: np.ndarray, n_samples: np.ndarray, kappa: float) -> np.ndarray:
    """Vectorised `decide` winner: (T, K) log-likelihoods, (T,) sample counts -> (T,) indices."""
    ll = np.asarray(log_likelihoods, dtype=float)
    if ll.size == 0:
        return np.full(ll.shape[0], NONE, dtype=int)
    safe = np.where(np.isfinite(ll), ll, -np.inf)
    best = np.argmax(safe, axis=1)
    top = safe[np.arange(len(safe)), best]
    ok = (np.asarray(n_samples) > 0) & (top > kappa)
    return np.where(ok, best, NONE)
