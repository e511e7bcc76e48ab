"""The eye tracker without a Node: gaze source + AoI analysis, message in, message out.

Gaze sources (`source`): "sim" reads the operator model through the device model
(gaze_intent_core.device.tracker); "pupil_core" a Pupil Core through Pupil Capture's network
API (gaze_intent_core.device.pupil); "head" the attention a head gaze follower
(gaze_intent_core.gaze_following.head_follower) reads from the head pose, for a headset that
tracks no eyes (nodes/gaze_follower.py). A source is a class with `step(t)` in SOURCES. The node
(nodes/eye_tracker.py) and the fast generator (datagen.loop) both run EyeTrackerCore.
"""
import time

import numpy as np
from geometry_msgs.msg import PoseStamped

from gaze_intent_msgs.msg import AoiLikelihoods, OperatorEye, SceneState

from gaze_intent_core.aoi.analysis import DEFAULT_SIGMA_DEG, AoiAnalyzer
from gaze_intent_core.aoi.scene import AoiInputError
from gaze_intent_core.device import tracker as device
from gaze_intent_core.device.pupil import PupilGazeSource
from gaze_intent_nodes.messages.gaze import (AOI_STATUS, aoi_to_msg, eye_input_from_msg,
                                             gaze_sample_to_msg)
from gaze_intent_nodes.messages.scene import objects_from_scene_msg, pose_tuples
from gaze_intent_nodes.params import Param, in_range, non_negative, one_of, positive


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
            raise ValueError("parameter 'pupil_screen_corners' must be 8 numbers (4 corners x, "
                             "y), got %d"
                             % corners.size)
        super().__init__(host=p["pupil_host"], port=p["pupil_port"], topic=p["pupil_topic"],
                         screen_corners=corners.reshape(4, 2), min_confidence=cfg.min_confidence,
                         aspect=p["pupil_screen_aspect"], clock=time.time)


class HeadAttentionSource:
    """Gaze from the head pose (/operator/head) through a HeadGazeFollower: one sample per tick,
    the follower's attention for the latest head pose; lost until a head pose has arrived or when
    the latest is older than `max_age_s`."""

    max_age_s = 0.5

    def __init__(self, cfg, seed, p=None, follower=None):
        from gaze_intent_core.gaze_following.head_follower import HeadGazeFollower

        self.follower = follower if follower is not None else HeadGazeFollower(seed=int(seed))
        self.head = None            # (t, azimuth, elevation) of the latest head pose

    def push(self, head):
        self.head = head

    def step(self, t):
        if self.head is None or t - self.head[0] > self.max_age_s:
            return [device.GazeSampleData(t, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0, device.STATUS_LOST)]
        a = self.follower.estimate(self.head[1], self.head[2])
        return [device.GazeSampleData(t, a.direction, a.azimuth, a.elevation, 1.0,
                                      device.STATUS_VALID)]


SOURCES = {"sim": SimEyeSource, "pupil_core": PupilCoreSource, "head": HeadAttentionSource}
_CFG = device.EyeTrackerConfig()
PARAMS = [
    Param("source", "sim", "gaze source: " + ", ".join(SOURCES), one_of(*SOURCES), read_only=True),
    Param("rate_hz", _CFG.rate_hz, "tracker sampling rate (Pupil Core in the paper: 100 Hz)",
          in_range(1.0, 2000.0),
          True),
    Param("sigma_deg", DEFAULT_SIGMA_DEG,
          "gaze density sigma of the AoI analysis (paper §3.3: 2 deg)", positive, True),
    Param("accuracy_deg", _CFG.accuracy_deg, "calibration offset (Pupil Core: 0.6 deg)",
          non_negative, True),
    Param("drift_deg", _CFG.drift_deg, "RMS of the slow drift on top of the offset", non_negative,
          True),
    Param("drift_tau_s", _CFG.drift_tau_s, "time constant of the drift", positive, True),
    Param("precision_deg", _CFG.precision_deg, "RMS sample-to-sample noise (0.08 deg, seed 001)",
          non_negative, True),
    Param("min_confidence", _CFG.min_confidence, "below: STATUS_LOW_CONFIDENCE",
          in_range(0.0, 1.0), True),
    Param("dropout_rate_hz", _CFG.dropout_rate_hz, "tracking losses per second", non_negative,
          True),
    Param("dropout_mean_s", _CFG.dropout_mean_s, "mean duration of a tracking loss", positive,
          True),
    Param("latency_s", _CFG.latency_s, "delivery delay after capture", in_range(0.0, 1.0), True),
    Param("eye_timeout_s", _CFG.eye_timeout_s, "older eye input counts as lost", positive, True),
    Param("seed", 0, "random seed of the device model", non_negative, True),
    Param("cylinder_sides", 16, "prism sides of cylinder and disk meshes", in_range(3, 256), True),
    Param("warn_period_s", 2.0, "throttle period of input warnings (wall time)", positive, True),
    Param("pupil_host", "127.0.0.1", "pupil_core: host of Pupil Capture", None, True),
    Param("pupil_port", 50020, "pupil_core: Pupil Remote port", in_range(1, 65535), True),
    Param("pupil_topic", "gaze.3d.",
          "pupil_core: 'gaze.3d.' (world camera) or 'surfaces.<name>' (the screen)",
          lambda v: None if v.startswith(("gaze.", "surfaces."))
          else "must start with gaze. or surfaces.", True),
    Param("pupil_screen_corners", [0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0],
          "pupil_core, gaze.* topics: the screen's bottom-left, bottom-right, top-right, top-left "
          "corners in world-camera norm_pos (x, y each)", None, True),
    Param("pupil_screen_aspect", 16.0 / 9.0, "pupil_core: screen width / height", positive, True),
]
CFG_KEYS = ("rate_hz", "accuracy_deg", "drift_deg", "drift_tau_s", "precision_deg",
            "min_confidence",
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
        self.source = SOURCES[p.get("source", "sim")](cfg, int(p.get("seed", 0) if seed is None
                                                               else seed), p)
        self.scene, self.scene_error, self.gripper = None, None, None
        self.warn = warn or (lambda key, text: None)

    @classmethod
    def from_params(cls, params, seed=None, warn=None, reuse_unchanged=False):
        """From a parameter dict (e.g. config/eye_tracker.yaml); missing keys take the declared
        defaults."""
        p = {spec.name: spec.default for spec in PARAMS}
        p.update(params)
        return cls(p, seed, warn, reuse_unchanged)

    def set_scene(self, m: SceneState):
        try:
            self.scene, self.scene_error = objects_from_scene_msg(m, self.scene,
                                                                  self.reuse_unchanged), None
            # a device source maps screen points with the viewer camera
            if hasattr(self.source, "set_view"):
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
            status = (AoiLikelihoods.STATUS_INVALID_INPUT if self.scene_error
                      else AoiLikelihoods.STATUS_NO_SCENE)
            return aoi_to_msg(s.t, None, status=status, sigma_deg=self.sigma)
        if scene.has_effector() and self.gripper is None:
            self.warn("gripper", "no /world/gripper/pose received yet: no gripper AoI")
            return aoi_to_msg(s.t, scene, status=AoiLikelihoods.STATUS_NO_SCENE,
                              sigma_deg=self.sigma)
        try:
            if scene.has_effector():
                scene = scene.with_effector_pose(*self.gripper)
            result = self.analyzer.analyze(s.direction, scene)
            if not (np.all(np.isfinite(result.likelihoods))
                    and np.all(np.isfinite(result.visible_fraction))):
                raise AoiInputError("non-finite likelihoods (scene poses?)")
        except AoiInputError as exc:
            self.warn("aoi", "AoI analysis refused its input: %s" % exc)
            return aoi_to_msg(s.t, scene, status=AoiLikelihoods.STATUS_INVALID_INPUT,
                              sigma_deg=self.sigma)
        return aoi_to_msg(s.t, scene, result, sigma_deg=self.sigma)
