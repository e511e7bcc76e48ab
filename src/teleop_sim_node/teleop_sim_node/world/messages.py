"""Messages of the gripper world, built from its state without a Node.

The live node (nodes/gripper_world.py) and the in-process data generator both call
these, so the two paths publish exactly the same messages (docs/CONVENTIONS.md).
Every message is built with gaze_intent_nodes.messages's constructors. Imports message
types only, never rclpy.

- `SceneMsgBuilder()(state, display, trial_id, t)` -> gaze_intent_msgs/SceneState:
  cylinders (KIND_PICKABLE, SHAPE_CYLINDER), every place position (KIND_PLACE_TARGET,
  SHAPE_DISK, `visible` only for the disk shown), the table (KIND_STATIC, SHAPE_BOX)
  and the gripper (KIND_EFFECTOR, SHAPE_MESH: 4 boxes, 48 triangles, in the TCP frame
  at the current finger opening; its pose is the TCP pose). For a stream of states:
  sub-messages whose inputs are bit for bit those of the previous call (the table, the
  place targets, resting cylinders, constant poses) are the previous message's objects
  again. Messages it returns share those objects, so they must not be modified
  (nothing in the graph modifies a received message).
- `scene_to_msg(state, display, trial_id, t)`: the same message from a new builder
  (one state, nothing shared with other messages).
- `gripper_pose_to_msg(state)` -> geometry_msgs/PoseStamped of the TCP.
- `trial_event_to_msg(event)` -> gaze_intent_msgs/TrialEvent.
- `clock_to_msg(t)`, `command_from_msg(msg)`.
- `view_image_msg(jpeg, t)` -> sensor_msgs/CompressedImage, `view_info_msg(camera, t)` ->
  sensor_msgs/CameraInfo: the operator's view (world.view).
"""
import array

import numpy as np
from sensor_msgs.msg import CameraInfo, CompressedImage, RegionOfInterest
from std_msgs.msg import ColorRGBA

from gaze_intent_msgs.msg import SceneObject, SceneState, TrialEvent
from gaze_intent_nodes.messages.build import constructor
from gaze_intent_nodes.messages.std import clock, header, pose, pose_stamped

from .sim import _BOX_CORNERS, finger_half_opening, gripper_boxes, gripper_mesh

WORLD_FRAME = "world"
_UPRIGHT = (0.0, 0.0, 0.0, 1.0)

_color_msg = constructor(ColorRGBA)
_object_msg = constructor(SceneObject)
_scene_msg = constructor(SceneState)
_trial_event = constructor(TrialEvent)
_compressed_image = constructor(CompressedImage)
_camera_info = constructor(CameraInfo)
_roi = constructor(RegionOfInterest)


def _color(rgba):
    r, g, b, a = (float(v) for v in rgba)
    return _color_msg(r=r, g=g, b=b, a=a)


def _object(name, kind, index, pose_, shape, dimensions, color, visible, verts=(), tris=()):
    # the builder's own arrays (never modified, like every message the generator hands over) are
    # shared, not copied: an unchanged gripper mesh is then the very same array in consecutive
    # messages, which the eye tracker need not compare (messages.scene.objects_from_scene_msg)
    return _object_msg(name=name, kind=kind, index=index, pose=pose_, shape=shape,
                       dimensions=dimensions,
                       color=color, visible=visible, mesh_vertices=verts, mesh_triangles=tris)


_FIXED_BOXES = None


def _gripper_vertices(opening):
    """gripper_mesh(opening)[0], (N, 3) float64: the fixed boxes once, the fingers' vertices with
    gripper_mesh's arithmetic."""
    global _FIXED_BOXES
    boxes = gripper_boxes(opening)
    if _FIXED_BOXES is None or _FIXED_BOXES[0] != boxes[:2]:
        fixed = np.vstack([_BOX_CORNERS * np.asarray(size) + np.asarray(centre)
                           for _, centre, size in boxes[:2]])
        _FIXED_BOXES = (boxes[:2], fixed)
    return np.vstack([_FIXED_BOXES[1]] + [_BOX_CORNERS * np.asarray(size) + np.asarray(centre)
                                          for _, centre, size in boxes[2:]])


class SceneMsgBuilder:
    """SceneState messages for a stream of world states, reusing what did not change (module
    docstring)."""

    def __init__(self):
        self._scene = None
        self._objs = {}                # slot -> (inputs, SceneObject)
        self._mesh = (None, None)      # (clamped half opening, array('d') of the vertices)

    def _reuse(self, slot, key, make):
        old = self._objs.get(slot)
        if old is not None and old[0] == key:
            return old[1]
        m = make()
        self._objs[slot] = (key, m)
        return m

    def _set_scene(self, sc):
        self._scene, self._objs = sc, {}
        self._viewer = pose(sc.viewer_position, sc.viewer_orientation)
        self._rest = pose(sc.rest_position, sc.rest_orientation)
        self._centers = [sc.place_center(j) for j in range(sc.n_place)]
        sx, sy, sz = sc.table_size
        self._table = _object("table", SceneObject.KIND_STATIC, 0,
                              pose((0.0, 0.0, -sz / 2.0), _UPRIGHT),
                              SceneObject.SHAPE_BOX, [float(sx), float(sy), float(sz)],
                              _color((0.75, 0.68, 0.55, 1.0)), True)
        self._grip_color = _color((0.45, 0.45, 0.5, 1.0))
        _, tris = gripper_mesh(0.0)
        self._tris = array.array("I", [int(k) for k in tris.ravel()])

    def _gripper_vertices(self, opening):
        h = finger_half_opening(opening)                     # what gripper_boxes makes of it
        if self._mesh[0] != h:
            self._mesh = (h, array.array("d", _gripper_vertices(opening).tobytes()))
        return self._mesh[1]

    def __call__(self, state, display, trial_id, t=None):
        sc = state.scene
        if sc is not self._scene:
            self._set_scene(sc)
        objects = []
        r, h = sc.cylinder_radius, sc.cylinder_height
        for i, (pos, orn) in enumerate(zip(state.cylinder_positions, state.cylinder_orientations)):
            c = state.colors[i]
            objects.append(self._reuse(
                ("c", i), (pos.tobytes(), orn.tobytes(), np.asarray(c, float).tobytes(), r, h),
                lambda: _object("cylinder_%d" % i, SceneObject.KIND_PICKABLE, i, pose(pos, orn),
                                SceneObject.SHAPE_CYLINDER, [r, r, h], _color(c), True)))
        for j in range(sc.n_place):
            shown = j == state.place_visible
            rgba = state.disk_color if shown else (1.0, 1.0, 1.0, 0.0)
            objects.append(self._reuse(
                ("p", j), (shown, np.asarray(rgba, float).tobytes()),
                lambda: _object("place_%d" % j, SceneObject.KIND_PLACE_TARGET, j,
                                pose(self._centers[j], _UPRIGHT), SceneObject.SHAPE_DISK,
                                [sc.disk_radius, sc.disk_radius, sc.disk_thickness], _color(rgba),
                                shown)))
        objects.append(self._table)
        tp, tq, op = state.tcp_position, state.tcp_orientation, state.finger_opening
        objects.append(self._reuse(
            "g", (tp.tobytes(), tq.tobytes(), float(op)),
            lambda: _object("gripper", SceneObject.KIND_EFFECTOR, 0, pose(tp, tq),
                            SceneObject.SHAPE_MESH,
                            [0.0, 0.0, 0.0], self._grip_color, True, self._gripper_vertices(op),
                            self._tris)))
        return _scene_msg(header=header(state.time if t is None else t, WORLD_FRAME),
                          trial_id=int(trial_id),
                          scene_name=sc.name, configuration=sc.configuration, display=int(display),
                          viewer_pose=self._viewer, viewer_hfov=float(sc.viewer_hfov),
                          rest_pose=self._rest,
                          objects=objects)


def scene_to_msg(state, display, trial_id, t=None):
    """`SceneState` of a WorldState; stamped with the state's sim time unless t is given."""
    return SceneMsgBuilder()(state, display, trial_id, t)


def gripper_pose_to_msg(state):
    """`PoseStamped` of the TCP at the state's time."""
    return pose_stamped(state.time, WORLD_FRAME, state.tcp_position, state.tcp_orientation)


def trial_event_to_msg(ev):
    return _trial_event(header=header(ev.t, WORLD_FRAME), trial_id=int(ev.trial_id),
                        event=int(ev.event),
                        scene_name=ev.scene_name, configuration=ev.configuration,
                        pick_target=int(ev.pick_target), place_target=int(ev.place_target),
                        intention=ev.intention, grasp_attempts=int(ev.grasp_attempts),
                        success=bool(ev.success),
                        failure_reason=int(ev.failure_reason), failure_detail=ev.failure_detail,
                        seed=int(ev.seed) & 0xFFFFFFFFFFFFFFFF)


def clock_to_msg(t):
    return clock(t)


def view_image_msg(jpeg, t, frame="viewer_optical"):
    """sensor_msgs/CompressedImage of the operator's view (world.view.OperatorView.frame's
    JPEG)."""
    return _compressed_image(header=header(t, frame), format="jpeg", data=array.array("B", jpeg))


def view_info_msg(camera, t, frame="viewer_optical"):
    """sensor_msgs/CameraInfo of a world.view.ViewCamera (no distortion, the ROS pixel-centre
    convention)."""
    k, p = camera.intrinsics()
    return _camera_info(header=header(t, frame), height=camera.height, width=camera.width,
                        distortion_model="plumb_bob", d=[0.0] * 5, k=k,
                        r=(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), p=p, binning_x=0,
                        binning_y=0, roi=_roi(x_offset=0, y_offset=0, height=0, width=0,
                                              do_rectify=False))


def command_from_msg(msg):
    """(position, orientation xyzw, grasp) of a gaze_intent_msgs/GripperCommand."""
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w]), bool(msg.grasp)
