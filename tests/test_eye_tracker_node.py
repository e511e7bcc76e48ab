"""eye_tracker node in-process: rates, the looked-at object wins, bad input, sim time, bad params."""
import math

import pytest

import rclpy  # noqa: F401  (make test sources the workspace: a missing rclpy is an error, not a skip)

from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from gaze_intent_msgs.msg import AoiLikelihoods, GazeSample, OperatorEye, SceneObject, SceneState  # noqa: E402
from gaze_intent_nodes import qos  # noqa: E402
from gaze_intent_core.aoi.examples import direction_to, lined_up_scene  # noqa: E402
from gaze_intent_nodes.messages.scene import objects_from_scene_msg  # noqa: E402
from gaze_intent_nodes.nodes.eye_tracker import EyeTracker  # noqa: E402
from gaze_intent_nodes.params import ParameterError  # noqa: E402


def _set_pose(p, pos, quat):
    p.position.x, p.position.y, p.position.z = (float(c) for c in pos)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (float(c) for c in quat)


def scene_msg(desc, unknown_kind=False):
    m = SceneState()
    m.header.frame_id = "world"
    _set_pose(m.viewer_pose, desc.viewer_position, desc.viewer_quat)
    for o in desc.objects:
        so = SceneObject(name=o.name, kind=9 if unknown_kind and o.kind == 0 else o.kind, index=o.index,
                         shape=o.shape, dimensions=[float(d) for d in o.dimensions], visible=o.visible)
        _set_pose(so.pose, o.position, o.quat)
        m.objects.append(so)
    return m


class Operator:
    """Publishes the scene, the gripper pose and the eyes (looking at `target`) at 100 Hz."""

    def __init__(self, ros, desc, sim_clock=False):
        self.node = ros.node("fake_world")
        self.desc = desc
        self.target = (0.0, 0.3, 0.1)         # cylinder_1
        self.nan = False
        self.t = 0.0
        self.sim_clock = sim_clock
        self.pub_scene = self.node.create_publisher(SceneState, "/world/scene", qos.LATCHED)
        self.pub_grip = self.node.create_publisher(PoseStamped, "/world/gripper/pose", qos.STREAM)
        self.pub_eye = self.node.create_publisher(OperatorEye, "/operator/eye", qos.STREAM)
        self.pub_clock = self.node.create_publisher(Clock, "/clock", qos.CLOCK)
        self.samples, self.aois = [], []
        self.node.create_subscription(GazeSample, "/gaze/sample", self.samples.append, qos.STREAM)
        self.node.create_subscription(AoiLikelihoods, "/gaze/aoi", self.aois.append, qos.STREAM)
        self.node.create_timer(0.01, self.tick)

    def stamp(self):
        if self.sim_clock:
            ns = int(round(self.t * 1e9))
            return Time(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)
        return self.node.get_clock().now().to_msg()

    def tick(self):
        if self.sim_clock:
            self.t += 0.01
            self.pub_clock.publish(Clock(clock=self.stamp()))
        g = PoseStamped()
        g.header.stamp = self.stamp()
        _set_pose(g.pose, (0.0, 0.0, 0.35), (0, 0, 0, 1))
        self.pub_grip.publish(g)
        e = OperatorEye()
        e.header.stamp = self.stamp()
        d = (float("nan"),) * 3 if self.nan else direction_to(self.desc, self.target)
        e.direction.x, e.direction.y, e.direction.z = (float(c) for c in d)
        e.eyes_open = True
        self.pub_eye.publish(e)


def tracker(ros, **overrides):
    params = [Parameter(k, value=v) for k, v in dict(dropout_rate_hz=0.0, **overrides).items()]
    return ros.add(EyeTracker(context=ros.context, parameter_overrides=params))


def test_scene_msg_roundtrip():
    desc = lined_up_scene()
    back = objects_from_scene_msg(scene_msg(desc))
    assert back.aoi_names == desc.aoi_names and back.geometry_key == desc.geometry_key


def test_rates_looked_at_object_wins_and_nan_input_gives_invalid_samples(ros):
    desc = lined_up_scene()
    op = Operator(ros, desc)
    node = tracker(ros)
    # no scene yet: samples arrive but the AoIs are invalid (NO_SCENE), not zeros that look valid
    assert ros.spin_until(lambda: len(op.aois) >= 5, timeout_s=10)
    assert all(not a.valid and a.status == AoiLikelihoods.STATUS_NO_SCENE for a in op.aois)
    op.pub_scene.publish(scene_msg(desc))
    assert ros.spin_until(lambda: sum(a.valid for a in op.aois) >= 1, timeout_s=10)
    op.samples.clear()
    op.aois.clear()
    assert ros.spin_until(lambda: len(op.aois) >= 100, timeout_s=10)
    stamps = [a.header.stamp.sec + 1e-9 * a.header.stamp.nanosec for a in op.aois]
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert rate == pytest.approx(100.0, rel=0.25)
    assert len(op.samples) >= 0.9 * len(op.aois)
    valid = [a for a in op.aois if a.valid]
    assert len(valid) >= 0.9 * len(op.aois)
    a = valid[-1]
    assert list(a.names) == ["a0", "a1", "a2", "b0", "b1", "b2", "R"] and a.sigma_deg == 2.0
    assert list(a.object_names)[1] == "cylinder_1"
    wins = [v.names[max(range(len(v.likelihoods)), key=v.likelihoods.__getitem__)] for v in valid]
    assert wins.count("a1") >= 0.9 * len(wins)
    assert all(0.0 <= x <= 1.0 for v in valid for x in v.likelihoods)
    # the gripper is looked at once the eyes move to it
    # (each predicate reads every sample since the change, not only the newest: a loaded machine
    # checks it seldom, and the newest can be a blink)
    op.target = (0.0, 0.0, 0.35)
    since = len(op.aois)
    assert ros.spin_until(lambda: any(a.valid and a.likelihoods[6] == max(a.likelihoods) for a in op.aois[since:]),
                          timeout_s=20)
    # NaN gaze: invalid samples, all zero, nothing non-finite, and the node keeps running
    op.nan = True
    op.aois.clear()
    op.samples.clear()
    assert ros.spin_until(lambda: len(op.aois) >= 20, timeout_s=10)
    bad = op.aois[5:]
    assert all(not a.valid and a.status == AoiLikelihoods.STATUS_INVALID_INPUT for a in bad)
    assert all(all(x == 0.0 for x in a.likelihoods) for a in bad)
    assert all(s.status == GazeSample.STATUS_INVALID_INPUT and not s.valid for s in op.samples[5:])
    assert all(math.isfinite(c) for s in op.samples for c in (s.direction.x, s.direction.y, s.direction.z))
    op.nan = False
    since = len(op.aois)
    assert ros.spin_until(lambda: any(a.valid for a in op.aois[since:]), timeout_s=20)
    # a scene with an unknown kind: invalid input, still running
    op.pub_scene.publish(scene_msg(desc, unknown_kind=True))
    since = len(op.aois)
    assert ros.spin_until(lambda: any(a.status == AoiLikelihoods.STATUS_INVALID_INPUT for a in op.aois[since:]),
                          timeout_s=20)
    assert node.core.scene_error and "unknown kind" in node.core.scene_error


def test_sim_time_stamps_follow_clock(ros):
    desc = lined_up_scene()
    op = Operator(ros, desc, sim_clock=True)
    op.pub_scene.publish(scene_msg(desc))
    tracker(ros, use_sim_time=True)
    assert ros.spin_until(lambda: sum(a.valid for a in op.aois) >= 20, timeout_s=10)
    stamps = [a.header.stamp.sec + 1e-9 * a.header.stamp.nanosec for a in op.aois]
    assert max(stamps) <= op.t + 1e-6 < 100.0          # sim time, not wall time
    assert all(abs(s * 100 - round(s * 100)) < 1e-3 for s in stamps)   # on the 10 ms sim ticks


@pytest.mark.parametrize("bad", [dict(rate_hz=-5.0), dict(source="pupil_magic"), dict(min_confidence=2.0)])
def test_bad_parameters_refused_at_start(ros, bad):
    with pytest.raises(ParameterError, match=list(bad)[0]):
        tracker(ros, **bad)
