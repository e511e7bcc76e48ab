"""The whole graph in one process with a stepped clock (ARCHITECTURE.md, "Two ways
to run the same nodes", 2): world, synthetic operator, VR controller, eye tracker
with AoI analysis, arbitration (and optionally the intent estimator), composed from
the same cores the nodes run, with the same parameter files, emitting the same
messages built by the same converters (gaze_intent_nodes.messages, world.messages).

Each component runs at its own rate on the sim clock, exactly as its node's timer
would under use_sim_time; the world steps at its time step and publishes every
step (100 Hz). A message's bag timestamp is the sim time at which it is
published, as the live recorder (node clock at reception, ~0 transport delay on
loopback) writes it. The loop is deterministic given the seed.

What the live graph has and this loop does not: DDS transport jitter and the
scheduling jitter of separate processes. The test `test_generated_vs_live`
holds the two paths together.
"""
import os
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from rclpy.serialization import serialize_message

from gaze_intent_core.timing import Periodic, stamp_to_sec
from gaze_intent_core.yaml_file import read_yaml

from gaze_intent_nodes.messages.cdr import Serializer

# realpath: under colcon --symlink-install the module is reached through ros2_ws/build
REPO = os.environ.get("GAZE_INTENT_ROOT") or os.path.normpath(
    os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "..", "..", ".."))


def node_params(name, config_dir=None):
    """ros__parameters of config/<name>.yaml (the node's own parameter file)."""
    path = os.path.join(config_dir or os.path.join(REPO, "config"), name + ".yaml")
    data = read_yaml(path)      # YamlFileError (a ValueError) naming the file
    for key in (name, "/**"):
        section = data.get(key)
        if isinstance(section, dict) and isinstance(section.get("ros__parameters"), dict):
            return section["ros__parameters"]
    raise ValueError("%s: no '%s' or '/**' section with ros__parameters" % (path, name))


@dataclass(frozen=True)
class SessionSpec:
    """What one session runs: one operator in one scene for a schedule of trials.

    `trials` are world.protocol.TrialSpec (e.g. Schedule.cycled(...).trials); `seed` seeds
    the world, the protocol, the operator and the devices; `config_dir` holds the nodes'
    parameter files (config/ of the repository when None). `view_rate` > 0: also the
    operator's view (/operator/view + camera_info, world.view) at that sim-time rate and
    gripper_world.yaml's camera size; 0 writes nothing of it, the bag as without the option.
    """

    scene: str
    profile_path: str
    trials: Sequence
    seed: int
    rest_s: float = 1.0
    participant: str = ""
    arbitration_mode: str = "off"
    config_dir: Optional[str] = None
    view_rate: float = 0.0


class SessionLoop:
    """One session (a SessionSpec), written to one bag."""

    def __init__(self, spec: SessionSpec, writer=None, estimator=None, reference=False):
        """`reference`: the straightforward paths instead of the fast ones (every scene built
        anew by scene_to_msg instead of one SceneMsgBuilder reusing unchanged objects, rclpy's
        serialize_message instead of messages.cdr, field comparison of every scene object): the
        same messages, slower; for tests of the fast paths (tests/test_datagen_fast.py)."""
        from teleop_sim_node.world.protocol import ProtocolConfig, Schedule, TrialProtocol
        from teleop_sim_node.world.scene import load_scene
        from teleop_sim_node.world.sim import GripperWorld
        from teleop_sim_node.operator.model import OperatorModel
        from teleop_sim_node.operator.profile import load_profile
        from teleop_sim_node.operator.devices import SimControllerSource, TrackingNoise
        from gaze_intent_core.arbitration.core import ArbitrationParams, Arbitrator
        from gaze_intent_nodes import eye_tracking as eyenode

        self.spec = spec
        config_dir, seed = spec.config_dir, int(spec.seed)
        wp = node_params("gripper_world", config_dir)
        vp = node_params("vr_teleop", config_dir)
        op = node_params("synthetic_operator", config_dir)
        self.world = GripperWorld(load_scene(spec.scene), time_step=float(wp["time_step"]),
                                  substeps=int(wp["substeps"]), seed=seed)
        self.protocol = TrialProtocol(self.world, Schedule(list(spec.trials)),
                                      ProtocolConfig(rest_s=spec.rest_s), seed=seed)
        # the operator knows whether assistance is on (operator/response.py judges what it sees
        # then)
        self.operator = OperatorModel(load_profile(spec.profile_path),
                                      np.random.default_rng(seed + 1),
                                      assisted=spec.arbitration_mode != "off")
        self.vr = SimControllerSource(latency_s=float(vp["latency_s"]))
        self.vr_noise = TrackingNoise(np.random.default_rng(seed + 2),
                                      float(vp["position_noise_m"]),
                                      float(vp["orientation_noise_rad"]))
        # the loop never modifies a message it hands over: unchanged scene objects need no
        # comparison
        self.eye = eyenode.EyeTrackerCore.from_params(node_params("eye_tracker", config_dir),
                                                      seed=seed + 3,
                                                      reuse_unchanged=not reference)
        self.reference = bool(reference)
        ap = {k: v for k, v in node_params("arbitration", config_dir).items()
              if k not in ("mode", "use_sim_time")}
        self.arbitrator = Arbitrator(spec.arbitration_mode, ArbitrationParams.from_dict(ap))
        # nodes.intent_estimator.EstimatorCore (messages in, IntentEstimate out)
        self.estimator = estimator
        self.writer = writer
        self.participant = spec.participant
        self.dt = float(wp["time_step"])
        self.clocks = {"world": Periodic(float(wp["publish_rate"]), 0.0),
                       "operator": Periodic(float(op["rate_hz"]), 0.0),
                       "vr": Periodic(float(vp["rate_hz"]), 0.0),
                       "eye": Periodic(self.eye.rate_hz, 0.0)}
        self.view = None
        if spec.view_rate > 0:
            from teleop_sim_node.world.view import OperatorView
            self.view = OperatorView(self.world, int(wp["camera_width"]), int(wp["camera_height"]),
                                     int(wp.get("camera_jpeg_quality", 90)))
            self.clocks["view"] = Periodic(float(spec.view_rate), 0.0)
        self.events = []
        # CDR in Python (datagen.cdr): the same messages as rclpy's serialize_message, faster
        self._serialize = serialize_message if reference else Serializer().serialize
        self._scene_msg = None
        self._gripper_msg = None
        self._objects = None
        self._last_vr_t = None
        # id(SceneObject) -> (it, its objects_from_scene entries), last message
        self._seen = {}
        # (the SceneObjects and fields scene_from_msg read, its SceneInfo)
        self._arb_scene = None
        # id(SceneObject) -> (it, scene_object_info(it)), last message
        self._arb_objects = {}

    def _operator_objects(self, msg, objects_from_scene):
        """objects_from_scene(msg), converting only the SceneObjects that are not the very objects
        of the last message (SceneMsgBuilder reuses unchanged ones and the loop never modifies a
        message): the converter maps each object on its own, so the tuple is the same."""
        last, now, out = self._seen, {}, []
        for o in msg.objects:
            e = last.get(id(o))
            if e is None or e[0] is not o:
                e = (o, objects_from_scene(_Objects((o,))))
            now[id(o)] = e
            out.extend(e[1])
        self._seen = now
        return tuple(out)

    def _arbitration_scene(self, msg, scene_from_msg, scene_object_info):
        """scene_from_msg(msg), or the last one's SceneInfo again when everything it reads is the
        very same (the cylinder and place objects, the viewer pose) and the display is equal;
        otherwise with the conversions of the objects that are the very objects of the last
        message kept (the converter maps each object on its own)."""
        key = [msg.viewer_pose, msg.display] + [o for o in msg.objects if o.kind in (0, 1)]
        last = self._arb_scene
        if last is not None and len(last[0]) == len(key) and key[1] == last[0][1] and all(
                a is b for i, (a, b) in enumerate(zip(key, last[0])) if i != 1):
            return last[1]
        last_objs, now = self._arb_objects, {}

        def object_info(o):              # the conversion of an object the last message had is kept
            e = last_objs.get(id(o))
            if e is None or e[0] is not o:
                e = (o, scene_object_info(o))
            now[id(o)] = e
            return e[1]

        info = scene_from_msg(msg, object_info)
        self._arb_objects = now
        self._arb_scene = (key, info)
        return info

    def _out(self, topic, t, msg):
        if self.writer is not None:
            self.writer.write(topic, int(round(t * 1e9)), self._serialize(msg))

    def run(self, max_sim_s=1e6):
        from teleop_sim_node.world import messages as wm
        from teleop_sim_node.nodes.synthetic_operator import objects_from_scene, percept_from_msgs
        from teleop_sim_node.nodes.vr_teleop import hand_sample_from_msg
        from gaze_intent_nodes.messages.arbitration import (command_to_msg, estimate_from_msg,
                                                            joy_pressed, scene_from_msg,
                                                            scene_object_info, state_to_msg)
        from gaze_intent_nodes.messages.operator import (controller_joy_msg, controller_pose_msg,
                                                         eye_to_msg, hand_to_msg)
        from gaze_intent_nodes.messages.std import pose_arrays

        world, protocol = self.world, self.protocol
        # reuses unchanged parts
        scene_msg = wm.scene_to_msg if self.reference else wm.SceneMsgBuilder()
        t = 0.0
        while not protocol.finished and t < max_sim_s:
            # world node: step, protocol, publish (every time step at the publish rate)
            world.step(self.dt)
            t = world.time
            st = world.state()
            events = protocol.update(st)
            if events:
                st = world.state()
            for _ in self.clocks["world"].due(t):
                self._scene_msg = scene_msg(st, protocol.display, protocol.trial_id, t)
                self._objects = (objects_from_scene(self._scene_msg) if self.reference
                                 else self._operator_objects(self._scene_msg, objects_from_scene))
                self._gripper_msg = wm.gripper_pose_to_msg(st)
                self._out("/clock", t, wm.clock_to_msg(t))
                self._out("/world/scene", t, self._scene_msg)
                self._out("/world/gripper/pose", t, self._gripper_msg)
                self.eye.set_scene(self._scene_msg)
                self.eye.set_gripper(self._gripper_msg)
                self.arbitrator.set_scene(scene_from_msg(self._scene_msg) if self.reference
                                          else self._arbitration_scene(self._scene_msg,
                                                                       scene_from_msg,
                                                                       scene_object_info))
                self.arbitrator.set_gripper(stamp_to_sec(self._gripper_msg.header.stamp),
                                            *pose_arrays(self._gripper_msg.pose))
            if self.view is not None:
                for _ in self.clocks["view"].due(t):
                    _, jpeg = self.view.frame()
                    self._out("/operator/view", t, wm.view_image_msg(jpeg, t))
                    self._out("/operator/view/camera_info", t,
                              wm.view_info_msg(self.view.camera, t))
            for ev in events:
                self.events.append(ev)
                self._out("/world/trial", t, wm.trial_event_to_msg(ev))
            # synthetic_operator node
            for tk in self.clocks["operator"].due(t):
                eye, hand = self.operator.update(tk, percept_from_msgs(self._scene_msg,
                                                                       self._gripper_msg,
                                                                       self._objects))
                if eye is None:
                    continue
                eye_msg, hand_msg = eye_to_msg(eye, tk), hand_to_msg(hand, tk)
                self._out("/operator/eye", tk, eye_msg)
                self._out("/operator/hand", tk, hand_msg)
                self.vr.push(hand_sample_from_msg(hand_msg))
                self.eye.set_eye(eye_msg)
            # vr_teleop node, then arbitration on each controller sample
            for tk in self.clocks["vr"].due(t):
                s = self.vr.sample(tk)
                if s is None or (self._last_vr_t is not None and s.t <= self._last_vr_t):
                    continue
                self._last_vr_t = s.t
                s = self.vr_noise(s)
                pose_msg, joy_msg = controller_pose_msg(s), controller_joy_msg(s)
                self._out("/teleop/controller/pose", tk, pose_msg)
                self._out("/teleop/controller/joy", tk, joy_msg)
                self.arbitrator.set_grasp(joy_pressed(joy_msg))
                if self.estimator is not None:
                    self.estimator.on_joy(joy_msg)
                pos, quat = pose_arrays(pose_msg.pose)
                result = self.arbitrator.step(s.t, pos, quat)
                cmd = command_to_msg(result, pose_msg.header)
                self._out("/arbitration/command", tk, cmd)
                self._out("/arbitration/state", tk, state_to_msg(result, pose_msg.header))
                world.set_command(*wm.command_from_msg(cmd))
            # eye_tracker node (+ intent estimator on each AoI sample)
            for tk in self.clocks["eye"].due(t):
                for gaze_msg, aoi_msg in self.eye.tick(tk):
                    self._out("/gaze/sample", tk, gaze_msg)
                    self._out("/gaze/aoi", tk, aoi_msg)
                    if self.estimator is not None:
                        est = self.estimator.on_aoi(aoi_msg)
                        if est is not None:
                            self._out("/intent/estimate", tk, est)
                            self.arbitrator.set_estimate(estimate_from_msg(est))
        return self.events


class _Objects:
    """A stand-in SceneState holding some objects (what objects_from_scene reads)."""

    __slots__ = ("objects",)

    def __init__(self, objects):
        self.objects = objects
