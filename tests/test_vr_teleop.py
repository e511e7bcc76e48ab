"""vr_teleop in-process (the `ros` fixture) and its device core: rate, jitter, latency, trigger in buttons[0]."""
import numpy as np
import pytest


def _count_rate(stamps):
    return (len(stamps) - 1) / (stamps[-1] - stamps[0])


def test_vr_teleop_node_rate_noise_and_trigger(ros):
    import rclpy.parameter
    from gaze_intent_msgs.msg import OperatorHand
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import Joy
    from teleop_sim_node.nodes.vr_teleop import VrTeleop

    from gaze_intent_nodes.messages.std import stamp
    from gaze_intent_nodes.qos import STREAM

    ros.add(VrTeleop(context=ros.context, parameter_overrides=[rclpy.parameter.Parameter("latency_s", value=0.0)]))
    helper = ros.node("vr_test_helper")
    poses, joys = [], []
    helper.create_subscription(PoseStamped, "/teleop/controller/pose", poses.append, STREAM)
    helper.create_subscription(Joy, "/teleop/controller/joy", joys.append, STREAM)
    pub = helper.create_publisher(OperatorHand, "/operator/hand", STREAM)
    clock = helper.get_clock()

    def feed(pressed):
        m = OperatorHand()
        m.header.stamp = stamp(clock.now().nanoseconds * 1e-9)
        m.header.frame_id = "world"
        m.pose.position.x, m.pose.position.y, m.pose.position.z = 0.1, 0.2, 0.3
        m.pose.orientation.w = 1.0
        m.trigger, m.trigger_pressed = (1.0, True) if pressed else (0.0, False)
        pub.publish(m)

    helper.create_timer(0.005, lambda: feed(len(joys) > 60))
    assert ros.spin_until(lambda: len(joys) >= 120, timeout_s=10.0)
    t = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in poses]
    assert 60 <= _count_rate(t) <= 110
    xs = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in poses[5:]])
    assert poses[-1].header.frame_id == "world"
    assert np.all(np.abs(xs - [0.1, 0.2, 0.3]) < 0.003) and 0 < xs.std(axis=0).max() < 0.001   # sub-mm jitter
    assert joys[0].buttons[0] == 0 and joys[-1].buttons[0] == 1 and joys[-1].axes[0] == pytest.approx(1.0)


def test_vr_teleop_sim_source_latency():
    from teleop_sim_node.operator.devices import ControllerSample, SimControllerSource
    src = SimControllerSource(latency_s=0.05)
    for k in range(100):
        t = k * 0.01
        src.push(ControllerSample(t, np.array([t, 0.0, 0.0]), np.array([0, 0, 0, 1.0]), 0.0, False))
    s = src.sample(0.5)
    assert s.t == pytest.approx(0.45) and s.position[0] == pytest.approx(0.45)
    assert src.sample(0.01) is None
