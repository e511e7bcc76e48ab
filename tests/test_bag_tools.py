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
    from gaze_intent_nodes.messages.std import stamp

    m = AoiLikelihoods()
    m.header.stamp = stamp(stamp_ns * 1e-9)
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


def recorder_counts(ros):
    """A function giving the recorder's latest /diagnostics key/values (nodes.diagnostics)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from gaze_intent_nodes.qos import STATUS

    latest = {}

    def on(arr):
        for st in arr.status:
            if st.name == "/bag_recorder":
                latest.clear()
                latest.update({kv.key: kv.value for kv in st.values})
    ros.node("recorder_watch").create_subscription(DiagnosticArray, "/diagnostics", on, STATUS)
    return lambda: latest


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
        received = recorder_counts(ros)
        publish_stream(ros, 200, 200.0)
        # every message has reached the recorder (which may still have them queued, on a loaded machine)
        assert ros.spin_until(lambda: received().get("/gaze/aoi received") == "200", 60.0), received()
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


def test_sigkill_loses_only_what_was_not_flushed(ros, tmp_path):
    """The recorder flushes by itself every flush_interval_s: once it has received a stream, the
    stream is on disk without a close, and a SIGKILL then loses none of it (after recovery). (How
    much a SIGKILL loses in messages depends on how far behind a loaded machine holds the recorder,
    so the test waits for the flush rather than bounding the count.)"""
    from gaze_intent_nodes.bag.recover import recover, scan

    bag = str(tmp_path / "killed")
    flush = 0.5
    proc = start("bag_recorder.sh", "-p", "use_sim_time:=false", "-p", "output:=" + bag,
                 "-p", "flush_interval_s:=%g" % flush, "-p", "topics:=['/gaze/aoi']")

    def on_disk():
        files = [f for f in os.listdir(bag) if f.endswith(".mcap")] if os.path.isdir(bag) else []
        return sum(1 for f in files for item in scan(os.path.join(bag, f)) if item[0] == "message")

    try:
        received = recorder_counts(ros)
        publish_stream(ros, 300, 100.0)
        assert ros.spin_until(lambda: received().get("/gaze/aoi received") == "300", 60.0), received()
        assert ros.spin_until(lambda: on_disk() == 300, 60.0, step_s=0.1), "%d of 300 flushed" % on_disk()
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=10)
    assert not os.path.exists(os.path.join(bag, "metadata.yaml"))  # what a SIGKILL leaves
    out, n, counts = recover(bag)
    assert read_values(out) == [float(k) for k in range(300)]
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
    got = []     # (the player's publication time, from the DDS source timestamp; message)
    node.create_subscription(AoiLikelihoods, "/replayed/aoi",
                             lambda m, info: got.append((info["source_timestamp"] * 1e-9, m)), STREAM)
    proc = start("bag_player.sh", "-p", "bag:=" + bag, "-p", "rate:=2.0", "-p", "wait_for_subscribers_s:=30.0",
                 "-p", "remap:=['/gaze/aoi:=/replayed/aoi']")
    try:
        assert ros.spin_until(lambda: len(got) >= n, 30.0), "got %d of %d" % (len(got), n)
    finally:
        out, _ = proc.communicate(timeout=20)
    assert proc.returncode == 0, out
    assert [m.likelihoods[0] for _, m in got] == [float(k) for k in range(n)]
    # the bag's timing at rate 2: no message is published before its time (a loaded machine can only
    # make the player late, so lateness is not bounded here), and the session is not compressed
    period = period_ns * 1e-9 / 2.0
    early = [k for k, (t, _) in enumerate(got) if t - got[0][0] < k * period - 0.002]
    assert not early, "published before their time: %s" % early[:10]
    span = got[-1][0] - got[0][0]
    print("replay of %.2f s took %.3f s" % ((n - 1) * period, span))


def test_recovered_bag_keeps_the_recorders_metadata(ros, tmp_path):
    """A killed recorder's bag, recovered, has the intact recording's metadata: the participant
    (custom_data) and every topic's type and offered QoS (the estimate's 50 ms deadline)."""
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile
    from rosbags.rosbag2 import Reader
    from gaze_intent_msgs.msg import IntentEstimate
    from gaze_intent_nodes.bag.recover import recover
    from gaze_intent_nodes.qos import STREAM

    from gaze_intent_msgs.msg import AoiLikelihoods

    node = ros.node("meta_source")
    deadline_qos = QoSProfile(depth=STREAM.depth, reliability=STREAM.reliability, durability=STREAM.durability,
                              deadline=Duration(seconds=0.05))
    pub = node.create_publisher(IntentEstimate, "/intent/estimate", deadline_qos)
    pub_aoi = node.create_publisher(AoiLikelihoods, "/gaze/aoi", STREAM)
    bags = {}
    for how in ("intact", "killed"):
        bag = bags[how] = str(tmp_path / how)
        proc = start("bag_recorder.sh", "-p", "use_sim_time:=false", "-p", "output:=" + bag,
                     "-p", "participant:=op7", "-p", "flush_interval_s:=0.2",
                     "-p", "topics:=['/gaze/aoi','/intent/estimate']")
        try:
            assert ros.spin_until(lambda: pub.get_subscription_count() and pub_aoi.get_subscription_count(), 20.0)
            for k in range(100):
                pub.publish(IntentEstimate())
                pub_aoi.publish(aoi_msg(k, 10**9 + k * 10**7))
                ros.spin_for(0.01)
            ros.spin_for(1.0)          # several flushes
        finally:
            os.killpg(proc.pid, signal.SIGINT if how == "intact" else signal.SIGKILL)
            proc.communicate(timeout=20)
    recovered, _, _ = recover(bags["killed"])

    def metadata(bag):
        import yaml

        with open(os.path.join(bag, "metadata.yaml")) as f:
            info = yaml.safe_load(f)["rosbag2_bagfile_information"]
        with Reader(bag) as r:
            conns = {c.topic: (c.msgtype, c.msgdef.data, c.digest, c.ext.serialization_format,
                               c.ext.offered_qos_profiles) for c in r.connections}
        # what metadata.yaml says of each topic, less the message count
        topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in info["topics_with_message_count"]}
        return info["custom_data"], conns, topics

    intact, rec = metadata(bags["intact"]), metadata(recovered)
    assert rec[0] == intact[0] == {"participant": "op7"}
    assert set(rec[1]) == set(intact[1]) == {"/gaze/aoi", "/intent/estimate"}
    for topic in intact[1]:
        assert rec[1][topic] == intact[1][topic], topic
        assert rec[2][topic] == intact[2][topic], topic
    deadline = rec[1]["/intent/estimate"][4][0].deadline
    assert (deadline.sec, deadline.nsec) == (0, 50_000_000), deadline
