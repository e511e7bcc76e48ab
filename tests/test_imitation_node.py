"""Node imitation_policy in-process (issue 18): a view and the gripper in, one target per new
image out on /imitation/target, bad images skipped and counted, bad model files refused at
start-up naming the file and the field."""
import numpy as np
import pytest

torch = pytest.importorskip("torch")


def _models(tmp_path, action="keypose", width=160):
    from gaze_intent_core.imitation import modelfile
    from gaze_intent_core.imitation.mdn import GazeMDN, NetConfig
    from gaze_intent_core.imitation.policy import GazePolicy, PolicyConfig

    torch.manual_seed(0)
    mdn, pol = tmp_path / "mdn.npz", tmp_path / "policy.npz"
    modelfile.save(mdn, GazeMDN(NetConfig()))
    modelfile.save(pol, GazePolicy(PolicyConfig(width=width, action=action)))
    return str(mdn), str(pol)


def _node(ros, **params):
    from rclpy.parameter import Parameter

    from gaze_intent_nodes.nodes.imitation_policy import ImitationPolicyNode
    return ros.add(ImitationPolicyNode(context=ros.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()]))


def _view(t, jpeg):
    from sensor_msgs.msg import CompressedImage

    from gaze_intent_nodes.messages.std import header
    return CompressedImage(header=header(t, "viewer_optical"), format="jpeg", data=list(jpeg))


def test_one_target_per_new_image_and_bad_images_are_skipped(ros, tmp_path):
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import CompressedImage

    from gaze_intent_msgs.msg import GripperCommand
    from gaze_intent_core.imitation.camera import encode_jpeg
    from gaze_intent_nodes.bag.schema import IMITATION_TARGET, OPERATOR_VIEW, WORLD_GRIPPER_POSE
    from gaze_intent_nodes.messages.std import pose_stamped

    mdn, pol = _models(tmp_path)
    node = _node(ros, mdn_file=mdn, policy_file=pol)
    helper = ros.node("imitation_test")
    got = []
    helper.create_subscription(GripperCommand, IMITATION_TARGET, got.append, 10)
    pub_view = helper.create_publisher(CompressedImage, OPERATOR_VIEW, 10)
    pub_pose = helper.create_publisher(PoseStamped, WORLD_GRIPPER_POSE, 10)
    img = np.random.default_rng(0).integers(0, 256, (120, 160, 3), dtype=np.uint8)
    assert ros.spin_until(lambda: pub_view.get_subscription_count() and
                          helper.count_publishers(IMITATION_TARGET), 20.0)
    pub_view.publish(_view(1.5, encode_jpeg(img, 90)))
    ros.spin_for(0.3)
    assert got == []                                    # no gripper pose yet: nothing
    pub_pose.publish(pose_stamped(1.5, "world", [-0.4, 0.0, 0.3], [0, 0, 0, 1]))
    pub_view.publish(_view(1.6, encode_jpeg(img, 90)))
    assert ros.spin_until(lambda: len(got) >= 1, 30.0)
    ros.spin_for(0.5)                                   # several timer periods, no new image
    assert len(got) == 1 and got[0].header.stamp.sec == 1 and got[0].header.stamp.nanosec == 6e8
    p = got[0].pose.position
    assert np.all(np.isfinite([p.x, p.y, p.z])) and got[0].header.frame_id == "world"
    # one at a time: the node looks at the newest image at each timer tick, so a second image
    # sent at once can replace the first before it is looked at
    pub_view.publish(_view(1.7, b"not a jpeg"))
    assert ros.spin_until(lambda: sum(node.diag.counts.values()) >= 1, 30.0)
    pub_view.publish(_view(1.8, encode_jpeg(img[:60, :80], 90)))
    assert ros.spin_until(lambda: sum(node.diag.counts.values()) >= 2, 30.0)
    assert set(node.diag.counts) == {"/operator/view: undecodable", "/operator/view: size"}
    pub_view.publish(_view(1.9, encode_jpeg(img, 90)))
    assert ros.spin_until(lambda: len(got) >= 2, 30.0)  # still running after a bad image
    assert got[1].header.stamp.nanosec == pytest.approx(9e8, abs=10)
    assert node.published == 2


def test_bad_model_files_are_refused_at_start_up_naming_file_and_field(ros, tmp_path):
    from gaze_intent_nodes.params import ParameterError

    mdn, pol = _models(tmp_path)
    with pytest.raises(ParameterError, match="'policy_file' required"):
        _node(ros, mdn_file=mdn)
    with pytest.raises(ParameterError, match="model file %s: kind: 'mdn' is not a policy" % mdn):
        _node(ros, mdn_file=mdn, policy_file=mdn)
    (tmp_path / "junk.npz").write_bytes(b"junk")
    with pytest.raises(ParameterError, match="junk.npz: cannot be read as an npz"):
        _node(ros, mdn_file=mdn, policy_file=str(tmp_path / "junk.npz"))
    (tmp_path / "w").mkdir()
    _, small = _models(tmp_path / "w", width=120)
    with pytest.raises(ParameterError, match="policy.npz: config: image 120x120, the MDN"):
        _node(ros, mdn_file=mdn, policy_file=small)
