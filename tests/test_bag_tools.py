"""Recorder and player as separate processes over DDS: a SIGINT leaves a complete
bag, a SIGKILL loses at most the last flush interval (after recovery), a bag is
never overwritten, and the player reproduces a bag's messages and timing."""
import os
import signal
import subprocess
import time

import pytest

from gaze_intent_nodes.bag.writer import BagExistsError, BagWriter

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pytestmark = pytest.mark.process


def aoi_msg(k, stamp_ns):
    from gaze_intent_msgs.msg import AoiLikelihoods
    from gaze_intent_nodes.nodes.common import sec_to_stamp

    m = AoiLikelihoods()
    m.header.stamp = sec_to_stamp(stamp_ns * 1e-9)
    m.names = ["a0", "R"]
    m.likelihoods = [float(k), 0.5]
    m.valid = True
    return m


def start(script, *args):
    return subprocess.Popen([os.path.join(REPO, "scripts", script), "--ros-args", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)


def publish_stream(ros, n, rate_hz, proc=None):
    from gaze_intent_msgs.msg import AoiLikelihoods
    from gaze_intent_nodes.qos import STREAM

    node = ros.node("stream_source")
    pub = node.create_publisher(AoiLikelihoods, "/gaze/aoi", STREAM)
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 20.0), "recorder never subscribed"
    t0 = time.monotonic()
    for k in range(n):
        pub.publish(aoi_msg(k, 10**9 + k * 10**7))
        ros.spin_until(lambda: time.monotonic() >= t0 + (k + 1) / rate_hz, 1.0, step_s=0.001)
    return time.monotonic()


def read_values(bag, topic="/gaze/aoi"):
    from rosbags.rosbag2 import Reader
    from gaze_intent_nodes.bag.schema import typestore

    out = []
    with Reader(bag) as r:
        for c, t, raw in r.messages(connections=[c for c in r.connections if c.topic == topic]):
            out.append(typestore().deserialize_cdr(raw, c.msgtype).likelihoods[0])
    return out


def test_sigint_leaves_complete_bag(ros, tmp_path):
    bag = str(tmp_path / "rec")
    proc = start("bag_recorder.sh", "-p", "use_sim_time:=false", "-p", "output:=" + bag,
                 "-p", "topics:=['/gaze/aoi','/world/trial']")
    try:
        publish_stream(ros, 200, 200.0)
        ros.spin_for(0.5)
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=20)
    assert proc.returncode == 0, out
    assert read_values(bag) == [float(k) for k in range(200)]


def test_existing_bag_is_refused(tmp_path):
    bag = tmp_path / "exists"
    bag.mkdir()
    with pytest.raises(BagExistsError):
        BagWriter(str(bag))
    proc = start("bag_recorder.sh", "-p", "use_sim_time:=false", "-p", "output:=" + str(bag))
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2 and "never overwritten" in out, out


def test_sigkill_loses_at_most_one_flush_interval(ros, tmp_path):
    from gaze_intent_nodes.bag.recover import recover

    bag = str(tmp_path / "killed")
    rate, flush = 100.0, 0.5
    proc = start("bag_recorder.sh", "-p", "use_sim_time:=false", "-p", "output:=" + bag,
                 "-p", "flush_interval_s:=%g" % flush, "-p", "topics:=['/gaze/aoi']")
    try:
        publish_stream(ros, 300, rate)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=10)
    assert not os.path.exists(os.path.join(bag, "metadata.yaml"))  # what a SIGKILL leaves
    out, n, counts = recover(bag)
    values = read_values(out)
    assert values == [float(k) for k in range(len(values))]  # an intact prefix, in order
    lost = 300 - len(values)
    assert lost <= rate * flush + 15, "lost %d messages, more than one flush interval" % lost
    assert os.path.isdir(bag) and out != bag  # the original is left as it was


def test_player_reproduces_messages_and_timing(ros, tmp_path):
    from rclpy.serialization import serialize_message
    from gaze_intent_msgs.msg import AoiLikelihoods
    from gaze_intent_nodes.qos import STREAM

    bag = str(tmp_path / "src")
    n, period_ns = 100, 20_000_000  # 50 Hz for 2 s
    with BagWriter(bag) as w:
        for k in range(n):
            w.write("/gaze/aoi", 5 * 10**9 + k * period_ns, serialize_message(aoi_msg(k, 5 * 10**9 + k * period_ns)))
    node = ros.node("player_sink")
    got = []
    node.create_subscription(AoiLikelihoods, "/replayed/aoi", lambda m: got.append((time.monotonic(), m)), STREAM)
    proc = start("bag_player.sh", "-p", "bag:=" + bag, "-p", "rate:=2.0", "-p", "wait_for_subscribers_s:=30.0",
                 "-p", "remap:=['/gaze/aoi:=/replayed/aoi']")
    try:
        assert ros.spin_until(lambda: len(got) >= n, 30.0), "got %d of %d" % (len(got), n)
    finally:
        out, _ = proc.communicate(timeout=20)
    assert proc.returncode == 0, out
    assert [m.likelihoods[0] for _, m in got] == [float(k) for k in range(n)]
    span = got[-1][0] - got[0][0]
    expected = (n - 1) * period_ns * 1e-9 / 2.0
    assert abs(span - expected) < 0.25 * expected, "replay took %.3f s, expected %.3f s" % (span, expected)
