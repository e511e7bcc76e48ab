"""Node `imitation_policy`: seed 000's learnt policy live, as an assistance target.

Subscribes /operator/view (CompressedImage, JPEG: the world renders it with camera_rate > 0),
/world/gripper/pose (PoseStamped: the TCP) and /arbitration/command (GripperCommand: the
grasp the world executes). On a timer at the policy's own control rate (1 / replan_s of
its model file, or `rate_hz`) it runs the gaze MDN and the policy on the newest image
(gaze_intent_core.imitation.runtime.PolicyDriver) and publishes where the policy sends the
TCP and the grasp it wants there (runtime.target_of) on /imitation/target
(gaze_intent_msgs/GripperCommand, frame world, stamped with the image's stamp): a gripper
command like the arbitration's own, which mode `learned` blends as mode blend blends a
goal (gaze_intent_core.arbitration.learned).

Each image gives at most one target: with no image newer than the last one used (or no
gripper pose yet) the node publishes nothing, so an old target is never sent as new. An
image that does not decode or has another size than the model's is skipped, logged
(throttled) and counted on /diagnostics; the node keeps running.

Parameters (read-only): `mdn_file` and `policy_file`, the model files (npz + JSON, no
pickle; a file that does not load is refused at start-up, the error naming the file and
the field), `rate_hz` (0: the policy's rate), `threads` (torch's, 1 by default).
"""
import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import CompressedImage

from gaze_intent_msgs.msg import GripperCommand

from gaze_intent_core.imitation.camera import decode_jpeg
from gaze_intent_core.imitation.runtime import PolicyDriver, target_of
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.bag.schema import (ARBITRATION_COMMAND, IMITATION_TARGET, OPERATOR_VIEW,
                                          WORLD_GRIPPER_POSE)
from gaze_intent_nodes.common import run_node
from gaze_intent_nodes.diagnostics import NodeDiagnostics
from gaze_intent_nodes.messages.build import constructor
from gaze_intent_nodes.messages.std import header, pose, pose_arrays
from gaze_intent_nodes.params import Param, ParameterError, declare_validated, in_range
from gaze_intent_nodes.qos import STREAM

UPRIGHT = (0.0, 0.0, 0.0, 1.0)
_command = constructor(GripperCommand)


PARAMS = [
    Param("mdn_file", "", "the gaze MDN's model file (train_mdn); required", read_only=True),
    Param("policy_file", "", "the policy's model file (train_policy); required",
          read_only=True),
    Param("rate_hz", 0.0, "policy rate [Hz]; 0: the policy's own (1 / replan_s)",
          in_range(0.0, 100.0), read_only=True),
    Param("threads", 1, "torch threads", in_range(1, 16), read_only=True),
]


class ImitationPolicyNode(Node):
    def __init__(self, **kwargs):
        super().__init__("imitation_policy", **kwargs)
        p = declare_validated(self, PARAMS)
        import torch

        torch.set_num_threads(int(p["threads"]))
        for name in ("mdn_file", "policy_file"):
            if p[name] == "":
                raise ParameterError("node imitation_policy: parameter '%s' required (a model "
                                     "file)" % name)
        try:
            self.driver = PolicyDriver.load(p["mdn_file"], p["policy_file"])
        except ValueError as exc:          # modelfile.ModelFileError: names file and field
            raise ParameterError("node imitation_policy: %s" % exc)
        self.cfg = self.driver.policy.cfg
        rate = float(p["rate_hz"]) or 1.0 / self.cfg.replan_s
        self.diag = NodeDiagnostics(self)
        self.pub = self.create_publisher(GripperCommand, IMITATION_TARGET, STREAM)
        self.diag.subscribe(CompressedImage, OPERATOR_VIEW, self._on_view, STREAM)
        self.diag.subscribe(PoseStamped, WORLD_GRIPPER_POSE, self._on_gripper, STREAM)
        self.diag.subscribe(GripperCommand, ARBITRATION_COMMAND, self._on_command, STREAM)
        self.view = None                  # (stamp s, msg) of the newest image
        self.used = -np.inf               # stamp of the last image the policy ran on
        self.tcp = None
        self.grasp = False
        self.published = 0
        self.create_timer(1.0 / rate, self._tick)
        self.get_logger().info("policy %s (%s, %s) at %.1f Hz" % (
            p["policy_file"], self.driver.policy.kind, self.cfg.action, rate))

    def _on_view(self, msg):
        t = stamp_to_sec(msg.header.stamp)
        if self.view is None or t > self.view[0]:
            self.view = (t, msg)

    def _on_gripper(self, msg):
        self.tcp = pose_arrays(msg.pose)[0]

    def _on_command(self, msg):
        self.grasp = bool(msg.grasp)

    def _refuse(self, key, text):
        self.diag.count("/operator/view: " + key)
        self.get_logger().warn("/operator/view: %s; skipped" % text, throttle_duration_sec=2.0)

    def _tick(self):
        if self.view is None or self.tcp is None or self.view[0] <= self.used:
            return
        t, msg = self.view
        self.used = t
        try:
            rgb = decode_jpeg(bytes(msg.data))
        except ValueError as exc:
            self._refuse("undecodable", str(exc))
            return
        if rgb.shape[:2] != (self.cfg.height, self.cfg.width):
            self._refuse("size", "image %dx%d, the policy takes %dx%d" % (
                rgb.shape[1], rgb.shape[0], self.cfg.width, self.cfg.height))
            return
        motion, logit, _ = self.driver.act(rgb, self.tcp, self.grasp)
        position, grasp = target_of(self.cfg, self.tcp, motion, logit)
        self.pub.publish(_command(header=header(t, "world"), pose=pose(position, UPRIGHT),
                                  grasp=grasp))
        self.published += 1


def main(args=None):
    return run_node(ImitationPolicyNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
