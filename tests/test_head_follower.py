"""Issue 22 in the graph: the operator's head (operator.head), seed 004's learner on it
(gaze_following.head_follower), its files, and the gaze_follower node in-process."""
import math

import numpy as np
import pytest

import rclpy  # noqa: F401  (make test sources the workspace: a missing rclpy is an error, not a skip)

from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from gaze_intent_msgs.msg import AoiLikelihoods, GazeSample  # noqa: E402
from gaze_intent_core.aoi.examples import direction_to, lined_up_scene  # noqa: E402
from gaze_intent_core.gaze_following.head_follower import FollowerConfig, HeadGazeFollower  # noqa: E402
from gaze_intent_core.geometry import quat_to_matrix  # noqa: E402
from gaze_intent_nodes import qos  # noqa: E402
from gaze_intent_nodes.params import ParameterError  # noqa: E402
from teleop_sim_node.operator.head import HeadModel, HeadState, replay_head  # noqa: E402
from teleop_sim_node.operator.profile import HeadParams, load_profile  # noqa: E402

from test_eye_tracker_node import scene_msg  # noqa: E402


def unit(az_deg, el_deg):
    a, e = math.radians(az_deg), math.radians(el_deg)
    return (math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e))


def still_head(**kw):
    p = dict(follow_gain=0.5, eye_only_range_deg=10.0, time_constant_s=0.05, sway_sd_deg=0.0, sway_time_s=1.0)
    p.update(kw)
    return HeadModel(HeadParams(**p), np.random.default_rng(0))


def settle(head, direction, t0, fixating=True, seconds=1.0):
    state = None
    for k in range(int(seconds * 100)):
        state = head.step(t0 + 0.01 * k, direction, fixating and k > 0)
    return state


def test_head_moves_only_for_shifts_beyond_the_eye_only_range_by_its_gain():
    head = still_head()
    s = settle(head, unit(8.0, 0.0), 0.0)                  # within the 10 deg range: eyes alone
    assert abs(math.degrees(s.azimuth)) < 1e-9
    s = settle(head, unit(30.0, 0.0), 1.0)                 # 30 deg: the head takes 0.5 of the 20 beyond
    assert math.degrees(s.azimuth) == pytest.approx(10.0, abs=1e-3)
    assert math.degrees(s.elevation) == pytest.approx(0.0, abs=1e-9)
    s = settle(head, unit(15.0, 0.0), 2.0)                 # 5 deg from where the head points: no move
    assert math.degrees(s.azimuth) == pytest.approx(10.0, abs=1e-3)


def test_head_lags_and_a_saccade_or_blink_does_not_move_it():
    head = still_head(time_constant_s=0.2)
    settle(head, unit(30.0, 0.0), 0.0, fixating=False)     # never a fixation: the target stays
    assert head.step(1.0, unit(30.0, 0.0), False).azimuth == 0.0
    head.step(1.01, unit(30.0, 0.0), True)                 # a fixation starts: target 10 deg, from t = 1
    s = head.step(1.2, unit(30.0, 0.0), True)              # one time constant on: 1 - 1/e of the way
    assert math.degrees(s.azimuth) == pytest.approx(10.0 * (1 - math.exp(-1.0)), rel=1e-6)


def test_head_quaternion_turns_the_viewer_x_axis_to_its_direction():
    for az, el in ((0.3, 0.2), (-0.5, -0.3), (1.0, 0.7)):
        s = HeadState(0.0, az, el)
        np.testing.assert_allclose(quat_to_matrix(np.array(s.quat))[:, 0], s.direction, atol=1e-12)


def test_replay_of_an_eye_stream_is_deterministic_and_every_profile_has_a_head(repo_root):
    prof = load_profile(repo_root + "/config/operators/op1.yaml")
    eyes = [(0.01 * k, unit(25.0 * math.sin(0.02 * k), 5.0), k % 30 != 0) for k in range(500)]
    a, b = replay_head(prof.head, 7, eyes), replay_head(prof.head, 7, eyes)
    assert a == b and replay_head(prof.head, 8, eyes) != a
    assert max(abs(s.azimuth) for s in a) > math.radians(3.0)        # op1's head does turn


def synthetic_pairs(rng, n):
    """Head poses and the gaze a 'person' with head gain 1/1.6 and a fixed offset shows."""
    head = np.radians(rng.uniform([-10, -6], [10, 12], size=(n, 2)))
    gaze = head * 1.6 + np.radians([1.0, 2.0]) + np.radians(rng.normal(0, 1.0, size=(n, 2)))
    return head, gaze


def angle_deg(a, b):
    return math.degrees(math.acos(max(-1.0, min(1.0, float(np.dot(a, b))))))


def test_the_learner_maps_head_to_gaze_better_than_the_head_itself_and_than_chance():
    rng = np.random.default_rng(3)
    follower = HeadGazeFollower(FollowerConfig(), seed=1)
    head, gaze = synthetic_pairs(rng, 40000)
    for k, (h, g) in enumerate(zip(head, gaze)):
        follower.learn(0.05 * k, h[0], h[1], unit(*np.degrees(g)))
    head, gaze = synthetic_pairs(rng, 500)
    learned = [angle_deg(follower.estimate(*h).direction, unit(*np.degrees(g))) for h, g in zip(head, gaze)]
    raw = [angle_deg(unit(*np.degrees(h)), unit(*np.degrees(g))) for h, g in zip(head, gaze)]
    untrained = HeadGazeFollower(FollowerConfig(), seed=1)
    chance = [angle_deg(untrained.estimate(*h).direction, unit(*np.degrees(g))) for h, g in zip(head, gaze)]
    print("median error: learned %.1f, head itself %.1f, untrained %.1f deg"
          % (np.median(learned), np.median(raw), np.median(chance)))
    assert np.median(learned) < 0.85 * np.median(raw) and np.median(learned) < 0.5 * np.median(chance)


def test_follower_file_round_trip_and_refusals(tmp_path):
    f = HeadGazeFollower(FollowerConfig(gaze_step_deg=4.0), seed=2)
    for k in range(300):
        f.learn(0.05 * k, 0.01 * (k % 20), 0.0, unit(5.0, 0.0))
    path = str(tmp_path / "follower.npz")
    f.save(path)
    g = HeadGazeFollower.load(path)
    assert g.config == f.config and g.decisions == f.decisions
    assert g.estimate(0.1, 0.05) == f.estimate(0.1, 0.05)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"\x00not a zip" * 10)
    with pytest.raises(ValueError, match="junk.npz"):
        HeadGazeFollower.load(str(junk))
    other = tmp_path / "other.npz"
    np.savez(other, M=np.zeros((2, 2)), w=np.zeros(2), meta=np.array('{"format": "x", "version": 1}'))
    with pytest.raises(ValueError, match="format"):
        HeadGazeFollower.load(str(other))
    data = dict(np.load(path, allow_pickle=False))
    data["M"] = data["M"][:, :-1]
    np.savez(tmp_path / "shape.npz", **data)
    with pytest.raises(ValueError, match="M must be finite with shape"):
        HeadGazeFollower.load(str(tmp_path / "shape.npz"))


def head_msg(node, az_deg, el_deg):
    m = PoseStamped()
    m.header.stamp = node.get_clock().now().to_msg()
    m.header.frame_id = "viewer"
    q = HeadState(0.0, math.radians(az_deg), math.radians(el_deg)).quat
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = q
    return m


def test_gaze_follower_node_learns_from_gaze_and_publishes_attention_as_aoi(ros, tmp_path):
    from gaze_intent_nodes.nodes.gaze_follower import GazeFollower

    desc = lined_up_scene()
    save = str(tmp_path / "learned.npz")
    node = ros.add(GazeFollower(context=ros.context, parameter_overrides=[Parameter("save_file", value=save)]))
    io = ros.node("fake_operator")
    pub_head = io.create_publisher(PoseStamped, "/operator/head", qos.STREAM)
    pub_gaze = io.create_publisher(GazeSample, "/gaze/sample", qos.STREAM)
    io.create_publisher(type(scene_msg(desc)), "/world/scene", qos.LATCHED).publish(scene_msg(desc))
    grip = PoseStamped()
    grip.pose.position.z, grip.pose.orientation.w = 0.35, 1.0
    io.create_publisher(PoseStamped, "/world/gripper/pose", qos.STREAM).publish(grip)
    samples, aois = [], []
    io.create_subscription(GazeSample, "/gaze_follower/sample", samples.append, qos.STREAM)
    io.create_subscription(AoiLikelihoods, "/gaze_follower/aoi", aois.append, qos.STREAM)
    assert ros.spin_until(lambda: len(samples) >= 3, timeout_s=20)
    assert all(not s.valid and s.status == GazeSample.STATUS_LOST for s in samples)    # no head yet
    target = direction_to(desc, (0.0, 0.3, 0.1))                                      # cylinder_1

    def teach():
        pub_head.publish(head_msg(io, 0.0, 0.0))
        g = GazeSample()
        g.header.stamp = io.get_clock().now().to_msg()
        g.direction.x, g.direction.y, g.direction.z = (float(c) for c in target)
        g.valid = True
        pub_gaze.publish(g)

    io.create_timer(0.01, teach)
    assert ros.spin_until(lambda: node.follower.decisions >= 40, timeout_s=60)
    assert ros.spin_until(lambda: aois and aois[-1].valid, timeout_s=20)
    assert list(aois[-1].names)[:3] == ["a0", "a1", "a2"] and aois[-1].sigma_deg == 8.0
    assert node.diag.counts.get("decisions", 0) >= 40
    node.destroy_node()                     # writes save_file (the fixture's second destroy does not)
    assert HeadGazeFollower.load(save).decisions == node.follower.decisions


def test_gaze_follower_refuses_a_bad_follower_file_and_an_existing_save_file(ros, tmp_path):
    from gaze_intent_nodes.nodes.gaze_follower import GazeFollower

    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"garbage")
    with pytest.raises(ParameterError, match="junk.npz"):
        GazeFollower(context=ros.context, parameter_overrides=[Parameter("follower_file", value=str(junk))])
    with pytest.raises(ParameterError, match="exists"):
        GazeFollower(context=ros.context, parameter_overrides=[Parameter("save_file", value=str(junk))])
