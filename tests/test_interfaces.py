"""Every project message survives a DDS round trip and a rosbag2 round trip
through `rosbags` (types registered from the same .msg files) and an independent
MCAP reader; two processes exchange all of them."""
import subprocess
import sys

import pytest

from gaze_intent_nodes.tools.interface_probe import message_types
from gaze_intent_nodes.tools.msgfill import filled, to_plain

TYPES = message_types()


def test_all_contract_types_exist():
    names = {n for n, _ in TYPES}
    assert {"SceneObject", "SceneState", "TrialEvent", "GazeSample", "AoiLikelihoods", "IntentEstimate",
            "ArbitrationState", "GripperCommand", "OperatorEye", "OperatorHand"} <= names


def test_filled_messages_differ_from_defaults():
    for name, cls in TYPES:
        assert filled(cls(), 1) != cls(), name


@pytest.mark.parametrize("name,cls", TYPES, ids=[n for n, _ in TYPES])
def test_dds_round_trip(ros, name, cls):
    from gaze_intent_nodes.qos import STREAM

    node = ros.node("rt_" + name.lower())
    sent = filled(cls(), 3)
    got = []
    node.create_subscription(cls, "/rt/" + name, got.append, STREAM)
    pub = node.create_publisher(cls, "/rt/" + name, STREAM)
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 5.0)
    pub.publish(sent)
    assert ros.spin_until(lambda: got, 5.0), "nothing arrived on /rt/" + name
    assert got[0] == sent


def test_bag_round_trip_rosbags_and_mcap(tmp_path):
    from rclpy.serialization import serialize_message, deserialize_message
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    from gaze_intent_nodes.bag.schema import rosbags_qos, typestore

    store = typestore()
    bag = tmp_path / "rt"
    sent = {}
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        for k, (name, cls) in enumerate(TYPES):
            msgtype = "gaze_intent_msgs/msg/" + name
            conn = w.add_connection("/rt/" + name, msgtype, typestore=store, offered_qos_profiles=[rosbags_qos("stream")])
            msg = filled(cls(), 5 + k)
            raw = serialize_message(msg)
            w.write(conn, 1_000_000_000 + k, raw)
            sent[msgtype] = (msg, raw)

    seen = set()
    with Reader(bag) as r:
        for conn, ts, raw in r.messages():
            msg, ref_raw = sent[conn.msgtype]
            assert bytes(raw) == ref_raw
            # rosbags decodes with its own definitions (from the .msg files) ...
            decoded = store.deserialize_cdr(raw, conn.msgtype)
            assert to_plain(decoded) == to_plain(msg)  # filler values are exact in float32
            # ... and what rosbags encodes, rclpy decodes back to the same message
            # (CDR padding bytes are unspecified, so compare messages, not bytes)
            assert deserialize_message(bytes(store.serialize_cdr(decoded, conn.msgtype)), type(msg)) == msg
            assert deserialize_message(bytes(raw), type(msg)) == msg
            seen.add(conn.msgtype)
    assert seen == set(sent)

    # an independent reader (test-only oracle) decodes the same bag from its embedded schemas
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    mcap_file = next(bag.glob("*.mcap"))
    with open(mcap_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        n = 0
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            msg, _ = sent[schema.name]
            if schema.name.endswith("GripperCommand"):
                assert decoded.grasp == msg.grasp
                assert decoded.pose.position.x == msg.pose.position.x
            if schema.name.endswith("AoiLikelihoods"):
                assert list(decoded.names) == list(msg.names)
                assert list(decoded.likelihoods) == list(msg.likelihoods)
            n += 1
    assert n == len(sent)


def test_two_processes_exchange_every_message():
    out = subprocess.run([sys.executable, "-m", "gaze_intent_nodes.tools.interface_probe", "--timeout", "30"],
                         capture_output=True, text=True, timeout=90)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "%d/%d message types passed" % (len(TYPES), len(TYPES)) in out.stdout


def test_recorded_messages_with_empty_8_byte_sequences_are_read(tmp_path):
    """Fast CDR pads after the length of an empty float64[]; rosbags alone refuses such a message.
    The eye tracker publishes one before it has a scene, the estimator one for a sample it refuses
    before any layout: a bag holding them is still read by the project's reader."""
    from rclpy.serialization import serialize_message
    from rosbags.serde import SerdeError

    from gaze_intent_msgs.msg import AoiLikelihoods, IntentEstimate
    from gaze_intent_nodes.bag.schema import TOPIC_BY_NAME, deserialize, typestore
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.intent.dataset import _read_messages

    aoi = AoiLikelihoods(status=AoiLikelihoods.STATUS_NO_SCENE)
    aoi.header.stamp.sec = 3
    est = IntentEstimate(input_status=IntentEstimate.INPUT_BAD_LAYOUT, winner=IntentEstimate.NONE)
    raws = {"/gaze/aoi": bytes(serialize_message(aoi)), "/intent/estimate": bytes(serialize_message(est))}
    for topic, raw in raws.items():
        msgtype = TOPIC_BY_NAME[topic].msgtype
        with pytest.raises(SerdeError):        # the case this reader exists for
            typestore().deserialize_cdr(raw, msgtype)
        assert deserialize(raw, msgtype) is not None
    bag = str(tmp_path / "bag")
    with BagWriter(bag) as w:
        for topic, raw in raws.items():
            w.add_topic(topic)
            w.write(topic, 1, raw)
    got = _read_messages(bag, tuple(raws))
    assert got["/gaze/aoi"][0].status == AoiLikelihoods.STATUS_NO_SCENE
    assert got["/gaze/aoi"][0].header.stamp.sec == 3 and len(got["/gaze/aoi"][0].likelihoods) == 0
    assert got["/intent/estimate"][0].input_status == IntentEstimate.INPUT_BAD_LAYOUT
    assert got["/intent/estimate"][0].winner == IntentEstimate.NONE
