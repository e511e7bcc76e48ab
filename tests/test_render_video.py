"""tools.render_video: a real bag (BagWriter, CDR from rclpy) -> an MP4 whose frames show the
scene through the viewer camera, the gaze point, the intention bars and alpha."""
import os

import cv2
import numpy as np
import pytest

import rclpy  # noqa: F401
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from gaze_intent_msgs.msg import ArbitrationState, GazeSample, IntentEstimate, SceneObject, SceneState  # noqa: E402
from gaze_intent_core.aoi.examples import direction_to, lined_up_scene  # noqa: E402
from gaze_intent_nodes.bag.writer import BagWriter  # noqa: E402
from gaze_intent_nodes.live.video import Camera, render_frame  # noqa: E402
from gaze_intent_nodes.tools import render_video  # noqa: E402

CYL1 = (0.0, 0.3, 0.1)


def _set_pose(p, pos, quat):
    p.position.x, p.position.y, p.position.z = (float(c) for c in pos)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (float(c) for c in quat)


def _stamp(m, t):
    m.header.stamp.sec, m.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))


def _messages(t):
    desc = lined_up_scene()
    scene = SceneState(scene_name="lined_up", viewer_hfov=1.2, trial_id=1, display=2)
    _set_pose(scene.viewer_pose, desc.viewer_position, desc.viewer_quat)
    for o in desc.objects:
        so = SceneObject(name=o.name, kind=o.kind, index=o.index, shape=o.shape,
                         dimensions=[float(d) for d in o.dimensions], visible=o.visible)
        so.color.r, so.color.g, so.color.b, so.color.a = (0.0, 0.0, 1.0, 1.0) if o.name == "cylinder_1" else (
            0.6, 0.6, 0.6, 1.0)
        _set_pose(so.pose, o.position, o.quat)
        scene.objects.append(so)
    grip = PoseStamped()
    _set_pose(grip.pose, (0.0, 0.0, 0.35), (0.0, 0.0, 0.0, 1.0))
    gaze = GazeSample(valid=True, confidence=0.9)
    gaze.direction.x, gaze.direction.y, gaze.direction.z = direction_to(desc, CYL1)
    est = IntentEstimate(intent_names=["pick_0", "pick_1", "pick_2"], probabilities=[0.1, 0.8, 0.1],
                         log_likelihoods=[-2.0, -1.0, -2.0], winner=1,
                         winner_name="pick_1", confident=True, confidence=0.8)
    arb = ArbitrationState(mode=1, mode_name="blend", alpha=0.5, assisted_goal="pick_1", assisted_goal_index=1)
    for m in (scene, grip, gaze, est, arb):
        _stamp(m, t)
    return desc, {"/world/scene": scene, "/world/gripper/pose": grip, "/gaze/sample": gaze,
                  "/intent/estimate": est, "/arbitration/state": arb}


def _write_bag(path, topics=render_video.TOPICS, seconds=1.0, rate_hz=20):
    with BagWriter(path) as w:
        for topic in topics:
            w.add_topic(topic)
        for k in range(int(seconds * rate_hz)):
            t = 10.0 + k / rate_hz
            for topic, m in _messages(t)[1].items():
                if topic in topics:
                    w.write(topic, int(round(t * 1e9)), serialize_message(m))


def test_frame_shows_the_object_the_gaze_point_and_the_bars():
    desc, msgs = _messages(10.0)
    img = render_frame(msgs["/world/scene"], msgs["/world/gripper/pose"].pose, None, msgs["/intent/estimate"],
                       msgs["/arbitration/state"], 640, 360)
    cam = Camera(msgs["/world/scene"], 640, 360)
    u, v = np.round(cam.project_viewer(cam.to_viewer(np.array(CYL1)))).astype(int)
    b, g, r = img[v, u].astype(int)
    assert b > 120 and g < 60 and r < 60          # cylinder_1 (blue) is where the camera puts its centre
    with_gaze = render_frame(msgs["/world/scene"], msgs["/world/gripper/pose"].pose, msgs["/gaze/sample"],
                             None, None, 640, 360)
    ring = with_gaze[v - 12:v + 13, u - 12:u + 13].astype(int)
    assert ((ring[..., 2] > 180) & (ring[..., 0] < 80)).sum() > 20    # the red gaze ring around it
    # the winner's bar (pick_1, p = 0.8) is filled four fifths of its height, pick_0's one tenth
    col = lambda x: (img[248:339, x].astype(int) == (200, 120, 40)).all(axis=1).sum()   # bar fill colour
    assert col(10 + 48 + 20) == pytest.approx(0.8 * 90, abs=3)
    assert col(10 + 20) == pytest.approx(0.1 * 90, abs=3)


def test_render_video_writes_an_mp4_from_a_bag_and_never_overwrites(tmp_path):
    bag = str(tmp_path / "session")
    _write_bag(bag)
    out = str(tmp_path / "session.mp4")
    assert render_video.main([bag, "--fps", "10"]) == 0            # default output: BAG.mp4 beside the bag
    cap = cv2.VideoCapture(out)
    n = 0
    ok, frame = cap.read()
    while ok:
        n += 1
        last = frame
        ok, frame = cap.read()
    cap.release()
    assert n == pytest.approx(10, abs=1) and last.shape == (360, 640, 3)
    size = os.path.getsize(out)
    assert render_video.main([bag, "--out", out]) == 2                  # refused, file kept
    assert os.path.getsize(out) == size


def test_a_bag_without_the_scene_is_a_clear_error(tmp_path, capsys):
    bag = str(tmp_path / "no_scene")
    _write_bag(bag, topics=("/gaze/sample",))
    assert render_video.main([bag]) == 2
    err = capsys.readouterr().err
    assert "no /world/scene" in err and len(err.strip().splitlines()) == 1
    assert not os.path.exists(bag + ".mp4")
