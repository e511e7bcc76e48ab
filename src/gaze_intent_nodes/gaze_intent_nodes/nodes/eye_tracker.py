"""eye_tracker: the eye-tracker device node, with the paper's AoI analysis (§3.3).

Subscribes /operator/eye (OperatorEye, STREAM), /world/scene (SceneState, LATCHED),
/world/gripper/pose (PoseStamped, STREAM; fresher than the scene's effector pose).
On a timer at `rate_hz` of the node clock (sim time) it takes one sample from the
gaze source, publishes /gaze/sample (GazeSample) and /gaze/aoi (AoiLikelihoods),
both stamped with the sample's capture time and STREAM QoS (recorded and scored:
reliable, no drops on loopback at 100 Hz). A sample that is not valid (blink, low
confidence, lost, bad input, no scene yet) is published as valid = false with a
status and zero likelihoods, never as zeros that look valid; what is wrong is
logged as a throttled warning. Its messages are built by convert.gaze, as the
in-process generator builds them.

Gaze sources (`source`): "sim" reads the operator model through aoi.device's
tracker model; "pupil_core" a Pupil Core through Pupil Capture's network API
(aoi.pupil; parameters pupil_*; run with use_sim_time false: its samples are
stamped in system time). A source is a class with `step(t)` in SOURCES.
"""
import math
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node

from gaze_intent_msgs.msg import AoiLikelihoods, GazeSample, OperatorEye, SceneState

from .. import qos
from ..aoi import device
from ..aoi.analysis import DEFAULT_SIGMA_DEG, AoiAnalyzer
from ..aoi.pupil import PupilGazeSource
from ..aoi.scene import AoiInputError
from ..convert.gaze import AOI_STATUS, aoi_to_msg, eye_input_from_msg, gaze_sample_to_msg, objects_from_scene_msg, \
    pose_tuples
from ..timing import Periodic
from .common import run_node
from .diagnostics import NodeDiagnostics
from .params import Param, declare_validated, in_range, non_negative, one_of, positive

class SimEyeSource:
    """Gaze from the operator model (/operator/eye) through the simulated tracker."""

    def __init__(self, cfg, seed, p=None):
        self.model = device.EyeTrackerModel(cfg, seed)
        self.eye = None

    def push(self, eye_msg):
        self.eye = eye_input_from_msg(eye_msg)

    def step(self, t):
        return self.model.step(t, self.eye)


class PupilCoreSource(PupilGazeSource):
    """Gaze from Pupil Capture (aoi.pupil); refuses at start-up when Capture does not answer."""

    def __init__(self, cfg, seed, p):
        corners = np.asarray(p["pupil_screen_corners"], float)
        if corners.shape != (8,):
            raise ValueError("parameter 'pupil_screen_corners' must be 8 numbers (4 corners x, y), got %d"
                             % corners.size)
        super().__init__(host=p["pupil_host"], port=p["pupil_port"], topic=p["pupil_topic"],
                         screen_corners=corners.reshape(4, 2), min_confidence=cfg.min_confidence,
                         aspect=p["pupil_screen_aspect"], clock=time.time)


SOURCES = {"sim": SimEyeSource, "pupil_core": PupilCoreSource}
_CFG = device.EyeTrackerConfig()
PARAMS = [
    Param("source", "sim", "gaze source: " + ", ".join(SOURCES), one_of(*SOURCES), read_only=True),
    Param("rate_hz", _CFG.rate_hz, "tracker sampling rate (Pupil Core in the paper: 100 Hz)", in_range(1.0, 2000.0),
          True),
    Param("sigma_deg", DEFAULT_SIGMA_DEG, "gaze density sigma of the AoI analysis (paper §3.3: 2 deg)", positive, True),
    Param("accuracy_deg", _CFG.accuracy_deg, "calibration offset (Pupil Core: 0.6 deg)", non_negative, True),
    Param("drift_deg", _CFG.drift_deg, "RMS of the slow drift on top of the offset", non_negative, True),
    Param("drift_tau_s", _CFG.drift_tau_s, "time constant of the drift", positive, True),
    Param("precision_deg", _CFG.precision_deg, "RMS sample-to-sample noise (0.08 deg, seed 001)", non_negative, True),
    Param("min_confidence", _CFG.min_confidence, "below: STATUS_LOW_CONFIDENCE", in_range(0.0, 1.0), True),
    Param("dropout_rate_hz", _CFG.dropout_rate_hz, "tracking losses per second", non_negative, True),
    Param("dropout_mean_s", _CFG.dropout_mean_s, "mean duration of a tracking loss", positive, True),
    Param("latency_s", _CFG.latency_s, "delivery delay after capture", in_range(0.0, 1.0), True),
    Param("eye_timeout_s", _CFG.eye_timeout_s, "older eye input counts as lost", positive, True),
    Param("seed", 0, "random seed of the device model", non_negative, True),
    Param("cylinder_sides", 16, "prism sides of cylinder and disk meshes", in_range(3, 256), True),
    Param("warn_period_s", 2.0, "throttle period of input warnings (wall time)", positive, True),
    Param("pupil_host", "127.0.0.1", "pupil_core: host of Pupil Capture", None, True),
    Param("pupil_port", 50020, "pupil_core: Pupil Remote port", in_range(1, 65535), True),
    Param("pupil_topic", "gaze.3d.", "pupil_core: 'gaze.3d.' (world camera) or 'surfaces.<name>' (the screen)",
          lambda v: None if v.startswith(("gaze.", "surfaces.")) else "must start with gaze. or surfaces.", True),
    Param("pupil_screen_corners", [0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0],
          "pupil_core, gaze.* topics: the screen's bottom-left, bottom-right, top-right, top-left corners in "
          "world-camera norm_pos (x, y each)", None, True),
    Param("pupil_screen_aspect", 16.0 / 9.0, "pupil_core: screen width / height", positive, True),
]
CFG_KEYS = ("rate_hz", "accuracy_deg", "drift_deg", "drift_tau_s", "precision_deg", "min_confidence",
            "dropout_rate_hz", "dropout_mean_s", "latency_s", "eye_timeout_s")


class EyeTrackerCore:
    """The eye tracker without a Node: source + AoI analysis, message in, message out.

    The node feeds it from its subscriptions and calls `tick(t)` on its timer; the
    fast generator (datagen.loop) does the same on the stepped clock, so both
    publish the same samples. `warn(key, text)` reports bad input (throttled by
    the node).
    """

    def __init__(self, p, seed=None, warn=None, reuse_unchanged=False):
        self.reuse_unchanged = bool(reuse_unchanged)   # see objects_from_scene_msg
        cfg = device.EyeTrackerConfig(**{k: float(p[k]) for k in CFG_KEYS})
        self.rate_hz = cfg.rate_hz
        self.sigma = float(p.get("sigma_deg", DEFAULT_SIGMA_DEG))
        self.analyzer = AoiAnalyzer(self.sigma, int(p.get("cylinder_sides", 16)))
        self.source = SOURCES[p.get("source", "sim")](cfg, int(p.get("seed", 0) if seed is None else seed), p)
        self.scene, self.scene_error, self.gripper = None, None, None
        self.warn = warn or (lambda key, text: None)

    @classmethod
    def from_params(cls, params, seed=None, warn=None, reuse_unchanged=False):
        """From a parameter dict (e.g. config/eye_tracker.yaml); missing keys take the declared defaults."""
        p = {spec.name: spec.default for spec in PARAMS}
        p.update(params)
        return cls(p, seed, warn, reuse_unchanged)

    def set_scene(self, m: SceneState):
        try:
            self.scene, self.scene_error = objects_from_scene_msg(m, self.scene, self.reuse_unchanged), None
            if hasattr(self.source, "set_view"):        # a device source maps screen points with the viewer camera
                self.source.set_view(m.viewer_hfov)
        except AoiInputError as exc:
            self.scene, self.scene_error = None, "/world/scene unusable: %s" % exc

    def set_gripper(self, m: PoseStamped):
        self.gripper = pose_tuples(m.pose)

    def set_eye(self, m: OperatorEye):
        self.source.push(m)

    def tick(self, t):
        """[(GazeSample, AoiLikelihoods)] delivered at time t."""
        return [(gaze_sample_to_msg(s), self.analyze(s)) for s in self.source.step(t)]

    def analyze(self, s):
        scene = self.scene
        if not s.valid:
            if s.status == device.STATUS_INVALID_INPUT:
                self.warn("eye", "/operator/eye gives a non-finite or zero gaze direction")
            return aoi_to_msg(s.t, scene, status=AOI_STATUS[s.status], sigma_deg=self.sigma)
        if scene is None:
            self.warn("scene", self.scene_error or "no /world/scene received yet")
            status = AoiLikelihoods.STATUS_INVALID_INPUT if self.scene_error else AoiLikelihoods.STATUS_NO_SCENE
            return aoi_to_msg(s.t, None, status=status, sigma_deg=self.sigma)
        if scene.has_effector() and self.gripper is None:
            self.warn("gripper", "no /world/gripper/pose received yet: no gripper AoI")
            return aoi_to_msg(s.t, scene, status=AoiLikelihoods.STATUS_NO_SCENE, sigma_deg=self.sigma)
        try:
            if scene.has_effector():
                scene = scene.with_effector_pose(*self.gripper)
            result = self.analyzer.analyze(s.direction, scene)
            if not (np.all(np.isfinite(result.likelihoods)) and np.all(np.isfinite(result.visible_fraction))):
                raise AoiInputError("non-finite likelihoods (scene poses?)")
        except AoiInputError as exc:
            self.warn("aoi", "AoI analysis refused its input: %s" % exc)
            return aoi_to_msg(s.t, scene, status=AoiLikelihoods.STATUS_INVALID_INPUT, sigma_deg=self.sigma)
        return aoi_to_msg(s.t, scene, result, sigma_deg=self.sigma)


class EyeTracker(Node):
    def __init__(self, **kwargs):
        super().__init__("eye_tracker", **kwargs)
        p = declare_validated(self, PARAMS)
        self.warn_period = float(p["warn_period_s"])
        self._warned = {}
        self.core = EyeTrackerCore(p, warn=self._warn)
        self.diag = NodeDiagnostics(self)   # /diagnostics: losses per subscription, counters
        self.pub_sample = self.create_publisher(GazeSample, "/gaze/sample", qos.STREAM)
        self.pub_aoi = self.create_publisher(AoiLikelihoods, "/gaze/aoi", qos.STREAM)
        self.diag.subscribe(OperatorEye, "/operator/eye", self.core.set_eye, qos.STREAM)
        self.diag.subscribe(SceneState, "/world/scene", self.core.set_scene, qos.LATCHED)
        self.diag.subscribe(PoseStamped, "/world/gripper/pose", self.core.set_gripper, qos.STREAM)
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
