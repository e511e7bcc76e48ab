"""SceneState -> the AoI analysis' SceneDesc (the eye tracker's and the calibration's
conversion)."""
import numpy as np

from gaze_intent_msgs.msg import SceneState

from gaze_intent_core.aoi.scene import ObjectDesc, SceneDesc


def pose_tuples(p):
    """(position, quaternion xyzw) of a geometry_msgs/Pose, as tuples of floats."""
    return (p.position.x, p.position.y, p.position.z), (p.orientation.x, p.orientation.y,
                                                        p.orientation.z, p.orientation.w)


def objects_from_scene_msg(msg: SceneState, previous: SceneDesc = None,
                           reuse_unchanged=False) -> SceneDesc:
    """`SceneState` -> SceneDesc (raises AoiInputError naming the bad object).

    `previous`: the SceneDesc of the last message. An object whose fields are all
    unchanged is that message's ObjectDesc again; one that only moved keeps its mesh
    arrays; SceneDesc then skips their checks and geometry keys (at 100 Hz usually
    only the gripper and a held cylinder change). A mesh whose triangles did not
    change keeps its triangle array.

    `reuse_unchanged`: the caller promises that the SceneObjects of the previous
    message were not modified since; one that is the very same object as in that
    message then gives its ObjectDesc again without comparing fields (the fast
    generator's messages share their unchanged sub-messages, world.messages.
    SceneMsgBuilder). Off for received messages."""
    prev = {o.name: o for o in previous.objects} if previous is not None else {}
    src = getattr(previous, "source_objects",
                  None) if reuse_unchanged and previous is not None else None
    objs = []
    for o in msg.objects:
        p = prev.get(o.name)
        if src is not None and p is not None and src.get(o.name) is o:
            objs.append(p)
            continue
        pos, quat = pose_tuples(o.pose)
        q = src.get(o.name) if src is not None and p is not None else None
        if p is not None and _same_fields(o, p, q):
            if pos == p.position and quat == p.quat:
                objs.append(p)
                continue
            else:
                objs.append(ObjectDesc(p.name, p.kind, p.index, p.shape, p.dimensions, pos, quat,
                                       p.visible,
                                       p.mesh_vertices, p.mesh_triangles))
                continue
        tris = np.asarray(o.mesh_triangles)
        if (p is not None and p.mesh_triangles is not None and p.mesh_triangles.shape == tris.shape
                and p.mesh_triangles.dtype == tris.dtype
                and np.array_equal(p.mesh_triangles, tris)):
            tris = p.mesh_triangles
        objs.append(ObjectDesc(o.name, int(o.kind), int(o.index), int(o.shape),
                               tuple(o.dimensions), pos, quat,
                               bool(o.visible), np.asarray(o.mesh_vertices, float), tris))
    vp, vq = pose_tuples(msg.viewer_pose)
    desc = SceneDesc(vp, vq, objs, previous=previous)
    if reuse_unchanged:
        desc.source_objects = {o.name: o for o in msg.objects}
    return desc


def _same_fields(o, p, q=None):
    """Whether the message's object o equals the ObjectDesc p in all but its pose.

    q: the same object's SceneObject in the previous message, which gave p (so p equals
    q in all but the pose); mesh arrays that are q's very arrays then need no comparison
    (the generator's messages share an unchanged gripper mesh, world.messages.
    SceneMsgBuilder; only with reuse_unchanged)."""
    if not (o.kind == p.kind and o.index == p.index and o.shape == p.shape
            and bool(o.visible) == p.visible
            and tuple(o.dimensions) == tuple(p.dimensions)):
        return False
    if p.mesh_vertices is None or p.mesh_triangles is None:
        return False
    if q is not None:
        mv, mt, qv, qt = o.mesh_vertices, o.mesh_triangles, q.mesh_vertices, q.mesh_triangles
        if (mv is qv or not len(mv) and not len(qv)) and (mt is qt or not len(mt) and not len(qt)):
            return True
    if (len(o.mesh_vertices) != p.mesh_vertices.size
            or len(o.mesh_triangles) != p.mesh_triangles.size):
        return False
    if len(o.mesh_vertices) and not (np.array_equal(np.asarray(o.mesh_vertices, float),
                                                    p.mesh_vertices)
                                     and np.array_equal(np.asarray(o.mesh_triangles),
                                                        p.mesh_triangles)):
        return False
    return True
