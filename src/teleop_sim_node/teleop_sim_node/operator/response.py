"""How the operator responds to assistance it sees (profile section ``response``).

The operator knows where its hand put the controller (proprioception) and sees
where the gripper is. With assistance switched on, a gripper seen away from the
hand is the robot's pull, and the operator judges it by where it goes:

- *going where I intend*: the pull points, horizontally, within
  ``agree_angle_deg`` of the direction from the hand to the operator's own
  target (the axis of the cylinder it means to pick; the disk it carries the
  load to). While it does, trust rises at ``trust_gain_per_s`` toward 1, and the
  operator lets go: of each error it sees it leaves the share ``trust`` to the
  robot, so it corrects less and less often (Aronson & Short, HRI 2024,
  arXiv 2403.12023: users let go of the input when the robot moves the way
  they want);
- *going elsewhere*: a pull that does not agree and is larger than
  ``resist_deviation_m`` is resisted ``reaction_time_s`` after it is first seen
  (visual reaction time, 50-200 ms, Helander et al. 1987): the hand pushes
  back against the pull, by the deviation it sees then, and the operator takes over
  (the interrupted movement is judged and planned again from what it sees). Trust
  drops to 0 and may rise again only ``trust_recovery_s`` after the wrong pull
  (users intervene, then resume letting go; Aronson & Short 2024).

A pull is judged only while the hand is slow: during a fast movement the drive
lags the hand by several centimetres and a person cannot tell that lag from a
pull (the unassisted bump rule, model._bumped, waits for the slow phases for
the same reason). It has to be larger than ``hand.bump_detect_m`` to be seen at
all. Without assistance none of this runs: the operator's behaviour and its
random draws are those of the calibrated model (docs/CALIBRATION.md).
"""
import math
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np

# below this hand speed a gripper-hand discrepancy is not drive lag (as in model._bumped)
SLOW_M_S = 0.2


@dataclass
class Reaction:
    """One resisted pull: first seen at t_seen, pushed back at t_react (for reports and tests)."""

    t_seen: float
    t_react: float
    deviation_m: float
    phase: str


@dataclass
class ResponseState:
    """The operator's trust and the pending reaction to a wrong pull, per trial."""

    trust: float = 0.0
    trust_blocked_until: float = -math.inf
    pending: Optional[Reaction] = None
    pushing_until: float = -math.inf          # a push-back under way: judged again after it
    reactions: List[Reaction] = field(default_factory=list)
    agree_s: float = 0.0                      # seconds of seen pulls that went the operator's way


def pull_agrees(pull: np.ndarray, hand: np.ndarray, target: np.ndarray,
                agree_angle_deg: float) -> bool:
    """Tell whether a pull (gripper - hand) goes, horizontally, toward `target` from `hand`."""
    p, d = np.asarray(pull, float)[:2], (np.asarray(target, float) - np.asarray(hand, float))[:2]
    np_, nd = float(np.linalg.norm(p)), float(np.linalg.norm(d))
    if np_ < 1e-9:
        return True
    if nd < 1e-9:
        return False
    return float(np.dot(p, d)) / (np_ * nd) >= math.cos(math.radians(agree_angle_deg))


class Response:
    """The response model of one operator (its ResponseParams, the hand's noticing threshold)."""

    def __init__(self, params, notice_m: float):
        """Start with no trust; `notice_m`: the least gripper-hand distance the operator sees."""
        self.p = params
        self.notice_m = float(notice_m)
        self.state = ResponseState()

    def new_trial(self):
        """Trust carries over between trials of a session; a pending reaction does not."""
        self.state.pending = None

    def let_go_share(self) -> float:
        """Return the share of a seen error the operator leaves to the robot (its trust)."""
        return self.state.trust

    def step(self, t: float, dt: float, hand: np.ndarray, seen: np.ndarray, speed: float,
             target: np.ndarray, phase: str) -> Optional[np.ndarray]:
        """One tick: update trust and return the push-back displacement when a reaction is due.

        hand: where the hand put the controller; seen: the gripper as seen; speed: the hand's
        speed (m/s); target: the operator's own target point (horizontal direction matters).
        """
        s, p = self.state, self.p
        pull = np.asarray(seen, float) - np.asarray(hand, float)
        if s.pending is not None:
            if t + 1e-9 < s.pending.t_react:
                return None
            # the push goes against the pull as it is seen now (it may have grown or shrunk)
            s.reactions.append(s.pending)
            s.pending = None
            return -pull
        if t < s.pushing_until or speed >= SLOW_M_S:
            return None
        size = float(np.linalg.norm(pull))
        if size <= self.notice_m:
            return None
        if pull_agrees(pull, hand, target, p.agree_angle_deg):
            s.agree_s += dt
            if t >= s.trust_blocked_until:
                s.trust = min(1.0, s.trust + p.trust_gain_per_s * dt)
            return None
        if size > p.resist_deviation_m:
            s.trust = 0.0
            s.trust_blocked_until = t + p.reaction_time_s + p.trust_recovery_s
            s.pending = Reaction(t_seen=t, t_react=t + p.reaction_time_s,
                                 deviation_m=round(size, 4), phase=phase)
        return None
