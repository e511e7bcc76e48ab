"""The one bag schema: which topics a session has, their types and QoS kinds, and
the `rosbags` typestore with this project's messages registered from the same
`.msg` files colcon builds (so live recording, fast generation and offline
reading share one set of definitions).

This module does not import rclpy: offline tools (training, evaluation) read
bags without a ROS middleware.
"""
import functools
import glob
import importlib
import os
from dataclasses import dataclass

MSG_PACKAGE = "gaze_intent_msgs"

# The QoS kinds of the topic contract: (keep-last depth, transient local); all are
# reliable. gaze_intent_nodes.qos builds the rclpy profiles from this table and
# rosbags_qos() the offered QoS written into bags, so the two cannot disagree.
QOS_KINDS = {
    "stream": (1000, False),   # 1 s at 1 kHz: recorded and scored streams lose nothing on loopback
    # /world/scene: late joiners get it, the recorder loses none at 100 Hz
    "latched": (100, True),
    "events": (1000, True),    # /world/trial: a late recorder still gets the session's events
    # /clock: 10 s at 100 Hz on both sides. A reliable keep-last writer drops its oldest
    # unacknowledged sample once its history is full, and the reader's queue does the same:
    # with depth 10 a recorder that stalled for 0.1 s on a loaded machine lost clock samples.
    "clock": (1000, False),
    "status": (100, False),    # /diagnostics: each node's status at 1 Hz; 100 s of it
}


# Topic names: code names a topic by these constants (a misspelt one fails at import, where a
# misspelt string would be a new, silent topic); TOPICS below gives each its type and QoS kind.
CLOCK = "/clock"
WORLD_SCENE = "/world/scene"
WORLD_GRIPPER_POSE = "/world/gripper/pose"
WORLD_TRIAL = "/world/trial"
OPERATOR_EYE = "/operator/eye"
OPERATOR_HAND = "/operator/hand"
OPERATOR_HEAD = "/operator/head"
CONTROLLER_POSE = "/teleop/controller/pose"
CONTROLLER_JOY = "/teleop/controller/joy"
GAZE_SAMPLE = "/gaze/sample"
GAZE_AOI = "/gaze/aoi"
INTENT_ESTIMATE = "/intent/estimate"
ARBITRATION_COMMAND = "/arbitration/command"
ARBITRATION_STATE = "/arbitration/state"
DIAGNOSTICS = "/diagnostics"
OPERATOR_VIEW = "/operator/view"
OPERATOR_VIEW_INFO = "/operator/view/camera_info"
IMITATION_TARGET = "/imitation/target"


@dataclass(frozen=True)
class TopicSpec:
    topic: str
    msgtype: str          # rosbags / ROS 2 name, e.g. "gaze_intent_msgs/msg/SceneState"
    qos: str              # a key of QOS_KINDS (gaze_intent_nodes.qos)
    rate_hz: float        # nominal rate in the default configuration, 0 = event-driven
    description: str


# the head-pose gaze source (nodes/gaze_follower.py), recorded when it runs (graph.sh does not
# run it)
GAZE_FOLLOWER_SAMPLE = "/gaze_follower/sample"
GAZE_FOLLOWER_AOI = "/gaze_follower/aoi"


TOPICS = (
    # name, type, QoS kind, nominal rate [Hz] (0 = event-driven), description
    TopicSpec(CLOCK, "rosgraph_msgs/msg/Clock", "clock", 100.0, "sim time from the world"),
    TopicSpec(WORLD_SCENE, "gaze_intent_msgs/msg/SceneState", "latched", 100.0,
              "scene as the operator sees it"),
    TopicSpec(WORLD_GRIPPER_POSE, "geometry_msgs/msg/PoseStamped", "stream", 100.0,
              "gripper TCP pose"),
    TopicSpec(WORLD_TRIAL, "gaze_intent_msgs/msg/TrialEvent", "events", 0.0,
              "trial protocol events, ground truth"),
    TopicSpec(OPERATOR_EYE, "gaze_intent_msgs/msg/OperatorEye", "stream", 100.0,
              "operator model: eyes"),
    TopicSpec(OPERATOR_HAND, "gaze_intent_msgs/msg/OperatorHand", "stream", 100.0,
              "operator model: hand"),
    TopicSpec(OPERATOR_HEAD, "geometry_msgs/msg/PoseStamped", "stream", 100.0,
              "operator model: head orientation (viewer frame), what a headset reports"),
    TopicSpec(CONTROLLER_POSE, "geometry_msgs/msg/PoseStamped", "stream", 90.0,
              "VR controller pose"),
    TopicSpec(CONTROLLER_JOY, "sensor_msgs/msg/Joy", "stream", 90.0, "VR controller trigger"),
    TopicSpec(GAZE_SAMPLE, "gaze_intent_msgs/msg/GazeSample", "stream", 100.0,
              "eye-tracker samples"),
    TopicSpec(GAZE_AOI, "gaze_intent_msgs/msg/AoiLikelihoods", "stream", 100.0, "AoI likelihoods"),
    TopicSpec(GAZE_FOLLOWER_SAMPLE, "gaze_intent_msgs/msg/GazeSample", "stream", 100.0,
              "head-pose gaze source: attention direction"),
    TopicSpec(GAZE_FOLLOWER_AOI, "gaze_intent_msgs/msg/AoiLikelihoods", "stream", 100.0,
              "head-pose gaze source: AoI likelihoods"),
    TopicSpec(INTENT_ESTIMATE, "gaze_intent_msgs/msg/IntentEstimate", "stream", 100.0,
              "intent estimates"),
    TopicSpec(ARBITRATION_COMMAND, "gaze_intent_msgs/msg/GripperCommand", "stream", 90.0,
              "command to the world"),
    TopicSpec(ARBITRATION_STATE, "gaze_intent_msgs/msg/ArbitrationState", "stream", 90.0,
              "arbitration state"),
    # only when the world renders the operator's view (gripper_world camera_rate > 0,
    # datagen --view-rate)
    TopicSpec(OPERATOR_VIEW, "sensor_msgs/msg/CompressedImage", "stream", 10.0,
              "the operator's screen, JPEG, rendered through the viewer camera (world.view)"),
    TopicSpec(OPERATOR_VIEW_INFO, "sensor_msgs/msg/CameraInfo", "stream", 10.0,
              "intrinsics of /operator/view (optical frame of the viewer), one per image"),
    # only when the imitation policy runs (nodes/imitation_policy.py): where it sends the TCP and
    # the grasp it wants there, a gripper command as the arbitration's own (mode learned blends it)
    TopicSpec(IMITATION_TARGET, "gaze_intent_msgs/msg/GripperCommand", "stream", 10.0,
              "the learnt policy's target from /operator/view (seed 000), the assistance target"),
    # live graph only (gaze_intent_nodes.diagnostics): the fast generator has no DDS to lose
    # messages on
    TopicSpec(DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", "status", 0.0,
              "per node at 1 Hz (wall): messages received and lost per topic, refused inputs"),
)
TOPIC_BY_NAME = {t.topic: t for t in TOPICS}


def msg_dir():
    """Directory of this project's .msg files: the installed share (ament index), else the source
    tree."""
    try:
        from ament_index_python.packages import get_package_share_directory

        d = os.path.join(get_package_share_directory(MSG_PACKAGE), "msg")
        if os.path.isdir(d):
            return d
    except Exception:  # not built / not sourced: fall back to the checkout
        pass
    d = os.path.join(os.path.dirname(__file__), "..", "..", "..", "..", "msgs", "msg")
    d = os.path.normpath(d)
    if not os.path.isdir(d):
        raise FileNotFoundError("cannot find the %s .msg files (build the workspace: make setup)"
                                % MSG_PACKAGE)
    return d


@functools.lru_cache(maxsize=1)
def typestore():
    """A Jazzy typestore with every gaze_intent_msgs type registered from its .msg file."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(glob.glob(os.path.join(msg_dir(), "*.msg"))):
        name = "%s/msg/%s" % (MSG_PACKAGE, os.path.splitext(os.path.basename(path))[0])
        with open(path, encoding="utf-8") as f:
            types.update(get_types_from_msg(f.read(), name))
    store.register(types)
    return store


def deserialize(raw, msgtype):
    """One recorded message, decoded with the project typestore (rosbags).

    Fast CDR (the live graph's rmw) pads after the length of an empty sequence of
    8-byte elements, where rosbags expects no padding and refuses the message ("CDR
    message size mismatch"): an AoiLikelihoods without likelihoods (no scene yet) or
    an IntentEstimate without intents. Such a message is decoded by rclpy's own
    deserializer instead, which reads what the rmw wrote (same field names; arrays
    as array.array rather than numpy).
    """
    from rosbags.serde import SerdeError

    try:
        return typestore().deserialize_cdr(raw, msgtype)
    except SerdeError as exc:
        if "size mismatch" not in str(exc):
            raise
    from rclpy.serialization import deserialize_message

    return deserialize_message(bytes(raw), msg_class(msgtype))


def msg_class(msgtype):
    """The generated message class of a type name such as "gaze_intent_msgs/msg/GazeSample"."""
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(pkg + ".msg"), name)


def rosbags_qos(kind):
    """The offered QoS written into a bag for a QoS kind of gaze_intent_nodes.qos."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                    QosTime)

    zero = QosTime(0, 0)
    depth, latched = QOS_KINDS[kind]
    durability = QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE
    return Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE, durability,
               zero, zero, QosLiveliness.AUTOMATIC, zero, False)
