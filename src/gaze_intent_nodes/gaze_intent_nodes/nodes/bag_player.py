"""Node `bag_player`: publishes a bag's messages on their topics with the original
timing (scaled by `rate`), optionally /clock from the bag, topic filter, remap, loop.

    bag_player --ros-args -p bag:=bags/session_X -p rate:=1.0 -p publish_clock:=true \
        -p topics:="['/gaze/aoi','/teleop/controller/joy','/world/scene']" \
        -p remap:="['/intent/estimate:=/recorded/intent/estimate']"

Messages are published as the serialized bytes stored in the bag (no decoding).
With `publish_clock`, /clock follows the bag's timestamps so nodes under
use_sim_time see the recorded time line. /clock recorded in the bag is not
replayed in that case (the player's own clock replaces it).
"""
import time

from rclpy.node import Node
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock

from gaze_intent_nodes import qos as Q
from gaze_intent_nodes.bag.schema import CLOCK, TOPIC_BY_NAME, msg_class
from gaze_intent_nodes.common import run_node, shutdown_requested
from gaze_intent_nodes.diagnostics import NodeDiagnostics
from gaze_intent_nodes.params import Param, declare_validated, non_negative, positive


def parse_remap(items):
    out = {}
    for item in items:
        if ":=" not in item:
            raise ValueError("remap entry %r is not 'from:=to'" % item)
        a, b = item.split(":=", 1)
        out[a] = b
    return out


class BagPlayerNode(Node):
    def __init__(self):
        super().__init__("bag_player")
        p = declare_validated(self, [
            Param("bag", "", "bag to play",
                  lambda v: None if v else "must name a bag (-p bag:=bags/NAME)"),
            Param("rate", 1.0, "playback rate factor (2.0 = twice as fast)", positive),
            Param("topics", [""], "topics to play ([''] = all in the bag)"),
            Param("remap", [""], "topic remaps 'from:=to'"),
            Param("publish_clock", False, "publish /clock from the bag's timestamps"),
            Param("loop", False, "start again at the end"),
            Param("start_delay_s", 0.5, "wall seconds to wait before playing", non_negative),
            Param("wait_for_subscribers_s", 0.0,
                  "before playing, wait up to this long (wall seconds) until "
                  "every played topic has a subscriber (0 = do not wait)", non_negative),
            Param("exit_when_done", True, "shut down after the last message (unless loop)"),
        ])
        self.p = p
        self.remap = parse_remap([r for r in p["remap"] if r])
        wanted = {t for t in p["topics"] if t}
        self.reader = Reader(p["bag"])
        self.reader.open()
        self.conns = [c for c in self.reader.connections
                      if (not wanted or c.topic in wanted)
                      and not (p["publish_clock"] and c.topic == CLOCK)]
        if not self.conns:
            raise ValueError("bag %s has none of the topics %s" % (p["bag"], sorted(wanted)))
        self.diag = NodeDiagnostics(self)   # /diagnostics: losses per subscription, counters
        self.pubs = {}
        for c in self.conns:
            spec = TOPIC_BY_NAME.get(c.topic)
            self.pubs[c.topic] = self.create_publisher(
                msg_class(c.msgtype), self.remap.get(c.topic, c.topic),
                Q.BY_KIND[spec.qos] if spec else Q.STREAM)
        self.clock_pub = self.create_publisher(Clock, CLOCK,
                                               Q.CLOCK) if p["publish_clock"] else None
        self.played = 0
        self.done = False
        self.create_timer(p["start_delay_s"], self._play_once_started)
        self._started = False
        self._wait_started = None

    def _play_once_started(self):
        if self._started:
            return
        if self.p["wait_for_subscribers_s"] > 0:
            if self._wait_started is None:
                self._wait_started = time.monotonic()
            missing = [t for t, pub in self.pubs.items() if pub.get_subscription_count() == 0]
            waited = time.monotonic() - self._wait_started
            if missing and waited < self.p["wait_for_subscribers_s"]:
                return  # the timer comes back
            if missing:
                self.get_logger().warning("playing although nobody subscribes to %s"
                                          % ", ".join(missing))
        self._started = True
        while not shutdown_requested():
            self._play()
            if not self.p["loop"]:
                break
        self.done = True
        self.get_logger().info("played %d messages from %s" % (self.played, self.p["bag"]))
        if self.p["exit_when_done"]:
            raise SystemExit(0)

    def _play(self):
        t0_bag = None
        t0_wall = time.monotonic()
        for conn, t_ns, raw in self.reader.messages(connections=self.conns):
            if shutdown_requested():      # Ctrl-C: playback runs inside one callback
                return
            if t0_bag is None:
                t0_bag = t_ns
            due = t0_wall + (t_ns - t0_bag) * 1e-9 / self.p["rate"]
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if self.clock_pub is not None:
                self.clock_pub.publish(Clock(clock=_stamp(t_ns)))
            self.pubs[conn.topic].publish(bytes(raw))
            self.played += 1

    def destroy_node(self):
        self.reader.close()
        return super().destroy_node()


def _stamp(t_ns):
    from builtin_interfaces.msg import Time

    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def main(args=None):
    try:
        return run_node(BagPlayerNode, args)
    except SystemExit as e:
        return e.code
