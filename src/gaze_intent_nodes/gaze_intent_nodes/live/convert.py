"""Our message fields -> Foxglove schema objects and JSON records, without ROS.

Every function reads messages by attribute only (scene.objects[i].pose.position.x,
...), so it takes the rclpy messages of the live graph and the rosbags messages
of a bag alike (the operator video, tools.render_video, draws from the same
geometry). Frames and units as in docs/CONVENTIONS.md: everything is drawn in
the `world` frame, metres.

- scene_update(scene, gripper_pose): the table, cylinders, disks, the gripper
  (posed by /world/gripper/pose, fresher than the scene's effector) and the
  operator's viewpoint, one SceneEntity per object (id = SceneObject.name).
- gaze_hit(scene, direction): where the gaze ray from the viewer first meets a
  visible object (Moller-Trumbore on the AoI analysis's own meshes), or None.
- gaze_update(scene, gaze, gripper_pose): the gaze ray and its hit point.
- aoi_record / intent_record / arbitration_record: plain dicts for the JSON
  channels the Plot and Raw Messages panels read (likelihood per AoI,
  probability per intention, alpha and the assisted goal).
"""
import math

import numpy as np
from foxglove.messages import (ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive,
                               LinePrimitive,
                               LinePrimitiveLineType, Point3, Pose, Quaternion, SceneEntity,
                               SceneUpdate,
                               SpherePrimitive, TextPrimitive, Timestamp, TriangleListPrimitive,
                               Vector3)

from gaze_intent_core.aoi.mesh import object_mesh
from gaze_intent_core.aoi.scene import ObjectDesc
from gaze_intent_core.geometry import quat_to_matrix

FRAME = "world"
KIND_EFFECTOR = 2                       # SceneObject.KIND_EFFECTOR
SHAPE_CYLINDER, SHAPE_BOX, SHAPE_DISK, SHAPE_MESH = 0, 1, 2, 3
RAY_MISS_M = 3.0                        # how long the gaze ray is drawn when it meets nothing
GAZE_COLOR = Color(r=1.0, g=0.1, b=0.1, a=1.0)
VIEWER_COLOR = Color(r=0.2, g=0.4, b=1.0, a=1.0)


def timestamp(stamp):
    return Timestamp(sec=int(stamp.sec), nsec=int(stamp.nanosec))


def stamp_ns(stamp):
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _xyz(p):
    return (float(p.x), float(p.y), float(p.z))


def _xyzw(q):
    return (float(q.x), float(q.y), float(q.z), float(q.w))


def fox_pose(position, quat):
    x, y, z = position
    qx, qy, qz, qw = quat
    return Pose(position=Vector3(x=float(x), y=float(y), z=float(z)),
                orientation=Quaternion(x=float(qx), y=float(qy), z=float(qz), w=float(qw)))


def object_pose(obj, gripper_pose=None):
    """(position, quat) of a SceneObject; the effector takes `gripper_pose` (a Pose) if given."""
    p = gripper_pose if (gripper_pose is not None and int(obj.kind) == KIND_EFFECTOR) else obj.pose
    return _xyz(p.position), _xyzw(p.orientation)


def object_shape(obj, gripper_pose=None):
    """The plain drawing of a SceneObject: {"id", "primitive" (cylinder | cube | triangles),
    "position",
    "quat", "size" (bounding box, m), "rgba"}; the effector at `gripper_pose` (a Pose) if given."""
    pos, quat = object_pose(obj, gripper_pose)
    d = [float(v) for v in obj.dimensions]
    shape = int(obj.shape)
    c = obj.color
    rgba = (float(c.r), float(c.g), float(c.b), float(c.a) * (1.0 if obj.visible else 0.25))
    out = {"id": str(obj.name), "position": pos, "quat": quat, "rgba": rgba}
    if shape in (SHAPE_CYLINDER, SHAPE_DISK):
        out.update(primitive="cylinder", size=(2 * d[0], 2 * d[1], d[2]))
    elif shape == SHAPE_BOX:
        out.update(primitive="cube", size=tuple(d))
    else:
        out.update(primitive="triangles", size=tuple(d),
                   points=np.asarray(obj.mesh_vertices, float).reshape(-1, 3).tolist(),
                   indices=[int(i) for i in obj.mesh_triangles])
    return out


def object_entity(obj, stamp, gripper_pose=None):
    """One SceneEntity for a SceneObject (object_shape as a Foxglove primitive)."""
    s = object_shape(obj, gripper_pose)
    pose = fox_pose(s["position"], s["quat"])
    color = Color(r=s["rgba"][0], g=s["rgba"][1], b=s["rgba"][2], a=s["rgba"][3])
    size = Vector3(x=s["size"][0], y=s["size"][1], z=s["size"][2])
    kw = {}
    if s["primitive"] == "cylinder":
        kw["cylinders"] = [CylinderPrimitive(pose=pose, size=size, bottom_scale=1.0, top_scale=1.0,
                                             color=color)]
    elif s["primitive"] == "cube":
        kw["cubes"] = [CubePrimitive(pose=pose, size=size, color=color)]
    else:
        kw["triangles"] = [TriangleListPrimitive(pose=pose, points=[Point3(x=a, y=b, z=c)
                                                                    for a, b, c in s["points"]],
                                                 color=color, indices=s["indices"])]
    return SceneEntity(timestamp=timestamp(stamp), frame_id=FRAME, id=s["id"], frame_locked=False,
                       **kw)


def viewer_entity(scene):
    """The operator's viewpoint: an arrow along the viewer's +x (its line of sight)."""
    pose = fox_pose(_xyz(scene.viewer_pose.position), _xyzw(scene.viewer_pose.orientation))
    return SceneEntity(timestamp=timestamp(scene.header.stamp), frame_id=FRAME, id="viewer",
                       arrows=[ArrowPrimitive(pose=pose, shaft_length=0.15, shaft_diameter=0.02,
                                              head_length=0.05,
                                              head_diameter=0.05, color=VIEWER_COLOR)])


def scene_update(scene, gripper_pose=None):
    """`SceneUpdate` of a SceneState: every object and the viewer; `gripper_pose` (Pose) poses the
    effector."""
    ents = [object_entity(o, scene.header.stamp, gripper_pose) for o in scene.objects]
    ents.append(viewer_entity(scene))
    return SceneUpdate(entities=ents)


def _object_desc(obj, gripper_pose=None):
    pos, quat = object_pose(obj, gripper_pose)
    verts = tris = None
    if int(obj.shape) == SHAPE_MESH:
        verts = np.asarray(obj.mesh_vertices, float).reshape(-1, 3)
        tris = np.asarray(obj.mesh_triangles, np.int64).reshape(-1, 3)
    return ObjectDesc(str(obj.name), int(obj.kind), int(obj.index), int(obj.shape),
                      tuple(float(v) for v in obj.dimensions), pos, quat, bool(obj.visible), verts,
                      tris)


def world_triangles(scene, gripper_pose=None):
    """(triangles (K, 3, 3) in the world frame, owner names (K,)) of the objects drawn on the
    screen."""
    tris, owners = [], []
    for o in scene.objects:
        if not o.visible:
            continue
        desc = _object_desc(o, gripper_pose)
        mesh = object_mesh(desc)
        R = quat_to_matrix(desc.quat)
        v = mesh.vertices @ R.T + np.asarray(desc.position)
        tris.append(v[mesh.triangles])
        owners += [desc.name] * len(mesh.triangles)
    if not tris:
        return np.zeros((0, 3, 3)), []
    return np.concatenate(tris), owners


def ray_triangles(origin, direction, tris):
    """(distance, index) of the nearest triangle the ray meets (Moller-Trumbore), or (None,
    None)."""
    if len(tris) == 0:
        return None, None
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - tris[:, 0]
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9)
    if not hit.any():
        return None, None
    i = int(np.argmin(np.where(hit, t, np.inf)))
    return float(t[i]), i


def gaze_ray(scene, direction):
    """(origin, unit world direction) of a viewer-frame gaze direction (x, y, z)."""
    origin = np.array(_xyz(scene.viewer_pose.position))
    d = quat_to_matrix(_xyzw(scene.viewer_pose.orientation)) @ np.asarray(direction, float)
    return origin, d / np.linalg.norm(d)


def gaze_hit(scene, direction, gripper_pose=None, tris=None):
    """(hit point, object name) where the gaze first meets a visible object, or (None, None)."""
    if tris is None:
        tris = world_triangles(scene, gripper_pose)
    origin, d = gaze_ray(scene, direction)
    t, i = ray_triangles(origin, d, tris[0])
    if t is None:
        return None, None
    return origin + t * d, tris[1][i]


def gaze_valid(gaze):
    d = _xyz(gaze.direction)
    return bool(gaze.valid) and all(math.isfinite(c) for c in d) and any(c != 0.0 for c in d)


def gaze_geometry(scene, gaze, gripper_pose=None, tris=None):
    """{"origin", "end", "hit" (or None), "object" (or None)} of a valid GazeSample in the world
    frame; None for an invalid one. The ray ends at the hit point, or RAY_MISS_M out when it meets
    nothing."""
    if not gaze_valid(gaze):
        return None
    origin, d = gaze_ray(scene, _xyz(gaze.direction))
    hit, name = gaze_hit(scene, _xyz(gaze.direction), gripper_pose, tris)
    end = hit if hit is not None else origin + RAY_MISS_M * d
    return {"origin": origin, "end": end, "hit": hit, "object": name}


def gaze_update(scene, gaze, gripper_pose=None, tris=None):
    """`SceneUpdate` with entity 'gaze': the ray from the viewer to its hit point and a sphere
    there.

    An invalid sample (blink, low confidence, lost) replaces the ray with a grey
    label, so the view never shows a stale ray as current.
    """
    stamp = timestamp(gaze.header.stamp)
    g = gaze_geometry(scene, gaze, gripper_pose, tris)
    if g is None:
        origin = _xyz(scene.viewer_pose.position)
        label = TextPrimitive(pose=fox_pose(origin, (0, 0, 0, 1)), billboard=True, font_size=14.0,
                              scale_invariant=True, color=Color(r=0.6, g=0.6, b=0.6, a=1.0),
                              text="gaze invalid (status %d)" % int(gaze.status))
        return SceneUpdate(entities=[SceneEntity(timestamp=stamp, frame_id=FRAME, id="gaze",
                                                 texts=[label])])
    line = LinePrimitive(type=LinePrimitiveLineType.LineStrip,
                         pose=fox_pose((0, 0, 0), (0, 0, 0, 1)),
                         thickness=2.0, scale_invariant=True,
                         points=[Point3(x=float(a), y=float(b), z=float(c))
                                 for a, b, c in (g["origin"], g["end"])],
                         color=GAZE_COLOR)
    kw = {"lines": [line]}
    if g["hit"] is not None:
        kw["spheres"] = [SpherePrimitive(pose=fox_pose(g["hit"], (0, 0, 0, 1)),
                                         size=Vector3(x=0.02, y=0.02, z=0.02),
                                         color=GAZE_COLOR)]
        kw["texts"] = [TextPrimitive(pose=fox_pose(g["hit"] + np.array([0, 0, 0.03]),
                                                   (0, 0, 0, 1)), billboard=True,
                                     font_size=12.0, scale_invariant=True, color=GAZE_COLOR,
                                     text=g["object"])]
    return SceneUpdate(entities=[SceneEntity(timestamp=stamp, frame_id=FRAME, id="gaze", **kw)])


def _t(stamp):
    return stamp_ns(stamp) * 1e-9


def _finite(x):
    x = float(x)
    # JSON has no inf/nan; -inf log-likelihood = not scored
    return x if math.isfinite(x) else None


def aoi_record(aoi):
    """/gaze/aoi -> {"t", "valid", "status", "likelihood": {name: value}, "visible_fraction":
    {...}}."""
    return {"t": _t(aoi.header.stamp), "valid": bool(aoi.valid), "status": int(aoi.status),
            "likelihood": {str(n): _finite(v) for n, v in zip(aoi.names, aoi.likelihoods)},
            "visible_fraction": {str(n): _finite(v)
                                 for n, v in zip(aoi.names, aoi.visible_fraction)}}


def intent_record(est):
    """/intent/estimate -> {"t", "probability": {intent: p}, "winner", "confidence", ...}."""
    return {"t": _t(est.header.stamp),
            "probability": {str(n): _finite(p)
                            for n, p in zip(est.intent_names, est.probabilities)},
            "winner": str(est.winner_name), "confident": bool(est.confident),
            "confidence": _finite(est.confidence),
            "window_samples": int(est.window_samples), "model": str(est.model_id)}


def arbitration_record(state):
    """/arbitration/state -> {"t", "alpha", "assisted_goal", "mode", "stale", "reason"}."""
    return {"t": _t(state.header.stamp), "alpha": _finite(state.alpha),
            "assisted_goal": str(state.assisted_goal),
            "assisted_goal_index": int(state.assisted_goal_index), "mode": str(state.mode_name),
            "stale": bool(state.estimate_stale), "clamped": bool(state.clamped),
            "reason": str(state.reason)}


def assist_update(state):
    """`SceneUpdate` with entity 'assist': an arrow at the assistance pose, its length alpha x 0.2
    m."""
    alpha = float(state.alpha)
    kw = {}
    if alpha > 0 and math.isfinite(alpha):
        pose = fox_pose(_xyz(state.assist_pose.position),
                        (0.0, 0.7071067811865476, 0.0, 0.7071067811865476))
        kw["arrows"] = [ArrowPrimitive(pose=pose, shaft_length=0.2 * alpha, shaft_diameter=0.01,
                                       head_length=0.03,
                                       head_diameter=0.03,
                                       color=Color(r=0.1, g=0.8, b=0.2, a=1.0))]
        kw["texts"] = [TextPrimitive(pose=fox_pose(_xyz(state.assist_pose.position), (0, 0, 0, 1)),
                                     billboard=True,
                                     font_size=12.0, scale_invariant=True,
                                     color=Color(r=0.1, g=0.8, b=0.2, a=1.0),
                                     text="%s a=%.2f" % (state.assisted_goal, alpha))]
    return SceneUpdate(entities=[SceneEntity(timestamp=timestamp(state.header.stamp),
                                             frame_id=FRAME, id="assist",
                                             **kw)])
