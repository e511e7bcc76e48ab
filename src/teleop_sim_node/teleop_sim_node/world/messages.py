"""Messages of the gripper world, built from core state without a Node.

The live node (nodes/gripper_world.py) and the fast in-process data generator
both call these, so the two paths publish exactly the same messages
(docs/CONVENTIONS.md). Imports message types only, never rclpy.

- `scene_to_msg(state, display, trial_id)` -> gaze_intent_msgs/SceneState:
  cylinders (KIND_PICKABLE, SHAPE_CYLINDER), every place position (KIND_PLACE_TARGET,
  SHAPE_DISK, `visible` only for the disk shown), the table (KIND_STATIC, SHAPE_BOX)
  and the gripper (KIND_EFFECTOR, SHAPE_MESH: 4 boxes, 48 triangles, in the TCP frame
  at the current finger opening; its pose is the TCP pose).
- `gripper_pose_to_msg(state)` -> geometry_msgs/PoseStamped of the TCP.
- `trial_event_to_msg(event)` -> gaze_intent_msgs/TrialEvent.
- `clock_to_msg(t)`, `image_to_msg(rgb, t)`, `command_from_msg(msg)`.
"""
import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from std_msgs.msg import ColorRGBA, Header

from gaze_intent_msgs.msg import SceneObject, SceneState, TrialEvent

from .sim import gripper_mesh

WORLD_FRAME = "world"


def stamp(t):
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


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


def gripper_pose_to_msg(state):
    return PoseStamped(header=header(state.time), pose=pose_msg(state.tcp_position, state.tcp_orientation))


def trial_event_to_msg(ev):
    return TrialEvent(header=header(ev.t), trial_id=int(ev.trial_id), event=int(ev.event),
                      scene_name=ev.scene_name, configuration=ev.configuration,
                      pick_target=int(ev.pick_target), place_target=int(ev.place_target),
                      intention=ev.intention, grasp_attempts=int(ev.grasp_attempts), success=bool(ev.success),
                      failure_reason=int(ev.failure_reason), failure_detail=ev.failure_detail,
                      seed=int(ev.seed) & 0xFFFFFFFFFFFFFFFF)


def clock_to_msg(t):
    from rosgraph_msgs.msg import Clock
    return Clock(clock=stamp(t))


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
