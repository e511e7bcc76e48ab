"""Per-node diagnostics on /diagnostics: what each subscription received and lost, and counters.

    diag = NodeDiagnostics(node)
    sub = diag.subscribe(AoiLikelihoods, "/gaze/aoi", self.on_aoi, STREAM)
    diag.count("/gaze/aoi refused")                     # e.g. a malformed sample

Every node of the graph makes its subscriptions of the topic contract through
`subscribe`, which counts per topic the messages received and the messages lost,
logs a loss (throttled per topic) and publishes once a second (wall time, so a
paused sim clock does not silence it) one `diagnostic_msgs/DiagnosticStatus`
named after the node, WARN once anything was lost, with these key/values:
`<topic> received`, `<topic> lost`, `<topic> lost (dds event)`, `<topic> rate_hz`
(over the last period) and every `count()` key.

How a loss is measured: DDS's message-lost status (rclpy's `message_lost` event)
does not see most losses. With Fast DDS 2.14 (measured, tests/test_diagnostics.py):
a reliable keep-last reader whose queue is full drops the oldest sample without an
event, and a writer whose history overwrites unacknowledged samples reports only
part of them. So the loss counted is the gap in the publisher's sequence numbers
(`publication_sequence_number` of the message info), which every sample carries;
the DDS event's count is published beside it. The first sample seen is the
baseline (a late joiner missed nothing that came before it), so a loss before the
first sample taken is not counted. Every topic of the contract has one publisher;
a sequence number that goes back (a publisher restarted) starts the count again
from there rather than counting it as a loss. A topic with several publishers
(/diagnostics itself) is subscribed with gaps=False: the sequence numbers are per
publisher and the message info does not say which one sent a message.

Messages taken outside the executor (gaze_intent_nodes.common.take_pending, for bursts) are
counted too: take_pending reports them through `seen_by()`.
"""
import time
import weakref

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks

from gaze_intent_nodes.bag.schema import DIAGNOSTICS
LOG_EVERY_S = 2.0          # at most one loss line per topic this often

# subscription -> its _TopicStats.seen(info), for messages taken outside the executor
_SEEN = weakref.WeakKeyDictionary()


def seen_by(sub):
    """The function to report a message info taken on `sub` to, or None if no diagnostics watch
    it."""
    return _SEEN.get(sub)


class _TopicStats:
    __slots__ = ("topic", "received", "lost", "lost_dds", "last_seq", "logged_lost", "logged_at",
                 "period_received", "diag", "gaps")

    def __init__(self, topic, diag, gaps=True):
        self.topic, self.diag, self.gaps = topic, diag, gaps
        self.received = self.lost = self.lost_dds = self.period_received = 0
        self.last_seq = None
        self.logged_lost, self.logged_at = 0, -1e9

    def seen(self, info):
        self.received += 1
        seq = info.get("publication_sequence_number") if (info and self.gaps) else None
        if seq is None:
            return
        last = self.last_seq
        self.last_seq = seq
        if last is not None and seq > last + 1:
            self.lost += seq - last - 1
            self.diag._log_loss(self)


class NodeDiagnostics:
    def __init__(self, node, period_s=1.0):
        from diagnostic_msgs.msg import DiagnosticArray

        from gaze_intent_nodes.qos import STATUS

        self.node = node
        self._topics = {}
        self._counts = {}
        self._pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS, STATUS)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._period_start = time.monotonic()
        self.timer = node.create_timer(period_s, self.publish, clock=self._steady)

    def stats(self, topic, gaps=True):
        st = self._topics.get(topic)
        if st is None:
            st = self._topics[topic] = _TopicStats(topic, self, gaps)
        return st

    def subscribe(self, msg_type, topic, callback, qos, event_callbacks=None, gaps=True, **kwargs):
        """node.create_subscription(...), counting what is received and lost on `topic`.

        `callback(msg)` as usual; `event_callbacks` (e.g. a deadline handler) are kept,
        message_lost and incompatible_qos are added to them. gaps=False: a topic with
        several publishers, whose losses only the DDS event counts (see above)."""
        st = self.stats(topic, gaps)
        events = event_callbacks or SubscriptionEventCallbacks()
        events.message_lost = self._chain(events.message_lost,
                                          lambda info: self._on_message_lost(st, info))
        events.incompatible_qos = self._chain(events.incompatible_qos,
                                              lambda info: self._on_incompatible(topic, info))
        seen = st.seen

        def cb(msg, info):
            seen(info)
            callback(msg)

        sub = self.node.create_subscription(msg_type, topic, cb, qos, event_callbacks=events,
                                            **kwargs)
        _SEEN[sub] = seen
        return sub

    def count(self, key, n=1):
        """Add n to the counter `key` (published with the losses), e.g. refused inputs."""
        self._counts[key] = self._counts.get(key, 0) + n

    @property
    def counts(self):
        """The counters given to count(), by key."""
        return dict(self._counts)

    def lost(self, topic):
        st = self._topics.get(topic)
        return 0 if st is None else st.lost + st.lost_dds

    @staticmethod
    def _chain(first, second):
        if first is None:
            return second

        def both(info):
            first(info)
            second(info)
        return both

    def _on_message_lost(self, st, info):
        st.lost_dds += int(info.total_count_change)
        self._log_loss(st)

    def _on_incompatible(self, topic, info):
        self.count("%s incompatible qos" % topic)
        self.node.get_logger().error("%s: a publisher offers an incompatible QoS (policy id %d); "
                                     "no message from it arrives" % (topic, info.last_policy_kind),
                                     throttle_duration_sec=LOG_EVERY_S)

    def _log_loss(self, st):
        now = time.monotonic()
        total = st.lost + st.lost_dds
        if now - st.logged_at >= LOG_EVERY_S and total > st.logged_lost:
            self.node.get_logger().warning(
                "%s: %d messages lost (%d in all: %d by sequence gaps, %d by DDS events; %d "
                "received)"
                % (st.topic, total - st.logged_lost, total, st.lost, st.lost_dds, st.received))
            st.logged_lost, st.logged_at = total, now

    def status(self):
        """This node's DiagnosticStatus now (rates over the period since the last call)."""
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        now = time.monotonic()
        dt = max(now - self._period_start, 1e-9)
        self._period_start = now
        values, lost_topics = [], []
        for topic, st in sorted(self._topics.items()):
            self._log_loss(st)          # a loss logged late by the throttle is logged now
            values += [KeyValue(key="%s received" % topic, value=str(st.received)),
                       KeyValue(key="%s lost" % topic, value=str(st.lost)),
                       KeyValue(key="%s lost (dds event)" % topic, value=str(st.lost_dds)),
                       KeyValue(key="%s rate_hz" % topic,
                                value="%.1f" % ((st.received - st.period_received) / dt))]
            st.period_received = st.received
            if st.lost or st.lost_dds:
                lost_topics.append("%s %d" % (topic, st.lost + st.lost_dds))
        values += [KeyValue(key=k, value=str(v)) for k, v in sorted(self._counts.items())]
        level = DiagnosticStatus.WARN if lost_topics else DiagnosticStatus.OK
        message = ("lost: " + ", ".join(lost_topics)) if lost_topics else "no message lost"
        return DiagnosticStatus(level=level, name=self.node.get_fully_qualified_name(),
                                message=message,
                                hardware_id="", values=values)

    def publish(self):
        from diagnostic_msgs.msg import DiagnosticArray

        msg = DiagnosticArray(status=[self.status()])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self._pub.publish(msg)
