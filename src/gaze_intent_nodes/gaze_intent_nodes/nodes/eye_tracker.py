"""eye_tracker: the eye-tracker device node, with the paper's AoI analysis (§3.3).

Subscribes /operator/eye (OperatorEye, STREAM), /world/scene (SceneState, LATCHED),
/world/gripper/pose (PoseStamped, STREAM; fresher than the scene's effector pose).
On a timer at `rate_hz` of the node clock (sim time) it takes one sample from the
gaze source, publishes /gaze/sample (GazeSample) and /gaze/aoi (AoiLikelihoods),
both stamped with the sample's capture time and STREAM QoS (recorded and scored:
reliable, no drops on loopback at 100 Hz). A sample that is not valid (blink, low
confidence, lost, bad input, no scene yet) is published as valid = false with a
status and zero likelihoods, never as zeros that look valid; what is wrong is
logged as a throttled warning. The work is EyeTrackerCore's (gaze_intent_nodes.eye_tracking,
which the fast generator runs without a Node); the messages are built by
gaze_intent_nodes.messages.gaze and .scene.

Gaze sources (`source`): "sim" reads the operator model through the device model;
"pupil_core" a Pupil Core through Pupil Capture's network API (parameters pupil_*; run
with use_sim_time false: its samples are stamped in system time).
"""
import math
import time

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node

from gaze_intent_msgs.msg import AoiLikelihoods, GazeSample, OperatorEye, SceneState

from gaze_intent_core.timing import Periodic
from gaze_intent_nodes import qos
from gaze_intent_nodes.common import run_node
from gaze_intent_nodes.diagnostics import NodeDiagnostics
from gaze_intent_nodes.eye_tracking import PARAMS, EyeTrackerCore
from gaze_intent_nodes.params import declare_validated
from gaze_intent_nodes.bag.schema import (GAZE_AOI, GAZE_SAMPLE, OPERATOR_EYE, WORLD_GRIPPER_POSE,
                                          WORLD_SCENE)


class EyeTracker(Node):
    def __init__(self, **kwargs):
        super().__init__("eye_tracker", **kwargs)
        p = declare_validated(self, PARAMS)
        self.warn_period = float(p["warn_period_s"])
        self._warned = {}
        self.core = EyeTrackerCore(p, warn=self._warn)
        self.diag = NodeDiagnostics(self)   # /diagnostics: losses per subscription, counters
        self.pub_sample = self.create_publisher(GazeSample, GAZE_SAMPLE, qos.STREAM)
        self.pub_aoi = self.create_publisher(AoiLikelihoods, GAZE_AOI, qos.STREAM)
        self.diag.subscribe(OperatorEye, OPERATOR_EYE, self.core.set_eye, qos.STREAM)
        self.diag.subscribe(SceneState, WORLD_SCENE, self.core.set_scene, qos.LATCHED)
        self.diag.subscribe(PoseStamped, WORLD_GRIPPER_POSE, self.core.set_gripper, qos.STREAM)
        self.samples = Periodic(self.core.rate_hz)
        self.create_timer(1.0 / self.core.rate_hz, self._tick)

    def _warn(self, key, text):
        now = time.monotonic()
        if now - self._warned.get(key, -math.inf) >= self.warn_period:
            self._warned[key] = now
            self.get_logger().warning(text)

    def destroy_node(self):
        close = getattr(self.core.source, "close", None)     # a device source holds sockets
        if close is not None:
            close()
        return super().destroy_node()

    def _tick(self):
        # every sample time that has passed, even if this callback came late (timing.Periodic)
        for t in self.samples.due(self.get_clock().now().nanoseconds * 1e-9):
            for sample_msg, aoi_msg in self.core.tick(t):
                self.pub_sample.publish(sample_msg)
                self.pub_aoi.publish(aoi_msg)


def main(args=None):
    return run_node(EyeTracker, args)


if __name__ == "__main__":
    raise SystemExit(main())
