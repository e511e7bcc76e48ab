"""What the operator sees: a ROS-free snapshot of the screen.

The synthetic operator may only use what a participant of the paper's study saw
on the display (§3.2): the table with the cylinders and the cue disk (colours,
poses, whether drawn), the robot gripper, the fixation cross / rest indication,
and the camera it is rendered from. It never sees the trial's ground truth
(which cylinder is the target); it infers it from colours as a person does.

`Percept` is built by ``teleop_sim_node.nodes.synthetic_operator.percept_from_msgs``
from a SceneState and the gripper PoseStamped, so the live node and the fast
generator give the model the same input.
"""
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from .viewgeom import ray_table_point

# Same values as gaze_intent_msgs/SceneObject and SceneState (a test holds them together).
KIND_PICKABLE = 0
KIND_PLACE_TARGET = 1
KIND_EFFECTOR = 2
KIND_STATIC = 3
DISPLAY_REST = 0
DISPLAY_FIXATION = 1
DISPLAY_CUE = 2
DISPLAY_DONE = 3
SHAPE_CYLINDER = 0
SHAPE_BOX = 1
SHAPE_DISK = 2
SHAPE_MESH = 3


@dataclass(frozen=True)
class SeenObject:
    name: str
    kind: int
    index: int
    position: np.ndarray          # world frame, object origin (centre)
    quat: np.ndarray              # x y z w
    dimensions: np.ndarray        # SceneObject.dimensions
    shape: int
    color: Tuple[float, float, float, float]
    visible: bool

    @property
    def half_height(self):
        return 0.5 * float(self.dimensions[2])

    @property
    def radius(self):
        """Horizontal half-size: the radius of a cylinder/disk, half the larger side of a box."""
        if self.shape in (SHAPE_CYLINDER, SHAPE_DISK):
            return float(self.dimensions[0])
        return 0.5 * float(max(self.dimensions[0], self.dimensions[1]))

    def tilt(self):
        """Angle (rad) between the object's z axis and the world's up (toppled: ~pi/2)."""
        x, y, z, w = self.quat / np.linalg.norm(self.quat)
        zz = 1.0 - 2.0 * (x * x + y * y)
        return float(np.arccos(np.clip(zz, -1.0, 1.0)))


@dataclass(frozen=True)
class Percept:
    """One look at the screen at sim time `t`."""

    t: float
    display: int
    trial_id: int
    configuration: str
    viewer_position: np.ndarray
    viewer_quat: np.ndarray
    viewer_hfov: float
    rest_position: np.ndarray
    rest_quat: np.ndarray
    objects: Tuple[SeenObject, ...]
    gripper_position: Optional[np.ndarray] = None   # TCP, world frame; None until seen
    gripper_quat: Optional[np.ndarray] = None

    def pickables(self):
        return sorted((o for o in self.objects if o.kind == KIND_PICKABLE), key=lambda o: o.index)

    def place_targets(self):
        return sorted((o for o in self.objects if o.kind == KIND_PLACE_TARGET),
                      key=lambda o: o.index)

    def by_name(self, name):
        for o in self.objects:
            if o.name == name:
                return o
        return None

    def effector(self):
        for o in self.objects:
            if o.kind == KIND_EFFECTOR:
                return o
        return None

    def cue_disk(self):
        """The visible place target (the disk); None when no disk is drawn."""
        vis = [o for o in self.place_targets() if o.visible]
        return vis[0] if vis else None

    def pick_by_colour(self, disk):
        """The cylinder whose colour matches the disk's (the paper's cue, §3.2)."""
        cands = [o for o in self.pickables() if o.visible]
        if disk is None or not cands:
            return None
        c = np.asarray(disk.color[:3])
        return min(cands, key=lambda o: float(np.sum((np.asarray(o.color[:3]) - c) ** 2)))

    def table_centre(self):
        """Where the fixation cross is drawn: the point the camera looks at on the table plane."""
        return ray_table_point(self.viewer_position, self.viewer_quat)
