"""synthetic_operator: the human model as a node.

Subscribes what a person sees: /world/scene (SceneState, LATCHED) and
/world/gripper/pose (PoseStamped, STREAM). Never /world/trial (ground truth).
Publishes /operator/eye (OperatorEye) and /operator/hand (OperatorHand) at `rate_hz`
on a timer of the node's clock (sim time under use_sim_time), STREAM QoS: both are
recorded device inputs and must not drop samples on loopback. With `publish_head`
also /operator/head (PoseStamped in the viewer frame, at the same times): the head
orientation of operator.head, what a headset that tracks no eyes reports (its
position is the viewer's origin; only the orientation is modelled). It is off by
default because only the head-pose gaze source (nodes/gaze_follower.py) reads it,
and the generator's bags, which hold no head, keep the live graph's schema; the
same head is rebuilt from a bag's /operator/eye by operator.head.replay_head.

Assistance: it subscribes /arbitration/state (ArbitrationState, STREAM) and, from
the first state whose mode_name is an assisted mode (blend, expected, autopilot),
runs the operator as assisted (OperatorModel.set_assisted: the response model,
operator/response.py), as the generator does for a session of an assisted mode
(datagen.loop: assisted = mode != off). The state, not a parameter of its own:
the mode is the arbitration node's (read-only) parameter, so a second copy in the
launch could disagree with it, and the state is what the graph runs. It stays
assisted when a later state says off (the estimate went stale: the arbitration
passes the hand through for a moment, the operator still knows the robot may
help). Without an arbitration node, or with mode off, the operator is the
calibrated unassisted one.

The model is teleop_sim_node.operator.OperatorModel; the percepts are built by
module-level functions and the messages by gaze_intent_nodes.messages.operator, so
that the in-process generator builds the same percepts and messages without a Node
(docs/CONVENTIONS.md).
"""
import numpy as np

from gaze_intent_msgs.msg import ArbitrationState, OperatorEye, OperatorHand, SceneState
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node

from gaze_intent_nodes.common import run_node
from gaze_intent_nodes.diagnostics import NodeDiagnostics
from gaze_intent_nodes.messages.operator import eye_to_msg, hand_to_msg, head_to_msg
from gaze_intent_nodes.params import Param, declare_validated, in_range, non_negative
from gaze_intent_nodes.qos import LATCHED, STREAM
from gaze_intent_core.timing import Periodic, stamp_to_sec
from gaze_intent_nodes.bag.schema import (ARBITRATION_STATE, OPERATOR_EYE, OPERATOR_HAND,
                                          OPERATOR_HEAD, WORLD_GRIPPER_POSE, WORLD_SCENE)

from ..operator.head import HeadModel, head_seed
from ..operator.model import OperatorModel
from ..operator.percept import Percept, SeenObject
from ..operator.profile import load_profile

ASSISTED_MODES = ("blend", "expected", "autopilot")


def _vec(p):
    return np.array([p.x, p.y, p.z], float)


def _quat(q):
    return np.array([q.x, q.y, q.z, q.w], float)


def objects_from_scene(scene):
    """Return the SeenObject tuple of a SceneState (static scenery dropped: no task object)."""
    out = []
    for o in scene.objects:
        if o.kind == 3:
            continue
        c = o.color
        out.append(SeenObject(name=o.name, kind=int(o.kind), index=int(o.index),
                              position=_vec(o.pose.position), quat=_quat(o.pose.orientation),
                              dimensions=np.asarray(o.dimensions, float), shape=int(o.shape),
                              color=(c.r, c.g, c.b, c.a), visible=bool(o.visible)))
    return tuple(out)


def percept_from_msgs(scene, gripper_pose=None, objects=None):
    """Percept of a SceneState and an optional gripper PoseStamped (the fresher TCP pose).

    `objects`: a precomputed objects_from_scene(scene), to save work when only the
    gripper changed. The effector object takes the gripper pose so both agree.
    """
    if objects is None:
        objects = objects_from_scene(scene)
    gp = gq = None
    if gripper_pose is not None:
        gp, gq = _vec(gripper_pose.pose.position), _quat(gripper_pose.pose.orientation)
        objects = tuple(SeenObject(o.name, o.kind, o.index, gp, gq, o.dimensions, o.shape,
                                   o.color, o.visible)
                        if o.kind == 2 else o for o in objects)
    else:
        for o in objects:
            if o.kind == 2:
                gp, gq = o.position, o.quat
    stamp = gripper_pose.header.stamp if gripper_pose is not None else scene.header.stamp
    t = stamp_to_sec(stamp)
    return Percept(t=t, display=int(scene.display), trial_id=int(scene.trial_id),
                   configuration=scene.configuration,
                   viewer_position=_vec(scene.viewer_pose.position),
                   viewer_quat=_quat(scene.viewer_pose.orientation),
                   viewer_hfov=float(scene.viewer_hfov),
                   rest_position=_vec(scene.rest_pose.position),
                   rest_quat=_quat(scene.rest_pose.orientation), objects=objects,
                   gripper_position=gp, gripper_quat=gq)


def _check_profile(path):
    import os
    if not isinstance(path, str) or not path:
        return "must be the path of an operator profile YAML (config/operators/*.yaml)"
    if not os.path.isfile(path):
        return "file %s does not exist" % path
    return None


class SyntheticOperator(Node):
    def __init__(self, **kwargs):
        super().__init__("synthetic_operator", **kwargs)
        p = declare_validated(self, [
            Param("profile", "", "operator profile YAML (config/operators/*.yaml)",
                  _check_profile, read_only=True),
            Param("seed", 1, "seed of the operator's random generator", non_negative,
                  read_only=True),
            Param("publish_head", False, "also publish /operator/head (the head pose of "
                                         "operator.head)",
                  None, read_only=True),
            Param("rate_hz", 200.0, "publish rate of /operator/eye and /operator/hand [Hz]",
                  in_range(50.0, 2000.0),
                  read_only=True),
        ])
        # a bad file raises ProfileError (a ValueError): exit 2
        self.profile = load_profile(p["profile"])
        self.model = OperatorModel(self.profile, np.random.default_rng(int(p["seed"])))
        self.scene = None
        self.objects = None
        self.gripper = None
        self.diag = NodeDiagnostics(self)   # /diagnostics: losses per subscription, counters
        self.pub_eye = self.create_publisher(OperatorEye, OPERATOR_EYE, STREAM)
        self.pub_hand = self.create_publisher(OperatorHand, OPERATOR_HAND, STREAM)
        self.head = self.pub_head = None
        if p["publish_head"]:
            self.head = HeadModel(self.profile.head,
                                  np.random.default_rng(head_seed(int(p["seed"]))))
            self.pub_head = self.create_publisher(PoseStamped, OPERATOR_HEAD, STREAM)
        self.diag.subscribe(SceneState, WORLD_SCENE, self._on_scene, LATCHED)
        self.diag.subscribe(PoseStamped, WORLD_GRIPPER_POSE, self._on_gripper, STREAM)
        self.diag.subscribe(ArbitrationState, ARBITRATION_STATE, self._on_arbitration, STREAM)
        self.ticks = Periodic(p["rate_hz"])
        self.timer = self.create_timer(1.0 / p["rate_hz"], self._tick)
        self.get_logger().info("operator %s (%s), seed %d, %.0f Hz"
                               % (self.profile.name, self.profile.style, p["seed"], p["rate_hz"]))

    def _on_scene(self, msg):
        self.scene, self.objects = msg, objects_from_scene(msg)

    def _on_gripper(self, msg):
        self.gripper = msg

    def _on_arbitration(self, msg):
        if self.model.response is None and msg.mode_name in ASSISTED_MODES:
            self.model.set_assisted()
            self.get_logger().info("arbitration mode %s: the operator responds to assistance"
                                   % msg.mode_name)

    def _tick(self):
        if self.scene is None:
            return
        percept = percept_from_msgs(self.scene, self.gripper, self.objects)
        # every tick time that has passed, even if this callback came late
        # (gaze_intent_core.timing)
        for t in self.ticks.due(self.get_clock().now().nanoseconds * 1e-9):
            eye, hand = self.model.update(t, percept)
            if eye is None:
                continue
            self.pub_eye.publish(eye_to_msg(eye, t))
            self.pub_hand.publish(hand_to_msg(hand, t))
            if self.head is not None:
                fixating = eye.eyes_open and eye.movement == OperatorEye.MOVEMENT_FIXATION
                self.pub_head.publish(head_to_msg(self.head.step(t, eye.direction, fixating)))


def main(args=None):
    return run_node(SyntheticOperator, args)


if __name__ == "__main__":
    raise SystemExit(main())
