"""Arbitration core (ROS-free): confidence-based shared autonomy by policy blending.

    arb = Arbitrator("blend", ArbitrationParams(...))
    arb.set_scene(SceneInfo(...)); arb.set_gripper(t, pos, quat)
    arb.set_grasp(pressed); arb.set_estimate(EstimateInfo(...))
    result = arb.step(t, user_position, user_orientation)   # one command + one state record

Policy (Dragan & Srinivasa 2013, "A policy-blending formalism for shared
control"): command = (1 - α)·user + α·assist in position, slerp in orientation,
α = arbitration(confidence) · proximity(distance to the goal), bounded by
`alpha_max` (`place_alpha_max` toward a place goal) < 1 so the user always
keeps some control.

- Goals are the intents the grasp button allows: with the trigger released only
  pick_i (a pre-grasp pose behind/above cylinder i sliding into the grasp pose on
  its axis as the user comes close), with the trigger pressed only place_j (the
  TCP pose that puts the held cylinder's bottom `place_release_height_m` above
  disk j). The estimate's probabilities are renormalised over those goals. The
  cylinder just put down (a release while holding it) is no pick goal until
  the screen shows no task (the hand is leaving it).
- Modes: `off` (user's command passed through unchanged, α = 0), `blend` (toward
  the most probable allowed goal), `expected` (toward the probability-weighted
  mean of the allowed goals' poses, after Javdani et al. 2015's expectation over
  goals; α from the top probability).
- arbitration(c) is 0 below `confidence_threshold`, ramps linearly to
  `alpha_max` at `confidence_full`; proximity(d) is 1 within near and 0 beyond
  far (assistance helps the end of a movement, where precision costs time, and
  far from the goal a wrong guess would drag the gripper across the table).
  Per phase: pick goals measure the hand's horizontal distance to the cylinder
  axis (`pick_near_m`/`pick_far_m`: only the final alignment over the cylinder
  is helped, where the right cylinder is unambiguous); place goals the
  horizontal distance to the place pose (`place_near_m`/`place_far_m`), and the
  place assistance is horizontal only (the height, lifting over the other
  cylinders and putting down, stays the user's). α rises only after the same
  goal has led the estimate for `stable_s`, at most `alpha_rise_per_s`, and
  falls at `alpha_fall_per_s`.
- α falls to 0 (quickly, `alpha_fall_per_s`) when the estimate has no winner,
  when the scene shows no task, and when the user disagrees; a goal the user
  disagreed with is refused for `disagree_hold_s` unless the estimate changes
  its mind. Disagreement is judged per phase, because near the goal an
  operator's own corrections go any way (its depth judgement from a 2-D screen
  errs by several cm, so a correction often points away from the true goal):
  pick: the hand `pick_retreat_m` farther (horizontally) from the cylinder
  axis than its closest approach (backing off, heading elsewhere) if
  `pick_retreat_m` > 0, else (the default) the hand moving away: velocity
  faster than `disagree_speed` at more than 90° + to the goal direction
  (`disagree_cos`), as for goals other than pick_/place_; place: the hand over
  another disk (within `place_near_m` of its place pose and nearer to it than
  to the goal). The retreat rule keeps pick assistance on through the
  operator's corrections, but also keeps a wrong pick goal (triangle: the
  front cylinder while the hand goes for the rear one) longer: in the closed
  loop it measured no faster and had more pick timeouts, so it is off.
- v5, for the pick's final alignment (reports/closed_loop_v5): the slow hand's
  position informs the pick goal (`pick_hand_sd_m` > 0: P(g | gaze, hand) ~
  P(g | gaze) exp(-d_g^2 / 2 sd^2), d_g the hand's horizontal distance to
  cylinder g's axis capped at `pick_far_m`, only while the hand is slower than
  `pick_hand_speed_m_s`, also when the estimator names no winner), because at
  the final alignment the gaze estimate is often unsure or names the
  neighbour (triangle: pick_1 while the hand aligns with pick_0), and that is
  where the operator's misjudged alignment makes it bump the cylinder or miss
  it; the pick disagreement is the hand heading away from the axis
  horizontally outside `pick_free_m` (v4's 3-D rule, judged while the
  operator corrected at the pre-grasp point, withdrew the help for a second,
  through the descent); with `pick_centre_height_m` > 0 the pick target is
  the hand moved onto the axis horizontally at its own height, across the
  line of sight always (a finger landing on the top is a bump) and along it
  only once the TCP is below the cylinder top + this (above, the operator is
  lining up its pre-grasp point behind the cylinder, and a pull onto the axis
  would be an error it corrects back). Each is off at 0 (v4's behaviour).
- The assist offset α·(assist - user) is capped: `pick_max_offset_m` before the
  grasp (an operator who sees the gripper far from where its hand put it during
  the careful final approach takes it for blocked and backs off: the synthetic
  operator does so beyond 3 cm, operator/model.py `_bumped`; 1.2 cm leaves room
  for the drive lag: measured hand-gripper discrepancy in the slow phases p99
  1.5 cm with it, 1.1 cm unassisted), `place_max_offset_m` while carrying (the
  operator's judged disk position errs by 5-20 cm in depth, so the place help
  is strong: α up to `place_alpha_max`), shrunk where it would carry the held
  cylinder into another one. While carrying the offset changes at most at
  `place_offset_speed_m_s` (α falling or a change of goal cannot jerk the load;
  α itself, reported in the state, still falls at `alpha_fall_per_s`).
- Grasp transitions: at a trigger press or release the current offset
  (command - user) is latched so the gripper does not jump while the fingers
  close or open; it decays at `latch_decay_speed` once the hand has moved
  `latch_release_m` away. The grasp button always stays the user's.
- Safety (blend and expected): the commanded position is clamped to the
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

Numbers (config/arbitration.yaml) are chosen against the synthetic operators'
primary-movement errors (a few cm, operator/hand.py), their judged disk
positions and the scenes' 21-30 cm cylinder and 30 cm disk spacing; the
closed-loop evaluation (arbitration.closed_loop) measures what they buy.
"""
import math
from dataclasses import dataclass, field, fields
from typing import List

import numpy as np

from gaze_intent_core.geometry import slerp

MODES = ("off", "blend", "expected")
UP = np.array([0.0, 0.0, 1.0])
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ArbitrationParams:
    confidence_threshold: float = 0.5   # renormalised probability below which α = 0
    confidence_full: float = 0.85       # ... at which α reaches alpha_max
    alpha_max: float = 0.6              # < 1: the user always keeps 1 - alpha_max of the command
    near_m: float = 0.10                # full assistance within this distance of the goal pose
    far_m: float = 0.30                 # no assistance beyond it (goals other than pick_/place_)
    pick_near_m: float = 0.05           # pick: full assistance with the hand this close to the cylinder axis
    pick_far_m: float = 0.12            # ... none beyond it (horizontal distance to the grasp point)
    place_near_m: float = 0.10          # place: full assistance this close to the place pose (horizontally)
    place_far_m: float = 0.30           # ... none beyond it
    stable_s: float = 0.3               # the same goal must lead this long before alpha rises
    alpha_rise_per_s: float = 2.0
    alpha_fall_per_s: float = 10.0      # alpha_max -> 0 in 60 ms
    disagree_speed: float = 0.06        # m/s of hand motion below which the direction is not judged
    disagree_cos: float = -0.1          # cos(hand velocity, goal direction) below which the user disagrees
    disagree_min_dist_m: float = 0.03   # closer than this to the goal, direction is not judged
    disagree_hold_s: float = 1.0
    velocity_tau_s: float = 0.06        # low-pass of the hand velocity
    estimate_timeout_s: float = 0.1     # estimate older than this (by stamp) = stale
    max_speed: float = 1.5              # m/s of the commanded position (the world's drive limit)
    workspace_min: tuple = (-0.60, -0.70, 0.005)   # config/scenes/*.yaml workspace
    workspace_max: tuple = (0.60, 0.70, 0.60)
    grasp_depth_m: float = 0.06         # grasp point below the cylinder top (upper half of the cylinder)
    approach_back_m: float = 0.08       # pre-grasp: toward the viewer ...
    approach_up_m: float = 0.10         # ... and up
    place_release_height_m: float = 0.01
    obstacle_clearance_m: float = 0.03  # keep the assisted TCP this far above other cylinders' tops
    latch_release_m: float = 0.04
    latch_decay_speed: float = 0.08     # m/s
    pick_max_offset_m: float = 0.012    # before the grasp the gripper stays this close to where the hand puts it
    place_max_offset_m: float = 0.15    # ... while carrying (horizontal: the judged disk position errs by 5-20 cm)
    place_alpha_max: float = 0.85       # alpha_max of place goals (< 1: the user keeps 15 % over the disk)
    place_offset_speed_m_s: float = 0.4  # while carrying, the assist offset changes at most this fast
    pick_retreat_m: float = 0.0         # > 0: pick disagreement = the hand this much farther from the axis than its
                                        # closest approach (instead of the velocity rule); 0: velocity rule
    pick_hand_sd_m: float = 0.0         # > 0: pick goal probabilities x the slow hand's position likelihood
    pick_hand_speed_m_s: float = 0.25   # ... used only while the hand is slower than this (not passing by)
    pick_free_m: float = 0.0            # > 0: pick disagreement judged horizontally, not within this of the axis
    pick_nearest_m: float = 0.0         # > 0: pick help only toward the cylinder whose axis is the hand's nearest, by
                                        # at least this (horizontally); 0: any goal the estimate names
    pick_centre_height_m: float = 0.0   # > 0: pick help centres on the axis horizontally at the user's height (depth
                                        # only with the TCP below the top + this); 0: the sliding pre-grasp pose

    def __post_init__(self):
        problems = [e for e in (check_field(f.name, getattr(self, f.name)) for f in fields(self)) if e]
        if not self.confidence_threshold < self.confidence_full:
            problems.append("need confidence_threshold < confidence_full, got %r, %r"
                            % (self.confidence_threshold, self.confidence_full))
        for a, b in (("near_m", "far_m"), ("pick_near_m", "pick_far_m"), ("place_near_m", "place_far_m")):
            if not getattr(self, a) < getattr(self, b):
                problems.append("need %s < %s, got %r, %r" % (a, b, getattr(self, a), getattr(self, b)))
        lo, hi = np.asarray(self.workspace_min, float), np.asarray(self.workspace_max, float)
        if lo.shape == (3,) and hi.shape == (3,) and not np.all(lo < hi):
            problems.append("workspace_min %r must be below workspace_max %r on every axis"
                            % (self.workspace_min, self.workspace_max))
        if problems:
            raise ValueError("arbitration parameters: " + "; ".join(problems))

    @classmethod
    def from_dict(cls, d, where="arbitration parameters"):
        """From a parameter mapping (config/arbitration.yaml's ros__parameters without mode/use_sim_time);
        an unknown name is refused (a misspelt parameter would otherwise be silently left at its default)."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError("%s: unknown parameter(s) %s (known: %s)" % (where, ", ".join(unknown),
                                                                         ", ".join(sorted(names))))
        kw = {}
        for k, v in d.items():
            try:
                kw[k] = tuple(float(x) for x in v) if k.startswith("workspace") else float(v)
            except (TypeError, ValueError):
                raise ValueError("%s: parameter '%s' must be %s, got %r"
                                 % (where, k, "3 numbers" if k.startswith("workspace") else "a number", v))
        return cls(**kw)


# Range of every ArbitrationParams field: the core checks them, and the node declares each with its
# description and refuses a bad value at start-up naming the parameter (nodes/arbitration.py).
PARAM_RULES = {
    "confidence_threshold": ("unit", "renormalised goal probability below which alpha = 0"),
    "confidence_full": ("unit", "goal probability at which alpha reaches alpha_max (> confidence_threshold)"),
    "alpha_max": ("alpha", "maximal assistance weight in [0, 1) (the user keeps 1 - alpha_max)"),
    "near_m": ("non_negative", "other goals: full assistance within this distance of the goal [m]"),
    "far_m": ("positive", "other goals: no assistance beyond this distance of the goal [m] (> near_m)"),
    "pick_near_m": ("non_negative", "pick: full assistance with the hand this close (horizontally) to the "
                    "cylinder axis [m]"),
    "pick_far_m": ("positive", "pick: no assistance beyond this horizontal distance to the axis [m] (> pick_near_m)"),
    "place_near_m": ("non_negative", "place: full assistance this close (horizontally) to the place pose [m]"),
    "place_far_m": ("positive", "place: no assistance beyond this horizontal distance [m] (> place_near_m)"),
    "stable_s": ("non_negative", "the same goal must lead the estimate this long before alpha rises [s]"),
    "alpha_rise_per_s": ("positive", "alpha rate limit, rising [1/s]"),
    "alpha_fall_per_s": ("positive", "alpha rate limit, falling [1/s]"),
    "disagree_speed": ("non_negative", "hand speed above which its direction is judged [m/s]"),
    "disagree_cos": ("cosine", "cosine (hand velocity, goal direction) below which the user disagrees"),
    "disagree_min_dist_m": ("non_negative", "closer to the goal than this, direction is not judged [m]"),
    "disagree_hold_s": ("non_negative", "a goal the user moved away from is refused this long [s]"),
    "velocity_tau_s": ("positive", "low-pass time constant of the hand velocity [s]"),
    "estimate_timeout_s": ("positive", "an estimate older than this (by stamp) is stale [s]"),
    "max_speed": ("positive", "speed limit of the commanded position [m/s]"),
    "workspace_min": ("box", "workspace bound of the command, lower corner [m] (config/scenes/*.yaml workspace)"),
    "workspace_max": ("box", "workspace bound of the command, upper corner [m] (config/scenes/*.yaml workspace)"),
    "grasp_depth_m": ("non_negative", "grasp point below the cylinder top [m]"),
    "approach_back_m": ("non_negative", "pre-grasp offset toward the viewer [m]"),
    "approach_up_m": ("non_negative", "pre-grasp offset up [m]"),
    "place_release_height_m": ("non_negative", "place pose: held cylinder's bottom above the disk [m]"),
    "obstacle_clearance_m": ("non_negative", "assisted TCP stays this far above other cylinders' tops [m]"),
    "latch_release_m": ("non_negative", "after a grasp press/release the offset is held until the hand moved "
                        "this far [m]"),
    "latch_decay_speed": ("positive", "then it decays at this speed [m/s]"),
    "pick_max_offset_m": ("non_negative", "cap of the assist offset before the grasp [m]"),
    "place_max_offset_m": ("non_negative", "cap of the assist offset while carrying [m]"),
    "place_alpha_max": ("alpha", "maximal assistance weight toward a place goal in [0, 1)"),
    "place_offset_speed_m_s": ("positive", "while carrying, the assist offset changes at most this fast [m/s] "
                               "(alpha falling or rising cannot jerk the load)"),
    "pick_retreat_m": ("non_negative", "pick: the user disagrees once the hand is this much farther "
                       "(horizontally) from the cylinder axis than its closest approach [m]; 0: velocity rule"),
    "pick_hand_sd_m": ("non_negative", "pick: > 0 multiplies the goal probabilities by the likelihood of the slow "
                       "hand's horizontal distance to each cylinder axis, exp(-d^2 / 2 sd^2), d capped at "
                       "pick_far_m [m]; 0: gaze estimate only"),
    "pick_hand_speed_m_s": ("positive", "pick: the hand's position informs the goal only while it is slower than "
                            "this (the primary movement has ended; not passing by another cylinder) [m/s]"),
    "pick_nearest_m": ("non_negative", "pick: > 0 helps only toward the cylinder whose axis is the hand's nearest "
                       "(horizontally) by at least this margin [m]; 0: whichever the estimate names"),
    "pick_centre_height_m": ("non_negative", "pick: > 0 the help centres the gripper on the cylinder axis "
                             "horizontally at the user's own height, across the line of sight always and along it "
                             "only with the TCP below the cylinder top + this [m]; 0: the pre-grasp pose sliding "
                             "into the grasp pose"),
    "pick_free_m": ("non_negative", "pick: > 0 judges disagreement by the hand's horizontal direction and not "
                    "within this horizontal distance of the axis (the final alignment) [m]; 0: 3-D direction"),
}


def check_field(name, value):
    """Error text for a bad value of ArbitrationParams field `name` (None if fine)."""
    kind = PARAM_RULES[name][0]
    if kind == "box":
        try:
            v = [float(x) for x in value]
        except (TypeError, ValueError):
            return "%s must be 3 numbers, got %r" % (name, value)
        if len(v) != 3 or not all(math.isfinite(x) for x in v):
            return "%s must be 3 finite numbers, got %r" % (name, value)
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return "%s must be a finite number, got %r" % (name, value)
    ok, want = {"unit": (0.0 <= value <= 1.0, "in [0, 1]"), "alpha": (0.0 <= value < 1.0, "in [0, 1)"),
                "cosine": (-1.0 <= value <= 1.0, "in [-1, 1]"), "positive": (value > 0, "> 0"),
                "non_negative": (value >= 0, ">= 0")}[kind]
    return None if ok else "%s must be %s, got %r" % (name, want, value)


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
    input_error: str = ""       # not "": the estimator refused its input (IntentEstimate.input_status)


def check_estimate(est):
    """Error text for an estimate the arbitration cannot use (None if fine): probabilities must be
    one per intent, finite and >= 0 (any scale: they are renormalised over the allowed goals)."""
    p = np.asarray(est.probabilities, dtype=float)
    if p.ndim != 1 or len(p) != len(est.intent_names):
        return "%d probabilities for %d intents" % (p.size, len(est.intent_names))
    bad = ~(np.isfinite(p) & (p >= 0.0))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        return "probability %d (%s) is %r: must be finite and >= 0" % (k, est.intent_names[k], float(p[k]))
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


def arbitration_alpha(confidence, params, alpha_max=None):
    """α(c) of the policy blend: 0 below the threshold, linear up to alpha_max at confidence_full."""
    c = float(confidence)
    if not math.isfinite(c) or c <= params.confidence_threshold:
        return 0.0
    s = min(1.0, (c - params.confidence_threshold) / (params.confidence_full - params.confidence_threshold))
    return (params.alpha_max if alpha_max is None else alpha_max) * s


def proximity(distance, params, near=None, far=None):
    near = params.near_m if near is None else near
    far = params.far_m if far is None else far
    if distance <= near:
        return 1.0
    if distance >= far:
        return 0.0
    return (far - distance) / (far - near)


def _axis_quat(axis):
    """The rotation taking +z to `axis` (shortest arc): an upright gripper aligned with a cylinder's axis."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    if a[2] < 0:
        a = -a
    c = float(a[2])
    v = np.cross(UP, a)
    s = float(np.linalg.norm(v))
    if s < 1e-9:
        return IDENTITY.copy()
    ang = math.atan2(s, c)
    v = v / s * math.sin(ang / 2)
    return np.array([v[0], v[1], v[2], math.cos(ang / 2)])


def _cyl_axis(q):
    x, y, z, w = q
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


class Arbitrator:
    def __init__(self, mode="off", params=None):
        if mode not in MODES:
            raise ValueError("arbitration mode %r unknown (one of %s)" % (mode, ", ".join(MODES)))
        self.mode = mode
        self.params = params or ArbitrationParams()
        self._grasp = False
        self.scene = None
        self.estimate = None
        self._stale_event = ""        # reason text while the node's QoS events say stale
        self.estimate_error = ""      # why the last estimate is unusable ("" if usable)
        self.gripper = None           # (t, position, orientation) seen from the world
        self._held_offset = None      # held cylinder centre - TCP, measured at the grasp
        self._held_index = -1
        self._placed = -1             # cylinder just put down: not a pick goal until the task display ends
        self.alpha = 0.0
        self.goal = None              # (name, index into estimate) of the current assistance
        self._goal_target = None      # (position, quaternion) of that goal
        self._refused = {}            # goal name -> time until which it is refused (disagreement)
        self._last = None             # previous (t, user position, command position)
        self._last_now = None         # the node's clock at the previous command (speed limit)
        self._vel = np.zeros(3)
        self._latch = np.zeros(3)     # latched offset command - user
        self._latch_from = None       # user position at the latch
        self._prev_grasp = False
        self._lead = None             # goal name leading the allowed goals, and since when
        self._lead_since = 0.0
        self._closest = math.inf      # closest horizontal hand distance to the leading pick goal's axis
        self._carry_off = np.zeros(3)  # assist offset applied while carrying (rate-limited)

    # ---- inputs -------------------------------------------------------------------------
    def set_grasp(self, pressed):
        self._grasp = bool(pressed)

    def set_scene(self, scene):
        self.scene = scene
        if scene is not None and not scene.task_shown:
            self._placed = -1             # the task is over: the objects are reset for the next one

    def set_gripper(self, t, position, orientation):
        self.gripper = (float(t), np.asarray(position, float), np.asarray(orientation, float))

    def set_estimate(self, estimate):
        """A new estimate: fresh again (the QoS events' stale mark is cleared). One that is unusable
        (check_estimate) or says its input was refused replaces the last one and makes the following
        commands off, the state saying why, until a usable estimate comes. Returns that error or None."""
        error = check_estimate(estimate)
        if error is None and estimate.input_error:
            error = "the estimator refused its input (%s)" % estimate.input_error
        self.estimate = estimate
        self.estimate_error = error or ""
        self._stale_event = ""
        return error

    def mark_stale(self, reason):
        """The estimate stream is gone (QoS deadline missed / liveliness lost): off until a new estimate."""
        self._stale_event = reason or "estimate stream stale"

    # ---- goals ------------------------------------------------------------------------------
    def _pick_pose(self, cyl, user_pos):
        p = self.params
        axis = _cyl_axis(cyl.orientation)
        axis = axis if axis[2] >= 0 else -axis
        top = cyl.position + axis * cyl.half_height
        grasp = top - axis * min(p.grasp_depth_m, cyl.half_height)
        depth = cyl.position - self.scene.viewer_position
        depth[2] = 0.0
        depth /= max(np.linalg.norm(depth), 1e-9)
        if self._front_blocked(cyl, depth):
            pre = grasp + UP * (p.approach_up_m + p.grasp_depth_m)
        else:
            pre = grasp - depth * p.approach_back_m + UP * p.approach_up_m
        # slide from the pre-grasp into the grasp as the hand nears the grasp point
        d = float(np.linalg.norm(user_pos - grasp))
        span = float(np.linalg.norm(pre - grasp))
        s = min(1.0, max(0.0, (d - 0.5 * span) / span))
        return grasp + s * (pre - grasp), _axis_quat(axis), grasp

    def _centre_target(self, i, gp, user_pos):
        """The pick help's target with pick_centre_height_m > 0: the user's position moved onto the cylinder
        axis horizontally, at the user's own height (the descent stays the user's). Across the line of
        sight always (a finger landing on the top is a bump); along it (toward the viewer) only once the
        TCP is below the cylinder top + pick_centre_height_m: above, the operator is lining up its
        pre-grasp behind the cylinder, and a pull onto the axis would be an error it corrects back."""
        cyl = next(c for c in self.scene.cylinders if c.index == i)
        depth = cyl.position - self.scene.viewer_position
        depth[2] = 0.0
        depth /= max(np.linalg.norm(depth), 1e-9)
        err = np.array([gp[0] - user_pos[0], gp[1] - user_pos[1], 0.0])
        top = cyl.position[2] + cyl.half_height
        if user_pos[2] > top + self.params.pick_centre_height_m:
            err -= depth * float(np.dot(err, depth))
        return user_pos + err

    def _grasp_point(self, i):
        cyl = next((c for c in self.scene.cylinders if c.index == i), None)
        axis = _cyl_axis(cyl.orientation)
        axis = axis if axis[2] >= 0 else -axis
        return cyl.position + axis * (cyl.half_height - min(self.params.grasp_depth_m, cyl.half_height))

    def _front_blocked(self, cyl, depth):
        lateral = np.array([-depth[1], depth[0], 0.0])
        for o in self.scene.cylinders:
            if o.index == cyl.index:
                continue
            d = o.position - cyl.position
            along = -float(np.dot(d[:2], depth[:2]))
            across = abs(float(np.dot(d[:2], lateral[:2])))
            if 0 < along < self.params.approach_back_m + cyl.radius + o.radius + 0.05 and \
                    across < cyl.radius + o.radius + 0.05:
                return True
        return False

    def _place_pose(self, disk):
        off = self._held_offset if self._held_offset is not None else np.array([0.0, 0.0, -0.04])
        cyl_hh = self.scene.cylinders[0].half_height if self.scene.cylinders else 0.1
        centre = disk.position + UP * (disk.half_thickness + self.params.place_release_height_m + cyl_hh)
        return centre - off, IDENTITY.copy()

    def _goal_pose(self, name, user_pos):
        kind, _, idx = name.partition("_")
        try:
            i = int(idx)
        except ValueError:
            return None
        sc = self.scene
        if kind == "pick" and not self._grasp:
            if i == self._placed:
                return None                      # just put down: the hand is leaving it
            cyl = next((c for c in sc.cylinders if c.index == i), None)
            if cyl is None or abs(_cyl_axis(cyl.orientation)[2]) < math.cos(0.5):
                return None                      # toppled: nothing to align with
            pos, quat, _ = self._pick_pose(cyl, user_pos)
            return pos, quat
        if kind == "place" and self._grasp:
            disk = next((d for d in sc.disks if d.index == i), None)
            return None if disk is None else self._place_pose(disk)
        return None

    def _allowed(self, est, user_pos, uniform=False):
        """[(name, index in estimate, p renormalised, position, quat)] of the goals the grasp state allows."""
        out = []
        for k, name in enumerate(est.intent_names):
            pose = self._goal_pose(name, user_pos)
            if pose is not None and est.probabilities[k] > 0:
                out.append([name, k, float(est.probabilities[k]), pose[0], pose[1]])
        if not out:
            return []
        # finite and > 0 (check_estimate), of any scale; a sum that overflows (3 x 1e308) is taken
        # after dividing by the largest (then it is at least 1 and at most the number of goals)
        total = sum(g[2] for g in out)
        if not math.isfinite(total):
            top = max(g[2] for g in out)
            for g in out:
                g[2] /= top
            total = sum(g[2] for g in out)
        for g in out:
            g[2] /= total
        return self._hand_fused([g for g in out if g[2] > 0], user_pos, uniform)   # > 0: tiny ones underflow

    def _hand_fused(self, goals, user_pos, uniform=False):
        """Pick goals: P(g | gaze, hand) ~ P(g | gaze) L(hand | g) once the hand is slow (pick_hand_sd_m > 0).

        L = exp(-d^2 / 2 sd^2) of the hand's horizontal distance d to cylinder g's grasp point, with d
        capped at pick_far_m: beyond the reach of the pick help the hand says nothing and the gaze
        decides; over a cylinder (the scenes' cylinders are 21-30 cm apart) it all but names it.
        Only while the hand is slower than pick_hand_speed_m_s: a hand passing by on its primary
        movement is not aligning with the cylinder below it (Dragan & Srinivasa 2013 predict the goal
        from the motion; seed 001: gaze + hand beats gaze alone). `uniform`: no usable gaze estimate.
        """
        p = self.params
        if p.pick_hand_sd_m <= 0 or self._grasp or not goals or \
                float(np.linalg.norm(self._vel)) >= p.pick_hand_speed_m_s:
            return goals
        logs = []
        for g in goals:
            if not g[0].startswith("pick_"):
                return goals
            d = min(float(np.linalg.norm((self._grasp_point(int(g[0][5:])) - user_pos)[:2])), p.pick_far_m)
            logs.append((0.0 if uniform else math.log(g[2])) - 0.5 * (d / p.pick_hand_sd_m) ** 2)
        w = np.exp(np.array(logs) - max(logs))
        w /= w.sum()
        for g, wi in zip(goals, w):
            g[2] = float(wi)
        return goals

    # ---- held object -----------------------------------------------------------------------
    def _track_held(self):
        if not self._grasp:
            self._held_offset, self._held_index = None, -1
            return
        if self.gripper is None or self.scene is None:
            return
        tcp = self.gripper[1]
        best, bd = None, 0.08
        for c in self.scene.cylinders:
            d = float(np.linalg.norm((c.position - tcp)[:2]))
            if d < bd:
                best, bd = c, d
        if best is not None and (self._held_index in (-1, best.index)):
            self._held_index = best.index
            self._held_offset = best.position - tcp

    # ---- the step --------------------------------------------------------------------------
    def step(self, user_t, position, orientation, now=None):
        """One command for the user's pose at `user_t` (the latest trigger state applies); `now` is the
        node's clock in seconds (the speed limit's time base; None: the stamps)."""
        pos = np.asarray(position, float).reshape(3)
        quat = np.asarray(orientation, float).reshape(4)
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat))):
            raise ValueError("user pose is not finite (position %s, orientation %s)" % (pos, quat))
        user = UserCommand(float(user_t), pos, quat, self._grasp)
        if self.mode == "off":
            return ArbitrationResult(t=user_t, position=pos, orientation=quat, grasp=user.grasp, mode="off",
                                     user=user, reason="mode off: teleoperation, command passed through")
        return self._assisted(user, now)

    def _assisted(self, user, now=None):
        p, t, u = self.params, user.t, user.position
        dt = 0.0
        dt_limit = None               # the speed limit's elapsed time (None: the first command, no limit)
        if self._last is not None:
            dt = max(0.0, t - self._last[0])
            dt_limit = now - self._last_now if now is not None and self._last_now is not None else dt
            if dt > 0:
                k = min(1.0, dt / p.velocity_tau_s)
                self._vel = (1 - k) * self._vel + k * (u - self._last[1]) / dt
        prev_cmd = self._last[2] if self._last is not None else u
        # grasp transitions: latch the offset so the gripper does not jump as the fingers move
        if self._grasp != self._prev_grasp:
            self._latch = prev_cmd - u
            self._latch_from = u.copy()
            self._prev_grasp = self._grasp
            self.alpha, self.goal = 0.0, None
            self._carry_off = np.zeros(3)
            if not self._grasp and self._held_index >= 0:
                self._placed = self._held_index
        if self._latch_from is not None and np.linalg.norm(u - self._latch_from) > p.latch_release_m:
            n = float(np.linalg.norm(self._latch))
            step = p.latch_decay_speed * dt
            self._latch = np.zeros(3) if n <= step else self._latch * (1 - step / n)
        self._track_held()
        base = u + self._latch

        stale = self._stale_reason(t)
        target, alpha_to, goal, reason = None, 0.0, None, ""
        lead_kept = False
        fall_now = False
        if stale:
            reason = "estimate %s (%s): fallback to off" % ("unusable" if self.estimate_error else "stale", stale)
            fall_now = True
        elif self.scene is None:
            reason = "no /world/scene yet: no goals"
        elif not self.scene.task_shown:
            reason = "no task on the screen"
        elif self.estimate.winner < 0 and not (p.pick_hand_sd_m > 0 and not self._grasp):
            reason = "estimate: no winner above kappa"
        else:
            no_winner = self.estimate.winner < 0
            if no_winner:
                # the gaze names no goal: a slow hand over a cylinder still does (uniform gaze prior)
                goals = []
                if float(np.linalg.norm(self._vel)) < p.pick_hand_speed_m_s:
                    goals = self._allowed(EstimateInfo(self.estimate.t, self.estimate.intent_names,
                                                       np.ones(len(self.estimate.intent_names)), -1), u,
                                          uniform=True)
            else:
                goals = self._allowed(self.estimate, u)
            if not goals:
                reason = ("estimate: no winner above kappa" if no_winner else
                          "no goal allowed by the grasp state (%s)" % ("pressed" if self._grasp else "released"))
            else:
                if self.mode == "blend":
                    g = max(goals, key=lambda g: g[2])
                    goal, conf, target_pos, target_q = (g[0], g[1]), g[2], g[3], g[4]
                else:   # expected: probability-weighted goal pose
                    w = np.array([g[2] for g in goals])
                    target_pos = sum(wi * g[3] for wi, g in zip(w, goals))
                    target_q = goals[int(np.argmax(w))][4]
                    top = goals[int(np.argmax(w))]
                    goal, conf = (top[0], top[1]), float(w.max())
                if goal[0] != self._lead:
                    self._lead, self._lead_since = goal[0], t
                    self._closest = math.inf
                lead_kept = True
                kind = goal[0].partition("_")[0]
                if kind == "pick":
                    # the final alignment only: full with the hand over the cylinder, none from afar
                    # (there a wrong guess would drag the gripper toward another cylinder)
                    gp = self._grasp_point(int(goal[0][5:]))
                    hd = float(np.linalg.norm((gp - u)[:2]))
                    prox = proximity(hd, p, p.pick_near_m, p.pick_far_m)
                    if p.pick_nearest_m > 0:
                        # a hand on its way past a cylinder (triangle: the front ones on the way to the rear one)
                        # is not aligning with it: help only the cylinder the hand is clearly nearest to
                        others = [float(np.linalg.norm((self._grasp_point(c.index) - u)[:2]))
                                  for c in self.scene.cylinders if c.index != int(goal[0][5:])]
                        if others and min(others) < hd + p.pick_nearest_m:
                            prox = 0.0
                    if p.pick_centre_height_m > 0 and self.mode == "blend":
                        target_pos = self._centre_target(int(goal[0][5:]), gp, u)
                elif kind == "place":
                    # horizontal help over the disk; the height (lifting over the others, putting down)
                    # stays the user's
                    target_pos = np.array([target_pos[0], target_pos[1], u[2]])
                    hd = float(np.linalg.norm((target_pos - u)[:2]))
                    prox = proximity(hd, p, p.place_near_m, p.place_far_m)
                else:
                    hd = float(np.linalg.norm(target_pos - u))
                    prox = proximity(hd, p)
                target = (target_pos, target_q)
                d = float(np.linalg.norm(target_pos - u))
                a_conf = arbitration_alpha(conf, p, p.place_alpha_max if kind == "place" else None)
                alpha_to = a_conf * prox
                reason = "%s p=%.2f d=%.2f m: alpha(conf)=%.2f x proximity %.2f" % (
                    goal[0], conf, hd, a_conf, prox)
                if alpha_to > 0 and t - self._lead_since < p.stable_s:
                    alpha_to = 0.0
                    reason = "%s leads for %.2f s < %.2f s: not yet stable" % (goal[0], t - self._lead_since,
                                                                              p.stable_s)
                # disagreement: the hand moves away from the goal
                speed = float(np.linalg.norm(self._vel))
                if kind == "pick" and p.pick_free_m > 0:
                    # the final alignment over the cylinder: the operator's corrections (and the descent along
                    # the approach) go any way, so within pick_free_m of the axis nothing is judged; farther out
                    # the hand heading away from the axis (horizontally) is disagreement
                    vh = self._vel[:2]
                    sh = float(np.linalg.norm(vh))
                    if hd > p.pick_free_m and sh > p.disagree_speed:
                        cos = float(np.dot(vh, (gp - u)[:2])) / (sh * hd)
                        if cos < p.disagree_cos:
                            self._refused[goal[0]] = t + p.disagree_hold_s
                elif kind == "pick" and p.pick_retreat_m > 0:
                    # the final alignment: the operator's corrections go any way; a clear retreat from the
                    # closest approach to the axis (backing off, heading elsewhere) is disagreement
                    self._closest = min(self._closest, hd)
                    if hd > self._closest + p.pick_retreat_m:
                        self._refused[goal[0]] = t + p.disagree_hold_s
                elif kind == "place":
                    # carrying: the operator's own corrections over the disk go any way (its depth judgement
                    # errs by several cm), so the hand's direction says little; the hand over another disk
                    # (within place_near_m of its place pose, nearer than to this one) is disagreement, and
                    # beyond place_far_m there is no assistance anyway
                    other = min((float(np.linalg.norm((g[3] - u)[:2])) for g in goals if g[0] != goal[0]),
                                default=math.inf)
                    if other < min(hd, p.place_near_m):
                        self._refused[goal[0]] = t + p.disagree_hold_s
                elif speed > p.disagree_speed and d > p.disagree_min_dist_m:
                    cos = float(np.dot(self._vel, target_pos - u)) / (speed * d)
                    if cos < p.disagree_cos:
                        self._refused[goal[0]] = t + p.disagree_hold_s
                if self._refused.get(goal[0], -math.inf) > t:
                    alpha_to = 0.0
                    reason = "user moves away from %s: assistance withdrawn" % goal[0]
                if alpha_to == 0.0 and not reason.startswith("user"):
                    reason = "no assistance: " + reason
        if not lead_kept:
            self._lead = None
        # a change of goal passes through alpha = 0 (no jump from one goal to another)
        if goal is not None and self.goal is not None and goal[0] != self.goal[0] and self.alpha > 0:
            alpha_to = 0.0
        if fall_now:
            self.alpha = 0.0
        elif alpha_to >= self.alpha:
            self.alpha = min(alpha_to, self.alpha + p.alpha_rise_per_s * dt)
        else:
            self.alpha = max(alpha_to, self.alpha - p.alpha_fall_per_s * dt)
        if goal is not None and (self.goal is None or self.alpha <= 0 or goal[0] == self.goal[0]):
            self.goal = goal
            self._goal_target = target
        if self.alpha <= 0.0:
            self.alpha = 0.0
        a = self.alpha
        res = ArbitrationResult(t=t, position=base, orientation=user.orientation, grasp=user.grasp,
                                mode="off" if stale else self.mode, user=user, estimate_stale=bool(stale),
                                reason=reason)
        off = np.zeros(3)
        if a > 0 and self.goal is not None:
            tp, tq = self._goal_target
            if self.goal[0].startswith("place_"):
                tp = np.array([tp[0], tp[1], base[2]])      # horizontal only
            res.alpha = a
            res.assisted_goal, res.assisted_goal_index = self.goal
            res.assist_position, res.assist_orientation = tp, tq
            off = a * (tp - base)
            cap = p.place_max_offset_m if self._grasp else p.pick_max_offset_m
            n = float(np.linalg.norm(off))
            if n > cap:
                off *= cap / n
            res.orientation = slerp(user.orientation, tq, a)
        if self._grasp:
            # carrying: the offset moves toward its value at a bounded speed (also back to 0 when alpha falls)
            step = off - self._carry_off
            n, lim = float(np.linalg.norm(step)), p.place_offset_speed_m_s * dt
            off = self._carry_off + (step * (lim / n) if n > lim else step)
            if np.any(off != 0.0):
                off = self._load_clear_offset(base, off)
            self._carry_off = off
        res.position = base + off
        res.position, res.clamped = self._safe(res.position, base, prev_cmd, dt_limit, a > 0)
        self._last = (t, u.copy(), res.position.copy())
        self._last_now = now
        return res

    def _load_clear(self, tcp):
        """The held cylinder, hanging at `tcp`, stays clear of the other cylinders (beside or above them)."""
        held = next((c for c in self.scene.cylinders if c.index == self._held_index), None)
        if held is None or self._held_offset is None:
            return True
        centre = tcp + self._held_offset
        bottom = centre[2] - held.half_height
        for c in self.scene.cylinders:
            if c.index == held.index:
                continue
            if np.linalg.norm((centre - c.position)[:2]) < held.radius + c.radius + 0.03 and \
                    bottom < c.position[2] + c.half_height + self.params.obstacle_clearance_m:
                return False
        return True

    def _load_clear_offset(self, base, off):
        """While carrying: shrink the (horizontal) assist offset until the load clears the other cylinders."""
        if self.scene is None:
            return off
        for _ in range(4):
            if self._load_clear(base + off):
                return off
            off = 0.5 * off
        return off if self._load_clear(base + off) else np.zeros(3)

    def _stale_reason(self, t):
        if self._stale_event:
            return self._stale_event
        if self.estimate is None:
            return "no estimate received"
        if self.estimate_error:
            return self.estimate_error
        age = t - self.estimate.t
        if age > self.params.estimate_timeout_s:
            return "last estimate %.3f s old" % age
        return ""

    def _safe(self, cmd, base, prev, dt, assisted):
        p = self.params
        out = np.array(cmd, float)
        clamped = False
        if assisted and self.scene is not None:
            # the assistance never pushes the gripper down into another cylinder's footprint
            goal_cyl = -1
            if self.goal is not None and self.goal[0].startswith("pick_"):
                goal_cyl = int(self.goal[0][5:])
            for c in self.scene.cylinders:
                if c.index == goal_cyl or c.index == self._held_index:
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
            # elapsed time <= 0 (a pose not newer than the last, a clock that did not move): hold
            step = out - prev
            n = float(np.linalg.norm(step))
            lim = p.max_speed * max(dt, 0.0)
            if n > lim:
                out = prev + step * (lim / n) if lim > 0 else np.array(prev, float)
                clamped = True
        return out, clamped
