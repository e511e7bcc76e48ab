"""nodes.diagnostics over real Fast DDS: a burst that overruns a subscriber's queue is counted
(exactly, by the publisher's sequence numbers), logged, and published on /diagnostics; the
issue's probe (10 000 AoI samples at once) against the real intent_estimator process."""
import os
import signal
import subprocess
import time

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pytestmark = pytest.mark.process


def aoi(k):
    from gaze_intent_msgs.msg import AoiLikelihoods
    from gaze_intent_nodes.messages.std import stamp

    m = AoiLikelihoods()
    m.header.stamp = stamp(1.0 + 0.01 * k)
    m.names = ["a0", "R"]
    m.likelihoods = [float(k), 0.5]
    m.valid = True
    return m


def values_of(status):
    return {kv.key: kv.value for kv in status.values}


def test_burst_overrunning_a_small_queue_is_counted_exactly(ros):
    from diagnostic_msgs.msg import DiagnosticArray
    from gaze_intent_msgs.msg import AoiLikelihoods
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from gaze_intent_nodes.diagnostics import NodeDiagnostics
    from gaze_intent_nodes.qos import STATUS, STREAM

    sink = ros.node("burst_sink")
    diag = NodeDiagnostics(sink, period_s=0.2)
    got = []
    # a small reliable queue, as a slow subscriber has: keep-last drops the oldest without a DDS event
    diag.subscribe(AoiLikelihoods, "/probe/aoi", lambda m: got.append(int(m.likelihoods[0])),
                   QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    published = []
    ros.node("diag_listener").create_subscription(DiagnosticArray, "/diagnostics", published.append, STATUS)
    pub = ros.node("burst_source").create_publisher(AoiLikelihoods, "/probe/aoi", STREAM)
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 20.0)
    # a stream under way (its first sample is the count's baseline: a late joiner missed nothing), then a burst
    pub.publish(aoi(0))
    assert ros.spin_until(lambda: got, 20.0)
    n = 10_000
    for k in range(1, n):
        pub.publish(aoi(k))
    assert ros.spin_until(lambda: got and got[-1] == n - 1, 60.0), "the burst's last sample never arrived"
    lost = diag.stats("/probe/aoi").lost
    assert 0 < lost < n and lost + len(got) == n, (lost, len(got))   # every sample received or counted lost
    assert diag.lost("/probe/aoi") >= lost
    # published on /diagnostics, WARN, with the counts
    name = sink.get_fully_qualified_name()

    def latest():
        mine = [s for a in published for s in a.status if s.name == name]
        return mine[-1] if mine else None

    assert ros.spin_until(lambda: latest() is not None and values_of(latest())["/probe/aoi received"] == str(len(got)),
                          20.0)
    st = latest()
    assert st.level == st.WARN and "/probe/aoi" in st.message
    assert int(values_of(st)["/probe/aoi lost"]) == lost


def test_counters_and_take_pending_are_counted(ros):
    from gaze_intent_msgs.msg import AoiLikelihoods
    from gaze_intent_nodes.common import take_pending
    from gaze_intent_nodes.diagnostics import NodeDiagnostics
    from gaze_intent_nodes.qos import STREAM

    sink = ros.node("take_sink")
    diag = NodeDiagnostics(sink)
    got = []
    sub = None

    def cb(m):    # takes the rest of a burst itself, as the estimator and the recorder do
        got.append(m)
        while (more := take_pending(sub)) is not None:
            got.append(more)

    sub = diag.subscribe(AoiLikelihoods, "/probe/take", cb, STREAM)
    pub = ros.node("take_source").create_publisher(AoiLikelihoods, "/probe/take", STREAM)
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 20.0)
    for k in range(300):
        pub.publish(aoi(k))
    assert ros.spin_until(lambda: len(got) == 300, 30.0)
    st = diag.stats("/probe/take")
    assert (st.received, st.lost) == (300, 0)       # messages taken outside the executor are no gap
    diag.count("/probe/take refused")
    diag.count("/probe/take refused", 2)
    assert values_of(diag.status())["/probe/take refused"] == "3"
    assert diag.status().level == diag.status().OK


def test_issue_probe_estimator_counts_logs_and_publishes_a_burst_loss(ros, tmp_path):
    """The issue's probe: 10 000 AoI samples at once at the real intent_estimator process."""
    from diagnostic_msgs.msg import DiagnosticArray
    from gaze_intent_msgs.msg import AoiLikelihoods
    from gaze_intent_nodes.qos import STATUS, STREAM

    log = open(tmp_path / "intent_estimator.log", "w")
    proc = subprocess.Popen([os.path.join(REPO, "scripts", "intent_estimator.sh"), "--ros-args",
                             "-p", "use_sim_time:=false"], stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        node = ros.node("probe_source")
        published = []
        node.create_subscription(DiagnosticArray, "/diagnostics", published.append, STATUS)
        pub = node.create_publisher(AoiLikelihoods, "/gaze/aoi", STREAM)
        assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 60.0), "estimator never subscribed"

        def value(key):
            vals = [values_of(s) for a in published for s in a.status if s.name == "/intent_estimator"]
            return int(vals[-1].get(key, 0)) if vals else 0

        def lost():
            return value("/gaze/aoi lost")

        pub.publish(aoi(0))      # the stream under way (the baseline of the count), then the burst
        assert ros.spin_until(lambda: value("/gaze/aoi received") >= 1, 60.0), "the estimator counted nothing"
        for k in range(1, 10_000):
            pub.publish(aoi(k))

        assert ros.spin_until(lambda: lost() > 0, 60.0), "no loss on /diagnostics"
    finally:
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=30)
        log.close()
    text = (tmp_path / "intent_estimator.log").read_text()
    assert "/gaze/aoi:" in text and "messages lost" in text, text[-2000:]
    assert "Traceback" not in text, text[-2000:]
    print("estimator lost %d of 10000 AoI samples of the burst" % lost())
