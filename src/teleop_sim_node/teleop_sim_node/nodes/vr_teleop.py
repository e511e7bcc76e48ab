"""vr_teleop: the VR controller device node.

Publishes /teleop/controller/pose (PoseStamped, frame "world": the controller
pose mapped onto the gripper TCP) and /teleop/controller/joy (sensor_msgs/Joy:
axes[0] trigger travel in [0, 1], buttons[0] trigger pressed = the grasp command,
docs/CONVENTIONS.md) at `rate_hz` (90 Hz default) on a timer of the node's clock,
STREAM QoS (recorded and scored: no drops on loopback).

Parameter `source` chooses where samples come from (operator/devices.py):
`sim` subscribes /operator/hand (STREAM) and replays it with `latency_s`;
an OpenVR source would be one more ControllerSource class in devices.SOURCES.
Tracking jitter (`position_noise_m`, `orientation_noise_rad`) is added to
every published sample. Each message is stamped with the time the pose
describes (now - latency).
"""
import numpy as np

from gaze_intent_msgs.msg import OperatorHand
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import Joy

from gaze_intent_nodes.common import run_node
from gaze_intent_nodes.diagnostics import NodeDiagnostics
from gaze_intent_nodes.messages.operator import controller_joy_msg, controller_pose_msg
from gaze_intent_nodes.params import Param, declare_validated, in_range, non_negative, one_of
from gaze_intent_nodes.qos import STREAM
from gaze_intent_core.timing import Periodic, stamp_to_sec
from gaze_intent_nodes.bag.schema import CONTROLLER_JOY, CONTROLLER_POSE, OPERATOR_HAND

from ..operator.devices import SOURCES, ControllerSample, SimControllerSource, TrackingNoise


def hand_sample_from_msg(msg: OperatorHand):
    p, q = msg.pose.position, msg.pose.orientation
    return ControllerSample(stamp_to_sec(msg.header.stamp), np.array([p.x, p.y, p.z]),
                            np.array([q.x, q.y, q.z, q.w]), float(msg.trigger),
                            bool(msg.trigger_pressed))


class VrTeleop(Node):
    def __init__(self, **kwargs):
        super().__init__("vr_teleop", **kwargs)
        p = declare_validated(self, [
            Param("source", "sim", "controller source: sim (from /operator/hand)",
                  one_of(*sorted(SOURCES)),
                  read_only=True),
            Param("rate_hz", 90.0, "controller sampling rate [Hz] (Vive: 90)",
                  in_range(1.0, 1000.0), read_only=True),
            Param("latency_s", 0.02, "motion-to-report latency [s]", in_range(0.0, 1.0),
                  read_only=True),
            Param("position_noise_m", 0.0003,
                  "tracking jitter, rms per axis [m] (Lighthouse: sub-mm)",
                  in_range(0.0, 0.01), read_only=True),
            Param("orientation_noise_rad", 0.0005, "orientation jitter, rms per axis [rad]",
                  in_range(0.0, 0.1),
                  read_only=True),
            Param("seed", 1, "seed of the tracking noise", non_negative, read_only=True),
        ])
        self.source = SOURCES[p["source"]](latency_s=p["latency_s"])
        self.noise = TrackingNoise(np.random.default_rng(int(p["seed"])), p["position_noise_m"],
                                   p["orientation_noise_rad"])
        self.diag = NodeDiagnostics(self)   # /diagnostics: losses per subscription, counters
        if isinstance(self.source, SimControllerSource):
            self.diag.subscribe(OperatorHand, OPERATOR_HAND, self._on_hand, STREAM)
        self.pub_pose = self.create_publisher(PoseStamped, CONTROLLER_POSE, STREAM)
        self.pub_joy = self.create_publisher(Joy, CONTROLLER_JOY, STREAM)
        self.samples = Periodic(p["rate_hz"])
        self.timer = self.create_timer(1.0 / p["rate_hz"], self._tick)
        self._last_t = None

    def _on_hand(self, msg):
        self.source.push(hand_sample_from_msg(msg))

    def _tick(self):
        # every sample time that has passed, even if this callback came late
        # (gaze_intent_core.timing)
        for t in self.samples.due(self.get_clock().now().nanoseconds * 1e-9):
            s = self.source.sample(t)
            if s is None or (self._last_t is not None and s.t <= self._last_t):
                # nothing new (or the clock stood still): a device does not repeat a sample
                continue
            self._last_t = s.t
            s = self.noise(s)
            self.pub_pose.publish(controller_pose_msg(s))
            self.pub_joy.publish(controller_joy_msg(s))

    def destroy_node(self):
        self.source.close()
        return super().destroy_node()


def main(args=None):
    return run_node(VrTeleop, args)


if __name__ == "__main__":
    raise SystemExit(main())
