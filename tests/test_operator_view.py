"""The operator's view (/operator/view, world.view): the camera geometry agrees with the
rendered image and the operator's gaze, the fast generator records it (and nothing of it
when off), and the live world node's images are recorded by the bag recorder and decode."""
import os
import signal
import subprocess

import numpy as np
import pytest

from gaze_intent_nodes.bag.schema import deserialize

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VIEW_TOPICS = ("/operator/view", "/operator/view/camera_info")


def _world(scene="lined_up"):
    from teleop_sim_node.world.scene import load_scene
    from teleop_sim_node.world.sim import GripperWorld

    w = GripperWorld(load_scene(scene), 0.01, 3, seed=1)
    for _ in range(5):
        w.step(0.01)
    return w


def test_direction_and_pixel_are_inverse_and_the_centre_is_the_optical_axis():
    from teleop_sim_node.world.view import ViewCamera

    w = _world()
    cam = ViewCamera.from_scene(w.scene, 160, 120)
    assert np.allclose(cam.project_direction([1.0, 0.0, 0.0]), [80.0, 60.0])
    uv = np.array([[0.0, 0.0], [159.5, 3.0], [40.2, 110.7]])
    assert np.allclose(cam.project_direction(cam.direction_of_pixel(uv)), uv)
    # the image spans the scene's horizontal field of view
    left, right = cam.direction_of_pixel(np.array([[0.0, 60.0], [160.0, 60.0]]))
    assert np.degrees(np.arccos(left @ right)) == pytest.approx(np.degrees(w.scene.viewer_hfov))
    assert np.isnan(cam.project_direction([-1.0, 0.0, 0.0])).all()
    with pytest.raises(ValueError, match="at least 8 x 8"):
        ViewCamera.from_scene(w.scene, 4, 120)


@pytest.mark.parametrize("scene", ["lined_up", "triangle"])
def test_the_gaze_at_an_object_lands_on_that_object_in_the_rendered_image(scene):
    """Gaze directions toward each cylinder, in the operator's own viewer geometry
    (operator.viewgeom, as the operator model computes them), projected into the
    PyBullet image: the pixel there has that cylinder's colour."""
    from teleop_sim_node.operator.viewgeom import direction_to
    from teleop_sim_node.world.view import OperatorView, decode_jpeg

    w = _world(scene)
    view = OperatorView(w, 160, 120, quality=95)
    rgb, jpeg = view.frame()
    assert rgb.shape == (120, 120 * 4 // 3, 3) and rgb.dtype == np.uint8
    decoded = decode_jpeg(jpeg)
    assert decoded.shape == rgb.shape and np.abs(decoded.astype(int) - rgb).mean() < 4.0
    st = w.state()
    colours = np.asarray(st.colors)[:, :3] * 255.0
    for i, centre in enumerate(st.cylinder_positions):
        d = direction_to(centre, w.scene.viewer_position, w.scene.viewer_orientation)
        u, v = view.camera.project_direction(d)
        assert 0 <= u < 160 and 0 <= v < 120
        px = rgb[int(v), int(u)].astype(float)
        # lit and shaded by TinyRenderer: compare hue by the nearest colour of the scene's cylinders
        norm = px / max(1.0, px.sum())
        nearest = int(np.argmin([np.linalg.norm(norm - c / c.sum()) for c in colours]))
        assert nearest == i, "gaze at cylinder %d lands on pixel %s of colour %s" % (i, (u, v), px)
    assert view.camera.project_point(st.cylinder_positions[0]) == pytest.approx(
        view.camera.project_direction(direction_to(st.cylinder_positions[0], w.scene.viewer_position,
                                                   w.scene.viewer_orientation)))


def test_camera_info_matches_the_camera():
    from teleop_sim_node.world import messages as m
    from teleop_sim_node.world.view import ViewCamera

    cam = ViewCamera.from_scene(_world().scene, 160, 120)
    info = m.view_info_msg(cam, 1.25)
    assert (info.width, info.height) == (160, 120)
    assert info.k[0] == pytest.approx(cam.f) and info.k[2] == pytest.approx(79.5) and info.k[5] == pytest.approx(59.5)
    assert info.header.stamp.sec == 1 and info.header.stamp.nanosec == 250_000_000


def _generate(path, view_rate):
    from teleop_sim_node.world.protocol import Schedule, TrialSpec
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.datagen.generate import profile_path
    from gaze_intent_experiments.datagen.loop import SessionLoop, SessionSpec

    with BagWriter(str(path)) as w:
        spec = SessionSpec("lined_up", profile_path("op1"), Schedule([TrialSpec("lined_up", 1, 0, seed=5)]).trials,
                           11, 0.5, view_rate=view_rate)
        loop = SessionLoop(spec, writer=w)
        loop.run()
    return loop


def _read(bag, topics):
    from rosbags.rosbag2 import Reader

    out = {t: [] for t in topics}
    with Reader(str(bag)) as r:
        conns = [c for c in r.connections if c.topic in topics]
        # (rosbags reads every connection when given none)
        for c, t, raw in r.messages(connections=conns) if conns else ():
            out[c.topic].append((t, deserialize(raw, c.msgtype)))
        have = {c.topic for c in r.connections}
    return out, have


@pytest.mark.slow
def test_generated_bag_has_decodable_images_at_the_rate_and_the_gaze_on_the_fixated_object(tmp_path):
    """A generated trial with --view-rate 10: one image and one CameraInfo per 0.1 s of sim
    time, JPEGs that decode to the camera size, and during fixations of a cylinder the
    recorded eye direction projected into the image lands on that cylinder's colour most
    of the time. Without the option the bag has no view connection at all."""
    from teleop_sim_node.world.view import ViewCamera, decode_jpeg

    loop = _generate(tmp_path / "view", 10.0)
    got, have = _read(tmp_path / "view", VIEW_TOPICS + ("/operator/eye", "/world/scene"))
    imgs, infos = got["/operator/view"], got["/operator/view/camera_info"]
    sim_s = loop.world.time
    assert abs(len(imgs) - 10 * sim_s) <= 2 and len(infos) == len(imgs)
    stamps = [t for t, _ in imgs]
    assert stamps == sorted(stamps) and all(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec ==
                                            pytest.approx(t * 1e-9) for t, m in imgs)
    cam = ViewCamera.from_scene(loop.world.scene, 160, 120)
    assert infos[0][1].k[0] == pytest.approx(cam.f) and imgs[0][1].format == "jpeg"
    scene = got["/world/scene"][-1][1]
    colours = {o.name: np.array([o.color.r, o.color.g, o.color.b]) for o in scene.objects if o.kind == 0}
    eyes = got["/operator/eye"]
    hits = total = 0
    k = 0
    for t, img in imgs:
        while k + 1 < len(eyes) and eyes[k + 1][0] <= t:
            k += 1
        eye = eyes[k][1]
        if eye.movement != 0 or eye.fixated not in colours or abs(eyes[k][0] - t) > 20_000_000:
            continue
        rgb = decode_jpeg(img.data)
        assert rgb.shape == (120, 160, 3)
        u, v = cam.project_direction([eye.direction.x, eye.direction.y, eye.direction.z])
        if not (0 <= u < 160 and 0 <= v < 120):
            continue
        px = rgb[int(v), int(u)].astype(float)
        norm = px / max(1.0, px.sum())
        nearest = min(colours, key=lambda n: np.linalg.norm(norm - colours[n] / colours[n].sum()))
        total += 1
        hits += nearest == eye.fixated
    assert total >= 10 and hits / total > 0.7, (hits, total)

    _generate(tmp_path / "off", 0.0)
    _, have_off = _read(tmp_path / "off", VIEW_TOPICS)
    assert not set(VIEW_TOPICS) & have_off and set(VIEW_TOPICS) <= have


@pytest.mark.process
@pytest.mark.slow
def test_live_world_view_is_recorded_by_the_bag_recorder_and_decodes(ros, tmp_path):
    """The world node with camera_rate 10 in this process, the bag recorder as its own
    process over Fast DDS: the bag holds /operator/view JPEGs that decode to 160 x 120 and
    their CameraInfo, stamped on sim time, about 10 per sim second."""
    from rclpy.parameter import Parameter
    from teleop_sim_node.nodes.gripper_world import GripperWorldNode
    from teleop_sim_node.world.view import decode_jpeg

    bag = str(tmp_path / "live")
    proc = subprocess.Popen([os.path.join(REPO, "scripts", "bag_recorder.sh"), "--ros-args", "-p",
                             "use_sim_time:=true", "-p", "output:=" + bag, "-p",
                             "topics:=['/clock','/operator/view','/operator/view/camera_info']"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        world = ros.add(GripperWorldNode(context=ros.context, parameter_overrides=[
            Parameter("camera_rate", Parameter.Type.DOUBLE, 10.0),
            Parameter("start_when_matched", Parameter.Type.STRING, "/clock:1"),
        ]))
        got = []
        probe = ros.node("view_probe")
        from sensor_msgs.msg import CompressedImage
        from gaze_intent_nodes import qos
        probe.create_subscription(CompressedImage, "/operator/view", got.append, qos.STREAM)
        # the recorder subscribed (the world's start condition) and 3 s of sim time went by
        assert ros.spin_until(lambda: len(got) >= 30, 120.0), "only %d images" % len(got)
        sim_s = world.world.time
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    msgs, _ = _read(bag, VIEW_TOPICS)
    imgs, infos = msgs["/operator/view"], msgs["/operator/view/camera_info"]
    assert len(imgs) >= 20 and len(imgs) <= 10 * sim_s + 2 and len(infos) >= 20
    for t, img in imgs[:5]:
        assert decode_jpeg(img.data).shape == (120, 160, 3)
        stamp = img.header.stamp.sec + 1e-9 * img.header.stamp.nanosec
        assert 0.0 < stamp <= sim_s + 1e-6
        # recorded on sim time (use_sim_time): the bag time is the /clock time at arrival, near the stamp
        assert abs(t * 1e-9 - stamp) < 1.0
    assert infos[0][1].width == 160 and infos[0][1].height == 120
