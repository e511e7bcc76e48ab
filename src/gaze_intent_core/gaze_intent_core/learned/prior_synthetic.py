"""Seed 003's prior experiment on synthetic scenes with a known preference (Fig. 4g).

An instructor chooses among K objects with probability proportional to a
known preference over colour and size; the observer sees a noisy gaze point
on the line along which the objects lie, 1 / K of the line apart, so the gaze
alone becomes ambiguous as K grows. The MAP estimate with the prior learned
by EM from the instructor's earlier choices (`prior.OperatorPrior`) is
compared with a uniform prior. The recorded datasets cannot show this: the
protocol cues every (pick, place) pair equally often in random colours, so
no operator there has a preference to learn.
"""
from typing import Dict, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .prior import OperatorPrior

PALETTE = np.array([[0.85, 0.15, 0.15], [0.15, 0.65, 0.20], [0.15, 0.30, 0.90],
                    [0.90, 0.80, 0.10], [0.60, 0.20, 0.70], [0.95, 0.50, 0.10]])
RADII = np.array([0.03, 0.05])          # small, large
HEIGHT = 0.2
LINE_LENGTH_M = 0.6
# the preference: large green and large blue objects (the seed's instructor), 10x any other
PREFERRED = {(1, 1), (2, 1)}
PREFERENCE_RATIO = 10.0


def scene(k: int, rng: np.random.Generator
          ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(features (K, 7), colour index (K,), size index (K,), positions along the line (K,))."""
    ci = rng.integers(len(PALETTE), size=k)
    si = rng.integers(len(RADII), size=k)
    pos = (np.arange(k) + 0.5) / k * LINE_LENGTH_M - LINE_LENGTH_M / 2
    F = np.column_stack([PALETTE[ci], RADII[si], np.full(k, HEIGHT), np.zeros(k), pos])
    return F, ci, si, pos


def choose(ci: ArrayLike, si: ArrayLike, rng: np.random.Generator) -> int:
    """The instructor's choice under the known preference."""
    w = np.array([PREFERENCE_RATIO if (c, s) in PREFERRED else 1.0 for c, s in zip(ci, si)])
    return int(rng.choice(len(w), p=w / w.sum()))


def gaze_loglik(pos: np.ndarray, target: int, sigma_m: float,
                rng: np.random.Generator) -> np.ndarray:
    """The log N(observed gaze | each object's position, sigma) for a gaze aimed at `target`."""
    obs = pos[target] + rng.normal(0.0, sigma_m)
    return -0.5 * ((obs - pos) / sigma_m) ** 2


def learn(n_train: int, k_train: int, rng: np.random.Generator, n_components: int = 3,
          seed: int = 0, ratio: bool = True) -> OperatorPrior:
    """The OperatorPrior from n_train choices in scenes of k_train objects (`ratio`: against the
    objects
    offered, `prior.OperatorPrior.fit`)."""
    chosen, offered = [], []
    for _ in range(n_train):
        F, ci, si, _ = scene(k_train, rng)
        chosen.append(F[choose(ci, si, rng)])
        offered.extend(F)
    return OperatorPrior.fit(np.array(chosen), n_components=n_components, seed=seed,
                             offered_features=np.array(offered) if ratio else None)


def map_accuracy(prior: OperatorPrior, ks: Sequence[int], n_test: int, sigma_m: float,
                 rng: np.random.Generator) -> Dict[int, Tuple[float, float]]:
    """{K: (accuracy with the learned prior, accuracy with a uniform prior)} over n_test scenes
    each;
    both see the same scenes, choices and gaze."""
    out = {}
    for k in ks:
        hits = np.zeros(2)
        for _ in range(n_test):
            F, ci, si, pos = scene(k, rng)
            target = choose(ci, si, rng)
            ll = gaze_loglik(pos, target, sigma_m, rng)
            hits[0] += int(np.argmax(ll + np.log(prior.probabilities(F)))) == target
            hits[1] += int(np.argmax(ll)) == target
        out[int(k)] = (hits[0] / n_test, hits[1] / n_test)
    return out


def sweep(seed: int = 3, n_train: int = 50, ks: Sequence[int] = (2, 4, 6, 8, 12, 16, 20),
          n_test: int = 400, sigma_m: float = 0.06, repeats: int = 3,
          ratio: bool = True) -> Dict[int, Tuple[float, float]]:
    """The Fig. 4g curve: mean over `repeats` instructors' learned priors, {K: (learned,
    uniform)}."""
    acc = {int(k): np.zeros(2) for k in ks}
    for r in range(repeats):
        rng = np.random.default_rng(seed + r)
        prior = learn(n_train, 6, rng, seed=seed + r, ratio=ratio)
        for k, v in map_accuracy(prior, ks, n_test, sigma_m, rng).items():
            acc[k] += np.array(v) / repeats
    return {k: (float(v[0]), float(v[1])) for k, v in acc.items()}
