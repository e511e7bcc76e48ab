"""The fast generator's optimised paths give what the straightforward ones give.

- a short generated session, fast paths vs `SessionLoop(reference=True)` (scene_to_msg,
  rclpy serialisation, rosbags' own write): the same bag, message by message
  (datagen.compare, exact);
- datagen.cdr vs serialize_message, BagWriter's inlined MCAP write vs rosbags'
  (byte-identical files). The converters against the generated constructors:
  tests/test_convert.py.
"""
import array
import os

import numpy as np
import pytest

pytest.importorskip("rclpy")


def _session(path, reference, max_sim_s):
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.datagen.generate import profile_path, session_seed
    from gaze_intent_experiments.datagen.loop import SessionLoop, SessionSpec
    from teleop_sim_node.world.protocol import Schedule

    seed = session_seed(7, "op1", "lined_up")
    with BagWriter(str(path), inline=not reference) as w:
        w.set_metadata("participant", "op1")
        loop = SessionLoop(SessionSpec("lined_up", profile_path("op1"), Schedule.cycled(1, ["lined_up"], seed).trials,
                                       seed, 1.0, participant="op1"), writer=w, reference=reference)
        loop.run(max_sim_s=max_sim_s)
        return dict(w.counts)


def test_fast_session_equals_reference_message_by_message(tmp_path):
    from gaze_intent_experiments.datagen.compare import compare_datasets

    # 9 s of sim time: rest, fixation, the reach, the grasp (the fingers close, the cylinder moves)
    fast = _session(tmp_path / "fast" / "s", False, 9.0)
    ref = _session(tmp_path / "ref" / "s", True, 9.0)
    assert fast == ref and fast["/world/scene"] >= 890 and fast["/gaze/aoi"] >= 890
    out = []
    assert compare_datasets(str(tmp_path / "fast"), str(tmp_path / "ref"), tol=0.0, out=out.append) == 0, out


def test_compare_reports_a_changed_message(tmp_path):
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.datagen.compare import compare_datasets
    from rclpy.serialization import serialize_message
    from teleop_sim_node.world.messages import clock_to_msg

    for name, last in (("a", 0.5), ("b", 0.5 + 1e-6)):
        with BagWriter(str(tmp_path / name / "bag")) as w:
            for t in (0.1, 0.2):
                w.write("/clock", int(t * 1e9), serialize_message(clock_to_msg(t)))
            from geometry_msgs.msg import PoseStamped
            m = PoseStamped()
            m.pose.position.x = last
            w.write("/world/gripper/pose", int(0.3e9), serialize_message(m))
    out = []
    assert compare_datasets(str(tmp_path / "a"), str(tmp_path / "b"), tol=1e-9, out=out.append) == 1
    assert any("pose.position.x" in line for line in out), out
    assert compare_datasets(str(tmp_path / "a"), str(tmp_path / "b"), tol=1e-3, out=out.append) == 0


def _messages():
    """One message of every type the generator writes, with awkward values for alignment."""
    from gaze_intent_msgs.msg import (AoiLikelihoods, ArbitrationState, GazeSample, GripperCommand, IntentEstimate,
                                      OperatorEye, OperatorHand, SceneObject, SceneState, TrialEvent)
    from geometry_msgs.msg import PoseStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Joy

    out = [Clock(), PoseStamped(), Joy(), GazeSample(), AoiLikelihoods(), OperatorEye(), OperatorHand(),
           GripperCommand(), ArbitrationState(), TrialEvent(), IntentEstimate(), SceneState()]
    for i, m in enumerate(out):
        if hasattr(m, "header"):
            m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = 12 + i, 345678 * i, "w" * (i % 5)
    out[1].pose.position.x, out[1].pose.orientation.w = -1.25, 0.5
    out[2].axes, out[2].buttons = array.array("f", [0.25, 1.0 / 3.0]), array.array("i", [1, -2, 3])
    out[3].azimuth, out[3].confidence, out[3].valid, out[3].status = 0.1, 0.95, True, 2
    a = out[4]
    a.names, a.object_names = ["a0", "a1", "R"], ["cylinder_0", "cylinder_10", "gripper"]
    a.kinds, a.indices = array.array("B", [0, 0, 2]) if isinstance(a.kinds, array.array) else bytes([0, 0, 2]), \
        array.array("I", [0, 10, 0])
    a.likelihoods, a.visible_fraction = array.array("d", [0.5, 1e-300, 0.0]), array.array("d", [1.0, 0.25, 0.0])
    a.valid, a.status, a.sigma_deg = True, 1, 2.0
    out[5].fixated, out[5].eyes_open, out[5].movement = "place_2", True, 3
    out[6].trigger, out[6].trigger_pressed = 0.75, True
    out[7].grasp = True
    s = out[8]
    s.mode_name, s.alpha, s.assisted_goal, s.assisted_goal_index, s.reason = "blend", 0.3, "pick_1", -1, "x" * 7
    e = out[9]
    e.scene_name, e.intention, e.seed, e.success, e.failure_detail = "triangle", "pick_2", 2 ** 64 - 5, True, "é"
    out[10].intent_names, out[10].probabilities = ["pick_0", "place_1"], array.array("d", [0.25, 0.75])
    sc = out[11]
    sc.scene_name, sc.configuration, sc.display, sc.viewer_hfov = "lined_up", "lined", 2, 1.1
    objs = []
    for k in range(4):
        o = SceneObject(name="o" * (k + 1), kind=k % 4, index=k, shape=3 if k == 3 else 0,
                        dimensions=[0.05, 0.05, 0.2 * k], visible=bool(k % 2))
        o.pose.position.y = 0.1 * k
        o.color.g = 0.5
        if k == 3:
            o.mesh_vertices = array.array("d", np.arange(24, dtype=float) * 0.01)
            o.mesh_triangles = array.array("I", [0, 1, 2, 2, 3, 0])
        objs.append(o)
    sc.objects = objs
    return out


def test_cdr_serializer_matches_rclpy():
    from rclpy.serialization import deserialize_message, serialize_message

    from gaze_intent_nodes.messages.cdr import Serializer

    ser = Serializer()
    for m in _messages():
        for _ in range(2):                           # the second time from the caches
            mine, ref = ser.serialize(m), serialize_message(m)
            assert len(mine) == len(ref), type(m).__name__
            assert deserialize_message(mine, type(m)) == deserialize_message(ref, type(m)), type(m).__name__
            # rclpy leaves its alignment padding uninitialised; ours is zero, the rest is equal
            assert all(a == b or a == 0 for a, b in zip(mine, ref)), type(m).__name__


def test_cdr_serializer_keeps_bytes_of_reused_objects_only():
    from rclpy.serialization import deserialize_message, serialize_message

    from gaze_intent_nodes.messages.cdr import Serializer

    ser = Serializer()
    sc = _messages()[-1]
    first = ser.serialize(sc)
    # a new object in the same place is encoded anew, a reused one again at another offset too
    objs = list(sc.objects)
    objs[0] = type(objs[0])(name="moved", kind=0, index=0, dimensions=[1.0, 1.0, 1.0])
    sc.objects = objs
    sc.scene_name = "a_longer_name_shifts_everything"
    second = ser.serialize(sc)
    assert second != first and deserialize_message(second, type(sc)) == deserialize_message(
        serialize_message(sc), type(sc))


def test_bag_inline_mcap_write_is_byte_identical(tmp_path):
    from gaze_intent_nodes.bag.writer import BagWriter

    for inline in (True, False):
        rng = np.random.default_rng(0)
        with BagWriter(str(tmp_path / str(inline) / "bag"), inline=inline) as w:
            assert w._inline == inline
            for k in range(3000):                    # > 1 MiB: chunks are closed on the way
                topic = ("/clock", "/world/scene", "/gaze/aoi")[k % 3]
                w.write(topic, 10_000_000 * (k // 3) + (k % 3), rng.bytes(int(rng.integers(1, 2000))))
            assert w.counts["/clock"] == 1000
    for name in ("bag.mcap", "metadata.yaml"):
        a = open(os.path.join(tmp_path, "True", "bag", name), "rb").read()
        b = open(os.path.join(tmp_path, "False", "bag", name), "rb").read()
        assert a == b and (len(a) > 2 ** 21 or name == "metadata.yaml"), name
