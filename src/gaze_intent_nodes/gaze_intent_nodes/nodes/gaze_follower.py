"""gaze_follower: seed 004's gaze-following learner as the gaze source of a headset without eyes.

Subscribes /operator/head (PoseStamped, viewer frame: the headset's orientation),
/gaze/sample (GazeSample: the eye tracker's gaze, while one is worn), /world/scene
and /world/gripper/pose. While valid gaze samples arrive and `learn` is true, it
learns online, in sim time, to map the head pose to where the eyes are
(gaze_intent_core.gaze_following.head_follower: the seed's actor-critic, rewarded
by the foveation of the true gaze in the bin it chooses). On a timer at `rate_hz`
it publishes its attention estimate through the eye tracker's AoI analysis
(gaze_intent_nodes.eye_tracking, source "head"): /gaze_follower/sample
(GazeSample) and /gaze_follower/aoi (AoiLikelihoods, with the AoI density's sigma
`sigma_deg`, wider than an eye tracker's because the head says less). An intent
estimator started with `-r /gaze/aoi:=/gaze_follower/aoi` then runs on head pose
alone.

`follower_file` starts from a saved follower (npz + JSON, no pickle; refused at
start-up naming the file when it is not one); `save_file` writes the learned one
when the node stops, and a file that exists already is refused at start-up, so
nothing is overwritten.
"""

import math
import os

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node

from gaze_intent_msgs.msg import AoiLikelihoods, GazeSample, SceneState

from gaze_intent_core.gaze_following.head_follower import HeadGazeFollower
from gaze_intent_core.geometry import quat_to_matrix
from gaze_intent_core.timing import Periodic, stamp_to_sec
from gaze_intent_nodes import qos
from gaze_intent_nodes.bag.schema import (GAZE_FOLLOWER_AOI, GAZE_FOLLOWER_SAMPLE, GAZE_SAMPLE,
                                          OPERATOR_HEAD, WORLD_GRIPPER_POSE, WORLD_SCENE)
from gaze_intent_nodes.common import run_node
from gaze_intent_nodes.diagnostics import NodeDiagnostics
from gaze_intent_nodes.eye_tracking import EyeTrackerCore
from gaze_intent_nodes.params import Param, declare_validated, in_range, non_negative, positive

HEAD_MAX_AGE_S = 0.1  # a gaze sample teaches the head pose at most this much older than itself


def head_az_el(msg):
    """(azimuth, elevation) in radians of a head PoseStamped's +x axis."""
    q = msg.pose.orientation
    d = quat_to_matrix(np.array([q.x, q.y, q.z, q.w], float))[:, 0]
    return math.atan2(d[1], d[0]), math.atan2(d[2], math.hypot(d[0], d[1]))


def _readable_follower(path):
    if path == "":
        return None
    try:
        HeadGazeFollower.load(path)
    except ValueError as exc:
        return str(exc)
    return None


def _new_file(path):
    if path != "" and os.path.exists(path):
        return "file %s exists; the node never overwrites a file" % path
    return None


PARAMS = [
    Param(
        "follower_file",
        "",
        "saved head follower (npz) to start from; empty: untrained",
        _readable_follower,
        read_only=True,
    ),
    Param(
        "save_file",
        "",
        "where to write the learned follower when the node stops; empty: nowhere",
        _new_file,
        read_only=True,
    ),
    Param(
        "learn", True, "learn from /gaze/sample while valid samples arrive", None, read_only=True
    ),
    Param(
        "rate_hz",
        100.0,
        "publish rate of the attention estimate [Hz]",
        in_range(1.0, 1000.0),
        read_only=True,
    ),
    Param(
        "sigma_deg",
        8.0,
        "AoI density sigma of the head-based attention [deg]",
        positive,
        read_only=True,
    ),
    Param("seed", 0, "seed of the learner's action draws", non_negative, read_only=True),
]


class GazeFollower(Node):
    def __init__(self, **kwargs):
        super().__init__("gaze_follower", **kwargs)
        p = declare_validated(self, PARAMS)
        self.save_file = p["save_file"]
        self.learning = bool(p["learn"])
        follower = (
            HeadGazeFollower.load(p["follower_file"])
            if p["follower_file"]
            else HeadGazeFollower(seed=int(p["seed"]))
        )
        self.core = EyeTrackerCore.from_params(
            {"source": "head", "rate_hz": p["rate_hz"], "sigma_deg": p["sigma_deg"]}
        )
        self.core.source.follower = follower
        self.follower = follower
        self.head = None
        self.diag = NodeDiagnostics(self)
        self.pub_sample = self.create_publisher(GazeSample, GAZE_FOLLOWER_SAMPLE, qos.STREAM)
        self.pub_aoi = self.create_publisher(AoiLikelihoods, GAZE_FOLLOWER_AOI, qos.STREAM)
        self.diag.subscribe(PoseStamped, OPERATOR_HEAD, self._on_head, qos.STREAM)
        self.diag.subscribe(GazeSample, GAZE_SAMPLE, self._on_gaze, qos.STREAM)
        self.diag.subscribe(SceneState, WORLD_SCENE, self.core.set_scene, qos.LATCHED)
        self.diag.subscribe(PoseStamped, WORLD_GRIPPER_POSE, self.core.set_gripper, qos.STREAM)
        self.samples = Periodic(self.core.rate_hz)
        self.create_timer(1.0 / self.core.rate_hz, self._tick)
        self.get_logger().info(
            "gaze follower: %s, learning %s"
            % (p["follower_file"] or "untrained", "on" if self.learning else "off")
        )

    def _on_head(self, msg):
        t = stamp_to_sec(msg.header.stamp)
        az, el = head_az_el(msg)
        if not (math.isfinite(az) and math.isfinite(el)):
            self.diag.count("refused_head")
            return
        self.head = (t, az, el)
        self.core.source.push(self.head)

    def _on_gaze(self, msg):
        if not (self.learning and msg.valid) or self.head is None:
            return
        t = stamp_to_sec(msg.header.stamp)
        d = (msg.direction.x, msg.direction.y, msg.direction.z)
        if abs(t - self.head[0]) > HEAD_MAX_AGE_S or not all(map(math.isfinite, d)) or not any(d):
            return
        if self.follower.learn(t, self.head[1], self.head[2], d) is not None:
            self.diag.count("decisions")

    def _tick(self):
        for t in self.samples.due(self.get_clock().now().nanoseconds * 1e-9):
            for sample_msg, aoi_msg in self.core.tick(t):
                self.pub_sample.publish(sample_msg)
                self.pub_aoi.publish(aoi_msg)

    def destroy_node(self):
        if self.save_file:
            path, self.save_file = self.save_file, ""  # once, however often the node is destroyed
            self.follower.save(path)
            self.get_logger().info(
                "head follower written to %s (%d decisions, RMS error %.1f deg)"
                % (path, self.follower.decisions, self.follower.error_deg)
            )
        return super().destroy_node()


def main(args=None):
    return run_node(GazeFollower, args)


if __name__ == "__main__":
    raise SystemExit(main())
