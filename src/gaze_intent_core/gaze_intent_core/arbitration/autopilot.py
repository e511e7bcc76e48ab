"""Mode `autopilot` (ROS-free): the robot takes the final approach when sure and the user agrees.

Blending leaves the fine work to the operator: the gripper only leans toward the
goal while the operator still aligns and descends by its own depth judgement.
In mode `autopilot` the arbitration blends as in `blend` until

- the estimate is confident: the intent estimator names the goal the blend
  assists as its winner (above its κ), and that goal (stable, not refused, the
  hand within the phase's far distance) has a renormalised probability (with
  the hand fusion of goals.hand_fused) of at least `autopilot_confidence`; the
  slow hand alone, without the gaze, never hands the approach to the robot, and
- the operator's motion agrees: the hand is slower than `disagree_speed` or
  heads toward the goal within `autopilot_agree_cos`,

and then the robot drives the gripper itself along the approach at
`autopilot_speed_m_s` (a speed a person can follow): for pick to the pre-grasp
point, then down the cylinder's axis into the grasp pose (with
`autopilot_pick_above_m` > 0: onto the axis at the current height, at least that
far above the cylinder top, then straight down, so the gripper's horizontal
motion always heads for the axis the operator aligns with); for place (unless
`autopilot_place` is 0: the place stays the blend's help) to
`autopilot_place_above_m` above the place pose (at least at the current height),
then down. There it holds. The grasp and the release stay the user's button
presses (a press or release ends the take-over, its offset latched as at every
grasp transition).

Control goes back to the user at the command that sees either
- a deliberate motion against it: the hand `autopilot_handback_m` farther from
  the goal than its closest approach since the take-over (the goal is then
  refused for `disagree_hold_s`, as a disagreement in `blend` is), or
- a change in the estimate: another goal leads, the estimator no longer names
  the goal as its winner, the goal's probability falls below
  `confidence_full`, the estimate goes stale or unusable, or the task ends.
From that command on the gripper follows the hand's motion from where it is
(the offset command - hand latched, decaying at `latch_decay_speed` once the
hand has moved `latch_release_m`), α restarts at 0, and /arbitration/state says
so in its reason. While the robot drives, the state reports mode `autopilot`,
α = 1 (the command is the assistance), the goal and its final pose. The safety
clamps (workspace, speed, other cylinders' footprints) hold as in every mode.
"""
from dataclasses import dataclass
from typing import TYPE_CHECKING, List, Optional

import numpy as np

from gaze_intent_core.arbitration.goals import UP, Goal, GoalGeometry
from gaze_intent_core.arbitration.params import ArbitrationParams
from gaze_intent_core.geometry import slerp

if TYPE_CHECKING:     # core imports this module: its types are named for the hints only
    from gaze_intent_core.arbitration.core import Load, Plan

ARRIVED_M = 1e-3        # a waypoint this close is reached (the drive then takes the next one)
# autopilot_pick_above_m: a gripper this close to the axis horizontally goes straight down (the
# open fingers clear a cylinder this far off centre)
ON_AXIS_M = 0.01


@dataclass
class Engagement:
    """One take-over: the goal, the approach still ahead, and the hand's closest approach."""

    goal: Goal
    waypoints: List[np.ndarray]       # TCP positions still to reach, the last one the goal pose
    orientation: np.ndarray           # the goal's gripper orientation
    final: np.ndarray                 # the goal pose's position (grasp pose, place pose)
    closest: float                    # the hand's closest distance to it so far [m]
    turn: float = 0.0                 # orientation weight user -> goal (rises at alpha_rise_per_s)


@dataclass
class AutopilotStep:
    """What the autopilot did at one command."""

    engaged: bool = False             # the robot drives this command
    handed_back: bool = False         # control went back to the user at this command
    user_disagreed: bool = False      # ... because the hand moved against it
    position: Optional[np.ndarray] = None
    orientation: Optional[np.ndarray] = None
    target: Optional[np.ndarray] = None     # the goal pose (the state's assist pose)
    goal: Optional[Goal] = None
    reason: str = ""


def agrees(vel: np.ndarray, to_goal: np.ndarray, p: ArbitrationParams) -> bool:
    """The hand is slow, or heads toward the goal within autopilot_agree_cos."""
    speed = float(np.linalg.norm(vel))
    d = float(np.linalg.norm(to_goal))
    if speed <= p.disagree_speed or d <= 0.0:
        return True
    return float(np.dot(vel, to_goal)) / (speed * d) >= p.autopilot_agree_cos


class Autopilot:
    """The take-over's state between commands (one per Arbitrator in mode autopilot)."""

    def __init__(self, params: ArbitrationParams):
        self.params = params
        self.engaged: Optional[Engagement] = None

    def release(self) -> None:
        """End a take-over without a hand-back record (a grasp transition: the user's press)."""
        self.engaged = None

    def waypoints(self, goal: Goal, geometry: GoalGeometry, cmd: np.ndarray) -> List[np.ndarray]:
        """The approach from the gripper's command `cmd` to the goal pose."""
        p = self.params
        if goal.kind == "pick":
            cyl = geometry.cylinder(goal.number)
            pre, grasp, _ = geometry.pick_waypoints(cyl)
            if p.autopilot_pick_above_m > 0:
                top = float(cyl.position[2] + cyl.half_height)
                z = max(float(cmd[2]), top + p.autopilot_pick_above_m)
                on_axis = np.linalg.norm((cmd - grasp)[:2]) <= ON_AXIS_M
                return [grasp] if on_axis else [np.array([grasp[0], grasp[1], z]), grasp]
            # already closer to the grasp point than the pre-grasp point is: straight in
            near = np.linalg.norm(cmd - grasp) < np.linalg.norm(pre - grasp)
            return [grasp] if near else [pre, grasp]
        final = np.asarray(goal.position, float)
        z = max(float(cmd[2]), final[2] + p.autopilot_place_above_m)
        above = np.array([final[0], final[1], z])
        return [above, final]

    def step(self, plan: "Plan", named: bool, t: float, u: np.ndarray, vel: np.ndarray,
             prev_cmd: np.ndarray, user_q: np.ndarray, dt: float, geometry: GoalGeometry,
             refused_until: float, load: Optional["Load"] = None) -> AutopilotStep:
        """Engage, drive, or hand back at one command.

        `plan`: the blend's core.Plan of this command (its goal, renormalised probability, α and
        whether the estimate is stale); `named`: the estimator's winner is the plan's goal;
        `refused_until`: until when the user's disagreement refuses the plan's goal; `load`:
        core.Load of a held cylinder (the drive lifts rather than carry it into another).
        """
        e = self.engaged
        if e is not None:
            reason = self._hand_back_reason(e, plan, named, u, refused_until > t)
            if reason:
                self.engaged = None
                return AutopilotStep(handed_back=True, user_disagreed=reason.startswith("user"),
                                     goal=e.goal, reason=reason)
            return self._drive(e, u, prev_cmd, user_q, dt, load)
        goal = plan.goal
        confident = named and plan.confidence >= self.params.autopilot_confidence
        if goal is not None and goal.kind == "place" and self.params.autopilot_place <= 0:
            return AutopilotStep()
        if goal is None or not confident or plan.fall_now or plan.alpha <= 0.0 or \
                refused_until > t or not agrees(vel, goal.position - u, self.params):
            return AutopilotStep()
        way = self.waypoints(goal, geometry, prev_cmd)
        self.engaged = Engagement(goal, way, goal.orientation, way[-1],
                                  float(np.linalg.norm(way[-1] - u)))
        return self._drive(self.engaged, u, prev_cmd, user_q, dt, load)

    def _hand_back_reason(self, e: Engagement, plan, named: bool, u, refused: bool) -> str:
        """Why control goes back to the user at this command ("" if it does not)."""
        p, name = self.params, e.goal.name
        d = float(np.linalg.norm(e.final - u))
        e.closest = min(e.closest, d)
        if d > e.closest + p.autopilot_handback_m:
            return ("user moves away from %s: autopilot handed back (the hand %.3f m farther than "
                    "its closest approach)" % (name, d - e.closest))
        if refused:       # the blend's rule of the phase (place: the hand over another disk)
            return "user moves away from %s: autopilot handed back (%s)" % (name, plan.reason)
        if plan.fall_now or plan.goal is None:
            return "autopilot handed back: %s" % plan.reason
        if plan.goal.name != name:
            return "autopilot handed back: the estimate changed to %s" % plan.goal.name
        if not named:
            return "autopilot handed back: the estimator no longer names %s" % name
        if plan.confidence < p.confidence_full:
            return "autopilot handed back: %s p=%.2f < %.2f" % (
                name, plan.confidence, p.confidence_full)
        return ""

    def _drive(self, e: Engagement, u, prev_cmd, user_q, dt: float, load) -> AutopilotStep:
        """The take-over's command: along the approach at autopilot_speed_m_s from the last one."""
        p = self.params
        step = p.autopilot_speed_m_s * dt
        pos = np.array(prev_cmd, float)
        while len(e.waypoints) > 1 and np.linalg.norm(e.waypoints[0] - pos) <= ARRIVED_M:
            e.waypoints.pop(0)
        to = e.waypoints[0] - pos
        n = float(np.linalg.norm(to))
        nxt = pos + (to * (step / n) if n > step else to)
        if load is not None and not load.clear_at(nxt):
            nxt = pos + UP * step                 # carrying: lift clear before going on
        e.turn = min(1.0, e.turn + p.alpha_rise_per_s * dt)
        first = len(e.waypoints) > 1
        if e.goal.kind == "pick":
            stage = "pre-grasp" if first else "grasp pose"
        else:
            stage = "above the disk" if first else "down"
        return AutopilotStep(engaged=True, position=nxt,
                             orientation=slerp(user_q, e.orientation, e.turn),
                             target=e.waypoints[-1], goal=e.goal,
                             reason="autopilot in control: %s, %s, %.3f m to go"
                             % (e.goal.name, stage, float(np.linalg.norm(e.waypoints[-1] - nxt))))
