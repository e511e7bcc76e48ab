"""Arbitration mode `learned` (ROS-free): the learnt imitation policy's target as the one goal.

    arb = LearnedArbitrator(ArbitrationParams(...), target_timeout_s=0.3)
    arb.set_learned(t, position, grasp)      # /imitation/target (gaze_intent_msgs/GripperCommand)
    result = arb.step(t, user_position, user_orientation)

It blends as mode `blend` blends a hand-made goal (core.Arbitrator: α from the confidence
times the proximity, the rate limits and the stable time, the offset caps, the latch at a
grasp transition, disagreement, the safety clamp), with one difference in what it blends
toward: instead of the goal poses of the estimate's most probable intent, the position the
policy sends the TCP to (gaze_intent_core.imitation.runtime.target_of). The policy gives no
probability, so the confidence is 1 (α reaches alpha_max / place_alpha_max where the
proximity allows). The phase is the grasp state's: before the grasp the target is a pick
(proximity on the hand's horizontal distance to it, pick_near_m / pick_far_m; the cylinder
nearest to it is exempt from the floor clamp), while holding a place (horizontal help only,
place_near_m / place_far_m).

The target stands in for the estimate: it is stale when it is older than
`target_timeout_s` by stamp (the arbitration's estimate_timeout_s is replaced by it, since
a policy at 10 Hz ages by its period between targets), and the GHMM's estimate stream
(set_estimate, mark_stale) is ignored in this mode.
"""
import dataclasses
from typing import Optional, Sequence

import numpy as np

from .core import (ArbitrationParams, Arbitrator, EstimateInfo, Plan, arbitration_alpha,
                   moving_away, proximity)
from .goals import Goal

LEARNED = "learned"
UPRIGHT = np.array([0.0, 0.0, 0.0, 1.0])


class LearnedArbitrator(Arbitrator):
    """Arbitrator of mode `learned` (module docstring)."""

    def __init__(self, params: Optional[ArbitrationParams] = None,
                 target_timeout_s: float = 0.3):
        if not target_timeout_s > 0:
            raise ValueError("target_timeout_s must be > 0 s, got %r" % (target_timeout_s,))
        params = dataclasses.replace(params or ArbitrationParams(),
                                     estimate_timeout_s=float(target_timeout_s))
        super().__init__("blend", params)
        self.mode = LEARNED
        self.target = None            # (t, position, grasp) of the latest usable target

    def set_learned(self, t: float, position: Sequence[float], grasp: bool) -> Optional[str]:
        """A new target of the policy; returns why it is refused (not finite), else None."""
        pos = np.asarray(position, float).reshape(3)
        if not (np.all(np.isfinite(pos)) and np.isfinite(t)):
            return "target is not finite (t %r, position %s)" % (t, pos)
        self.target = (float(t), pos, bool(grasp))
        super().set_estimate(EstimateInfo(float(t), [LEARNED], np.ones(1), 0))
        return None

    def set_estimate(self, estimate: EstimateInfo) -> Optional[str]:
        return None                   # the GHMM's estimate is not this mode's input

    def mark_stale(self, reason: str) -> None:
        pass

    def _plan(self, t, u, stale) -> Plan:
        if stale:
            why = "none received" if self.target is None else "stale: " + stale
            return Plan(reason="learned target %s: fallback to off" % why, fall_now=True)
        if self.scene is None:
            return Plan(reason="no /world/scene yet: no goals")
        if not self.scene.task_shown:
            return Plan(reason="no task on the screen")
        p, (_, target, _) = self.params, self.target
        kind = "place" if self._grasp else "pick"
        goal = Goal("%s_%s" % (LEARNED, kind), kind, self._nearest(kind, target), 0, 1.0,
                    target, UPRIGHT)
        if kind == "place":
            aim = np.array([target[0], target[1], u[2]])
            near, far, a_max = p.place_near_m, p.place_far_m, p.place_alpha_max
        else:
            aim, near, far, a_max = target, p.pick_near_m, p.pick_far_m, None
        d = float(np.linalg.norm((target - u)[:2]))
        a_conf, prox = arbitration_alpha(1.0, p, a_max), proximity(d, p, near, far)
        plan = Plan(goal, (aim, UPRIGHT), a_conf * prox, 1.0, lead=True,
                    reason="%s d=%.2f m: alpha(conf)=%.2f x proximity %.2f"
                    % (goal.name, d, a_conf, prox))
        if goal.name != self._lead:
            self._lead_since = t
        self._lead = goal.name
        if moving_away(self._vel, aim - u, p):
            self._refused[goal.name] = t + p.disagree_hold_s
        if self._refused.get(goal.name, -np.inf) > t:
            plan.alpha = 0.0
            plan.reason = "user moves away from %s: assistance withdrawn" % goal.name
        elif plan.alpha > 0 and t - self._lead_since < p.stable_s:
            plan.alpha = 0.0
            plan.reason = "%s leads for %.2f s < %.2f s: not yet stable" % (
                goal.name, t - self._lead_since, p.stable_s)
        return plan

    def _nearest(self, kind, target):
        """Index of the scene's cylinder (pick) or disk (place) nearest to the target."""
        items = self.scene.cylinders if kind == "pick" else self.scene.disks
        if not items:
            return -1
        d = [float(np.linalg.norm((c.position - target)[:2])) for c in items]
        return int(items[int(np.argmin(d))].index)
