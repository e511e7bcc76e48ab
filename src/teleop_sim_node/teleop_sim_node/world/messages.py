"""Messages of the gripper world, built from core state without a Node.

The live node (nodes/gripper_world.py) and the fast in-process data generator
both call these, so the two paths publish exactly the same messages
(docs/CONVENTIONS.md). Imports message types only, never rclpy.

- `scene_to_msg(state, display, trial_id)` -> gaze_intent_msgs/SceneState:
  cylinders (KIND_PICKABLE, SHAPE_CYLINDER), every place position (KIND_PLACE_TARGET,
  SHAPE_DISK, `visible` only for the disk shown), the table (KIND_STATIC, SHAPE_BOX)
  and the gripper (KIND_EFFECTOR, SHAPE_MESH: 4 boxes, 48 triangles, in the TCP frame
  at the current finger opening; its pose is the TCP pose).
- `SceneMsgBuilder()(state, display, trial_id, t)`: the same message as scene_to_msg,
  built faster for a stream of states (the fast generator): sub-messages whose
  inputs are bit for bit those of the previous call (the table, the place targets,
  resting cylinders, constant poses) are the previous message's objects again, the
  others are made without the generated constructors' redundant default
  sub-messages. Messages it returns share those objects, so they must not be
  modified (nothing in the graph modifies a received message).
  tests/test_datagen_fast.py holds it equal to scene_to_msg.
- `gripper_pose_to_msg(state)` -> geometry_msgs/PoseStamped of the TCP.
- `trial_event_to_msg(event)` -> gaze_intent_msgs/TrialEvent.
- `clock_to_msg(t)`, `image_to_msg(rgb, t)`, `command_from_msg(msg)`.
"""
import array

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from rosgraph_msgs.msg import Clock
from std_msgs.msg import ColorRGBA, Header

from gaze_intent_msgs.msg import SceneObject, SceneState, TrialEvent
from gaze_intent_nodes.common import fast_stamp, fields_settable, header_msg, new_msg, sec_to_stamp
from gaze_intent_nodes.common import pose_msg as fast_pose   # pose_msg below, without the constructors

from .sim import _BOX_CORNERS, finger_half_opening, gripper_boxes, gripper_mesh

WORLD_FRAME = "world"


def stamp(t):
    return sec_to_stamp(t)


def header(t, frame=WORLD_FRAME):
    return Header(stamp=stamp(t), frame_id=frame)


def pose_msg(position, orientation):
    x, y, z = (float(v) for v in position)
    qx, qy, qz, qw = (float(v) for v in orientation)
    return Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


def _color(rgba):
    r, g, b, a = (float(v) for v in rgba)
    return ColorRGBA(r=r, g=g, b=b, a=a)


_UPRIGHT = (0.0, 0.0, 0.0, 1.0)


def scene_to_msg(state, display, trial_id, t=None):
    """SceneState of a WorldState; stamped with the state's sim time unless t is given."""
    sc = state.scene
    objects = []
    r, h = sc.cylinder_radius, sc.cylinder_height
    for i, (pos, orn) in enumerate(zip(state.cylinder_positions, state.cylinder_orientations)):
        objects.append(SceneObject(name="cylinder_%d" % i, kind=SceneObject.KIND_PICKABLE, index=i,
                                   pose=pose_msg(pos, orn), shape=SceneObject.SHAPE_CYLINDER,
                                   dimensions=[r, r, h], color=_color(state.colors[i]), visible=True))
    for j in range(sc.n_place):
        shown = j == state.place_visible
        rgba = state.disk_color if shown else (1.0, 1.0, 1.0, 0.0)
        objects.append(SceneObject(name="place_%d" % j, kind=SceneObject.KIND_PLACE_TARGET, index=j,
                                   pose=pose_msg(sc.place_center(j), _UPRIGHT), shape=SceneObject.SHAPE_DISK,
                                   dimensions=[sc.disk_radius, sc.disk_radius, sc.disk_thickness],
                                   color=_color(rgba), visible=shown))
    sx, sy, sz = sc.table_size
    objects.append(SceneObject(name="table", kind=SceneObject.KIND_STATIC, index=0,
                               pose=pose_msg((0.0, 0.0, -sz / 2.0), _UPRIGHT), shape=SceneObject.SHAPE_BOX,
                               dimensions=[float(sx), float(sy), float(sz)],
                               color=_color((0.75, 0.68, 0.55, 1.0)), visible=True))
    verts, tris = gripper_mesh(state.finger_opening)
    objects.append(SceneObject(name="gripper", kind=SceneObject.KIND_EFFECTOR, index=0,
                               pose=pose_msg(state.tcp_position, state.tcp_orientation),
                               shape=SceneObject.SHAPE_MESH, dimensions=[0.0, 0.0, 0.0],
                               color=_color((0.45, 0.45, 0.5, 1.0)), visible=True,
                               mesh_vertices=verts.ravel().tolist(),
                               mesh_triangles=[int(k) for k in tris.ravel()]))
    return SceneState(header=header(state.time if t is None else t), trial_id=int(trial_id),
                      scene_name=sc.name, configuration=sc.configuration, display=int(display),
                      viewer_pose=pose_msg(sc.viewer_position, sc.viewer_orientation),
                      viewer_hfov=float(sc.viewer_hfov),
                      rest_pose=pose_msg(sc.rest_position, sc.rest_orientation), objects=objects)


# ---- fast construction ----------------------------------------------------------
# nodes.common.new_msg: the fields set the way the generated setters store them (with
# field checks off, the default), without the generated constructors' defaults and imports.

_FAST = fields_settable(Time, Header, Point, Quaternion, Pose, PoseStamped, ColorRGBA, SceneObject, SceneState)
_CLOCK_FAST = fields_settable(Clock)
_new = new_msg


def fast_header(t, frame=WORLD_FRAME):
    """header(t, frame), without the constructors where they can be skipped (nodes.common.header_msg)."""
    return header_msg(t, frame)


def _fast_color(rgba):
    if not _FAST:
        return _color(rgba)
    r, g, b, a = (float(v) for v in rgba)
    m = _new(ColorRGBA)
    m._r, m._g, m._b, m._a = r, g, b, a
    return m


def _fast_object(name, kind, index, pose, shape, dimensions, color, visible, verts=None, tris=None):
    if not _FAST:
        return SceneObject(name=name, kind=kind, index=index, pose=pose, shape=shape, dimensions=dimensions,
                           color=color, visible=visible, mesh_vertices=verts if verts is not None else [],
                           mesh_triangles=tris if tris is not None else [])
    m = _new(SceneObject)
    m._name, m._kind, m._index, m._pose, m._shape = name, kind, index, pose, shape
    m._dimensions = np.array(dimensions, dtype=np.float64)
    m._color, m._visible = color, visible
    # the builder's own arrays (never modified, like every message the generator hands over) are
    # shared, not copied as the setter would: an unchanged gripper mesh is then the very same array
    # in consecutive messages, which the eye tracker needs not compare (objects_from_scene_msg)
    m._mesh_vertices = verts if type(verts) is array.array and verts.typecode == "d" else array.array(
        "d", verts if verts is not None else [])
    m._mesh_triangles = tris if type(tris) is array.array and tris.typecode == "I" else array.array(
        "I", tris if tris is not None else [])
    return m


_FIXED_BOXES = None


def _gripper_vertices(opening):
    """gripper_mesh(opening)[0], (N, 3) float64: the fixed boxes once, the fingers' vertices with
    gripper_mesh's arithmetic."""
    global _FIXED_BOXES
    boxes = gripper_boxes(opening)
    if _FIXED_BOXES is None or _FIXED_BOXES[0] != boxes[:2]:
        fixed = np.vstack([_BOX_CORNERS * np.asarray(size) + np.asarray(centre) for _, centre, size in boxes[:2]])
        _FIXED_BOXES = (boxes[:2], fixed)
    return np.vstack([_FIXED_BOXES[1]] + [_BOX_CORNERS * np.asarray(size) + np.asarray(centre)
                                          for _, centre, size in boxes[2:]])


class SceneMsgBuilder:
    """scene_to_msg for a stream of world states, reusing what did not change (module docstring)."""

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
        self._viewer = fast_pose(sc.viewer_position, sc.viewer_orientation)
        self._rest = fast_pose(sc.rest_position, sc.rest_orientation)
        self._centers = [sc.place_center(j) for j in range(sc.n_place)]
        sx, sy, sz = sc.table_size
        self._table = _fast_object("table", SceneObject.KIND_STATIC, 0, fast_pose((0.0, 0.0, -sz / 2.0), _UPRIGHT),
                                   SceneObject.SHAPE_BOX, [float(sx), float(sy), float(sz)],
                                   _fast_color((0.75, 0.68, 0.55, 1.0)), True)
        self._grip_color = _fast_color((0.45, 0.45, 0.5, 1.0))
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
                lambda: _fast_object("cylinder_%d" % i, SceneObject.KIND_PICKABLE, i, fast_pose(pos, orn),
                                     SceneObject.SHAPE_CYLINDER, [r, r, h], _fast_color(c), True)))
        for j in range(sc.n_place):
            shown = j == state.place_visible
            rgba = state.disk_color if shown else (1.0, 1.0, 1.0, 0.0)
            objects.append(self._reuse(
                ("p", j), (shown, np.asarray(rgba, float).tobytes()),
                lambda: _fast_object("place_%d" % j, SceneObject.KIND_PLACE_TARGET, j,
                                     fast_pose(self._centers[j], _UPRIGHT), SceneObject.SHAPE_DISK,
                                     [sc.disk_radius, sc.disk_radius, sc.disk_thickness], _fast_color(rgba), shown)))
        objects.append(self._table)
        tp, tq, op = state.tcp_position, state.tcp_orientation, state.finger_opening
        objects.append(self._reuse(
            "g", (tp.tobytes(), tq.tobytes(), float(op)),
            lambda: _fast_object("gripper", SceneObject.KIND_EFFECTOR, 0, fast_pose(tp, tq), SceneObject.SHAPE_MESH,
                                 [0.0, 0.0, 0.0], self._grip_color, True, self._gripper_vertices(op), self._tris)))
        if not _FAST:
            return SceneState(header=header(state.time if t is None else t), trial_id=int(trial_id),
                              scene_name=sc.name, configuration=sc.configuration, display=int(display),
                              viewer_pose=self._viewer, viewer_hfov=float(sc.viewer_hfov), rest_pose=self._rest,
                              objects=objects)
        m = _new(SceneState)
        m._header = fast_header(state.time if t is None else t)
        m._trial_id, m._scene_name, m._configuration = int(trial_id), sc.name, sc.configuration
        m._display, m._viewer_pose, m._viewer_hfov = int(display), self._viewer, float(sc.viewer_hfov)
        m._rest_pose, m._objects = self._rest, objects
        return m


def gripper_pose_to_msg(state):
    if not _FAST:
        return PoseStamped(header=header(state.time), pose=pose_msg(state.tcp_position, state.tcp_orientation))
    m = _new(PoseStamped)
    m._header, m._pose = fast_header(state.time), fast_pose(state.tcp_position, state.tcp_orientation)
    return m


def trial_event_to_msg(ev):
    return TrialEvent(header=header(ev.t), trial_id=int(ev.trial_id), event=int(ev.event),
                      scene_name=ev.scene_name, configuration=ev.configuration,
                      pick_target=int(ev.pick_target), place_target=int(ev.place_target),
                      intention=ev.intention, grasp_attempts=int(ev.grasp_attempts), success=bool(ev.success),
                      failure_reason=int(ev.failure_reason), failure_detail=ev.failure_detail,
                      seed=int(ev.seed) & 0xFFFFFFFFFFFFFFFF)


def clock_to_msg(t):
    if not _FAST or not _CLOCK_FAST:
        return Clock(clock=stamp(t))
    m = _new(Clock)
    m._clock = fast_stamp(t)
    return m


def image_to_msg(rgb, t, frame="viewer"):
    from sensor_msgs.msg import Image
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    h, w = rgb.shape[:2]
    return Image(header=header(t, frame), height=h, width=w, encoding="rgb8", is_bigendian=0, step=3 * w,
                 data=rgb.tobytes())


def command_from_msg(msg):
    """(position, orientation xyzw, grasp) of a gaze_intent_msgs/GripperCommand."""
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w]), bool(msg.grasp)
