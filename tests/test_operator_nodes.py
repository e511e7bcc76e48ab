"""synthetic_operator and vr_teleop in-process (the `ros` fixture): topics, rates, trigger, bad parameters."""
import os

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OP1 = os.path.join(ROOT, "config", "operators", "op1.yaml")


def _scene_msg(display=2):
    from gaze_intent_msgs.msg import SceneObject, SceneState
    from geometry_msgs.msg import Point, Pose, Quaternion
    from std_msgs.msg import ColorRGBA

    from gaze_intent_core.geometry import look_at_matrix, matrix_to_quat

    def pose(p, q=(0, 0, 0, 1)):
        return Pose(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                    orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])))
    cols = [(0.85, 0.15, 0.15), (0.15, 0.65, 0.2), (0.15, 0.3, 0.9)]
    objs = []
    for i, x in enumerate((0.3, 0.0, -0.3)):
        r, g, b = cols[i]
        objs.append(SceneObject(name="cylinder_%d" % i, kind=0, index=i, pose=pose((x, 0.25, 0.1)), shape=0,
                                dimensions=[0.05, 0.05, 0.2], color=ColorRGBA(r=r, g=g, b=b, a=1.0), visible=True))
    for j, x in enumerate((0.3, 0.0, -0.3)):
        shown = j == 1
        r, g, b = cols[2] if shown else (1, 1, 1)
        objs.append(SceneObject(name="place_%d" % j, kind=1, index=j, pose=pose((x, -0.25, 0.001)), shape=2,
                                dimensions=[0.06, 0.06, 0.002], color=ColorRGBA(r=r, g=g, b=b, a=1.0 if shown else 0.0),
                                visible=shown))
    vp = (-1.1, 0.0, 0.75)
    vq = matrix_to_quat(look_at_matrix(vp, (0.05, 0.0, 0.0)))
    return SceneState(trial_id=1, scene_name="test", configuration="lined_up", display=display,
                      viewer_pose=pose(vp, vq), viewer_hfov=0.77, rest_pose=pose((-0.4, 0.0, 0.3)), objects=objs)


def test_percept_from_msgs_and_colour_matching():
    from geometry_msgs.msg import PoseStamped
    from teleop_sim_node.nodes.synthetic_operator import percept_from_msgs
    gp = PoseStamped()
    gp.pose.position.x, gp.pose.position.z = -0.4, 0.3
    gp.pose.orientation.w = 1.0
    pc = percept_from_msgs(_scene_msg(), gp)
    disk = pc.cue_disk()
    assert disk.name == "place_1"
    assert pc.pick_by_colour(disk).name == "cylinder_2"
    assert np.allclose(pc.gripper_position, [-0.4, 0.0, 0.3])


def _count_rate(stamps):
    return (len(stamps) - 1) / (stamps[-1] - stamps[0])


def test_synthetic_operator_node_publishes_eye_and_hand(ros):
    import rclpy.parameter
    from gaze_intent_msgs.msg import OperatorEye, OperatorHand, SceneState
    from geometry_msgs.msg import PoseStamped
    from teleop_sim_node.nodes.synthetic_operator import SyntheticOperator

    from gaze_intent_nodes.qos import LATCHED, STREAM

    node = ros.add(SyntheticOperator(context=ros.context, parameter_overrides=[
        rclpy.parameter.Parameter("profile", value=OP1), rclpy.parameter.Parameter("rate_hz", value=100.0)]))
    helper = ros.node("op_test_helper")
    eyes, hands = [], []
    helper.create_subscription(OperatorEye, "/operator/eye", eyes.append, STREAM)
    helper.create_subscription(OperatorHand, "/operator/hand", hands.append, STREAM)
    pub_scene = helper.create_publisher(SceneState, "/world/scene", LATCHED)
    pub_grip = helper.create_publisher(PoseStamped, "/world/gripper/pose", STREAM)
    pub_scene.publish(_scene_msg())
    gp = PoseStamped()
    gp.header.frame_id = "world"
    gp.pose.position.x, gp.pose.position.z = -0.4, 0.3
    gp.pose.orientation.w = 1.0
    pub_grip.publish(gp)
    assert ros.spin_until(lambda: len(eyes) >= 150 and len(hands) >= 150, timeout_s=10.0)
    t = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in eyes]
    assert 60 <= _count_rate(t) <= 140
    e = eyes[-1]
    assert abs(np.linalg.norm([e.direction.x, e.direction.y, e.direction.z]) - 1.0) < 1e-6
    assert hands[-1].header.frame_id == "world"
    assert any(m.fixated in ("place_1", "cylinder_2") for m in eyes)   # the cue is being processed


def test_synthetic_operator_refuses_a_bad_profile(ros, tmp_path):
    import rclpy.parameter
    from teleop_sim_node.nodes.synthetic_operator import SyntheticOperator
    from teleop_sim_node.operator.profile import ProfileError

    from gaze_intent_nodes.params import ParameterError

    bad = tmp_path / "bad.yaml"
    bad.write_text(open(OP1).read().replace("fixation_mean_s: 0.32", "fixation_mean_s: -1"))
    with pytest.raises(ProfileError, match="gaze.fixation_mean_s"):
        SyntheticOperator(context=ros.context, parameter_overrides=[rclpy.parameter.Parameter("profile", value=str(bad))])
    with pytest.raises(ParameterError, match="profile"):
        SyntheticOperator(context=ros.context, parameter_overrides=[
            rclpy.parameter.Parameter("profile", value="/nonexistent.yaml")])


def test_synthetic_operator_publishes_its_head_only_when_asked(ros):
    """publish_head: /operator/head at the eye samples' times, the head of operator.head fed the
    published eyes; off by default (the generator's bags hold no head)."""
    import rclpy.parameter
    from gaze_intent_msgs.msg import OperatorEye, SceneState
    from geometry_msgs.msg import PoseStamped
    from teleop_sim_node.nodes.synthetic_operator import SyntheticOperator
    from teleop_sim_node.operator.head import replay_head
    from teleop_sim_node.operator.profile import load_profile

    from gaze_intent_nodes.qos import LATCHED, STREAM

    for publish in (False, True):
        node = ros.add(SyntheticOperator(context=ros.context, parameter_overrides=[
            rclpy.parameter.Parameter("profile", value=OP1), rclpy.parameter.Parameter("rate_hz", value=100.0),
            rclpy.parameter.Parameter("publish_head", value=publish)]))
        helper = ros.node("head_test_helper_%d" % publish)
        eyes, heads = [], []
        helper.create_subscription(OperatorEye, "/operator/eye", eyes.append, STREAM)
        helper.create_subscription(PoseStamped, "/operator/head", heads.append, STREAM)
        helper.create_publisher(SceneState, "/world/scene", LATCHED).publish(_scene_msg())
        assert ros.spin_until(lambda: len(eyes) >= 100 and (not publish or len(heads) >= len(eyes) >= 100),
                              timeout_s=30.0)
        if not publish:
            assert not heads and node.pub_head is None
            node.destroy_node()
            continue
        n = min(len(eyes), len(heads))
        expect = replay_head(load_profile(OP1).head, 1, [
            (m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, (m.direction.x, m.direction.y, m.direction.z),
             m.eyes_open and m.movement == OperatorEye.MOVEMENT_FIXATION) for m in eyes[:n]])
        # the replay steps on the stamps, rounded to ns: the lag's factor differs in the 8th digit
        for h, want in zip(heads[:n], expect):
            q = h.pose.orientation
            assert np.allclose((q.x, q.y, q.z, q.w), want.quat, atol=1e-6) and h.header.frame_id == "viewer"


def test_synthetic_operator_is_assisted_from_the_first_assisted_arbitration_state(ros):
    """/arbitration/state mode_name off leaves the calibrated unassisted operator; the first
    blend (or expected, autopilot) state switches the response model on, and it stays on."""
    import rclpy.parameter
    from gaze_intent_msgs.msg import ArbitrationState
    from teleop_sim_node.nodes.synthetic_operator import SyntheticOperator

    from gaze_intent_nodes.qos import STREAM

    node = ros.add(SyntheticOperator(context=ros.context, parameter_overrides=[
        rclpy.parameter.Parameter("profile", value=OP1), rclpy.parameter.Parameter("rate_hz", value=100.0)]))
    helper = ros.node("arb_state_test_helper")
    pub = helper.create_publisher(ArbitrationState, "/arbitration/state", STREAM)
    got = []
    helper.create_subscription(ArbitrationState, "/arbitration/state", got.append, STREAM)
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 2, timeout_s=30.0)

    def publish_until_received(mode):
        n = len(got)
        pub.publish(ArbitrationState(mode=0, mode_name=mode))
        assert ros.spin_until(lambda: len(got) > n, timeout_s=30.0)

    publish_until_received("off")
    # the helper's own copy arrived; give the node's callback the same chance
    ros.spin_until(lambda: False, timeout_s=0.5)
    assert node.model.response is None
    pub.publish(ArbitrationState(mode=1, mode_name="blend"))
    assert ros.spin_until(lambda: node.model.response is not None, timeout_s=30.0)
    publish_until_received("off")
    ros.spin_until(lambda: False, timeout_s=0.5)
    assert node.model.response is not None
