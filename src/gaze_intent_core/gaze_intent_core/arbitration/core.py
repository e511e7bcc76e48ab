"""Arbitration core (ROS-free): confidence-based shared autonomy by policy blending.

    arb = Arbitrator("blend", ArbitrationParams(...))
    arb.set_scene(SceneInfo(...)); arb.set_gripper(t, pos, quat)
    arb.set_grasp(pressed); arb.set_estimate(EstimateInfo(...))
    result = arb.step(t, user_position, user_orientation)   # one command + one state record

Policy (Dragan & Srinivasa 2013, "A policy-blending formalism for shared
control"): command = (1 - α)·user + α·assist in position, slerp in orientation,
α = arbitration(confidence) · proximity(distance to the goal), bounded by
`alpha_max` (`place_alpha_max` toward a place goal) < 1 so the user always
keeps some control (toward a pick goal `pick_alpha_max` may be 1: its offset
stays within `pick_max_offset_m` of the user's command). The goals, their
poses and the selection per mode (`off`: the user's command unchanged;
`blend`: the most probable allowed goal; `expected`: the probability-weighted
goal) are in arbitration.goals; every
parameter is described in arbitration.params. Mode `autopilot` blends as `blend`
and lets the robot take the final approach itself when it is sure and the user
agrees (arbitration.autopilot).

- arbitration(c) is 0 below `confidence_threshold`, ramps linearly to
  `alpha_max` at `confidence_full`; proximity(d) is 1 within near and 0 beyond
  far (assistance helps the end of a movement, where precision costs time, and
  far from the goal a wrong guess would drag the gripper across the table).
  Per phase: pick goals measure the hand's horizontal distance to the cylinder
  axis (`pick_near_m`/`pick_far_m`: only the final alignment over the cylinder
  is helped, where the right cylinder is unambiguous; with
  `pick_centre_height_m` > 0 the target is the hand moved onto the axis at its
  own height, GoalGeometry.centre_target); place goals the horizontal distance
  to the place pose (`place_near_m`/`place_far_m`), and the place assistance
  is horizontal only (the height, lifting over the other cylinders and putting
  down, stays the user's). α rises only after the same goal has led the
  estimate for `stable_s`, at most `alpha_rise_per_s`, and falls at
  `alpha_fall_per_s` (`rate_limited`); a change of goal passes through α = 0.
- α falls to 0 when the estimate has no winner, when the scene shows no task,
  and when the user disagrees; a goal the user disagreed with is refused for
  `disagree_hold_s`. Disagreement is judged per phase (`PhaseRule`), because
  near the goal an operator's own corrections go any way (its depth judgement
  from a 2-D screen errs by several cm, so a correction often points away from
  the true goal): pick, with `pick_free_m` > 0: the hand heading away from the
  axis horizontally, not judged within `pick_free_m` of it (the align
  corrections and the descent); place: the hand over another disk (within
  `place_near_m` of its place pose and nearer to it than to the goal); else
  the hand moving away: velocity faster than `disagree_speed` at more than
  90° + to the goal direction (`disagree_cos`).
- The assist offset α·(assist - user) is capped: `pick_max_offset_m` before the
  grasp (the operator judges a pull by where it goes, operator/response.py, and
  the help only finishes an alignment its primary movement got within a few cm),
  `place_max_offset_m` while carrying (the operator's judged disk position errs
  by 5-20 cm in depth, so the place help is strong), shrunk where it would carry
  the held cylinder into another one. While carrying the offset changes at most
  at `place_offset_speed_m_s` (α falling or a change of goal cannot jerk the
  load; α itself, reported in the state, still falls at `alpha_fall_per_s`).
- Grasp transitions: at a trigger press or release the current offset
  (command - user) is latched so the gripper does not jump while the fingers
  close or open; it decays at `latch_decay_speed` once the hand has moved
  `latch_release_m` away. The grasp button always stays the user's.
- Safety (every assisted mode): the commanded position is clamped to the
  workspace box and its speed to `max_speed`; the assistance never lowers the
  gripper into the footprint of a cylinder that is not the goal below the
  user's own height. A stale estimate (`mark_stale`, from the node's QoS
  deadline / liveliness events, or an estimate older than
  `estimate_timeout_s` by stamp) means mode off for that command, α = 0, and the
  state says so. So does an estimate the arbitration cannot use
  (`check_estimate`: probabilities not one per intent, not finite or negative)
  or one whose input the estimator refused (`input_error`): every estimate the
  message can carry gives a command, assisted or off with the reason in the
  state. Probabilities need not sum to 1 (they are renormalised over the
  allowed goals, scaled by their maximum first so that no sum overflows).
- The speed limit is on the node's clock (`step(..., now=)`, sim time in the
  graph), not on the pose stamps: a pose stamped no later than the last one
  (or far later) moves the command at most `max_speed` x the clock's elapsed
  time. Without a clock (the in-process loop) the stamps' elapsed time is
  used, and a stamp not newer than the last holds the command.
"""
import math
from dataclasses import dataclass, field
from typing import Collection, List, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from gaze_intent_core.arbitration.autopilot import Autopilot, AutopilotStep
from gaze_intent_core.arbitration.goals import (Goal, GoalGeometry, Selection, allowed_goals,
                                                select)
from gaze_intent_core.arbitration.params import ArbitrationParams
from gaze_intent_core.geometry import slerp

MODES = ("off", "blend", "expected", "autopilot")


@dataclass
class Cylinder:
    index: int
    position: np.ndarray        # centre, world frame
    orientation: np.ndarray     # x y z w
    radius: float
    half_height: float


@dataclass
class Disk:
    index: int
    position: np.ndarray        # centre of the disk
    half_thickness: float


@dataclass
class SceneInfo:
    """What arbitration needs from /world/scene (arbitration.nodes.scene_from_msg)."""

    task_shown: bool            # display == CUE
    viewer_position: np.ndarray
    cylinders: List[Cylinder]
    disks: List[Disk]


@dataclass
class EstimateInfo:
    """What arbitration needs from /intent/estimate (nodes.arbitration.estimate_from_msg)."""

    t: float
    intent_names: list
    probabilities: np.ndarray
    winner: int                 # -1: none
    input_error: str = ""       # not "": the estimator refused its input (input_status)


def check_estimate(est: EstimateInfo) -> Optional[str]:
    """Error text for an estimate the arbitration cannot use (None if fine): probabilities must be
    one per intent, finite and >= 0 (any scale: they are renormalised over the allowed goals)."""
    p = np.asarray(est.probabilities, dtype=float)
    if p.ndim != 1 or len(p) != len(est.intent_names):
        return "%d probabilities for %d intents" % (p.size, len(est.intent_names))
    bad = ~(np.isfinite(p) & (p >= 0.0))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        return "probability %d (%s) is %r: must be finite and >= 0" % (
            k, est.intent_names[k], float(p[k]))
    return None


@dataclass
class UserCommand:
    t: float
    position: np.ndarray          # TCP position, world frame (m)
    orientation: np.ndarray       # quaternion x y z w
    grasp: bool


@dataclass
class ArbitrationResult:
    t: float
    position: np.ndarray
    orientation: np.ndarray
    grasp: bool
    mode: str
    alpha: float = 0.0
    assisted_goal: str = ""
    assisted_goal_index: int = -1
    assist_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    assist_orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    user: UserCommand = None
    estimate_stale: bool = False
    clamped: bool = False
    reason: str = ""


def arbitration_alpha(confidence: float, params: ArbitrationParams,
                      alpha_max: Optional[float] = None) -> float:
    """α(c) of the policy blend: 0 below the threshold, linear to alpha_max at confidence_full."""
    c = float(confidence)
    if not math.isfinite(c) or c <= params.confidence_threshold:
        return 0.0
    span = params.confidence_full - params.confidence_threshold
    s = min(1.0, (c - params.confidence_threshold) / span)
    return (params.alpha_max if alpha_max is None else alpha_max) * s


def proximity(distance: float, params: ArbitrationParams, near: Optional[float] = None,
              far: Optional[float] = None) -> float:
    """1 within `near` of the goal, 0 beyond `far`, linear between (default near_m, far_m)."""
    near = params.near_m if near is None else near
    far = params.far_m if far is None else far
    if distance <= near:
        return 1.0
    if distance >= far:
        return 0.0
    return (far - distance) / (far - near)


def rate_limited(value: float, target: float, dt: float, rise_per_s: float,
                 fall_per_s: float) -> float:
    """`value` moved toward `target` by at most rise_per_s·dt up or fall_per_s·dt down."""
    if target >= value:
        return min(target, value + rise_per_s * dt)
    return max(target, value - fall_per_s * dt)


def step_toward(current: np.ndarray, target: np.ndarray, max_step: float) -> np.ndarray:
    """`current` moved toward `target` by at most `max_step` (Euclidean)."""
    step = target - current
    n = float(np.linalg.norm(step))
    return current + (step * (max_step / n) if n > max_step else step)


def capped(offset: np.ndarray, cap: float) -> np.ndarray:
    """`offset` shortened to length `cap` if longer."""
    n = float(np.linalg.norm(offset))
    return offset * (cap / n) if n > cap else offset


def moving_away(vel: np.ndarray, to_goal: np.ndarray, params: ArbitrationParams) -> bool:
    """The hand moves (faster than disagree_speed) away from a goal beyond disagree_min_dist_m."""
    speed = float(np.linalg.norm(vel))
    d = float(np.linalg.norm(to_goal))
    if speed > params.disagree_speed and d > params.disagree_min_dist_m:
        return float(np.dot(vel, to_goal)) / (speed * d) < params.disagree_cos
    return False


@dataclass
class PhaseRule:
    """What the assistance toward one goal is in its phase: the target, how near the hand is, how
    much proximity allows, and whether the hand's motion disagrees with it."""

    target: np.ndarray            # the position assistance pulls to
    distance: float               # the phase's distance of the hand to the goal [m]
    proximity: float
    disagrees: bool


def pick_rule(sel: Selection, goals: List[Goal], u: np.ndarray, vel: np.ndarray,
              geometry: GoalGeometry,
              mode: str) -> PhaseRule:
    """The pick's final alignment.

    Help only with the hand near the cylinder axis (from afar a wrong guess would drag the
    gripper toward another cylinder); with pick_free_m > 0 the operator's corrections and the
    descent within pick_free_m of the axis are not judged, and farther out the hand heading away
    from the axis horizontally disagrees (else the 3-D velocity rule).
    """
    p, goal = geometry.params, sel.goal
    gp = geometry.grasp_point(goal.number)
    to_axis = (gp - u)[:2]
    hd = float(np.linalg.norm(to_axis))
    target = sel.position
    if p.pick_centre_height_m > 0 and mode in ("blend", "autopilot"):
        target = geometry.centre_target(goal.number, gp, u)
    if p.pick_free_m > 0:
        vh = vel[:2]
        sh = float(np.linalg.norm(vh))
        away = hd > p.pick_free_m and sh > p.disagree_speed and \
            float(np.dot(vh, to_axis)) / (sh * hd) < p.disagree_cos
    else:
        away = moving_away(vel, target - u, p)
    return PhaseRule(target, hd, proximity(hd, p, p.pick_near_m, p.pick_far_m), away)


def place_rule(sel: Selection, goals: List[Goal], u: np.ndarray, vel: np.ndarray,
               geometry: GoalGeometry,
               mode: str) -> PhaseRule:
    """Carrying: horizontal help over the disk (the height stays the user's). The operator's own
    corrections over the disk go any way (its depth judgement errs by several cm), so the hand over
    another disk (within place_near_m of it, nearer than to this one) disagrees."""
    p, goal = geometry.params, sel.goal
    target = np.array([sel.position[0], sel.position[1], u[2]])
    hd = float(np.linalg.norm((target - u)[:2]))
    other = min((float(np.linalg.norm((g.position - u)[:2])) for g in goals
                 if g.name != goal.name), default=math.inf)
    return PhaseRule(target, hd, proximity(hd, p, p.place_near_m, p.place_far_m),
                     other < min(hd, p.place_near_m))


def other_rule(sel: Selection, goals: List[Goal], u: np.ndarray, vel: np.ndarray,
               geometry: GoalGeometry,
               mode: str) -> PhaseRule:
    """Goals of other kinds: 3-D distance, the hand moving away disagrees."""
    p = geometry.params
    d = float(np.linalg.norm(sel.position - u))
    return PhaseRule(sel.position, d, proximity(d, p), moving_away(vel, sel.position - u, p))


PHASE_RULES = {"pick": pick_rule, "place": place_rule}


@dataclass
class Plan:
    """What one command's assistance aims at before the rate limit: the goal, its target pose and
    α, and the reason the state reports."""

    goal: Optional[Goal] = None
    target: Optional[tuple] = None    # (position, orientation)
    alpha: float = 0.0
    confidence: float = 0.0           # the goal's renormalised probability
    reason: str = ""
    lead: bool = False                # a goal led the allowed goals at this command
    fall_now: bool = False            # α drops to 0 at once (stale estimate)


class Arbitrator:
    """The policy's state between commands: inputs, α and the assisted goal, the hand's velocity,
    the latch of a grasp transition, the held cylinder and the refused goals."""

    def __init__(self, mode: str = "off", params: Optional[ArbitrationParams] = None):
        if mode not in MODES:
            raise ValueError("arbitration mode %r unknown (one of %s)" % (mode, ", ".join(MODES)))
        self.mode = mode
        self.params = params or ArbitrationParams()
        self.autopilot = Autopilot(self.params) if mode == "autopilot" else None
        self._grasp = False
        self.scene = None
        self._geometry = None         # GoalGeometry of the scene and parameters
        self.estimate = None
        self._stale_event = ""        # reason text while the node's QoS events say stale
        self.estimate_error = ""      # why the last estimate is unusable ("" if usable)
        self.gripper = None           # (t, position, orientation) seen from the world
        self._held_offset = None      # held cylinder centre - TCP, measured at the grasp
        self._held_index = -1
        self._placed = -1             # cylinder just put down: no pick goal until the task ends
        self.alpha = 0.0
        self.goal = None              # Goal of the current assistance
        self._goal_target = None      # (position, quaternion) it pulls to
        self._refused = {}            # goal name -> time until which it is refused (disagreement)
        self._last = None             # previous (t, user position, command position)
        self._last_now = None         # the node's clock at the previous command (speed limit)
        self._vel = np.zeros(3)
        self._latch = np.zeros(3)     # latched offset command - user
        self._latch_from = None       # user position at the latch
        self._prev_grasp = False
        self._lead = None             # goal name leading the allowed goals, and since when
        self._lead_since = 0.0
        self._carry_off = np.zeros(3)  # assist offset applied while carrying (rate-limited)
        # (pick goal name, horizontal offset) of the descent alignment

    # ---- inputs -------------------------------------------------------------------------
    def set_grasp(self, pressed: bool) -> None:
        self._grasp = bool(pressed)

    def set_scene(self, scene: Optional[SceneInfo]) -> None:
        self.scene = scene
        if scene is not None and not scene.task_shown:
            self._placed = -1         # the task is over: the objects are reset for the next one

    def set_gripper(self, t: float, position: ArrayLike, orientation: ArrayLike) -> None:
        self.gripper = (float(t), np.asarray(position, float), np.asarray(orientation, float))

    def set_estimate(self, estimate: EstimateInfo) -> Optional[str]:
        """A new estimate: fresh again (the QoS events' stale mark is cleared).

        One that is unusable (check_estimate) or says its input was refused replaces the last one
        and makes the following commands off, the state saying why, until a usable estimate
        comes. Returns that error or None.
        """
        error = check_estimate(estimate)
        if error is None and estimate.input_error:
            error = "the estimator refused its input (%s)" % estimate.input_error
        self.estimate = estimate
        self.estimate_error = error or ""
        self._stale_event = ""
        return error

    def mark_stale(self, reason: str) -> None:
        """The estimate stream is gone (QoS deadline or liveliness): off until a new estimate."""
        self._stale_event = reason or "estimate stream stale"

    # ---- goals ------------------------------------------------------------------------------
    @property
    def geometry(self) -> GoalGeometry:
        """The goal poses of the current scene and parameters."""
        g = self._geometry
        if g is None or g.scene is not self.scene or g.params is not self.params:
            g = self._geometry = GoalGeometry(self.scene, self.params)
        return g

    def _allowed(self, est: EstimateInfo, user_pos, uniform: bool = False) -> List[Goal]:
        """The goals the grasp state allows, renormalised, fused with the slow hand's position
        before the grasp if pick_hand_sd_m > 0 (goals.allowed_goals)."""
        fuse = self.params.pick_hand_sd_m > 0 and not self._grasp and self._hand_slow()
        return allowed_goals(est.intent_names, est.probabilities, self.geometry, user_pos,
                             (self._grasp, self._placed, self._held_offset), fuse, uniform)

    def _hand_slow(self):
        return float(np.linalg.norm(self._vel)) < self.params.pick_hand_speed_m_s

    def _candidates(self, u) -> List[Goal]:
        """The allowed goals of the estimate; without a gaze winner, before the grasp and with
        pick_hand_sd_m > 0, those a slow hand names (uniform gaze prior)."""
        est = self.estimate
        if est.winner >= 0:
            return self._allowed(est, u)
        if not self._hand_slow():
            return []
        names = est.intent_names
        return self._allowed(EstimateInfo(est.t, names, np.ones(len(names)), -1), u, uniform=True)

    # ---- held object -----------------------------------------------------------------------
    def _track_held(self):
        if not self._grasp:
            self._held_offset, self._held_index = None, -1
        elif self.gripper is not None and self.scene is not None:
            best = held_cylinder(self.scene, self.gripper[1], self._held_index)
            if best is not None:
                self._held_index, self._held_offset = best.index, best.position - self.gripper[1]

    # ---- the step --------------------------------------------------------------------------
    def step(self, user_t: float, position: ArrayLike, orientation: ArrayLike,
             now: Optional[float] = None) -> ArbitrationResult:
        """One command for the user's pose at `user_t` (the latest trigger state applies); `now` is
        the node's clock in seconds (the speed limit's time base; None: the stamps)."""
        pos = np.asarray(position, float).reshape(3)
        quat = np.asarray(orientation, float).reshape(4)
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))):
            raise ValueError("user pose is not finite (position %s, orientation %s)" % (pos, quat))
        user = UserCommand(float(user_t), pos, quat, self._grasp)
        if self.mode == "off":
            return ArbitrationResult(t=user_t, position=pos, orientation=quat, grasp=user.grasp,
                                     mode="off", user=user,
                                     reason="mode off: teleoperation, command passed through")
        return self._assisted(user, now)

    def _assisted(self, user: UserCommand, now: Optional[float]) -> ArbitrationResult:
        t, u = user.t, user.position
        dt, dt_limit, prev_cmd = self._motion(t, u, now)
        base = self._latched(u, prev_cmd, dt)
        stale = self._stale_event or stale_reason(self.estimate, self.estimate_error, t,
                                                  self.params.estimate_timeout_s)
        plan = self._plan(t, u, stale)
        ap = AutopilotStep()
        if self.autopilot is not None:
            ap = self._autopilot_step(plan, user, prev_cmd, dt)
        if ap.handed_back:
            base = self._hand_back(ap, t, u, prev_cmd)
            plan.alpha, plan.reason = 0.0, ap.reason
        if ap.engaged:
            self.alpha, self.goal, self._carry_off = 0.0, None, np.zeros(3)   # blending restarts
            res = autopilot_result(ap, user, self.mode)
        else:
            self._update_alpha(plan, dt)
            res = ArbitrationResult(t=t, position=base, orientation=user.orientation,
                                    grasp=user.grasp, mode="off" if stale else self.mode,
                                    user=user, estimate_stale=bool(stale), reason=plan.reason)
            res.position = base + self._blend(res, base, dt)
        res.position, res.clamped = self._safe(res.position, base, prev_cmd, dt_limit,
                                               self.alpha > 0 or ap.engaged,
                                               ap.goal if ap.engaged else self.goal)
        self._last = (t, u.copy(), res.position.copy())
        self._last_now = now
        return res

    def _motion(self, t, u, now):
        """(dt since the last command, the speed limit's elapsed time or None, the last command);
        updates the low-passed hand velocity."""
        dt, dt_limit = 0.0, None      # the first command: no speed limit
        if self._last is not None:
            dt = max(0.0, t - self._last[0])
            clock = now is not None and self._last_now is not None
            dt_limit = now - self._last_now if clock else dt
            if dt > 0:
                k = min(1.0, dt / self.params.velocity_tau_s)
                self._vel = (1 - k) * self._vel + k * (u - self._last[1]) / dt
        return dt, dt_limit, self._last[2] if self._last is not None else u

    def _latched(self, u, prev_cmd, dt):
        """The user's position plus the offset latched at a grasp transition (so the gripper does
        not jump as the fingers move), decaying once the hand has moved latch_release_m."""
        p = self.params
        if self._grasp != self._prev_grasp:
            self._latch = prev_cmd - u
            self._latch_from = u.copy()
            self._prev_grasp = self._grasp
            self.alpha, self.goal = 0.0, None
            self._carry_off = np.zeros(3)
            if self.autopilot is not None:
                self.autopilot.release()      # the press or release was the user's: it ends
            if not self._grasp and self._held_index >= 0:
                self._placed = self._held_index
        moved = self._latch_from is not None and \
            np.linalg.norm(u - self._latch_from) > p.latch_release_m
        if moved:
            n = float(np.linalg.norm(self._latch))
            step = p.latch_decay_speed * dt
            self._latch = np.zeros(3) if n <= step else self._latch * (1 - step / n)
        self._track_held()
        return u + self._latch

    def _plan(self, t, u, stale) -> Plan:
        """The goal, target and α this command aims at (before the rate limit), and why."""
        p = self.params
        lead, self._lead = self._lead, None      # kept only while a goal leads
        if stale:
            return Plan(reason="estimate %s (%s): fallback to off"
                        % ("unusable" if self.estimate_error else "stale", stale), fall_now=True)
        if self.scene is None:
            return Plan(reason="no /world/scene yet: no goals")
        if not self.scene.task_shown:
            return Plan(reason="no task on the screen")
        no_winner = self.estimate.winner < 0
        if no_winner and not (p.pick_hand_sd_m > 0 and not self._grasp):
            return Plan(reason="estimate: no winner above kappa")
        goals = self._candidates(u)
        if not goals:
            return Plan(reason="estimate: no winner above kappa" if no_winner else
                        "no goal allowed by the grasp state (%s)"
                        % ("pressed" if self._grasp else "released"))
        sel = select(goals, self.mode)
        goal = sel.goal
        if goal.name != lead:
            self._lead_since = t
        self._lead = goal.name
        rule = PHASE_RULES.get(goal.kind, other_rule)(sel, goals, u, self._vel, self.geometry,
                                                      self.mode)
        a_max = {"place": p.place_alpha_max, "pick": p.pick_alpha_max}.get(goal.kind)
        a_conf = arbitration_alpha(sel.confidence, p, a_max)
        plan = Plan(goal, (rule.target, sel.orientation), a_conf * rule.proximity, sel.confidence,
                    lead=True,
                    reason="%s p=%.2f d=%.2f m: alpha(conf)=%.2f x proximity %.2f"
                    % (goal.name, sel.confidence, rule.distance, a_conf, rule.proximity))
        if plan.alpha > 0 and t - self._lead_since < p.stable_s:
            plan.alpha = 0.0
            plan.reason = "%s leads for %.2f s < %.2f s: not yet stable" % (
                goal.name, t - self._lead_since, p.stable_s)
        if rule.disagrees:
            self._refused[goal.name] = t + p.disagree_hold_s
        if self._refused.get(goal.name, -math.inf) > t:
            plan.alpha = 0.0
            plan.reason = "user moves away from %s: assistance withdrawn" % goal.name
        if plan.alpha == 0.0 and not plan.reason.startswith("user"):
            plan.reason = "no assistance: " + plan.reason
        return plan

    def _autopilot_step(self, plan: Plan, user: UserCommand, prev_cmd, dt: float) -> AutopilotStep:
        held = self._load() if self._grasp and self.scene is not None else None
        refused = -math.inf
        if plan.goal is not None:
            refused = self._refused.get(plan.goal.name, -math.inf)
        named = plan.goal is not None and self.estimate.winner == plan.goal.index
        return self.autopilot.step(plan, named, user.t, user.position, self._vel, prev_cmd,
                                   user.orientation, dt, self.geometry, refused, held)

    def _hand_back(self, ap: AutopilotStep, t, u, prev_cmd):
        """Control back to the user: the gripper follows the hand's motion from where it is (the
        offset latched as at a grasp transition); a goal the user moved against is refused."""
        self._latch, self._latch_from = prev_cmd - u, u.copy()
        self._carry_off = np.zeros(3)
        self.alpha, self.goal = 0.0, None
        if ap.user_disagreed:
            self._refused[ap.goal.name] = t + self.params.disagree_hold_s
        return u + self._latch

    def _update_alpha(self, plan: Plan, dt: float):
        """α toward the plan's at the rate limits; a change of goal passes through α = 0 (no jump
        from one goal to another), and the assisted goal changes only there."""
        p, goal = self.params, plan.goal
        alpha_to = plan.alpha
        switch = goal is not None and self.goal is not None and goal.name != self.goal.name
        if switch and self.alpha > 0:
            alpha_to = 0.0
        if plan.fall_now:
            self.alpha = 0.0
        else:
            self.alpha = rate_limited(self.alpha, alpha_to, dt, p.alpha_rise_per_s,
                                      p.alpha_fall_per_s)
        if goal is not None and (self.goal is None or self.alpha <= 0 or
                                 goal.name == self.goal.name):
            self.goal = goal
            self._goal_target = plan.target
        if self.alpha <= 0.0:
            self.alpha = 0.0

    def _blend(self, res: ArbitrationResult, base, dt) -> np.ndarray:
        """The assist offset added to the (latched) user position; fills the state's fields."""
        p, a = self.params, self.alpha
        off = np.zeros(3)
        if a > 0 and self.goal is not None:
            tp, tq = self._goal_target
            if self.goal.kind == "place":
                tp = np.array([tp[0], tp[1], base[2]])      # horizontal only
            res.alpha = a
            res.assisted_goal, res.assisted_goal_index = self.goal.name, self.goal.index
            res.assist_position, res.assist_orientation = tp, tq
            cap = p.place_max_offset_m if self._grasp else p.pick_max_offset_m
            off = capped(a * (tp - base), cap)
            res.orientation = slerp(res.user.orientation, tq, a)
        if self._grasp:
            # carrying: the offset moves toward its value at a bounded speed (back to 0 as α falls)
            off = step_toward(self._carry_off, off, p.place_offset_speed_m_s * dt)
            if np.any(off != 0.0) and self.scene is not None:
                off = self._load().clear_offset(base, off)
            self._carry_off = off
        return off

    def _load(self):
        p = self.params
        return Load(self.scene, self._held_index, self._held_offset, p.obstacle_clearance_m)

    def _safe(self, cmd, base, prev, dt, assisted, goal):
        goal_cyl = goal.number if goal is not None and goal.kind == "pick" else -1
        floor = self.scene if assisted else None
        return safe_command(cmd, base, prev, dt, self.params, floor, (goal_cyl, self._held_index))


@dataclass
class Load:
    """The held cylinder (centre = TCP + offset) among the others in the scene."""

    scene: SceneInfo
    index: int
    offset: Optional[np.ndarray]
    clearance: float                # obstacle_clearance_m

    def clear_at(self, tcp: np.ndarray) -> bool:
        """The held cylinder hanging at `tcp` is clear of the other cylinders (beside or above)."""
        held = next((c for c in self.scene.cylinders if c.index == self.index), None)
        if held is None or self.offset is None:
            return True
        centre = tcp + self.offset
        bottom = centre[2] - held.half_height
        for c in self.scene.cylinders:
            if c.index == held.index:
                continue
            if np.linalg.norm((centre - c.position)[:2]) < held.radius + c.radius + 0.03 and \
                    bottom < c.position[2] + c.half_height + self.clearance:
                return False
        return True

    def clear_offset(self, base: np.ndarray, off: np.ndarray) -> np.ndarray:
        """While carrying: the (horizontal) assist offset halved until the load at base + offset
        clears the other cylinders (at most four times, else none)."""
        for _ in range(4):
            if self.clear_at(base + off):
                return off
            off = 0.5 * off
        return off if self.clear_at(base + off) else np.zeros(3)


def autopilot_result(ap: AutopilotStep, user: UserCommand, mode: str) -> ArbitrationResult:
    """The command and state of a command the autopilot drives: α = 1, the goal and its pose."""
    return ArbitrationResult(t=user.t, position=ap.position, orientation=ap.orientation,
                             grasp=user.grasp, mode=mode, alpha=1.0, assisted_goal=ap.goal.name,
                             assisted_goal_index=ap.goal.index, assist_position=ap.target,
                             assist_orientation=ap.goal.orientation, user=user, reason=ap.reason)


def stale_reason(estimate: Optional[EstimateInfo], error: str, t: float, timeout_s: float) -> str:
    """Why the estimate cannot be used at time t ("" if it can): none yet, unusable, or too old."""
    if estimate is None:
        return "no estimate received"
    if error:
        return error
    age = t - estimate.t
    return "last estimate %.3f s old" % age if age > timeout_s else ""


def held_cylinder(scene: SceneInfo, tcp: np.ndarray, held_index: int) -> Optional[Cylinder]:
    """The cylinder held at `tcp`: the nearest within 8 cm horizontally, if it is the one held so
    far (`held_index`, -1: none yet)."""
    best, bd = None, 0.08
    for c in scene.cylinders:
        d = float(np.linalg.norm((c.position - tcp)[:2]))
        if d < bd:
            best, bd = c, d
    return best if best is not None and held_index in (-1, best.index) else None


def safe_command(cmd: ArrayLike, base: np.ndarray, prev: np.ndarray, dt: Optional[float],
                 p: ArbitrationParams, floor_scene: Optional[SceneInfo] = None,
                 exempt: Collection[int] = ()) -> Tuple[np.ndarray, bool]:
    """(command, clamped): above the footprints of floor_scene's cylinders but `exempt` (the
    assistance never pushes the gripper down into another cylinder's footprint below the user's own
    height `base`), into the workspace box, and within max_speed x dt of `prev` (dt None: no limit;
    dt <= 0, a pose not newer than the last or a clock that did not move: hold)."""
    out = np.array(cmd, float)
    clamped = False
    if floor_scene is not None:
        for c in floor_scene.cylinders:
            if c.index in exempt:
                continue
            if np.linalg.norm((out - c.position)[:2]) < c.radius + 0.09:
                floor = min(base[2], c.position[2] + c.half_height + p.obstacle_clearance_m)
                if out[2] < floor:
                    out[2], clamped = floor, True
    lo, hi = np.asarray(p.workspace_min), np.asarray(p.workspace_max)
    box = np.clip(out, lo, hi)
    clamped |= bool(np.any(box != out))
    out = box
    if dt is not None:
        step = out - prev
        n = float(np.linalg.norm(step))
        lim = p.max_speed * max(dt, 0.0)
        if n > lim:
            out = prev + step * (lim / n) if lim > 0 else np.array(prev, float)
            clamped = True
    return out, clamped
