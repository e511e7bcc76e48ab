"""Node `live_view`: the running graph (or a replayed bag) in Foxglove, over its WebSocket
protocol.

Subscribes /world/scene (latched), /world/gripper/pose, /gaze/sample, /gaze/aoi,
/intent/estimate and /arbitration/state and serves, on a foxglove-sdk WebSocket
server (parameters host, port; default 127.0.0.1:8765):

- /live/scene (foxglove.SceneUpdate): table, cylinders, disks, the gripper at
  its latest pose, the operator's viewpoint;
- /live/gaze (foxglove.SceneUpdate): the gaze ray and the point it meets;
- /live/assist (foxglove.SceneUpdate): an arrow at the assistance pose, length alpha;
- /live/aoi, /live/intent, /live/arbitration (JSON): AoI likelihoods, each
  intention's probability, alpha and the assisted goal, for the Plot panels
  of config/foxglove/layout.json.

Messages are logged with their own header stamps as log time, so a replay
(scripts/replay.sh, sim time) plots on the bag's time axis. The 3-D channels
are sent at most max_rate_hz (of message time; the JSON records at full rate):
a viewer needs no more, and the gaze ray's mesh intersection costs CPU.
The conversions are gaze_intent_nodes.live.convert (ROS-free); this node only
wires topics to channels. A port already in use is refused at start-up.
"""
import foxglove
from foxglove.channels import SceneUpdateChannel
from geometry_msgs.msg import PoseStamped

from gaze_intent_msgs.msg import (AoiLikelihoods, ArbitrationState, GazeSample, IntentEstimate,
                                  SceneState)
from gaze_intent_nodes.live import convert
from gaze_intent_nodes.common import run_node
from gaze_intent_nodes.params import Param, declare_validated, positive
from gaze_intent_nodes.qos import LATCHED, STREAM
from gaze_intent_nodes.bag.schema import (ARBITRATION_STATE, GAZE_AOI, GAZE_SAMPLE,
                                          INTENT_ESTIMATE, WORLD_GRIPPER_POSE, WORLD_SCENE)
from rclpy.node import Node

JSON_OBJECT = {"type": "object"}
JUMP_BACK_NS = 1_000_000_000


class LiveView:
    """The node's logic without rclpy: messages in, Foxglove channels out (tests drive it
    directly)."""

    def __init__(self, context, max_rate_hz=30.0):
        self.min_dt_ns = int(1e9 / max_rate_hz)
        self.ch_scene = SceneUpdateChannel("/live/scene", context=context)
        self.ch_gaze = SceneUpdateChannel("/live/gaze", context=context)
        self.ch_assist = SceneUpdateChannel("/live/assist", context=context)
        self.ch_aoi = foxglove.Channel("/live/aoi", schema=JSON_OBJECT, context=context)
        self.ch_intent = foxglove.Channel("/live/intent", schema=JSON_OBJECT, context=context)
        self.ch_arb = foxglove.Channel("/live/arbitration", schema=JSON_OBJECT, context=context)
        self.scene = None
        self.gripper = None
        # world triangles of the last scene + gripper pose (gaze hits)
        self._tris = None
        self._sent = {}               # channel -> message time (ns) last sent

    def _due(self, key, t_ns):
        # scene and gripper stamps interleave, a little out of order: an older stamp is not due,
        # unless time went back by more than a second (a replay started again)
        last = self._sent.get(key)
        if last is not None and -JUMP_BACK_NS < t_ns - last < self.min_dt_ns:
            return False
        self._sent[key] = t_ns
        return True

    def _send_scene(self, t_ns):
        if self.scene is not None and self._due("scene", t_ns):
            self.ch_scene.log(convert.scene_update(self.scene, self.gripper), log_time=t_ns)

    def on_scene(self, msg):
        self.scene, self._tris = msg, None
        self._send_scene(convert.stamp_ns(msg.header.stamp))

    def on_gripper(self, msg):
        self.gripper, self._tris = msg.pose, None
        self._send_scene(convert.stamp_ns(msg.header.stamp))

    def on_gaze(self, msg):
        t = convert.stamp_ns(msg.header.stamp)
        if self.scene is None or not self._due("gaze", t):
            return
        if self._tris is None:
            self._tris = convert.world_triangles(self.scene, self.gripper)
        self.ch_gaze.log(convert.gaze_update(self.scene, msg, self.gripper, self._tris),
                         log_time=t)

    def on_aoi(self, msg):
        self.ch_aoi.log(convert.aoi_record(msg), log_time=convert.stamp_ns(msg.header.stamp))

    def on_estimate(self, msg):
        self.ch_intent.log(convert.intent_record(msg), log_time=convert.stamp_ns(msg.header.stamp))

    def on_arbitration(self, msg):
        t = convert.stamp_ns(msg.header.stamp)
        self.ch_arb.log(convert.arbitration_record(msg), log_time=t)
        if self._due("assist", t):
            self.ch_assist.log(convert.assist_update(msg), log_time=t)


def _port(v):
    return None if (isinstance(v, int)
                    and 0 <= v <= 65535) else "must be a TCP port in [0, 65535], got %r" % (v,)


class LiveViewNode(Node):
    def __init__(self, **kwargs):
        super().__init__("live_view", **kwargs)
        p = declare_validated(self, [
            Param("host", "127.0.0.1", "address the Foxglove WebSocket server binds to",
                  lambda v: None if v else "must name an address", read_only=True),
            Param("port", 8765, "TCP port of the Foxglove WebSocket server (0: any free port)",
                  _port, read_only=True),
            Param("max_rate_hz", 30.0, "most 3-D scene/gaze updates per second of message time",
                  positive,
                  read_only=True),
        ])
        self.fox = foxglove.Context()
        self.view = LiveView(self.fox, p["max_rate_hz"])
        try:
            self.server = foxglove.start_server(name="gaze_intent live_view", host=p["host"],
                                                port=p["port"],
                                                context=self.fox)
        except Exception as exc:   # the SDK raises its own RuntimeError for a port in use
            raise OSError("node live_view: cannot serve Foxglove on %s:%d: %s"
                          % (p["host"], p["port"], exc)) from exc
        self.port = self.server.port
        v = self.view
        self.create_subscription(SceneState, WORLD_SCENE, v.on_scene, LATCHED)
        self.create_subscription(PoseStamped, WORLD_GRIPPER_POSE, v.on_gripper, STREAM)
        self.create_subscription(GazeSample, GAZE_SAMPLE, v.on_gaze, STREAM)
        self.create_subscription(AoiLikelihoods, GAZE_AOI, v.on_aoi, STREAM)
        self.create_subscription(IntentEstimate, INTENT_ESTIMATE, v.on_estimate, STREAM)
        self.create_subscription(ArbitrationState, ARBITRATION_STATE, v.on_arbitration, STREAM)
        self.get_logger().info("Foxglove WebSocket server on ws://%s:%d (open "
                               "config/foxglove/layout.json)"
                               % (p["host"], self.port))

    def destroy_node(self):
        self.server.stop()
        return super().destroy_node()


def main(args=None):
    return run_node(LiveViewNode, args)
