"""The arbitration's goals (ROS-free): which the grasp state allows, their poses, the selection.

- Goals are the intents the grasp button allows: with the trigger released only
  pick_i (a pre-grasp pose behind/above cylinder i sliding into the grasp pose on
  its axis as the user comes close), with the trigger pressed only place_j (the
  TCP pose that puts the held cylinder's bottom `place_release_height_m` above
  disk j). The estimate's probabilities are renormalised over those goals. The
  cylinder just put down is no pick goal until the screen shows no task (the
  hand is leaving it).
- At the pick's final alignment the slow hand's position informs the goal
  (`pick_hand_sd_m` > 0, `hand_fused`), because there the gaze estimate is often
  unsure or names the neighbour (triangle: pick_1 while the hand aligns with
  pick_0), and that is where a misjudged alignment bumps or misses the cylinder.
- `select`: `blend` assists toward the most probable allowed goal, `expected`
  toward the probability-weighted mean of their poses (after Javdani et al.
  2015's expectation over goals), its confidence the top probability.
"""
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from gaze_intent_core.arbitration.params import ArbitrationParams

if TYPE_CHECKING:     # core imports this module: its scene types are named for the hints only
    from gaze_intent_core.arbitration.core import Cylinder, Disk, SceneInfo

UP = np.array([0.0, 0.0, 1.0])
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def parse_goal(name: str) -> Optional[Tuple[str, int]]:
    """'pick_2' -> ('pick', 2); None for a name without a number after its first '_'."""
    kind, _, idx = name.partition("_")
    try:
        return kind, int(idx)
    except ValueError:
        return None


@dataclass
class Goal:
    """One allowed goal: an intent of the estimate with its pose and renormalised probability."""

    name: str                   # the intent's name, e.g. "pick_1"
    kind: str                   # "pick" | "place"
    number: int                 # the cylinder's (pick) or disk's (place) index in the scene
    index: int                  # in the estimate's intents (ArbitrationState.assisted_goal_index)
    probability: float
    position: np.ndarray        # goal TCP pose, world frame
    orientation: np.ndarray     # x y z w


@dataclass
class Selection:
    """The goal assistance is toward and the pose it pulls to (expected: the weighted mean)."""

    goal: Goal
    confidence: float
    position: np.ndarray
    orientation: np.ndarray


def select(goals: List[Goal], mode: str) -> Selection:
    """The assisted goal of `mode` among the allowed goals (non-empty)."""
    if mode == "expected":
        w = np.array([g.probability for g in goals])
        top = goals[int(np.argmax(w))]
        position = sum(wi * g.position for wi, g in zip(w, goals))
        return Selection(top, float(w.max()), position, top.orientation)
    g = max(goals, key=lambda g: g.probability)
    return Selection(g, g.probability, g.position, g.orientation)


def axis_quat(axis: ArrayLike) -> np.ndarray:
    """The rotation taking +z to `axis` (shortest arc): a gripper along a cylinder's axis."""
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


def cylinder_axis(q: ArrayLike) -> np.ndarray:
    """The body z axis of orientation `q` (x y z w)."""
    x, y, z, w = q
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


class GoalGeometry:
    """Goal poses in one scene: pick pre-grasp and grasp poses, place poses, centring targets."""

    def __init__(self, scene: "SceneInfo", params: ArbitrationParams):
        self.scene, self.params = scene, params

    def cylinder(self, i: int) -> Optional["Cylinder"]:
        return next((c for c in self.scene.cylinders if c.index == i), None)

    def _depth(self, cyl):
        """The horizontal line of sight from the viewer to `cyl` (unit vector)."""
        depth = cyl.position - self.scene.viewer_position
        depth[2] = 0.0
        depth /= max(np.linalg.norm(depth), 1e-9)
        return depth

    def grasp_point(self, i: int) -> np.ndarray:
        """Cylinder i's grasp point: grasp_depth_m below its top on the axis."""
        cyl = self.cylinder(i)
        axis = cylinder_axis(cyl.orientation)
        axis = axis if axis[2] >= 0 else -axis
        depth = min(self.params.grasp_depth_m, cyl.half_height)
        return cyl.position + axis * (cyl.half_height - depth)

    def pick_waypoints(self, cyl: "Cylinder") -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pre-grasp point, grasp point, orientation) of cylinder `cyl`.

        The pre-grasp point is behind (toward the viewer) and above the grasp point, or straight
        above it when another cylinder stands in front.
        """
        p = self.params
        axis = cylinder_axis(cyl.orientation)
        axis = axis if axis[2] >= 0 else -axis
        top = cyl.position + axis * cyl.half_height
        grasp = top - axis * min(p.grasp_depth_m, cyl.half_height)
        depth = self._depth(cyl)
        if self._front_blocked(cyl, depth):
            pre = grasp + UP * (p.approach_up_m + p.grasp_depth_m)
        else:
            pre = grasp - depth * p.approach_back_m + UP * p.approach_up_m
        return pre, grasp, axis_quat(axis)

    def pick_pose(self, cyl: "Cylinder",
                  user_pos: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, orientation, grasp point): the pre-grasp pose sliding into the grasp pose as
        the hand nears the grasp point."""
        pre, grasp, quat = self.pick_waypoints(cyl)
        d = float(np.linalg.norm(user_pos - grasp))
        span = float(np.linalg.norm(pre - grasp))
        s = min(1.0, max(0.0, (d - 0.5 * span) / span))
        return grasp + s * (pre - grasp), quat, grasp

    def _front_blocked(self, cyl, depth):
        """Another cylinder stands in front of `cyl` (toward the viewer): approach from above."""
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

    def centre_target(self, i: int, gp: np.ndarray, user_pos: np.ndarray) -> np.ndarray:
        """The pick help's target with pick_centre_height_m > 0.

        The user's position moved onto the cylinder axis horizontally, at the user's own height
        (the descent stays the user's). Across the line of sight always (a finger landing on the
        top is a bump); along it only once the TCP is below the cylinder top +
        pick_centre_height_m: above, the operator is lining up its pre-grasp point behind the
        cylinder, and a pull onto the axis would be an error it corrects.
        """
        cyl = self.cylinder(i)
        depth = self._depth(cyl)
        err = np.array([gp[0] - user_pos[0], gp[1] - user_pos[1], 0.0])
        top = cyl.position[2] + cyl.half_height
        if user_pos[2] > top + self.params.pick_centre_height_m:
            err -= depth * float(np.dot(err, depth))
        return user_pos + err

    def place_pose(self, disk: "Disk",
                   held_offset: Optional[np.ndarray]) -> Tuple[np.ndarray, np.ndarray]:
        """The TCP pose that puts the held cylinder (centre = TCP + held_offset) on `disk`."""
        off = held_offset if held_offset is not None else np.array([0.0, 0.0, -0.04])
        cyl_hh = self.scene.cylinders[0].half_height if self.scene.cylinders else 0.1
        up = disk.half_thickness + self.params.place_release_height_m + cyl_hh
        centre = disk.position + UP * up
        return centre - off, IDENTITY.copy()

    def goal_pose(self, name: str, user_pos: np.ndarray, grasp: bool, placed: int,
                  held_offset: Optional[np.ndarray]) -> Optional[Tuple[np.ndarray, np.ndarray]]:
        """(position, orientation) of goal `name` if the grasp state allows it, else None."""
        parsed = parse_goal(name)
        if parsed is None:
            return None
        kind, i = parsed
        if kind == "pick" and not grasp:
            if i == placed:
                return None                      # just put down: the hand is leaving it
            cyl = self.cylinder(i)
            if cyl is None or abs(cylinder_axis(cyl.orientation)[2]) < math.cos(0.5):
                return None                      # toppled: nothing to align with
            pos, quat, _ = self.pick_pose(cyl, user_pos)
            return pos, quat
        if kind == "place" and grasp:
            disk = next((d for d in self.scene.disks if d.index == i), None)
            return None if disk is None else self.place_pose(disk, held_offset)
        return None


def renormalised(goals: List[Goal]) -> List[Goal]:
    """The goals' probabilities divided by their sum; those that underflow to 0 are left out.

    The probabilities are finite and > 0 (check_estimate) of any scale; a sum that overflows
    (3 x 1e308) is taken after dividing by the largest (then it is at least 1 and at most the
    number of goals)."""
    total = sum(g.probability for g in goals)
    if not math.isfinite(total):
        top = max(g.probability for g in goals)
        for g in goals:
            g.probability /= top
        total = sum(g.probability for g in goals)
    for g in goals:
        g.probability /= total
    return [g for g in goals if g.probability > 0]


def hand_fused(goals: List[Goal], geometry: GoalGeometry, user_pos: np.ndarray, uniform: bool,
               sd: float, far: float) -> List[Goal]:
    """Pick goals: P(g | gaze, hand) ~ P(g | gaze) L(hand | g), L = exp(-d^2 / 2 sd^2).

    d is the hand's horizontal distance to cylinder g's grasp point, capped at `far`
    (pick_far_m): beyond the reach of the pick help the hand says nothing and the gaze decides;
    over a cylinder (the scenes' cylinders are 21-30 cm apart) it all but names it. The caller
    applies it only while the hand is slow: a hand passing by on its primary movement is not
    aligning with the cylinder below it (Dragan & Srinivasa 2013 predict the goal from the
    motion; seed 001: gaze + hand beats gaze alone). `uniform`: no usable gaze estimate.
    """
    logs = []
    for g in goals:
        if g.kind != "pick":
            return goals
        d = min(float(np.linalg.norm((geometry.grasp_point(g.number) - user_pos)[:2])), far)
        logs.append((0.0 if uniform else math.log(g.probability)) - 0.5 * (d / sd) ** 2)
    w = np.exp(np.array(logs) - max(logs))
    w /= w.sum()
    for g, wi in zip(goals, w):
        g.probability = float(wi)
    return goals


def allowed_goals(names: Sequence[str], probabilities: Sequence[float], geometry: GoalGeometry,
                  user_pos: np.ndarray, grasp_state: bool, fuse: bool,
                  uniform: bool = False) -> List[Goal]:
    """The goals among the estimate's intents with a probability > 0 that the grasp state allows.

    grasp_state: (grasp pressed, the cylinder just put down, the held cylinder's offset). The
    probabilities are renormalised; `fuse`: times the slow hand's likelihood (hand_fused;
    pick_hand_sd_m > 0, before the grasp).
    """
    grasp, placed, held_offset = grasp_state
    goals = []
    for k, name in enumerate(names):
        pose = geometry.goal_pose(name, user_pos, grasp, placed, held_offset)
        if pose is not None and probabilities[k] > 0:
            kind, number = parse_goal(name)
            goals.append(Goal(name, kind, number, k, float(probabilities[k]), pose[0], pose[1]))
    if not goals:
        return []
    goals = renormalised(goals)
    if not fuse or not goals:
        return goals
    p = geometry.params
    return hand_fused(goals, geometry, user_pos, uniform, p.pick_hand_sd_m, p.pick_far_m)
