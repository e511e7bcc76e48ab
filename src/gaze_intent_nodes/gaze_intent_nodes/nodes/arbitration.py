"""Node `arbitration`: blends assistance into the user's command (shared autonomy).

Subscribes /teleop/controller/pose (PoseStamped) and /teleop/controller/joy
(Joy, buttons[0] = trigger); publishes /arbitration/command (GripperCommand) for
every controller pose, and /arbitration/state (ArbitrationState). The policy is
in gaze_intent_nodes.arbitration.core; this node converts messages.
"""
from geometry_msgs.msg import Pose, PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import Joy

from gaze_intent_msgs.msg import ArbitrationState, GripperCommand
from gaze_intent_nodes.arbitration.core import MODES, Arbitrator
from gaze_intent_nodes.nodes.common import run_node
from gaze_intent_nodes.nodes.params import Param, declare_validated, one_of
from gaze_intent_nodes.qos import STREAM

MODE_IDS = {"off": ArbitrationState.MODE_OFF, "blend": ArbitrationState.MODE_BLEND,
            "expected": ArbitrationState.MODE_EXPECTED}


def pose_msg(position, orientation):
    p = Pose()
    p.position.x, p.position.y, p.position.z = (float(v) for v in position)
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (float(v) for v in orientation)
    return p


def pose_arrays(pose):
    import numpy as np

    return (np.array([pose.position.x, pose.position.y, pose.position.z]),
            np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w]))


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


class ArbitrationNode(Node):
    def __init__(self):
        super().__init__("arbitration")
        p = declare_validated(self, [
            Param("mode", "off", "arbitration mode: " + " | ".join(MODES), one_of(*MODES)),
        ])
        self.core = Arbitrator(p["mode"])
        self.pub_cmd = self.create_publisher(GripperCommand, "/arbitration/command", STREAM)
        self.pub_state = self.create_publisher(ArbitrationState, "/arbitration/state", STREAM)
        self.create_subscription(PoseStamped, "/teleop/controller/pose", self.on_pose, STREAM)
        self.create_subscription(Joy, "/teleop/controller/joy", self.on_joy, STREAM)

    def on_joy(self, msg):
        pressed = joy_pressed(msg)
        if pressed is None:
            self.get_logger().warn("/teleop/controller/joy: message has no buttons[0] (trigger); ignored",
                                   throttle_duration_sec=2.0)
            return
        self.core.set_grasp(pressed)

    def on_pose(self, msg):
        try:
            position, orientation = pose_arrays(msg.pose)
            result = self.core.step(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, position, orientation)
        except ValueError as exc:
            self.get_logger().warn("/teleop/controller/pose: %s; ignored" % exc, throttle_duration_sec=2.0)
            return
        self.pub_cmd.publish(command_to_msg(result, msg.header))
        self.pub_state.publish(state_to_msg(result, msg.header))


def main(args=None):
    return run_node(ArbitrationNode, args)
