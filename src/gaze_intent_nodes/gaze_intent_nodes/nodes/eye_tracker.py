"""eye_tracker: the eye-tracker device node, with the paper's AoI analysis (§3.3).

Subscribes /operator/eye (OperatorEye, STREAM), /world/scene (SceneState, LATCHED),
/world/gripper/pose (PoseStamped, STREAM; fresher than the scene's effector pose).
On a timer at `rate_hz` of the node clock (sim time) it takes one sample from the
gaze source, publishes /gaze/sample (GazeSample) and /gaze/aoi (AoiLikelihoods),
both stamped with the sample's capture time and STREAM QoS (recorded and scored:
reliable, no drops on loopback at 100 Hz). A sample that is not valid (blink, low
confidence, lost, bad input, no scene yet) is published as valid = false with a
status and zero likelihoods, never as zeros that look valid; what is wrong is
logged as a throttled warning. Message construction is in module-level functions
so the fast generator builds the same messages without a Node.

Gaze sources (`source`): "sim" reads the operator model through aoi.device's
tracker model; "pupil_core" a Pupil Core through Pupil Capture's network API
(aoi.pupil; parameters pupil_*; run with use_sim_time false: its samples are
stamped in system time). A source is a class with `step(t)` in SOURCES.
"""
import array
import math
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Vector3
from rclpy.node import Node
from std_msgs.msg import Header

from gaze_intent_msgs.msg import AoiLikelihoods, GazeSample, OperatorEye, SceneState

from .. import qos
from ..aoi import device
from ..aoi.analysis import DEFAULT_SIGMA_DEG, AoiAnalyzer
from ..aoi.pupil import PupilGazeSource
from ..aoi.scene import AoiInputError, ObjectDesc, SceneDesc
from ..timing import Periodic
from .common import fast_header, fields_settable, new_msg, run_node, sec_to_stamp
from .diagnostics import NodeDiagnostics
from .params import Param, declare_validated, in_range, non_negative, one_of, positive

# GazeSample and AoiLikelihoods number INVALID_INPUT differently (4 vs 5)
AOI_STATUS = {device.STATUS_VALID: AoiLikelihoods.STATUS_VALID, device.STATUS_BLINK: AoiLikelihoods.STATUS_BLINK,
              device.STATUS_LOW_CONFIDENCE: AoiLikelihoods.STATUS_LOW_CONFIDENCE,
              device.STATUS_LOST: AoiLikelihoods.STATUS_LOST,
              device.STATUS_INVALID_INPUT: AoiLikelihoods.STATUS_INVALID_INPUT}


def _pose(p):
    return (p.position.x, p.position.y, p.position.z), (p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)


def objects_from_scene_msg(msg: SceneState, previous: SceneDesc = None, reuse_unchanged=False) -> SceneDesc:
    """SceneState -> SceneDesc (raises AoiInputError naming the bad object).

    `previous`: the SceneDesc of the last message. An object whose fields are all
    unchanged is that message's ObjectDesc again; one that only moved keeps its mesh
    arrays; SceneDesc then skips their checks and geometry keys (at 100 Hz usually
    only the gripper and a held cylinder change). A mesh whose triangles did not
    change keeps its triangle array.

    `reuse_unchanged`: the caller promises that the SceneObjects of the previous
    message were not modified since; one that is the very same object as in that
    message then gives its ObjectDesc again without comparing fields (the fast
    generator's messages share their unchanged sub-messages, world.messages.
    SceneMsgBuilder). Off for received messages."""
    prev = {o.name: o for o in previous.objects} if previous is not None else {}
    src = getattr(previous, "source_objects", None) if reuse_unchanged and previous is not None else None
    objs = []
    for o in msg.objects:
        p = prev.get(o.name)
        if src is not None and p is not None and src.get(o.name) is o:
            objs.append(p)
            continue
        pos, quat = _pose(o.pose)
        q = src.get(o.name) if src is not None and p is not None else None
        if p is not None and _same_fields(o, p, q):
            if pos == p.position and quat == p.quat:
                objs.append(p)
                continue
            else:
                objs.append(ObjectDesc(p.name, p.kind, p.index, p.shape, p.dimensions, pos, quat, p.visible,
                                       p.mesh_vertices, p.mesh_triangles))
                continue
        tris = np.asarray(o.mesh_triangles)
        if (p is not None and p.mesh_triangles is not None and p.mesh_triangles.shape == tris.shape
                and p.mesh_triangles.dtype == tris.dtype and np.array_equal(p.mesh_triangles, tris)):
            tris = p.mesh_triangles
        objs.append(ObjectDesc(o.name, int(o.kind), int(o.index), int(o.shape), tuple(o.dimensions), pos, quat,
                               bool(o.visible), np.asarray(o.mesh_vertices, float), tris))
    vp, vq = _pose(msg.viewer_pose)
    desc = SceneDesc(vp, vq, objs, previous=previous)
    if reuse_unchanged:
        desc.source_objects = {o.name: o for o in msg.objects}
    return desc


def _same_fields(o, p, q=None):
    """Whether the message's object o equals the ObjectDesc p in all but its pose.

    q: the same object's SceneObject in the previous message, which gave p (so p equals
    q in all but the pose); mesh arrays that are q's very arrays then need no comparison
    (the generator's messages share an unchanged gripper mesh, world.messages.
    SceneMsgBuilder; only with reuse_unchanged)."""
    if not (o.kind == p.kind and o.index == p.index and o.shape == p.shape and bool(o.visible) == p.visible
            and tuple(o.dimensions) == tuple(p.dimensions)):
        return False
    if p.mesh_vertices is None or p.mesh_triangles is None:
        return False
    if q is not None:
        mv, mt, qv, qt = o.mesh_vertices, o.mesh_triangles, q.mesh_vertices, q.mesh_triangles
        if (mv is qv or not len(mv) and not len(qv)) and (mt is qt or not len(mt) and not len(qt)):
            return True
    if len(o.mesh_vertices) != p.mesh_vertices.size or len(o.mesh_triangles) != p.mesh_triangles.size:
        return False
    if len(o.mesh_vertices) and not (np.array_equal(np.asarray(o.mesh_vertices, float), p.mesh_vertices)
                                     and np.array_equal(np.asarray(o.mesh_triangles), p.mesh_triangles)):
        return False
    return True


# Fast construction (nodes.common.new_msg, as world.messages does for the scene)
_FAST = fields_settable(Time, Header, Vector3, GazeSample, AoiLikelihoods)


def gaze_sample_to_msg(s: device.GazeSampleData, frame_id="viewer") -> GazeSample:
    if _FAST:
        m, d = new_msg(GazeSample), new_msg(Vector3)
        m._header = fast_header(s.t, frame_id)
        d._x, d._y, d._z = s.direction
        m._direction = d
        m._azimuth, m._elevation, m._confidence = s.azimuth, s.elevation, s.confidence
        m._valid, m._status = s.valid, s.status
        return m
    m = GazeSample()
    m.header.stamp = sec_to_stamp(s.t)
    m.header.frame_id = frame_id
    m.direction.x, m.direction.y, m.direction.z = s.direction
    m.azimuth, m.elevation, m.confidence = s.azimuth, s.elevation, s.confidence
    m.valid, m.status = s.valid, s.status
    return m


def aoi_to_msg(t, scene, result=None, status=AoiLikelihoods.STATUS_VALID, sigma_deg=DEFAULT_SIGMA_DEG,
               frame_id="viewer") -> AoiLikelihoods:
    """AoiLikelihoods of one sample; without a result: invalid, zeros, the scene's AoI names if known."""
    if _FAST:
        m = new_msg(AoiLikelihoods)
        m._header = fast_header(t, frame_id)
        m._sigma_deg = float(sigma_deg)
        if scene is not None:
            m._names, m._object_names = list(scene.aoi_names), list(scene.aoi_object_names)
            m._kinds, m._indices = array.array("B", scene.aoi_kinds), array.array("I", scene.aoi_indices)
            n = len(scene.aoi_names)
        else:
            m._names, m._object_names, m._kinds, m._indices = [], [], array.array("B"), array.array("I")
            n = 0
        ok = result is not None and status == AoiLikelihoods.STATUS_VALID
        if ok:                       # [float(x) for x in ...] of float64 arrays: the same doubles
            m._likelihoods = array.array("d", np.asarray(result.likelihoods, np.float64).tobytes())
            m._visible_fraction = array.array("d", np.asarray(result.visible_fraction, np.float64).tobytes())
        else:
            m._likelihoods, m._visible_fraction = array.array("d", [0.0] * n), array.array("d", [0.0] * n)
        m._valid = ok
        m._status = status if (ok or status != AoiLikelihoods.STATUS_VALID) else AoiLikelihoods.STATUS_INVALID_INPUT
        return m
    m = AoiLikelihoods()
    m.header.stamp = sec_to_stamp(t)
    m.header.frame_id = frame_id
    m.sigma_deg = float(sigma_deg)
    if scene is not None:
        m.names, m.object_names = list(scene.aoi_names), list(scene.aoi_object_names)
        m.kinds, m.indices = list(scene.aoi_kinds), list(scene.aoi_indices)
    n = len(m.names)
    ok = result is not None and status == AoiLikelihoods.STATUS_VALID
    m.likelihoods = [float(x) for x in result.likelihoods] if ok else [0.0] * n
    m.visible_fraction = [float(x) for x in result.visible_fraction] if ok else [0.0] * n
    m.valid = ok
    m.status = status if (ok or status != AoiLikelihoods.STATUS_VALID) else AoiLikelihoods.STATUS_INVALID_INPUT
    return m


def eye_input_from_msg(m: OperatorEye) -> device.EyeInput:
    t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
    return device.EyeInput(t, (m.direction.x, m.direction.y, m.direction.z), m.eyes_open)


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
        self.gripper = _pose(m.pose)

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
