"""intent_estimator with model_kind lstm, in-process (issue 17): scripted scene, gaze, controller,
gripper and Joy in, the LSTM estimator's estimates out; bad models refused at start-up."""
import math
import os

import numpy as np
import pytest

pytest.importorskip("torch")

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EYE = np.array([-1.1, 0.0, 0.75])
PICK = [(0.3, 0.25), (0.0, 0.25), (-0.3, 0.25)]
PLACE = [(0.3, -0.25), (0.0, -0.25), (-0.3, -0.25)]


def _stamp(t):
    from builtin_interfaces.msg import Time

    return Time(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))


def _scene():
    from gaze_intent_msgs.msg import SceneObject, SceneState

    from gaze_intent_core.geometry import look_at_matrix, matrix_to_quat

    q = matrix_to_quat(look_at_matrix(EYE, (0.05, 0.0, 0.0)))
    s = SceneState(scene_name="lined_up", configuration="lined_up", trial_id=1, display=2)
    s.header.stamp = _stamp(0.0)
    s.viewer_pose.position.x, s.viewer_pose.position.y, s.viewer_pose.position.z = EYE
    o = s.viewer_pose.orientation
    o.x, o.y, o.z, o.w = q
    objs = []
    for kind, pos, r, prefix in ((0, PICK, 0.05, "cylinder_"), (1, PLACE, 0.06, "place_")):
        for i, (x, y) in enumerate(pos):
            ob = SceneObject(name="%s%d" % (prefix, i), kind=kind, index=i, dimensions=[r, r, 0.2])
            ob.pose.position.x, ob.pose.position.y = x, y
            objs.append(ob)
    objs.append(SceneObject(name="gripper", kind=2, index=0))
    s.objects = objs
    return s, q


def _aoi(t, n_pick=3):
    from gaze_intent_msgs.msg import AoiLikelihoods

    names = ["cylinder_%d" % i for i in range(n_pick)] + ["place_%d" % j for j in range(3)] + ["gripper"]
    m = AoiLikelihoods(names=names, kinds=[0] * n_pick + [1] * 3 + [2], indices=list(range(n_pick)) + [0, 1, 2, 0],
                       likelihoods=[0.0] * len(names), valid=True)
    m.header.stamp = _stamp(t)
    return m


def _script(n=40, target=1):
    """[(topic, msg)] in publishing order: per 10 ms a gaze sample at pick `target`, the controller and
    gripper moving toward it, a released trigger, then the AoI sample of that stamp."""
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import Joy

    from gaze_intent_msgs.msg import GazeSample
    from gaze_intent_core.geometry import quat_to_matrix

    scene, q = _scene()
    R = quat_to_matrix(q)
    goal = np.array([PICK[target][0], PICK[target][1], 0.0])
    d = R.T @ ((goal - EYE) / np.linalg.norm(goal - EYE))
    out = []
    start = np.array([-0.4, 0.0, 0.3])
    for k in range(n):
        t = 1.0 + 0.01 * k
        g = GazeSample(valid=True, status=0, confidence=1.0)
        g.header.stamp = _stamp(t)
        g.direction.x, g.direction.y, g.direction.z = d
        p = start + (goal + [0, 0, 0.1] - start) * min(1.0, k / 60.0)
        poses = []
        for _ in range(2):
            ps = PoseStamped()
            ps.header.stamp = _stamp(t)
            ps.header.frame_id = "world"
            ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = p
            poses.append(ps)
        j = Joy(buttons=[0])
        j.header.stamp = _stamp(t)
        out += [("/gaze/sample", g), ("/teleop/controller/pose", poses[0]), ("/world/gripper/pose", poses[1]),
                ("/teleop/controller/joy", j), ("/gaze/aoi", _aoi(t))]
    return scene, out


def _node(ros, **params):
    from rclpy.parameter import Parameter

    from gaze_intent_nodes.nodes.intent_estimator import IntentEstimatorNode

    return IntentEstimatorNode(context=ros.context,
                               parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


@pytest.fixture
def model_file(tmp_path):
    from gaze_intent_core.learned.heatmap import HeatmapModel

    p = str(tmp_path / "lstm.npz")
    HeatmapModel("both", hidden=16, channels=4, seed=4, meta={"name": "test"}).save(p)
    return p


def _run(ros, node, scene, script):
    """Publish the scene, then the script's messages of the topics the node's estimator reads
    (`inputs`, types and QoS kinds from bag.schema's TOPICS) and /gaze/aoi, through a helper node;
    the estimates received, in order. Shared by the lstm and fused node tests."""
    from gaze_intent_msgs.msg import IntentEstimate
    from gaze_intent_nodes.bag.schema import GAZE_AOI, TOPIC_BY_NAME, WORLD_SCENE, msg_class
    from gaze_intent_nodes.qos import BY_KIND, STREAM

    helper = ros.node("feeder")
    got = []
    helper.create_subscription(IntentEstimate, "/intent/estimate", got.append, STREAM)
    specs = [TOPIC_BY_NAME[t] for t in (*node.core.inputs, GAZE_AOI)]
    pubs = {s.topic: helper.create_publisher(msg_class(s.msgtype), s.topic, BY_KIND[s.qos]) for s in specs}
    assert ros.spin_until(lambda: all(p.get_subscription_count() for p in pubs.values())
                          and node.pub.get_subscription_count(), 10.0)
    pubs[WORLD_SCENE].publish(scene)
    assert ros.spin_until(lambda: node.core.scene is not None, 10.0)
    for topic, msg in script:
        if topic not in pubs:
            continue
        n_before = len(got)
        pubs[topic].publish(msg)
        if topic == GAZE_AOI:
            assert ros.spin_until(lambda: len(got) > n_before, 10.0), "no estimate for %s" % msg.header.stamp
    return got


def _reference(estimator, params, scene, script):
    """The estimates of the same messages straight into the estimator, in the same order."""
    ref = estimator.from_params(params)
    ref.on_input("/world/scene", scene)
    want = []
    for topic, msg in script:
        if topic == "/gaze/aoi":
            want.append(ref.estimate(msg))
        elif topic in estimator.inputs:
            assert ref.on_input(topic, msg)
    return want


def test_lstm_node_gives_the_estimators_estimates(ros, model_file):
    from gaze_intent_core.learned.heatmap_estimator import LstmEstimator

    node = ros.add(_node(ros, model_kind="lstm", model_file=model_file, kappa=0.0))
    scene, script = _script()
    got = _run(ros, node, scene, script)
    want = _reference(LstmEstimator, dict(model_file=model_file, kappa=0.0, rate_hz=100.0), scene,
                      script)
    assert len(got) == len(want) == 40
    assert all(g.model_kind == "lstm" and g.input_status == 0 for g in got)
    assert list(got[0].intent_names) == ["pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"]
    assert [g.header.stamp.nanosec for g in got] == [m.header.stamp.nanosec for t, m in script if t == "/gaze/aoi"]
    assert np.allclose([list(g.probabilities) for g in got], [w.probabilities for w in want], atol=1e-6)
    assert [g.winner for g in got] == [w.winner for w in want]
    assert all(0 <= g.winner <= 2 for g in got)             # threshold 0, trigger released: a pick
    assert all(p == 0.0 for g in got for p in g.probabilities[3:])
    assert [g.window_samples for g in got] == [min(k + 1, 25) for k in range(40)]
    assert got[0].kappa == 0.0 and math.isclose(got[0].window_s, 0.25)


def test_lstm_node_refuses_a_layout_the_scene_does_not_have(ros, model_file):
    node = ros.add(_node(ros, model_kind="lstm", model_file=model_file))
    scene, script = _script(n=3)
    bad = _aoi(1.05, n_pick=4)         # four pickables, the scene has three
    got = _run(ros, node, scene, script + [("/gaze/aoi", bad)])
    assert [g.input_status for g in got] == [0, 0, 0, 3]
    assert got[-1].winner == -1 and all(p == 0.0 for p in got[-1].probabilities)
    assert got[0].kappa == 0.5                              # not given: the default mass threshold


@pytest.mark.skipif(not os.path.exists(os.path.join(REPO, "models", "heatmap_M3.npz")),
                    reason="models/heatmap_M3.npz not trained")
def test_trained_m3_names_the_gazed_and_approached_pick_target(ros):
    node = ros.add(_node(ros, model_kind="lstm", model_file=os.path.join(REPO, "models", "heatmap_M3.npz"),
                         kappa=0.0))
    scene, script = _script(n=60, target=0)
    got = _run(ros, node, scene, script)
    assert [g.winner for g in got[-10:]] == [0] * 10


def test_lstm_node_refuses_bad_model_and_threshold_at_start_up(ros, model_file, tmp_path):
    with pytest.raises(ValueError, match=r"semantic.npz: format .gaze_intent_nodes.hmm., expected"):
        _node(ros, model_kind="lstm", model_file=os.path.join(REPO, "models", "semantic.npz"))
    with pytest.raises(ValueError, match="kappa 1.5: .*heat-map mass in"):
        _node(ros, model_kind="lstm", model_file=model_file, kappa=1.5)
    with pytest.raises(ValueError, match="lstm.npz: metadata.json"):
        _node(ros, model_kind="semantic", model_file=model_file)
    with pytest.raises(FileNotFoundError, match="absent.npz"):
        _node(ros, model_kind="lstm", model_file=str(tmp_path / "absent.npz"))
