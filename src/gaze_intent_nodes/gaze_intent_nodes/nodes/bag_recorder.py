"""Node `bag_recorder`: records topics into a rosbag2 (MCAP default, sqlite3 option)
with `rosbags`, writing the serialized messages as received (never decoded).

Parameters: `topics` (default: every topic of the bag schema), `output` (a bag
path; "" = a new timestamped bag under `bag_dir`), `storage`, `flush_interval_s`
(a SIGKILL loses at most this much; recover with `python -m
gaze_intent_nodes.bag.recover`). Each topic's connection is created at its first message with the QoS its
publishers offer (as discovered, like ros2 bag record). Timestamps are the node clock at reception (sim
time under use_sim_time), as ros2 bag record does. SIGINT/SIGTERM close the bag.
"""
import importlib
import os

from rclpy.node import Node

from gaze_intent_nodes import qos as Q
from gaze_intent_nodes.bag.schema import TOPIC_BY_NAME, TOPICS
from gaze_intent_nodes.bag.writer import STORAGES, BagWriter, timestamped_path
from gaze_intent_nodes.nodes.common import run_node
from gaze_intent_nodes.nodes.params import Param, declare_validated, one_of, positive

QOS = Q.BY_KIND


def offered_qos(node, topic):
    """The QoS the topic's publishers offer (as discovered), in rosbags' form; None if none known."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    def t(d):
        ns = d.nanoseconds
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    out = []
    for info in node.get_publishers_info_by_topic(topic):
        q = info.qos_profile
        out.append(Qos(QosHistory(int(q.history)), int(q.depth), QosReliability(int(q.reliability)),
                       QosDurability(int(q.durability)), t(q.deadline), t(q.lifespan),
                       QosLiveliness(int(q.liveliness)), t(q.liveliness_lease_duration),
                       bool(q.avoid_ros_namespace_conventions)))
    return out or None


def msg_class(msgtype):
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(pkg + ".msg"), name)


class BagRecorderNode(Node):
    def __init__(self):
        super().__init__("bag_recorder")
        p = declare_validated(self, [
            Param("topics", [t.topic for t in TOPICS], "topics to record (default: the whole bag schema)",
                  lambda v: None if all(t in TOPIC_BY_NAME for t in v) else
                  "names topics outside the bag schema: %s" % [t for t in v if t not in TOPIC_BY_NAME]),
            Param("output", "", "bag path to create; empty = a timestamped bag under bag_dir"),
            Param("bag_dir", "bags", "directory for timestamped bags"),
            Param("storage", "mcap", "rosbag2 storage: mcap | sqlite3", one_of(*STORAGES)),
            Param("participant", "", "operator / participant id stored in the bag metadata (custom_data)"),
            Param("flush_interval_s", 1.0, "seconds between flushes to disk (bounds loss on SIGKILL)", positive),
        ])
        path = p["output"] or timestamped_path(p["bag_dir"])
        self.writer = BagWriter(path, p["storage"])  # refuses an existing path
        if p["participant"]:
            self.writer.set_metadata("participant", p["participant"])
        self.get_logger().info("recording %d topics to %s" % (len(p["topics"]), os.path.abspath(path)))
        self._subs = []
        for topic in p["topics"]:
            spec = TOPIC_BY_NAME[topic]
            self._subs.append(self.create_subscription(
                msg_class(spec.msgtype), topic, self._make_cb(topic, spec.msgtype), QOS[spec.qos], raw=True))
        self.create_timer(p["flush_interval_s"], self.writer.flush)

    def _make_cb(self, topic, msgtype):
        def cb(raw):
            if topic not in self.writer.counts:
                # the connection is made at the first message, with the QoS its publishers offer
                self.writer.add_topic(topic, msgtype, offered_qos(self, topic))
            self.writer.write(topic, self.get_clock().now().nanoseconds, raw)
        return cb

    def destroy_node(self):
        self.writer.close()
        counts = ", ".join("%s %d" % kv for kv in sorted(self.writer.counts.items()) if kv[1])
        self.get_logger().info("bag closed: %s (%s)" % (self.writer.path, counts or "no messages"))
        return super().destroy_node()


def main(args=None):
    return run_node(BagRecorderNode, args)
