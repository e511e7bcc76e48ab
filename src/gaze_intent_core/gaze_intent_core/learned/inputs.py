"""The LSTM heat map's inputs, one row per gaze sample (seed 001 §2.3), ROS-free.

Per step: the gaze point on the table (the gaze ray's intersection with the
table top z = 0) and the ray's point at the pickables' mid-height
(GAZE_MID_Z), whether that gaze sample was valid, the controller's velocity in
the table plane, the trigger (grasp) state and the gripper position.

Why two gaze points. The operator looks at a cylinder's body, 5-20 cm above
the table, and a ray that meets it there reaches the table plane some 20 cm
further on (the viewer sits 0.75 m high, 1.1 m in front of the table's
centre): on the table plane alone the gaze on the middle cylinder of the
lined-up row lands at the foot of the rear one (median 0.23 m from the pick
target's axis in the last third of the pick phases, 0.08 m at mid-height).
A place disk lies on the table, where the z = 0 point is right (0.06 m). The
two points together are the gaze ray in the table frame, so the network need
not know which the operator is looking at.

`InputState` builds the rows from the messages as they come, and the same
class serves the offline extraction from bags
(gaze_intent_experiments.intent.heatmap_data) and the node
(`learned.heatmap_estimator.LstmEstimator`), so training and live inference
see one feature definition.

Step and history. The eye tracker delivers 100 Hz and every estimate is made
at an AoI (= gaze) sample, so the step is one gaze sample (10 ms). The
thesis' 15 steps at 60 Hz span 0.25 s, which it chose to ride over blinks
and brief glances; HISTORY = 25 steps keeps that span at 100 Hz rather than
the step count (15 steps would be 0.15 s, shorter than a blink of the
generator's operator). Decimating to 60 Hz instead would alias the
saccades; the LSTM's cost at 25 steps is far below the 1 ms budget.

Feature scaling: positions are divided by the table's half extents (so the
table is [-1, 1]^2), velocities are in m/s (the operator's hand moves below
about 1 m/s), the gripper height is in metres; all are of order one, which is
what the LSTM's gates want without a fitted normaliser.
"""
from collections import deque
from typing import Any, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from ..geometry import quat_to_matrix
# GRASP_LAG_S: the grasp state of a step at t is the trigger at t - lag, as the GHMMs'
from ..intent.features import GRASP_LAG_S, KIND_PICKABLE, KIND_PLACE_TARGET

# The table top of every scene file (config/scenes/*.yaml: size [1.0, 1.3]) centred at the world
# origin; the heat map's grid spans it. A model file records the extent it was trained on.
TABLE_HALF_X = 0.5
TABLE_HALF_Y = 0.65
GRID = 28
HISTORY = 25
# the controller's velocity: position difference over this span (90 Hz pose)
VELOCITY_SPAN_S = 0.05
POSE_KEEP_S = 0.5           # controller positions kept for the velocity

# the gaze ray's second point: the pickables' mid-height (config/scenes: 20 cm high cylinders)
GAZE_MID_Z = 0.10

FEATURES = ("gaze_x", "gaze_y", "gaze_valid", "hand_vx", "hand_vy", "grasp",
            "gripper_x", "gripper_y", "gripper_z", "gaze_mx", "gaze_my")
GAZE_FEATURES = (0, 1, 2, 9, 10)
HAND_FEATURES = (3, 4, 5, 6, 7, 8)
INPUT_SETS = {"hand": HAND_FEATURES, "gaze": GAZE_FEATURES, "both": GAZE_FEATURES + HAND_FEATURES}


def gaze_on_table(direction: ArrayLike, viewer_position: ArrayLike, viewer_quat: ArrayLike,
                  z: float = 0.0) -> Optional[Tuple[float, float]]:
    """The gaze ray (unit `direction` in the viewer frame) hits the plane at height `z` (default
    the table top) at (x, y); None if it points level or up, or the direction is zero / not finite
    (an invalid sample)."""
    d = np.asarray(direction, dtype=float)
    if not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-9:
        return None
    w = quat_to_matrix(viewer_quat) @ d
    o = np.asarray(viewer_position, dtype=float)
    if w[2] > -1e-6:
        return None
    s = (z - o[2]) / w[2]
    return float(o[0] + s * w[0]), float(o[1] + s * w[1])


def gaze_points(direction: ArrayLike, viewer_position: ArrayLike,
                viewer_quat: ArrayLike) -> Optional[Tuple[float, float, float, float]]:
    """(x, y, mx, my): the gaze ray's points on the table and at GAZE_MID_Z (the module
    docstring), or None for an invalid sample."""
    low = gaze_on_table(direction, viewer_position, viewer_quat)
    if low is None:
        return None
    return low + gaze_on_table(direction, viewer_position, viewer_quat, GAZE_MID_Z)


def cell_centres() -> np.ndarray:
    """(GRID, GRID, 2) world (x, y) of the heat map's cell centres: row 0 is the table's rear (+x,
    top
    of the operator's screen), column 0 its left (+y)."""
    r = (np.arange(GRID) + 0.5) / GRID
    xs = TABLE_HALF_X - 2 * TABLE_HALF_X * r
    ys = TABLE_HALF_Y - 2 * TABLE_HALF_Y * r
    return np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)


def cell_size() -> Tuple[float, float]:
    """(dx, dy) of one cell in metres."""
    return 2 * TABLE_HALF_X / GRID, 2 * TABLE_HALF_Y / GRID


def to_cells(xy: ArrayLike) -> np.ndarray:
    """World (x, y) -> fractional (row, col) grid coordinates (cell centres at k + 0.5)."""
    xy = np.asarray(xy, dtype=float)
    dx, dy = cell_size()
    return np.stack([(TABLE_HALF_X - xy[..., 0]) / dx, (TABLE_HALF_Y - xy[..., 1]) / dy], axis=-1)


class InputState:
    """The latest inputs, and one feature row per step (`row(t)`); `history` keeps the last
    HISTORY.

    Inputs come with their stamps in any order across streams; each stream's own
    stamps should increase (an older one than the last is ignored). The grasp
    state at t is the latest trigger state stamped at or before t - GRASP_LAG_S.
    """

    def __init__(self, history: int = HISTORY):
        self.history = deque(maxlen=int(history))
        # last valid gaze points (x, y, mx, my), scaled; held through invalid samples
        self._gaze = (0.0, 0.0, 0.0, 0.0)
        self._gaze_t = -np.inf
        self._gaze_valid = 0.0
        self._poses = deque()          # (t, x, y) of the controller
        self._joy = deque()            # (t, pressed) not yet older than the query
        self._grasp = 0.0
        self._gripper = np.zeros(3)
        self._gripper_t = -np.inf

    def reset(self) -> None:
        self.__init__(self.history.maxlen)

    def on_gaze(self, t: float, points: Optional[Sequence[float]]) -> None:
        """A gaze sample: its (x, y, mx, my) in metres (`gaze_points`), or None when invalid / off
        the table plane."""
        if t < self._gaze_t:
            return
        self._gaze_t = t
        if points is None:
            self._gaze_valid = 0.0
            return
        half = (TABLE_HALF_X, TABLE_HALF_Y) * 2
        self._gaze = tuple(float(np.clip(v / h, -3, 3)) for v, h in zip(points, half))
        self._gaze_valid = 1.0

    def on_hand(self, t: float, position: Sequence[float]) -> None:
        if self._poses and t <= self._poses[-1][0]:
            return
        self._poses.append((float(t), float(position[0]), float(position[1])))
        while len(self._poses) > 2 and self._poses[1][0] < t - POSE_KEEP_S:
            self._poses.popleft()

    def on_gripper(self, t: float, position: Sequence[float]) -> None:
        if t < self._gripper_t:
            return
        self._gripper_t = t
        self._gripper = np.asarray(position[:3], dtype=float)

    def on_joy(self, t: float, pressed: bool) -> None:
        if self._joy and t < self._joy[-1][0]:
            return
        self._joy.append((float(t), 1.0 if pressed else 0.0))

    def _grasp_at(self, t):
        while self._joy and self._joy[0][0] <= t:
            self._grasp = self._joy.popleft()[1]
        return self._grasp

    def _velocity(self):
        if len(self._poses) < 2:
            return 0.0, 0.0
        t1, x1, y1 = self._poses[-1]
        k = len(self._poses) - 2
        while k > 0 and self._poses[k][0] > t1 - VELOCITY_SPAN_S:
            k -= 1
        t0, x0, y0 = self._poses[k]
        dt = t1 - t0
        return ((x1 - x0) / dt, (y1 - y0) / dt) if dt > 1e-6 else (0.0, 0.0)

    def row(self, t: float) -> np.ndarray:
        """The feature row of the step stamped t (FEATURES order), appended to `history`."""
        vx, vy = self._velocity()
        g = self._gripper
        gx, gy, mx, my = self._gaze
        r = np.array([gx, gy, self._gaze_valid, vx, vy, self._grasp_at(t - GRASP_LAG_S),
                      g[0] / TABLE_HALF_X, g[1] / TABLE_HALF_Y, g[2], mx, my], dtype=np.float32)
        self.history.append(r)
        return r

    def window(self) -> np.ndarray:
        """(HISTORY, n_features) float32: the last rows, the first repeated before HISTORY steps
        exist."""
        rows = list(self.history)
        if not rows:
            return np.zeros((self.history.maxlen, len(FEATURES)), dtype=np.float32)
        pad = [rows[0]] * (self.history.maxlen - len(rows))
        return np.stack(pad + rows)


class SceneSnapshot:
    """What the heat map needs of a SceneState: viewer pose and candidates (duck-typed message)."""

    def __init__(self, msg: Any):
        p, q = msg.viewer_pose.position, msg.viewer_pose.orientation
        self.viewer_position = (p.x, p.y, p.z)
        self.viewer_quat = (q.x, q.y, q.z, q.w)
        pick, place = {}, {}
        for o in msg.objects:
            if o.kind in (KIND_PICKABLE, KIND_PLACE_TARGET):
                d = pick if o.kind == KIND_PICKABLE else place
                d[int(o.index)] = [float(o.pose.position.x), float(o.pose.position.y),
                                   float(o.dimensions[0])]
        self.pick = [pick[i] for i in sorted(pick)]
        self.place = [place[i] for i in sorted(place)]
        self.trial_id = int(msg.trial_id)
        self.display = int(msg.display)
        self.scene_name = str(msg.scene_name)
