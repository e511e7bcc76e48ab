"""Node `arbitration`: blends assistance into the user's command (shared autonomy).

Subscribes /teleop/controller/pose (PoseStamped), /teleop/controller/joy (Joy,
buttons[0] = trigger), /intent/estimate (IntentEstimate), /world/scene
(SceneState, latched) and /world/gripper/pose (PoseStamped); publishes
/arbitration/command (GripperCommand) for every controller pose, and
/arbitration/state (ArbitrationState). The policy is in
gaze_intent_nodes.arbitration.core; this node converts messages (module-level
converters, also used by the in-process loop datagen.loop).

QoS: /intent/estimate is subscribed with the estimator's ESTIMATE_QOS (50 ms
deadline, automatic liveliness, 100 ms lease). A missed deadline or a lost
publisher marks the estimate stale: the next command is teleoperation (mode
off, α = 0) and the state says why, until a new estimate arrives. Everything
else is STREAM / LATCHED as in gaze_intent_nodes.qos.
"""
import numpy as np
from geometry_msgs.msg import Pose, PoseStamped
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from sensor_msgs.msg import Joy

from gaze_intent_msgs.msg import ArbitrationState, GripperCommand, IntentEstimate, SceneObject, SceneState
from gaze_intent_nodes.arbitration.core import (MODES, ArbitrationParams, Arbitrator, Cylinder, Disk,
                                                EstimateInfo, SceneInfo)
from gaze_intent_nodes.nodes.common import run_node
from gaze_intent_nodes.nodes.intent_estimator import ESTIMATE_QOS
from gaze_intent_nodes.nodes.params import Param, declare_validated, one_of
from gaze_intent_nodes.qos import LATCHED, STREAM

MODE_IDS = {"off": ArbitrationState.MODE_OFF, "blend": ArbitrationState.MODE_BLEND,
            "expected": ArbitrationState.MODE_EXPECTED}


def pose_msg(position, orientation):
    p = Pose()
    p.position.x, p.position.y, p.position.z = (float(v) for v in position)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (float(v) for v in orientation)
    return p


def pose_arrays(pose):
    return (np.array([pose.position.x, pose.position.y, pose.position.z]),
            np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w]))


def stamp_s(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


def command_to_msg(result, header):
    return GripperCommand(header=header, pose=pose_msg(result.position, result.orientation), grasp=result.grasp)


def state_to_msg(result, header):
    return ArbitrationState(
        header=header, mode=MODE_IDS[result.mode], mode_name=result.mode, alpha=float(result.alpha),
        assisted_goal=result.assisted_goal, assisted_goal_index=int(result.assisted_goal_index),
        assist_pose=pose_msg(result.assist_position, result.assist_orientation),
        user_pose=pose_msg(result.user.position, result.user.orientation),
        command_pose=pose_msg(result.position, result.orientation),
        estimate_stale=bool(result.estimate_stale), clamped=bool(result.clamped), reason=result.reason)


def joy_pressed(msg):
    """The trigger (grasp) state of a controller Joy message; None if malformed."""
    if len(msg.buttons) < 1:
        return None
    return bool(msg.buttons[0])


def estimate_from_msg(msg):
    """IntentEstimate -> core.EstimateInfo; ValueError if the arrays disagree."""
    if len(msg.probabilities) != len(msg.intent_names):
        raise ValueError("%d probabilities for %d intents" % (len(msg.probabilities), len(msg.intent_names)))
    return EstimateInfo(t=stamp_s(msg.header.stamp), intent_names=list(msg.intent_names),
                        probabilities=np.asarray(msg.probabilities, float), winner=int(msg.winner))


def scene_from_msg(msg):
    """SceneState -> core.SceneInfo (cylinders, place disks, the viewer, whether a task is shown)."""
    cyl, disks = [], []
    for o in msg.objects:
        pos, q = pose_arrays(o.pose)
        if o.kind == SceneObject.KIND_PICKABLE:
            cyl.append(Cylinder(int(o.index), pos, q, float(o.dimensions[0]), 0.5 * float(o.dimensions[2])))
        elif o.kind == SceneObject.KIND_PLACE_TARGET:
            disks.append(Disk(int(o.index), pos, 0.5 * float(o.dimensions[2])))
    viewer, _ = pose_arrays(msg.viewer_pose)
    return SceneInfo(task_shown=msg.display == SceneState.DISPLAY_CUE, viewer_position=viewer,
                     cylinders=cyl, disks=disks)


def _float_param(name, default, description):
    return Param(name, float(default), description, lambda v: None if isinstance(v, float) else "must be a float",
                 read_only=True)


PARAM_DOCS = {
    "confidence_threshold": "renormalised goal probability below which alpha = 0",
    "confidence_full": "goal probability at which alpha reaches alpha_max",
    "alpha_max": "maximal assistance weight, < 1 (the user keeps 1 - alpha_max)",
    "near_m": "full assistance within this distance of the goal [m]",
    "far_m": "no assistance beyond this distance of the goal [m]",
    "alpha_rise_per_s": "alpha rate limit, rising [1/s]",
    "alpha_fall_per_s": "alpha rate limit, falling [1/s]",
    "disagree_speed": "hand speed above which its direction is judged [m/s]",
    "disagree_cos": "cosine (hand velocity, goal direction) below which the user disagrees",
    "disagree_min_dist_m": "closer to the goal than this, direction is not judged [m]",
    "disagree_hold_s": "a goal the user moved away from is refused this long [s]",
    "velocity_tau_s": "low-pass time constant of the hand velocity [s]",
    "estimate_timeout_s": "an estimate older than this (by stamp) is stale [s]",
    "max_speed": "speed limit of the commanded position [m/s]",
    "grasp_depth_m": "grasp point below the cylinder top [m]",
    "approach_back_m": "pre-grasp offset toward the viewer [m]",
    "approach_up_m": "pre-grasp offset up [m]",
    "place_release_height_m": "place pose: held cylinder's bottom above the disk [m]",
    "obstacle_clearance_m": "assisted TCP stays this far above other cylinders' tops [m]",
    "latch_release_m": "after a grasp press/release the offset is held until the hand moved this far [m]",
    "latch_decay_speed": "then it decays at this speed [m/s]",
    "pick_max_offset_m": "cap of the assist offset before the grasp [m]",
    "place_max_offset_m": "cap of the assist offset while carrying [m]",
}


class ArbitrationNode(Node):
    def __init__(self, **kwargs):
        super().__init__("arbitration", **kwargs)
        d = ArbitrationParams()
        specs = [Param("mode", "off", "arbitration mode: " + " | ".join(MODES), one_of(*MODES), read_only=True)]
        specs += [_float_param(k, getattr(d, k), v) for k, v in PARAM_DOCS.items()]
        specs += [Param(k, [float(x) for x in getattr(d, k)], "workspace bound of the command [m] "
                        "(config/scenes/*.yaml workspace)",
                        lambda v: None if len(v) == 3 else "must have 3 values", read_only=True)
                  for k in ("workspace_min", "workspace_max")]
        p = declare_validated(self, specs)
        mode = p.pop("mode")
        try:
            params = ArbitrationParams.from_dict(p)
        except ValueError as exc:
            from gaze_intent_nodes.nodes.params import ParameterError
            raise ParameterError("node arbitration: %s" % exc)
        self.core = Arbitrator(mode, params)
        self.pub_cmd = self.create_publisher(GripperCommand, "/arbitration/command", STREAM)
        self.pub_state = self.create_publisher(ArbitrationState, "/arbitration/state", STREAM)
        self.create_subscription(PoseStamped, "/teleop/controller/pose", self.on_pose, STREAM)
        self.create_subscription(Joy, "/teleop/controller/joy", self.on_joy, STREAM)
        self.create_subscription(SceneState, "/world/scene", self.on_scene, LATCHED)
        self.create_subscription(PoseStamped, "/world/gripper/pose", self.on_gripper, STREAM)
        events = SubscriptionEventCallbacks(deadline=self.on_deadline, liveliness=self.on_liveliness)
        self.sub_estimate = self.create_subscription(IntentEstimate, "/intent/estimate", self.on_estimate,
                                                     ESTIMATE_QOS, event_callbacks=events)
        self.n_estimates = 0
        self.stale_events = 0
        self.get_logger().info("mode %s" % mode)

    def on_joy(self, msg):
        pressed = joy_pressed(msg)
        if pressed is None:
            self.get_logger().warn("/teleop/controller/joy: message has no buttons[0] (trigger); ignored",
                                   throttle_duration_sec=2.0)
            return
        self.core.set_grasp(pressed)

    def on_scene(self, msg):
        self.core.set_scene(scene_from_msg(msg))

    def on_gripper(self, msg):
        self.core.set_gripper(stamp_s(msg.header.stamp), *pose_arrays(msg.pose))

    def on_estimate(self, msg):
        try:
            self.core.set_estimate(estimate_from_msg(msg))
        except ValueError as exc:
            self.get_logger().warn("/intent/estimate: %s; ignored" % exc, throttle_duration_sec=2.0)
            return
        self.n_estimates += 1

    def on_deadline(self, info):
        self.stale_events += 1
        self.core.mark_stale("/intent/estimate deadline %.0f ms missed" % (1e3 * ESTIMATE_QOS.deadline.nanoseconds * 1e-9))

    def on_liveliness(self, info):
        if info.alive_count == 0:
            self.stale_events += 1
            self.core.mark_stale("/intent/estimate publisher not alive (liveliness)")

    def on_pose(self, msg):
        try:
            position, orientation = pose_arrays(msg.pose)
            result = self.core.step(stamp_s(msg.header.stamp), position, orientation)
        except ValueError as exc:
            self.get_logger().warn("/teleop/controller/pose: %s; ignored" % exc, throttle_duration_sec=2.0)
            return
        self.pub_cmd.publish(command_to_msg(result, msg.header))
        self.pub_state.publish(state_to_msg(result, msg.header))


def main(args=None):
    return run_node(ArbitrationNode, args)
