"""live_view: the conversions (gaze hit, scene entities) and the node served to a real
Foxglove WebSocket client (the `websockets` library speaking the protocol: subprotocol
foxglove.sdk.v1, serverInfo + advertise, subscribe, binary message data frames)."""
import json
import struct
import threading

import numpy as np
import pytest

import rclpy  # noqa: F401  (a missing rclpy is an error, not a skip)
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from websockets.sync.client import connect  # noqa: E402

from gaze_intent_msgs.msg import (AoiLikelihoods, ArbitrationState, GazeSample, IntentEstimate,  # noqa: E402
                                  SceneObject, SceneState)
from gaze_intent_nodes import qos  # noqa: E402
from gaze_intent_core.aoi.examples import direction_to, lined_up_scene  # noqa: E402
from gaze_intent_nodes.live import convert  # noqa: E402
from gaze_intent_nodes.nodes.live_view import LiveViewNode  # noqa: E402

SUBPROTOCOL = "foxglove.sdk.v1"
TOPICS = {"/live/scene", "/live/gaze", "/live/assist", "/live/aoi", "/live/intent", "/live/arbitration"}


def _set_pose(p, pos, quat):
    p.position.x, p.position.y, p.position.z = (float(c) for c in pos)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (float(c) for c in quat)


def _scene_msg(desc, sec=5):
    m = SceneState(scene_name="lined_up", viewer_hfov=1.0)
    m.header.frame_id = "world"
    m.header.stamp.sec = sec
    _set_pose(m.viewer_pose, desc.viewer_position, desc.viewer_quat)
    for o in desc.objects:
        so = SceneObject(name=o.name, kind=o.kind, index=o.index, shape=o.shape,
                         dimensions=[float(d) for d in o.dimensions], visible=o.visible)
        so.color.r, so.color.g, so.color.b, so.color.a = 0.5, 0.5, 0.5, 1.0
        _set_pose(so.pose, o.position, o.quat)
        m.objects.append(so)
    return m


def _gaze_msg(direction, sec=5, nanosec=10_000_000, valid=True):
    g = GazeSample(valid=valid, status=0 if valid else 1, confidence=0.9)
    g.header.stamp.sec, g.header.stamp.nanosec = sec, nanosec
    g.direction.x, g.direction.y, g.direction.z = (float(c) for c in direction)
    return g


def test_gaze_hit_is_on_the_looked_at_cylinder():
    desc = lined_up_scene()
    scene = _scene_msg(desc)
    hit, name = convert.gaze_hit(scene, direction_to(desc, (0.0, 0.3, 0.1)))
    assert name == "cylinder_1"
    # on the cylinder's surface (radius 5 cm about x=0, y=0.3), facing the viewer (-x side)
    assert np.hypot(hit[0], hit[1] - 0.3) == pytest.approx(0.05, abs=0.005)
    assert hit[0] < 0
    # the table behind: a ray at the table centre meets the table top at z = 0
    hit, name = convert.gaze_hit(scene, direction_to(desc, (0.2, -0.1, 0.0)))
    assert name == "table" and hit == pytest.approx([0.2, -0.1, 0.0], abs=1e-6)
    # looking up, away from everything: no hit
    assert convert.gaze_hit(scene, (0.0, 0.0, 1.0)) == (None, None)


def test_scene_shapes_have_every_object_with_its_size_and_the_gripper_pose():
    desc = lined_up_scene()
    scene = _scene_msg(desc)
    grip = PoseStamped()
    _set_pose(grip.pose, (0.1, 0.2, 0.4), (0.0, 0.0, 0.0, 1.0))
    shapes = {o.name: convert.object_shape(o, grip.pose) for o in scene.objects}
    cyl = shapes["cylinder_1"]
    assert cyl["primitive"] == "cylinder" and cyl["size"] == pytest.approx((0.1, 0.1, 0.2))
    assert cyl["position"] == pytest.approx((0.0, 0.3, 0.1))
    assert shapes["gripper"]["primitive"] == "cube"
    assert shapes["gripper"]["position"] == pytest.approx((0.1, 0.2, 0.4))   # the gripper topic's pose
    assert shapes["table"]["size"] == pytest.approx((1.2, 1.6, 0.05))
    assert shapes["place_0"]["primitive"] == "cylinder" and shapes["place_0"]["size"][2] == pytest.approx(0.005)
    assert convert.scene_update(scene, grip.pose).encode()      # builds a valid Foxglove message


def test_invalid_gaze_draws_no_ray():
    desc = lined_up_scene()
    scene = _scene_msg(desc)
    assert convert.gaze_geometry(scene, _gaze_msg((0, 0, 0), valid=False)) is None
    assert b"gaze invalid" in convert.gaze_update(scene, _gaze_msg((0, 0, 0), valid=False)).encode()
    g = convert.gaze_geometry(scene, _gaze_msg(direction_to(desc, (0.0, 0.3, 0.1))))
    assert g["object"] == "cylinder_1" and np.allclose(g["end"], g["hit"])
    assert np.allclose(g["origin"], desc.viewer_position)


class FoxgloveClient:
    """A Foxglove WebSocket client in a thread: subscribes every advertised channel, decodes the data frames."""

    def __init__(self, ws):
        self.ws = ws
        self.server_info = json.loads(self.ws.recv(timeout=30))
        self.channels = {}
        while len(self.channels) < len(TOPICS):
            msg = json.loads(self.ws.recv(timeout=30))
            if msg["op"] == "advertise":
                self.channels.update({c["id"]: c for c in msg["channels"]})
        self.by_sub = {}
        subs = []
        for i, (cid, c) in enumerate(sorted(self.channels.items())):
            subs.append({"id": 100 + i, "channelId": cid})
            self.by_sub[100 + i] = c["topic"]
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        self.received = {t: [] for t in TOPICS}     # topic -> [(log_time_ns, payload bytes)]
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop:
            try:
                frame = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            except Exception:
                return
            if isinstance(frame, bytes) and frame[0] == 0x01:      # message data
                _, sub_id, log_time = struct.unpack_from("<BIQ", frame)
                self.received[self.by_sub[sub_id]].append((log_time, frame[13:]))

    def json(self, topic):
        return [(t, json.loads(p)) for t, p in list(self.received[topic])]

    def close(self):
        self._stop = True
        self._thread.join(timeout=5)


def _connect(port):
    return connect("ws://127.0.0.1:%d" % port, subprotocols=[SUBPROTOCOL], open_timeout=30, proxy=None)


def test_live_view_serves_the_graph_to_a_foxglove_client(ros):
    view = ros.add(LiveViewNode(context=ros.context, parameter_overrides=[
        Parameter("port", value=0), Parameter("max_rate_hz", value=1000.0)]))
    with _connect(view.port) as ws:
        client = FoxgloveClient(ws)
        try:
            _check_served(ros, client)
        finally:
            client.close()


def _check_served(ros, client):
    assert client.server_info["op"] == "serverInfo"
    assert {c["topic"] for c in client.channels.values()} == TOPICS
    enc = {c["topic"]: c["encoding"] for c in client.channels.values()}
    assert enc["/live/scene"] == "protobuf" and enc["/live/intent"] == "json"

    desc = lined_up_scene()
    scene = _scene_msg(desc)
    grip = PoseStamped()
    grip.header.stamp.sec, grip.header.stamp.nanosec = 5, 5_000_000
    _set_pose(grip.pose, (0.0, 0.0, 0.35), (0.0, 0.0, 0.0, 1.0))
    gaze = _gaze_msg(direction_to(desc, (0.0, 0.3, 0.1)))
    aoi = AoiLikelihoods(names=["a0", "a1", "R"], likelihoods=[0.1, 2.5, 0.0],
                         visible_fraction=[1.0, 0.9, 1.0], valid=True)
    aoi.header.stamp.sec, aoi.header.stamp.nanosec = 5, 10_000_000
    est = IntentEstimate(intent_names=["pick_0", "pick_1", "place_0"], probabilities=[0.2, 0.7, 0.1],
                         log_likelihoods=[-3.0, -1.0, float("-inf")], winner=1, winner_name="pick_1",
                         confident=True, confidence=0.7, model_id="m1")
    est.header.stamp.sec, est.header.stamp.nanosec = 5, 10_000_000
    arb = ArbitrationState(mode=1, mode_name="blend", alpha=0.4, assisted_goal="pick_1", assisted_goal_index=1)
    arb.header.stamp.sec, arb.header.stamp.nanosec = 5, 20_000_000
    _set_pose(arb.assist_pose, (0.0, 0.3, 0.25), (0.0, 0.0, 0.0, 1.0))

    pub = ros.node("fake_graph")
    pubs = [(pub.create_publisher(SceneState, "/world/scene", qos.LATCHED), scene),
            (pub.create_publisher(PoseStamped, "/world/gripper/pose", qos.STREAM), grip),
            (pub.create_publisher(GazeSample, "/gaze/sample", qos.STREAM), gaze),
            (pub.create_publisher(AoiLikelihoods, "/gaze/aoi", qos.STREAM), aoi),
            (pub.create_publisher(IntentEstimate, "/intent/estimate", qos.STREAM), est),
            (pub.create_publisher(ArbitrationState, "/arbitration/state", qos.STREAM), arb)]
    # publish again and again until everything arrived: the subscriptions match at their own pace
    pub.create_timer(0.05, lambda: [p.publish(m) for p, m in pubs])
    assert ros.spin_until(lambda: all(client.received[t] for t in TOPICS), timeout_s=60.0), \
        {t: len(v) for t, v in client.received.items()}
    # the gaze ray is drawn once the scene and the gripper pose are in; wait for that frame
    want_gaze = convert.gaze_update(scene, gaze, grip.pose).encode()
    assert ros.spin_until(lambda: any(p == want_gaze for _, p in client.received["/live/gaze"]), timeout_s=30.0)
    want_scene = {convert.scene_update(scene, grip.pose).encode(), convert.scene_update(scene).encode()}
    assert all(p in want_scene for _, p in client.received["/live/scene"])
    assert b"cylinder_1" in want_gaze          # the hit object's label travels in the frame

    t, rec = client.json("/live/intent")[0]
    assert t == 5_010_000_000
    assert rec["probability"] == {"pick_0": 0.2, "pick_1": 0.7, "place_0": 0.1}
    assert rec["winner"] == "pick_1" and rec["confidence"] == 0.7
    t, rec = client.json("/live/aoi")[0]
    assert rec["likelihood"] == {"a0": 0.1, "a1": 2.5, "R": 0.0} and rec["valid"] is True
    t, rec = client.json("/live/arbitration")[0]
    assert t == 5_020_000_000
    assert rec["alpha"] == 0.4 and rec["assisted_goal"] == "pick_1" and rec["mode"] == "blend"
    assert client.received["/live/assist"][0][1] == convert.assist_update(arb).encode()


def test_a_port_in_use_is_refused_at_start_up(ros):
    first = ros.add(LiveViewNode(context=ros.context, parameter_overrides=[Parameter("port", value=0)]))
    with pytest.raises(OSError, match="cannot serve Foxglove on 127.0.0.1:%d" % first.port):
        LiveViewNode(context=ros.context, parameter_overrides=[Parameter("port", value=first.port)])


def test_3d_updates_are_rate_limited_on_message_time_even_out_of_order():
    import foxglove

    from gaze_intent_nodes.nodes.live_view import LiveView

    view = LiveView(foxglove.Context(), max_rate_hz=30.0)
    due = [view._due("scene", t) for t in (0, 10_000_000, 5_000_000, 40_000_000, 35_000_000, 80_000_000)]
    assert due == [True, False, False, True, False, True]
    assert view._due("scene", 3_000_000_000)
    assert view._due("scene", 1_000_000_000)                # 2 s back: a replay started again
