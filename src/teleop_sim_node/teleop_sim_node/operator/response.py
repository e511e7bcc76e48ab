"""How the operator responds to assistance it sees (profile section ``response``).

The operator knows where its hand put the controller (proprioception) and sees
where the gripper is and where it goes. With assistance switched on, a gripper
seen away from the hand is the robot's pull, and the operator judges it by where
the gripper is going, relative to its own target (the axis of the cylinder it
means to pick; the disk it carries the load to):

- *going where I intend*: the gripper's seen horizontal motion (over the last
  ``MOTION_WINDOW_S``) points within ``agree_angle_deg`` of the direction from
  the gripper to the target. A gripper seen still (slower than ``STILL_M_S``)
  or moving the way the hand moves (within that angle of the hand's own motion:
  the operator sees its own steering, the percept a little behind it) shows no
  new motion of the robot's, and it is judged by where the pull stands: the pull
  (gripper - hand) points within that angle of the direction from the hand to
  the target. A gripper moving elsewhere is the robot pulling elsewhere. So a
  gripper behind the hand on its way to the same target, as an autopilot
  carrying the load slower than the hand, goes my way, the operator's own
  corrections with a standing pull are not taken for the robot's motion, and a
  gripper at the target needs no judging.
  While it does, trust rises at ``trust_gain_per_s`` toward 1, and the operator
  lets go: of each error it sees it leaves the share ``trust`` to the robot, so
  it corrects less and less often (Aronson & Short, HRI 2024, arXiv
  2403.12023: users let go of the input when they see the robot move the way
  they want, and intervene when it moves elsewhere; the judgement follows the
  robot's motion, as theirs does, not its offset from the input);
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
from collections import deque
from dataclasses import dataclass, field
from typing import Deque, List, Optional, Tuple

import numpy as np

# below this hand speed a gripper-hand discrepancy is not drive lag (as in model._bumped)
SLOW_M_S = 0.2
# the gripper's seen motion is taken over this window: longer than a percept's period (the screen
# shows a new gripper pose every 10-33 ms) and shorter than the reaction time's upper end
MOTION_WINDOW_S = 0.1
# slower than this the gripper is seen still (3 mm in the window: about the drive's lag behind a
# slow hand and the percept's age; a person at arm's length resolves about 1-2 mm on the screen)
STILL_M_S = 0.03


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
    # t, seen, hand
    seen: Deque[Tuple[float, np.ndarray, np.ndarray]] = field(default_factory=deque)


def points_toward(v: np.ndarray, d: np.ndarray, agree_angle_deg: float) -> bool:
    """Tell whether `v` points, horizontally, within `agree_angle_deg` of `d` (a zero `v` does)."""
    v, d = np.asarray(v, float)[:2], np.asarray(d, float)[:2]
    nv, nd = float(np.linalg.norm(v)), float(np.linalg.norm(d))
    if nv < 1e-9:
        return True
    if nd < 1e-9:
        return False
    return float(np.dot(v, d)) / (nv * nd) >= math.cos(math.radians(agree_angle_deg))


def pull_agrees(pull: np.ndarray, hand: np.ndarray, target: np.ndarray,
                agree_angle_deg: float) -> bool:
    """Tell whether a pull (gripper - hand) goes, horizontally, toward `target` from `hand`."""
    return points_toward(pull, np.asarray(target, float) - np.asarray(hand, float),
                         agree_angle_deg)


def motion_agrees(motion: np.ndarray, hand_motion: np.ndarray, window_s: float,
                  seen: np.ndarray, hand: np.ndarray, target: np.ndarray,
                  agree_angle_deg: float, at_target_m: float) -> bool:
    """Tell whether the gripper, seen at `seen` and moving by `motion` over `window_s` while
    the hand moved by `hand_motion`, goes where the operator intends: toward `target`
    (horizontally, within the angle), or, still or moving with the hand, pulled toward it from
    the hand; a gripper within `at_target_m` of the target is there."""
    to_target = np.asarray(target, float) - np.asarray(seen, float)
    if float(np.linalg.norm(to_target[:2])) <= at_target_m:
        return True
    moving = float(np.linalg.norm(np.asarray(motion, float)[:2])) > STILL_M_S * window_s
    if moving and points_toward(motion, to_target, agree_angle_deg):
        return True
    # the hand's own motion, however small (the operator knows it): the seen gripper, shown a
    # little late, still moves on when the hand has nearly stopped
    if moving and not points_toward(motion, hand_motion, agree_angle_deg):
        return False
    return pull_agrees(np.asarray(seen, float) - np.asarray(hand, float), hand, target,
                       agree_angle_deg)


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
        self.state.seen.clear()

    def _seen_motion(self, t: float, seen: np.ndarray,
                     hand: np.ndarray) -> Tuple[np.ndarray, np.ndarray, float]:
        """Record the gripper seen and the hand at t; return over the window the gripper's
        motion, the hand's motion and the window's span."""
        hist = self.state.seen
        hist.append((t, np.array(seen, float), np.array(hand, float)))
        while len(hist) > 1 and hist[1][0] <= t - MOTION_WINDOW_S + 1e-9:
            hist.popleft()
        t0, g0, h0 = hist[0]
        return hist[-1][1] - g0, hist[-1][2] - h0, t - t0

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
        motion, hand_motion, window = self._seen_motion(t, seen, hand)
        pull = np.asarray(seen, float) - np.asarray(hand, float)
        if s.pending is not None:
            if t + 1e-9 < s.pending.t_react:
                return None
            # the push goes against the pull as it is seen now (it may have grown or shrunk)
            s.reactions.append(s.pending)
            s.pending = None
            return -pull
        # where the gripper goes is seen only over a window of looks
        if t < s.pushing_until or speed >= SLOW_M_S or window < MOTION_WINDOW_S - 1e-9:
            return None
        size = float(np.linalg.norm(pull))
        if size <= self.notice_m:
            return None
        if motion_agrees(motion, hand_motion, window, seen, hand, target, p.agree_angle_deg,
                         self.notice_m):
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
