"""The message converters (gaze_intent_nodes.messages, world.messages) build what the generated
constructors build: equal messages, and the same CDR bytes (datagen.cdr, which writes zero
padding; rclpy's serialize_message leaves the padding as it was in memory, so its bytes are
compared after a round trip)."""
import array
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("rclpy")

from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Vector3  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Image, Joy  # noqa: E402
from std_msgs.msg import ColorRGBA, Header  # noqa: E402

from gaze_intent_msgs.msg import (AoiLikelihoods, ArbitrationState, GazeSample, GripperCommand,  # noqa: E402
                                  OperatorEye, OperatorHand, SceneObject, SceneState, TrialEvent)


# ---- the references: generated constructors only ----------------------------------------

def _stamp(t):
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _header(t, frame):
    return Header(stamp=_stamp(t), frame_id=frame)


def _pose(p, q):
    return Pose(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))


def _color(c):
    return ColorRGBA(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3]))


def reference_scene(state, display, trial_id, t=None):
    """The SceneState of a world state, field by field with the generated constructors."""
    from teleop_sim_node.world.sim import gripper_mesh

    sc = state.scene
    objects = []
    r, h = sc.cylinder_radius, sc.cylinder_height
    for i, (pos, orn) in enumerate(zip(state.cylinder_positions, state.cylinder_orientations)):
        objects.append(SceneObject(name="cylinder_%d" % i, kind=SceneObject.KIND_PICKABLE, index=i,
                                   pose=_pose(pos, orn), shape=SceneObject.SHAPE_CYLINDER,
                                   dimensions=[r, r, h], color=_color(state.colors[i]), visible=True))
    for j in range(sc.n_place):
        shown = j == state.place_visible
        objects.append(SceneObject(name="place_%d" % j, kind=SceneObject.KIND_PLACE_TARGET, index=j,
                                   pose=_pose(sc.place_center(j), (0, 0, 0, 1)), shape=SceneObject.SHAPE_DISK,
                                   dimensions=[sc.disk_radius, sc.disk_radius, sc.disk_thickness],
                                   color=_color(state.disk_color if shown else (1.0, 1.0, 1.0, 0.0)), visible=shown))
    sx, sy, sz = sc.table_size
    objects.append(SceneObject(name="table", kind=SceneObject.KIND_STATIC, index=0,
                               pose=_pose((0.0, 0.0, -sz / 2.0), (0, 0, 0, 1)), shape=SceneObject.SHAPE_BOX,
                               dimensions=[float(sx), float(sy), float(sz)],
                               color=_color((0.75, 0.68, 0.55, 1.0)), visible=True))
    verts, tris = gripper_mesh(state.finger_opening)
    objects.append(SceneObject(name="gripper", kind=SceneObject.KIND_EFFECTOR, index=0,
                               pose=_pose(state.tcp_position, state.tcp_orientation), shape=SceneObject.SHAPE_MESH,
                               dimensions=[0.0, 0.0, 0.0], color=_color((0.45, 0.45, 0.5, 1.0)), visible=True,
                               mesh_vertices=verts.ravel().tolist(), mesh_triangles=[int(k) for k in tris.ravel()]))
    return SceneState(header=_header(state.time if t is None else t, "world"), trial_id=int(trial_id),
                      scene_name=sc.name, configuration=sc.configuration, display=int(display),
                      viewer_pose=_pose(sc.viewer_position, sc.viewer_orientation),
                      viewer_hfov=float(sc.viewer_hfov),
                      rest_pose=_pose(sc.rest_position, sc.rest_orientation), objects=objects)


def _same(a, b):
    from gaze_intent_nodes.messages.cdr import Serializer

    name = type(b).__name__
    assert type(a) is type(b), name
    assert a == b, name
    assert Serializer().serialize(a) == Serializer().serialize(b), name
    assert deserialize_message(serialize_message(a), type(b)) == deserialize_message(serialize_message(b), type(b)), \
        name


# ---- the converters ----------------------------------------------------------------------

def test_constructor_stores_what_the_setters_store():
    from gaze_intent_nodes.messages.build import constructor

    make = constructor(SceneObject)
    assert constructor(SceneObject) is make
    verts = array.array("d", [1.0, 2.0])
    kw = dict(name="a", kind=1, index=2, pose=Pose(), shape=3, dimensions=[0.1, 0.2, 0.3], color=ColorRGBA(),
              visible=True, mesh_vertices=verts, mesh_triangles=[0, 1, 2])
    m = make(**kw)
    _same(m, SceneObject(**kw))
    assert m.mesh_vertices is verts                       # handed over, not copied
    assert m.mesh_triangles.typecode == "I" and m.dimensions.dtype == np.float64
    signed = make(**dict(kw, mesh_triangles=array.array("i", [0, 1, 2])))
    assert signed.mesh_triangles.typecode == "I"          # converted as the setter converts it
    assert SceneObject(**dict(kw, mesh_triangles=array.array("i", [0, 1, 2]))).mesh_triangles.typecode == "I"
    with pytest.raises(TypeError):                       # every field is required: nothing defaulted
        make(name="a")
    with pytest.raises(TypeError):
        make(**kw, colour=None)


def test_std_converters():
    from gaze_intent_core.timing import stamp_to_sec
    from gaze_intent_nodes.messages import std

    p, q = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.6, 0.0, 0.8])
    _same(std.stamp(12.3456789012), _stamp(12.3456789012))
    _same(std.header(3.000000001, "world"), _header(3.000000001, "world"))
    _same(std.pose(p, q), _pose(p, q))
    _same(std.pose_stamped(7.5, "world", p, q), PoseStamped(header=_header(7.5, "world"), pose=_pose(p, q)))
    _same(std.clock(99.999999999), Clock(clock=_stamp(99.999999999)))
    _same(std.vector3(p), Vector3(x=0.1, y=-0.2, z=0.3))
    assert stamp_to_sec(std.stamp(12.25)) == 12.25
    pa, qa = std.pose_arrays(_pose(p, q))
    assert np.array_equal(pa, p) and np.array_equal(qa, q)


def test_operator_and_arbitration_converters():
    from gaze_intent_nodes.messages import arbitration as an, operator as op
    from teleop_sim_node.operator.devices import ControllerSample

    rng = np.random.default_rng(5)
    pos, quat = rng.normal(size=3), rng.normal(size=4)
    eye = SimpleNamespace(direction=rng.normal(size=3), point_of_regard=list(rng.normal(size=3)), movement=2,
                          eyes_open=True, fixated="cylinder_1")
    d, por = eye.direction, eye.point_of_regard
    _same(op.eye_to_msg(eye, 1.25),
          OperatorEye(header=_header(1.25, "viewer"), direction=Vector3(x=d[0], y=d[1], z=d[2]),
                      point_of_regard=Point(x=por[0], y=por[1], z=por[2]), movement=2, eyes_open=True,
                      fixated="cylinder_1"))
    hand = SimpleNamespace(position=pos, quat=quat, trigger=np.float32(0.25), trigger_pressed=np.bool_(True))
    _same(op.hand_to_msg(hand, 1.26), OperatorHand(header=_header(1.26, "world"), pose=_pose(pos, quat),
                                                   trigger=0.25, trigger_pressed=True))
    cs = ControllerSample(7.123456789, pos, quat, 0.75, True)
    _same(op.controller_pose_msg(cs), PoseStamped(header=_header(cs.t, "world"), pose=_pose(pos, quat)))
    _same(op.controller_joy_msg(cs), Joy(header=_header(cs.t, "controller"), axes=[0.75], buttons=[1]))

    user = SimpleNamespace(position=rng.normal(size=3), orientation=tuple(rng.normal(size=4)))
    result = SimpleNamespace(position=pos, orientation=quat, grasp=True, mode="blend", alpha=np.float64(0.3),
                             assisted_goal="pick_1", assisted_goal_index=np.int64(1), assist_position=[0.1, 0.2, 0.3],
                             assist_orientation=np.array([0.0, 0.0, 0.0, 1.0]), user=user,
                             estimate_stale=np.bool_(False), clamped=0, reason="assisting")
    h = _header(3.0, "world")
    _same(an.command_to_msg(result, h), GripperCommand(header=h, pose=_pose(pos, quat), grasp=True))
    _same(an.state_to_msg(result, h), ArbitrationState(
        header=h, mode=ArbitrationState.MODE_BLEND, mode_name="blend", alpha=0.3, assisted_goal="pick_1",
        assisted_goal_index=1, assist_pose=_pose([0.1, 0.2, 0.3], [0, 0, 0, 1]),
        user_pose=_pose(user.position, user.orientation), command_pose=_pose(pos, quat), estimate_stale=False,
        clamped=False, reason="assisting"))


def test_gaze_converters():
    from gaze_intent_core.device import tracker as device
    from gaze_intent_core.aoi.analysis import AoiAnalyzer
    from gaze_intent_core.aoi.examples import direction_to, lined_up_scene
    from gaze_intent_nodes.messages import gaze

    s = device.GazeSampleData(12.345678901, (0.9, 0.1, -0.2), 0.11, -0.22, 0.97, device.STATUS_VALID)
    _same(gaze.gaze_sample_to_msg(s), GazeSample(header=_header(s.t, "viewer"), direction=Vector3(x=0.9, y=0.1, z=-0.2),
                                                 azimuth=0.11, elevation=-0.22, confidence=0.97, valid=True,
                                                 status=device.STATUS_VALID))
    scene = lined_up_scene()
    res = AoiAnalyzer().analyze(direction_to(scene, scene.objects[1].position), scene)
    n = len(scene.aoi_names)
    for t, sc, r, st in [(3.21, scene, res, AoiLikelihoods.STATUS_VALID), (3.22, scene, None, AoiLikelihoods.STATUS_BLINK),
                         (3.23, None, None, AoiLikelihoods.STATUS_NO_SCENE),
                         (3.24, scene, None, AoiLikelihoods.STATUS_VALID)]:
        ok = r is not None
        ref = AoiLikelihoods(
            header=_header(t, "viewer"), names=list(sc.aoi_names) if sc else [],
            object_names=list(sc.aoi_object_names) if sc else [], kinds=list(sc.aoi_kinds) if sc else [],
            indices=list(sc.aoi_indices) if sc else [],
            likelihoods=[float(x) for x in r.likelihoods] if ok else [0.0] * (n if sc else 0),
            visible_fraction=[float(x) for x in r.visible_fraction] if ok else [0.0] * (n if sc else 0),
            valid=ok, sigma_deg=2.0,
            status=st if ok or st != AoiLikelihoods.STATUS_VALID else AoiLikelihoods.STATUS_INVALID_INPUT)
        _same(gaze.aoi_to_msg(t, sc, r, status=st, sigma_deg=2.0), ref)


def test_world_converters():
    from teleop_sim_node.world import messages as wm
    from teleop_sim_node.world.scene import load_scene
    from teleop_sim_node.world.sim import GripperWorld

    ev = SimpleNamespace(t=4.5, trial_id=3, event=6, scene_name="triangle", configuration="triangle", pick_target=1,
                         place_target=-1, intention="pick_1", grasp_attempts=2, success=True, failure_reason=0,
                         failure_detail="é", seed=-5)
    _same(wm.trial_event_to_msg(ev), TrialEvent(
        header=_header(4.5, "world"), trial_id=3, event=6, scene_name="triangle", configuration="triangle",
        pick_target=1, place_target=-1, intention="pick_1", grasp_attempts=2, success=True, failure_reason=0,
        failure_detail="é", seed=2 ** 64 - 5))
    _same(wm.clock_to_msg(12.3456789012), Clock(clock=_stamp(12.3456789012)))
    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    _same(wm.image_to_msg(rgb, 1.5), Image(header=_header(1.5, "viewer"), height=2, width=3, encoding="rgb8",
                                           is_bigendian=0, step=9, data=rgb.tobytes()))

    world = GripperWorld(load_scene("lined_up"), seed=3)
    build = wm.SceneMsgBuilder()
    try:
        for k in range(120):
            if k == 20:
                world.show_place_target(1, (0.2, 0.4, 0.9, 1.0))
            if k == 40:
                world.set_command(np.array([0.1, 0.25, 0.3]), np.array([0.0, 0.0, 0.0, 1.0]), True)
            if k == 80:
                world.load_scene(load_scene("triangle"))
            world.step()
            st = world.state()
            for t in (None, world.time + 0.5):
                ref = reference_scene(st, k % 4, k // 10, t)
                _same(build(st, k % 4, k // 10, t), ref)
                if k % 30 == 0:
                    _same(wm.scene_to_msg(st, k % 4, k // 10, t), ref)
            _same(wm.gripper_pose_to_msg(st), PoseStamped(header=_header(st.time, "world"),
                                                          pose=_pose(st.tcp_position, st.tcp_orientation)))
    finally:
        world.close()


def test_cdr_refuses_what_it_cannot_encode():
    from gaze_intent_nodes.messages.cdr import SerializeError, Serializer

    ser = Serializer()
    with pytest.raises(SerializeError, match="not a message type of the bag schema"):
        ser.serialize(SimpleNamespace(header=None))
    bad = TrialEvent()
    bad._trial_id = -1                                     # what no converter would store in a uint32
    with pytest.raises(SerializeError, match="TrialEvent"):
        ser.serialize(bad)
