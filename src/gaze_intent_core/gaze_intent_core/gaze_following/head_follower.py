"""Seed 004's learner on a teleoperation operator: from head pose to where the eyes are.

The seed's robot learns to look where a caregiver's head points, rewarded by
the saliency of what it then sees. Here the "caregiver" is the operator and the
learner is the estimator's gaze source when no eye tracker is worn: many VR
headsets track the head but not the eyes.

- State u: the head direction (azimuth, elevation in the viewer frame) coded
  by Gaussian bumps on a grid (coarse coding instead of the seed's five head
  poses, because a headset reports a continuous pose), each 1 at its centre,
  plus a constant `bias` (the critic needs it to learn the mean reward; kept
  small so that the actor's head-independent part does not drown the rest).
- Actions: gaze direction bins on a grid over the part of the view where the
  task is (the seed's spatial bins).
- Reward: foveation of the true gaze (an eye tracker worn while learning) in
  the chosen bin, exp(-angle^2 / (2 sigma_F^2)) (the seed's eq. 6 with the
  gazed point as the only salient thing). Habituation and memory decay (eqs. 5,
  7) make the seed's robot move on from an object it has seen; here the reward
  is where the operator looks now, which needs neither.
- Learning: `learner.ActorCritic`, the seed's eqs. 2-4, one decision per
  `decision_period_s` of gaze samples.

`estimate(head)` is the policy's attention at the test inverse temperature:
the probability-weighted mean direction of the bins, and its spread. The error
it makes on training data (`error_deg`) is the angular sd an AoI analysis of
its direction should assume.
"""

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence, Tuple

import numpy as np

from .learner import ActorCritic

FORMAT = "gaze_intent_core.head_follower"
VERSION = 1


@dataclass(frozen=True)
class FollowerConfig:
    """Grids and learning rates; the defaults cover the viewer frame's task region (the scenes'
    objects lie within about +-18 deg azimuth and -12..30 deg elevation)."""

    gaze_az_deg: Tuple[float, float] = (-24.0, 24.0)
    gaze_el_deg: Tuple[float, float] = (-16.0, 32.0)
    gaze_step_deg: float = 3.0
    head_az_deg: Tuple[float, float] = (-16.0, 16.0)
    head_el_deg: Tuple[float, float] = (-12.0, 20.0)
    head_step_deg: float = 2.0
    head_width_deg: float = 2.0
    fovea_deg: float = 3.0
    eta: float = 0.2
    beta_train: float = 20.0
    beta_test: float = 200.0
    decision_period_s: float = 0.05
    bias: float = 0.2

    def check(self) -> None:
        for name in (
            "gaze_step_deg",
            "head_step_deg",
            "head_width_deg",
            "fovea_deg",
            "eta",
            "decision_period_s",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError("head follower: %s must be a positive number, got %r" % (name, v))
        for name in ("beta_train", "beta_test"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError("head follower: %s must be >= 0, got %r" % (name, v))
        for name in ("gaze_az_deg", "gaze_el_deg", "head_az_deg", "head_el_deg"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(
                    "head follower: %s must be (low, high) with low < high, got %r"
                    % (name, (lo, hi))
                )


def _grid(az: Tuple[float, float], el: Tuple[float, float], step: float) -> np.ndarray:
    """(n, 2) grid centres in radians, azimuth-major."""
    a = np.arange(az[0], az[1] + 1e-9, step)
    e = np.arange(el[0], el[1] + 1e-9, step)
    return np.radians(np.array([(x, y) for x in a for y in e]))


def _unit(az_el: np.ndarray) -> np.ndarray:
    az, el = az_el[..., 0], az_el[..., 1]
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)


@dataclass
class Attention:
    azimuth: float  # rad, viewer frame
    elevation: float
    spread_deg: float  # the policy's own angular spread around that direction

    @property
    def direction(self) -> Tuple[float, float, float]:
        ce = math.cos(self.elevation)
        return (ce * math.cos(self.azimuth), ce * math.sin(self.azimuth), math.sin(self.elevation))


@dataclass
class HeadGazeFollower:
    config: FollowerConfig = field(default_factory=FollowerConfig)
    seed: int = 0

    def __post_init__(self):
        self.config.check()
        c = self.config
        self.head_centres = _grid(c.head_az_deg, c.head_el_deg, c.head_step_deg)
        self.bins = _grid(c.gaze_az_deg, c.gaze_el_deg, c.gaze_step_deg)
        self.bin_units = _unit(self.bins)
        self.learner = ActorCritic(
            len(self.head_centres) + 1, len(self.bins), eta=c.eta, beta=c.beta_train
        )
        self.rng = np.random.default_rng(self.seed)
        self.decisions = 0
        self.next_decision_t = -math.inf
        self.sq_error_sum = 0.0  # of estimate() against the true gaze at each decision
        self.error_n = 0

    # -- state ------------------------------------------------------------------------------
    def state(self, head_az: float, head_el: float) -> np.ndarray:
        d2 = (self.head_centres[:, 0] - head_az) ** 2 + (self.head_centres[:, 1] - head_el) ** 2
        bumps = np.exp(-0.5 * d2 / math.radians(self.config.head_width_deg) ** 2)
        return np.append(bumps, self.config.bias)

    # -- learning ---------------------------------------------------------------------------
    def reward(self, action: int, gaze_direction: Sequence[float]) -> float:
        g = np.asarray(gaze_direction, float)
        g = g / np.linalg.norm(g)
        angle = math.acos(max(-1.0, min(1.0, float(self.bin_units[action] @ g))))
        return math.exp(-0.5 * (angle / math.radians(self.config.fovea_deg)) ** 2)

    def learn(
        self, t: float, head_az: float, head_el: float, gaze_direction: Optional[Sequence[float]]
    ) -> Optional[float]:
        """One decision per decision period while the true gaze is known; returns the TD error or
        None (no decision due, or no valid gaze)."""
        if gaze_direction is None or t < self.next_decision_t:
            return None
        self.next_decision_t = t + self.config.decision_period_s
        u = self.state(head_az, head_el)
        est = self._attention(u)
        g = np.asarray(gaze_direction, float)
        err = math.degrees(
            math.acos(max(-1.0, min(1.0, float(np.dot(est.direction, g) / np.linalg.norm(g)))))
        )
        self.sq_error_sum += err * err
        self.error_n += 1
        action, p = self.learner.act(u, self.rng)
        self.decisions += 1
        return self.learner.update(u, action, self.reward(action, g), p)

    @property
    def error_deg(self) -> float:
        """RMS angle between the attention estimate and the true gaze over the decisions so far."""
        return math.sqrt(self.sq_error_sum / self.error_n) if self.error_n else math.nan

    def reset_error(self) -> None:
        self.sq_error_sum, self.error_n = 0.0, 0

    # -- estimate ---------------------------------------------------------------------------
    def _attention(self, u: np.ndarray) -> Attention:
        p = self.learner.policy(u, self.config.beta_test)
        mean = p @ self.bin_units
        norm = float(np.linalg.norm(mean))
        if norm < 1e-9:
            mean, norm = np.array([1.0, 0.0, 0.0]), 1.0
        mean = mean / norm
        cos = np.clip(self.bin_units @ mean, -1.0, 1.0)
        spread = math.degrees(math.sqrt(float(p @ np.arccos(cos) ** 2)))
        az, el = math.atan2(mean[1], mean[0]), math.atan2(mean[2], math.hypot(mean[0], mean[1]))
        return Attention(az, el, spread)

    def estimate(self, head_az: float, head_el: float) -> Attention:
        return self._attention(self.state(head_az, head_el))

    # -- files (npz of arrays + JSON metadata; no pickle) -----------------------------------
    def save(self, path: str) -> None:
        import json
        import dataclasses

        meta = {
            "format": FORMAT,
            "version": VERSION,
            "config": dataclasses.asdict(self.config),
            "decisions": self.decisions,
            "error_deg": self.error_deg,
        }
        np.savez(path, M=self.learner.M, w=self.learner.w, meta=np.array(json.dumps(meta)))

    @classmethod
    def load(cls, path: str) -> "HeadGazeFollower":
        """A saved follower; a file that is not one is refused, naming the file and the fault."""
        import json

        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in ("M", "w", "meta")}
        except (OSError, ValueError, KeyError, EOFError) as exc:
            raise ValueError(
                "head follower file %s: not a readable follower (%s)" % (path, exc)
            ) from None
        try:
            meta = json.loads(str(arrays["meta"]))
        except ValueError:
            raise ValueError("head follower file %s: meta is not JSON" % path) from None
        if (
            not isinstance(meta, dict)
            or meta.get("format") != FORMAT
            or meta.get("version") != VERSION
        ):
            raise ValueError(
                "head follower file %s: format must be %s version %d" % (path, FORMAT, VERSION)
            )
        try:
            cfg = dict(meta["config"])
            for k in ("gaze_az_deg", "gaze_el_deg", "head_az_deg", "head_el_deg"):
                cfg[k] = tuple(cfg[k])
            f = cls(FollowerConfig(**cfg))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError("head follower file %s: config: %s" % (path, exc)) from None
        for k in ("M", "w"):
            want = getattr(f.learner, k).shape
            if arrays[k].shape != want or not np.all(np.isfinite(arrays[k])):
                raise ValueError(
                    "head follower file %s: %s must be finite with shape %s, got %s"
                    % (path, k, want, arrays[k].shape)
                )
        f.learner.M, f.learner.w = arrays["M"].astype(float), arrays["w"].astype(float)
        f.decisions = int(meta.get("decisions", 0))
        err = meta.get("error_deg")
        if isinstance(err, (int, float)) and math.isfinite(err):
            f.sq_error_sum, f.error_n = err * err, 1
        return f
