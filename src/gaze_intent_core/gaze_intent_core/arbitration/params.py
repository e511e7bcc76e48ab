"""The arbitration's parameters, each described once (ROS-free).

`ArbitrationParams` holds every parameter of the arbitration core with its
default, its range and its description in the field's metadata. The node
declares its ROS parameters from these fields (nodes/arbitration.py
`param_specs`), the in-process loop and the closed-loop evaluation build them
from config/arbitration.yaml (`from_dict`), and the defaults equal that file
(tests/test_arbitration_params.py holds them equal), so code built without the
file behaves as the shipped graph does.

Numbers are chosen against the synthetic operators' primary-movement errors (a
few cm, operator/hand.py), their judged disk positions and the scenes' 21-30 cm
cylinder and 30 cm disk spacing; the closed-loop evaluation
(gaze_intent_experiments.closed_loop) measures what they buy.
"""
import math
from dataclasses import dataclass, field, fields
from typing import Any, Optional

import numpy as np

# range kinds of check_field
RANGES = {"unit": ("in [0, 1]", lambda v: 0.0 <= v <= 1.0),
          "alpha": ("in [0, 1)", lambda v: 0.0 <= v < 1.0),
          "cosine": ("in [-1, 1]", lambda v: -1.0 <= v <= 1.0),
          "positive": ("> 0", lambda v: v > 0),
          "non_negative": (">= 0", lambda v: v >= 0)}


def param(default: Any, kind: str, doc: str) -> Any:
    """A parameter field: its default, range kind (RANGES, or "box": 3 numbers) and description."""
    return field(default=default, metadata={"kind": kind, "doc": doc})


@dataclass(frozen=True)
class ArbitrationParams:
    """Every parameter of the arbitration core (defaults = config/arbitration.yaml)."""

    # alpha = arbitration(confidence) x proximity(distance), rate-limited
    confidence_threshold: float = param(
        0.5, "unit", "renormalised goal probability below which alpha = 0")
    confidence_full: float = param(
        0.85, "unit", "goal probability at which alpha reaches alpha_max (> confidence_threshold)")
    alpha_max: float = param(
        0.8, "alpha", "maximal assistance weight in [0, 1): the user keeps 1 - alpha_max of the "
        "command (the pick offset stays capped by pick_max_offset_m, so this firms up the final "
        "alignment)")
    near_m: float = param(
        0.10, "non_negative", "goals other than pick_/place_: full assistance within this "
        "distance of the goal [m]")
    far_m: float = param(
        0.30, "positive", "goals other than pick_/place_: no assistance beyond this distance [m] "
        "(> near_m)")
    pick_near_m: float = param(
        0.05, "non_negative", "pick: full assistance with the hand this close (horizontally) to "
        "the cylinder axis [m]")
    pick_far_m: float = param(
        0.12, "positive", "pick: no assistance beyond this horizontal distance to the axis [m] "
        "(> pick_near_m): only the final alignment is helped, where the cylinder is unambiguous")
    place_near_m: float = param(
        0.10, "non_negative", "place: full assistance this close (horizontally) to the place "
        "pose [m]")
    place_far_m: float = param(
        0.30, "positive", "place: no assistance beyond this horizontal distance [m] "
        "(> place_near_m)")
    stable_s: float = param(
        0.3, "non_negative", "the same goal must lead the estimate this long before alpha "
        "rises [s]")
    alpha_rise_per_s: float = param(2.0, "positive", "alpha rate limit, rising [1/s]")
    alpha_fall_per_s: float = param(
        10.0, "positive", "alpha rate limit, falling [1/s] (alpha_max -> 0 in 80 ms)")
    # disagreement (a refused goal stays refused for disagree_hold_s)
    disagree_speed: float = param(
        0.06, "non_negative", "hand speed above which its direction is judged [m/s]")
    disagree_cos: float = param(
        -0.1, "cosine", "cosine (hand velocity, goal direction) below which the user disagrees "
        "(moving away at more than ~95 deg)")
    disagree_min_dist_m: float = param(
        0.03, "non_negative", "closer to the goal than this, direction is not judged [m]")
    disagree_hold_s: float = param(
        1.0, "non_negative", "a goal the user disagreed with is refused this long [s]")
    velocity_tau_s: float = param(
        0.06, "positive", "low-pass time constant of the hand velocity [s]")
    estimate_timeout_s: float = param(
        0.1, "positive", "an estimate older than this (by stamp) is stale [s]; live, the QoS "
        "deadline (50 ms) and liveliness catch a dead stream first")
    # safety
    max_speed: float = param(
        1.5, "positive", "speed limit of the commanded position [m/s] (the world's drive limit)")
    workspace_min: tuple = param(
        (-0.60, -0.70, 0.005), "box", "workspace bound of the command, lower corner [m] "
        "(config/scenes/*.yaml workspace)")
    workspace_max: tuple = param(
        (0.60, 0.70, 0.60), "box", "workspace bound of the command, upper corner [m] "
        "(config/scenes/*.yaml workspace)")
    obstacle_clearance_m: float = param(
        0.03, "non_negative", "the assisted TCP stays this far above other cylinders' tops [m]")
    # goal poses
    grasp_depth_m: float = param(
        0.06, "non_negative", "grasp point below the cylinder top (its upper half) [m]")
    approach_back_m: float = param(0.08, "non_negative", "pre-grasp offset toward the viewer [m]")
    approach_up_m: float = param(0.10, "non_negative", "pre-grasp offset up [m]")
    place_release_height_m: float = param(
        0.01, "non_negative", "place pose: the held cylinder's bottom this far above the disk [m]")
    latch_release_m: float = param(
        0.04, "non_negative", "after a grasp press or release the offset is held until the hand "
        "moved this far [m]")
    latch_decay_speed: float = param(0.08, "positive", "then it decays at this speed [m/s]")
    # the assist offset alpha * (assist - user)
    pick_max_offset_m: float = param(
        0.04, "non_negative", "cap of the assist offset before the grasp [m]: the operator who "
        "knows assistance is on judges a pull by where it goes (operator/response.py), and its "
        "primary-movement errors are a few cm")
    place_max_offset_m: float = param(
        0.15, "non_negative", "cap of the (horizontal) assist offset while carrying [m]: the "
        "judged disk position errs by 5-20 cm in depth")
    place_alpha_max: float = param(
        0.85, "alpha", "maximal assistance weight toward a place goal in [0, 1)")
    place_offset_speed_m_s: float = param(
        0.4, "positive", "while carrying, the assist offset changes at most this fast [m/s] "
        "(alpha falling or a change of goal cannot jerk the load)")
    # the pick's final alignment
    pick_hand_sd_m: float = param(
        0.04, "non_negative", "pick: > 0 multiplies the goal probabilities by the likelihood of "
        "the slow hand's horizontal distance d to each cylinder axis, exp(-d^2 / 2 sd^2), d "
        "capped at pick_far_m [m]; 0: gaze estimate only")
    pick_hand_speed_m_s: float = param(
        0.25, "positive", "pick: the hand's position informs the goal only while it is slower "
        "than this (the primary movement has ended; not passing by another cylinder) [m/s]")
    pick_free_m: float = param(
        0.12, "non_negative", "pick: > 0 judges disagreement by the hand's horizontal direction, "
        "and not within this horizontal distance of the axis (the final alignment, where the "
        "operator's corrections and the descent go any way) [m]; 0: 3-D direction")
    pick_centre_height_m: float = param(
        0.02, "non_negative", "pick: > 0 the help centres the gripper on the cylinder axis "
        "horizontally at the user's own height, across the line of sight always and along it only "
        "with the TCP below the cylinder top + this [m]; 0: the pre-grasp pose sliding into the "
        "grasp pose")
    pick_alpha_max: float = param(
        1.0, "unit", "maximal assistance weight toward a pick goal in [0, 1] (1: the help takes "
        "the whole remaining alignment error within pick_max_offset_m)")
    # mode autopilot (arbitration/autopilot.py)
    autopilot_confidence: float = param(
        0.9, "unit", "autopilot: the robot takes over the final approach when the goal's "
        "renormalised probability is at least this (and the blend would assist it); it lets go "
        "again below confidence_full or when another goal leads")
    autopilot_agree_cos: float = param(
        0.5, "cosine", "autopilot: the operator's motion agrees when the hand is slower than "
        "disagree_speed or heads toward the goal within this cosine (0.5: 60 deg)")
    autopilot_speed_m_s: float = param(
        0.10, "positive", "autopilot: the gripper's speed along the approach [m/s], that of a "
        "person's careful final approach, so the operator can follow it")
    autopilot_handback_m: float = param(
        0.04, "positive", "autopilot: the hand this much farther from the goal than its closest "
        "approach since the take-over is a deliberate motion against it: control goes back to the "
        "user at that command (above the operator's ~2 cm alignment corrections) [m]")
    autopilot_place_above_m: float = param(
        0.05, "non_negative", "autopilot, place: the approach goes to this far above the place "
        "pose (at least at the current height), then down [m]")
    autopilot_pick_above_m: float = param(
        0.03, "non_negative", "autopilot, pick: > 0 the approach goes first onto the cylinder "
        "axis at the current height (at least this far above the cylinder top), then straight "
        "down to the grasp pose, so its horizontal motion always heads for the axis the operator "
        "aligns with; 0: to the pre-grasp point behind and above, then in [m]")
    autopilot_place: float = param(
        0.0, "unit", "autopilot: 1 the robot also takes the place approach while carrying; 0 the "
        "place stays the blend's help (the operator's own transport, the load pulled over the "
        "disk)")

    def __post_init__(self):
        problems = [e for e in (check_field(f.name, getattr(self, f.name)) for f in fields(self))
                    if e]
        if not self.confidence_threshold < self.confidence_full:
            problems.append("need confidence_threshold < confidence_full, got %r, %r"
                            % (self.confidence_threshold, self.confidence_full))
        for a, b in (("near_m", "far_m"), ("pick_near_m", "pick_far_m"),
                     ("place_near_m", "place_far_m")):
            if not getattr(self, a) < getattr(self, b):
                problems.append("need %s < %s, got %r, %r"
                                % (a, b, getattr(self, a), getattr(self, b)))
        lo, hi = np.asarray(self.workspace_min, float), np.asarray(self.workspace_max, float)
        if lo.shape == (3,) and hi.shape == (3,) and not np.all(lo < hi):
            problems.append("workspace_min %r must be below workspace_max %r on every axis"
                            % (self.workspace_min, self.workspace_max))
        if problems:
            raise ValueError("arbitration parameters: " + "; ".join(problems))

    @classmethod
    def from_dict(cls, d: dict, where: str = "arbitration parameters") -> "ArbitrationParams":
        """From a parameter mapping (config/arbitration.yaml's ros__parameters without mode and
        use_sim_time); an unknown name is refused (a misspelt one would keep its default)."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError("%s: unknown parameter(s) %s (known: %s)"
                             % (where, ", ".join(unknown), ", ".join(sorted(names))))
        kw = {}
        for k, v in d.items():
            box = param_kind(k) == "box"
            try:
                kw[k] = tuple(float(x) for x in v) if box else float(v)
            except (TypeError, ValueError):
                raise ValueError("%s: parameter '%s' must be %s, got %r"
                                 % (where, k, "3 numbers" if box else "a number", v))
        return cls(**kw)


_FIELDS = {f.name: f for f in fields(ArbitrationParams)}


def param_kind(name: str) -> str:
    """The range kind of parameter `name` (a key of RANGES, or "box")."""
    return _FIELDS[name].metadata["kind"]


def param_doc(name: str) -> str:
    """The description of parameter `name` (the node declares it with this text)."""
    return _FIELDS[name].metadata["doc"]


def check_field(name: str, value: Any) -> Optional[str]:
    """Error text for a bad value of ArbitrationParams field `name` (None if fine)."""
    kind = param_kind(name)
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
    want, ok = RANGES[kind]
    return None if ok(value) else "%s must be %s, got %r" % (name, want, value)
