"""The actor-critic of seed 004 (Kim et al., Sec. II-C, eqs. 2-4), numpy only.

- Actor: action values m = M u, softmax policy P(a) = exp(beta m_a) / sum exp(beta m_a') (eq. 2).
- Critic: value v = w . u; TD error delta = r - v. The seed's "simplified
  version" of its reference's scheme: each gaze shift is scored by its own
  reward, with no bootstrapped next-state value (a contextual bandit).
- Updates: w += eta delta u (eq. 3); M[a', :] += eta (1[a = a'] - P[a' | u]) delta u (eq. 4).
"""
from typing import Dict, Optional

import numpy as np


def softmax_policy(m: np.ndarray, beta: float) -> np.ndarray:
    """P(a) of eq. 2, stable for any beta (beta = inf: uniform over the argmax ties)."""
    m = np.asarray(m, dtype=float)
    if np.isinf(beta):
        top = m == m.max()
        return top / top.sum()
    z = beta * (m - m.max())
    e = np.exp(z)
    return e / e.sum()


class ActorCritic:
    def __init__(self, n_state: int, n_actions: int, eta: float = 0.05, beta: float = 1.0):
        if eta <= 0 or not np.isfinite(eta):
            raise ValueError(f"eta must be a positive number, got {eta!r}")
        if beta < 0 or np.isnan(beta):
            raise ValueError(f"beta must be >= 0, got {beta!r}")
        self.M = np.zeros((n_actions, n_state))
        self.w = np.zeros(n_state)
        self.eta = float(eta)
        self.beta = float(beta)

    def policy(self, u: np.ndarray, beta: Optional[float] = None) -> np.ndarray:
        return softmax_policy(self.M @ u, self.beta if beta is None else beta)

    def act(self, u: np.ndarray, rng: np.random.Generator,
            beta: Optional[float] = None) -> int:
        """(action drawn from the policy, the policy)."""
        p = self.policy(u, beta)
        return min(int(np.searchsorted(p.cumsum(), rng.random() * p.sum(), side="right")),
                   len(p) - 1), p

    def update(self, u: np.ndarray, action: int, reward: float,
               p: Optional[np.ndarray] = None) -> float:
        """One TD step for (u, action, reward); returns delta. p: the policy the action was drawn
        from."""
        if p is None:
            p = self.policy(u)
        delta = reward - float(self.w @ u)
        self.w += self.eta * delta * u
        g = -p
        g[action] += 1.0
        self.M += self.eta * delta * np.outer(g, u)
        return delta

    def copy_params(self) -> Dict[str, np.ndarray]:
        return {"M": self.M.copy(), "w": self.w.copy()}
