"""Node `bag_recorder`: records topics into a rosbag2 (MCAP default, sqlite3 option)
with `rosbags`, writing the serialized messages as received (never decoded).

Parameters: `topics` (default: every topic of the bag schema), `output` (a bag
path; "" = a new timestamped bag under `bag_dir`), `storage`, `flush_interval_s`
(a SIGKILL loses at most this much; recover with `python -m
gaze_intent_nodes.bag.recover`). Each topic's connection is created at its first message with the
QoS its publishers offer (as discovered, like ros2 bag record). Timestamps are the node clock at
reception (sim time under use_sim_time), as ros2 bag record does. SIGINT/SIGTERM close the bag.

Losing nothing on a loaded machine: each subscription's queue holds RECORD_DEPTH
messages (deeper than the publishers' histories: a reader may queue more than a
writer keeps), so the recorder may fall seconds behind without a loss; a callback
takes everything already queued on its topic in one executor wake-up (the wake-up,
not the write, is what costs: ~0.3 ms per message); and the flush's disk sync runs
on a thread of its own, so a slow disk never holds up the executor. Every loss
that still happens is counted per topic on /diagnostics (nodes.diagnostics).
"""
import os
import threading

from rclpy.node import Node
from rclpy.qos import QoSProfile

from gaze_intent_nodes import qos as Q
from gaze_intent_nodes.bag.schema import DIAGNOSTICS, TOPIC_BY_NAME, TOPICS, msg_class
from gaze_intent_nodes.bag.writer import STORAGES, BagWriter, timestamped_path
from gaze_intent_nodes.common import run_node, take_pending
from gaze_intent_nodes.diagnostics import NodeDiagnostics
from gaze_intent_nodes.params import Param, declare_validated, one_of, positive

QOS = Q.BY_KIND
RECORD_DEPTH = 2000      # messages queued per topic: 20 s at 100 Hz, 2 s at 1 kHz
DRAIN_LIMIT = 500        # messages one callback takes before the executor serves the other topics


def record_qos(kind):
    """The recorder's subscription profile for a QoS kind: the publishers' profile, a deeper
    queue."""
    q = QOS[kind]
    return QoSProfile(history=q.history, depth=max(q.depth, RECORD_DEPTH),
                      reliability=q.reliability,
                      durability=q.durability)


def offered_qos(node, topic):
    """The QoS the topic's publishers offer (as discovered), in rosbags' form; None if none
    known."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                    QosTime)

    def t(d):
        ns = d.nanoseconds
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    out = []
    for info in node.get_publishers_info_by_topic(topic):
        q = info.qos_profile
        out.append(Qos(QosHistory(int(q.history)), int(q.depth),
                       QosReliability(int(q.reliability)),
                       QosDurability(int(q.durability)), t(q.deadline), t(q.lifespan),
                       QosLiveliness(int(q.liveliness)), t(q.liveliness_lease_duration),
                       bool(q.avoid_ros_namespace_conventions)))
    return out or None


class BagRecorderNode(Node):
    def __init__(self):
        super().__init__("bag_recorder")
        p = declare_validated(self, [
            Param("topics", [t.topic for t in TOPICS],
                  "topics to record (default: the whole bag schema)",
                  lambda v: None if all(t in TOPIC_BY_NAME for t in v) else
                  "names topics outside the bag schema: %s"
                  % [t for t in v if t not in TOPIC_BY_NAME]),
            Param("output", "", "bag path to create; empty = a timestamped bag under bag_dir"),
            Param("bag_dir", "bags", "directory for timestamped bags"),
            Param("storage", "mcap", "rosbag2 storage: mcap | sqlite3", one_of(*STORAGES)),
            Param("participant", "",
                  "operator / participant id stored in the bag metadata (custom_data)"),
            Param("flush_interval_s", 1.0,
                  "seconds between flushes to disk (bounds loss on SIGKILL)", positive),
        ])
        path = p["output"] or timestamped_path(p["bag_dir"])
        self.writer = BagWriter(path, p["storage"])  # refuses an existing path
        # the executor thread writes (into memory), the flusher thread flushes: one lock between
        # them
        self._lock = threading.Lock()
        if p["participant"]:
            self.writer.set_metadata("participant", p["participant"])
        self.get_logger().info("recording %d topics to %s"
                               % (len(p["topics"]), os.path.abspath(path)))
        self.diag = NodeDiagnostics(self)
        self._subs = {}
        for topic in p["topics"]:
            spec = TOPIC_BY_NAME[topic]
            self._subs[topic] = self.diag.subscribe(msg_class(spec.msgtype), topic,
                                                    self._make_cb(topic, spec.msgtype),
                                                    record_qos(spec.qos), raw=True,
                                                    gaps=topic != DIAGNOSTICS)
        self._stop = threading.Event()
        self._flusher = threading.Thread(target=self._flush_loop, args=(p["flush_interval_s"],),
                                         name="bag_flush", daemon=True)
        self._flusher.start()

    def _make_cb(self, topic, msgtype):
        def cb(raw):
            with self._lock:
                self._write(topic, msgtype, raw)
                self._drain(topic, msgtype, DRAIN_LIMIT)
        return cb

    def _write(self, topic, msgtype, raw):
        w = self.writer
        if topic not in w.counts:
            # the connection is made at the first message, with the QoS its publishers offer
            w.add_topic(topic, msgtype, offered_qos(self, topic))
        w.write(topic, self.get_clock().now().nanoseconds, raw)

    def _drain(self, topic, msgtype, limit=None):
        """Write what is already queued on `topic` (at most `limit` messages)."""
        sub, n = self._subs[topic], 0
        while limit is None or n < limit:
            raw = take_pending(sub)
            if raw is None:
                return
            self._write(topic, msgtype, raw)
            n += 1

    def _flush_loop(self, period_s):
        while not self._stop.wait(period_s):
            with self._lock:
                fd = self.writer.flush(sync=False)
            if fd is not None:
                # the file stays open: destroy_node closes it after joining this thread
                os.fsync(fd)

    def destroy_node(self):
        # what arrived before the stop is in the bag: a recorder behind on a loaded machine still
        # has it queued (the executor stops after one callback)
        with self._lock:
            for topic in self._subs:
                self._drain(topic, TOPIC_BY_NAME[topic].msgtype)
        self._stop.set()
        self._flusher.join()
        with self._lock:
            self.writer.close()
        counts = ", ".join("%s %d" % kv for kv in sorted(self.writer.counts.items()) if kv[1])
        self.get_logger().info("bag closed: %s (%s)" % (self.writer.path, counts or "no messages"))
        return super().destroy_node()


def main(args=None):
    return run_node(BagRecorderNode, args)
