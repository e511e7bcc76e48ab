"""gripper_world: the PyBullet pick-and-place world and trial protocol as a ROS 2 node.

The node only converts: the physics is teleop_sim_node.world.sim, the protocol
teleop_sim_node.world.protocol, the messages teleop_sim_node.world.messages.
Sim time follows a wall (steady) clock scaled by real_time_factor (1 = wall-clock
speed, larger = faster): every timer callback takes the world through the
1/publish_rate steps whose time has come (gaze_intent_core.timing.Periodic on
that scaled clock), publishing each step's messages, so a callback that comes
late (a busy core) catches up. One step per callback let sim time fall behind
under load: an rcl timer skips the periods it missed. A callback spends at most
one timer period on a backlog (at least one step) and takes at most
MAX_STEPS_PER_CALLBACK steps, so the executor still serves /arbitration/command
between steps, a burst stays well inside the depth of /clock's keep-last queue
(10), and a world asked for more than it can do runs flat out, one step per
callback. Sim time goes out on /clock.

Catching up must not run the world ahead of its controllers: on a starved
machine the operator -> vr_teleop -> arbitration chain falls behind in sim
time, and a world that kept wall pace regardless closed the loop over seconds
of latency (the hand diverged to metres outside the workspace). So sim time
holds while the newest /arbitration/command is more than max_command_lag_s
older than the world (while commands keep arriving; a controller that stopped
does not stop the world): the world then runs at the pace of the slowest link
of its loop, and keeps wall pace whenever the graph can. The bound trades pace
for the loop's latency: beside two CPU hogs on 2 cores the chain lags 0.25-0.5 s
at times, so 0.5 s keeps sim/wall at 0.84-1.00 where 0.1 and 0.25 s give 0.64-
0.66; under heavier load the operator then steers over up to half a second of
latency and trials fail (toppled) where 0.1 s kept them (README, "Real time").

Each step's messages are built and serialised the fast generator's way
(world.messages.SceneMsgBuilder, datagen.cdr.Serializer: the same bytes as the
generated constructors + rclpy serialisation, tests/test_convert.py) and published
serialised: the scene with the gripper mesh at 100 Hz was most of the world's
CPU (bench/bench_graph_cpu.py). The world cannot itself use sim time (it would wait for the /clock
it is meant to publish), hence use_sim_time: false in config/gripper_world.yaml
and a refusal at start-up otherwise.

Topics: /clock (CLOCK), /world/scene (LATCHED), /world/gripper/pose (STREAM),
/world/trial (EVENTS), /operator/view (sensor_msgs/CompressedImage, JPEG) and
/operator/view/camera_info (STREAM, only if camera_rate > 0: world.view, TinyRenderer);
subscribes /arbitration/command (STREAM). Services /world/start_trial, /world/reset.
"""
import sys

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import CameraInfo, CompressedImage

from gaze_intent_msgs.msg import GripperCommand, SceneState, TrialEvent
from gaze_intent_msgs.srv import ResetWorld, StartTrial
from gaze_intent_core.timing import Periodic, stamp_to_sec
from gaze_intent_nodes import qos
from gaze_intent_nodes.bag.schema import (ARBITRATION_COMMAND, CLOCK, GAZE_AOI, OPERATOR_VIEW,
                                          OPERATOR_VIEW_INFO,
                                          WORLD_GRIPPER_POSE, WORLD_SCENE, WORLD_TRIAL)
from gaze_intent_nodes.messages.cdr import Serializer
from gaze_intent_nodes.common import run_node
from gaze_intent_nodes.diagnostics import NodeDiagnostics
from gaze_intent_nodes.params import (Param, ParameterError, declare_validated, in_range,
                                      non_negative, positive)

from ..world import messages as m
from ..world.protocol import ProtocolBusy, ProtocolConfig, Schedule, TrialProtocol, TrialSpec
from ..world.scene import load_scene
from ..world.sim import GripperWorld
from ..world.view import OperatorView


def _refused_by(parse):
    """A Param check from a parser: None if parse(v) accepts v, else the text of its ValueError."""
    def check(v):
        try:
            parse(v)
        except ValueError as exc:
            return str(exc)
        return None
    return check


def parse_match_spec(v):
    if not isinstance(v, str):
        raise ValueError("must be a string 'TOPIC:COUNT,...', got %r" % (v,))
    out = {}
    for item in filter(None, (x.strip() for x in v.split(","))):
        topic, _, count = item.rpartition(":")
        if topic not in MATCHABLE or not count.isdigit():
            raise ValueError("has %r; each item must be TOPIC:COUNT with TOPIC one of %s"
                             % (item, ", ".join(sorted(MATCHABLE))))
        out[topic] = int(count)
    return out


# a late callback catches up at most this many steps at once (5x real time at rtf 1): half /clock's
# depth
MAX_STEPS_PER_CALLBACK = 5

# the world's own endpoints whose DDS matches start_when_matched can wait for
MATCHABLE = (CLOCK, WORLD_SCENE, WORLD_GRIPPER_POSE, WORLD_TRIAL, ARBITRATION_COMMAND)


# topics the pre-roll can wait for: what the live graph sends back to the world (the controller
# chain:
# operator -> vr_teleop -> arbitration) and the eye tracker's output
GATE_TOPICS = (ARBITRATION_COMMAND, GAZE_AOI)


def parse_gate_spec(v):
    if not isinstance(v, str):
        raise ValueError("must be a string 'TOPIC,...', got %r" % (v,))
    topics = [x.strip() for x in v.split(",") if x.strip()]
    bad = [t for t in topics if t not in GATE_TOPICS]
    if bad:
        raise ValueError("has %s; each item must be one of %s"
                         % (", ".join(map(repr, bad)), ", ".join(GATE_TOPICS)))
    return topics


def _string_list(v):
    return None if isinstance(v, list) and all(isinstance(s, str) and s
                                               for s in v) else "must be a list of scene names"


PARAMS = [
    Param("scene", "lined_up", "scene file stem in config/scenes/ or a path", read_only=True),
    Param("time_step", 0.01, "physics step [s] (one stepSimulation call)", in_range(1e-4, 0.05),
          read_only=True),
    Param("substeps", 3, "solver sub-steps per physics step (PyBullet numSubSteps)",
          in_range(1, 20), read_only=True),
    Param("publish_rate", 100.0,
          "sim-time rate of /world/scene, /world/gripper/pose and /clock [Hz]",
          in_range(1.0, 1000.0), read_only=True),
    Param("real_time_factor", 1.0, "sim seconds per wall second (1 = wall clock, larger = faster)",
          positive),
    Param("rest_duration", 5.0, "rest period before the fixation cross [s] (paper: 5 s)",
          non_negative, read_only=True),
    Param("schedule_trials", 0, "automatic trials to run (0: wait for /world/start_trial)",
          non_negative, read_only=True),
    Param("schedule_scenes", ["lined_up", "triangle"],
          "scenes the automatic trials alternate over "
          "(targets balanced over the pick/place pairs)", _string_list, read_only=True),
    Param("exit_when_done", False, "shut the node down once the automatic schedule is finished "
          "(scripts/graph.sh stops the graph then)", read_only=True),
    Param("exit_grace_s", 1.0,
          "sim seconds to keep publishing after the last trial before exiting",
          non_negative, read_only=True),
    Param("seed", 1, "seed of every random draw of the world and the schedule", non_negative,
          read_only=True),
    Param("start_when_matched", "",
          "hold sim time at 0 (publish nothing) until each listed endpoint of the world "
          "has at least COUNT DDS matches, 'TOPIC:COUNT,...' (publishers: their subscriptions; "
          "/arbitration/command: its publishers); '' = start at once",
          _refused_by(parse_match_spec), read_only=True),
    Param("start_settle_s", 0.5,
          "wall seconds to wait after those matches before the first tick (the other side's "
          "matching of the world's endpoints lags its own)", in_range(0.0, 30.0), read_only=True),
    Param("start_timeout_s", 60.0,
          "give up (exit 1, naming what is missing) if the matches are not there, or the "
          "start_gate topics not arriving, after this many wall seconds", positive,
          read_only=True),
    Param("start_gate", "",
          "topics whose messages must have been arriving for start_gate_s of sim time before the "
          "protocol starts (a pre-roll: the clock, scene and gripper run, no trial), "
          "comma-separated, of "
          + ", ".join(GATE_TOPICS) + "; '' = no pre-roll", _refused_by(parse_gate_spec),
          read_only=True),
    Param("start_gate_s", 0.5, "sim seconds each start_gate topic must have been arriving",
          in_range(0.0, 60.0),
          read_only=True),
    Param("max_command_lag_s", 0.5,
          "hold sim time while the newest /arbitration/command (its stamp) is more than "
          "this many sim seconds behind the world, as long as commands keep arriving (one in the "
          "last wall second; unstamped ones do not count); 0 = never hold", in_range(0.0, 60.0),
          read_only=True),
    Param("camera_rate", 0.0,
          "/operator/view image rate [Hz, sim time; a divisor of publish_rate]; 0 = off",
          in_range(0.0, 30.0), read_only=True),
    Param("camera_width", 160, "rendered image width [px]", in_range(16, 1920), read_only=True),
    Param("camera_height", 120, "rendered image height [px]", in_range(16, 1080), read_only=True),
    Param("camera_jpeg_quality", 90, "JPEG quality of /operator/view", in_range(1, 100),
          read_only=True),
]


class GripperWorldNode(Node):
    def __init__(self, **kwargs):
        super().__init__("gripper_world", **kwargs)
        v = declare_validated(self, PARAMS)
        if self.get_parameter("use_sim_time").value:
            raise ParameterError("node gripper_world: parameter 'use_sim_time' must be false: "
                                 "the world publishes /clock and runs on wall timers")
        self.world = GripperWorld(load_scene(v["scene"]), v["time_step"], v["substeps"],
                                  seed=v["seed"])
        schedule = Schedule.cycled(v["schedule_trials"], v["schedule_scenes"],
                                   v["seed"]) if v["schedule_trials"] else None
        self.exit_when_done = bool(v["exit_when_done"]) and schedule is not None
        self.exit_grace_s = float(v["exit_grace_s"])
        self._done_at = None
        self.protocol = TrialProtocol(self.world, schedule,
                                      ProtocolConfig(rest_s=v["rest_duration"]), seed=v["seed"])
        self.period = 1.0 / v["publish_rate"]
        self.camera_every = round(v["publish_rate"]
                                  / v["camera_rate"]) if v["camera_rate"] > 0 else 0
        self.view = (OperatorView(self.world, v["camera_width"], v["camera_height"],
                                  v["camera_jpeg_quality"])
                     if self.camera_every else None)
        self.ticks = 0
        self._scene_msg, self._cdr = m.SceneMsgBuilder(), Serializer()

        self.diag = NodeDiagnostics(self)   # /diagnostics: losses per subscription, counters
        self.pub_clock = self.create_publisher(ClockMsg, CLOCK, qos.CLOCK)
        self.pub_scene = self.create_publisher(SceneState, WORLD_SCENE, qos.LATCHED)
        self.pub_pose = self.create_publisher(PoseStamped, WORLD_GRIPPER_POSE, qos.STREAM)
        self.pub_trial = self.create_publisher(TrialEvent, WORLD_TRIAL, qos.EVENTS)
        if self.camera_every:
            self.pub_view = self.create_publisher(CompressedImage, OPERATOR_VIEW, qos.STREAM)
            self.pub_view_info = self.create_publisher(CameraInfo, OPERATOR_VIEW_INFO, qos.STREAM)
        sub_command = self.diag.subscribe(GripperCommand, ARBITRATION_COMMAND, self._on_command,
                                          qos.STREAM)
        counters = {CLOCK: self.pub_clock.get_subscription_count,
                    WORLD_SCENE: self.pub_scene.get_subscription_count,
                    WORLD_GRIPPER_POSE: self.pub_pose.get_subscription_count,
                    WORLD_TRIAL: self.pub_trial.get_subscription_count,
                    ARBITRATION_COMMAND: sub_command.get_publisher_count}
        self._wait = [(t, n, counters[t])
                      for t, n in parse_match_spec(v["start_when_matched"]).items()] or None
        self._settle_s = float(v["start_settle_s"])
        self._start_timeout_s = float(v["start_timeout_s"])
        self._matched = None
        # pre-roll: sim time of the first message on each gate topic (None: not yet)
        self._gate = {t: None for t in parse_gate_spec(v["start_gate"])} or None
        self._gate_s = float(v["start_gate_s"])
        if self._gate is not None and GAZE_AOI in self._gate:
            from gaze_intent_msgs.msg import AoiLikelihoods
            self.diag.subscribe(AoiLikelihoods, GAZE_AOI, lambda _m: self._gate_seen(GAZE_AOI),
                                qos.STREAM)
        self.create_service(StartTrial, "/world/start_trial", self._on_start_trial)
        self.create_service(ResetWorld, "/world/reset", self._on_reset)
        # A steady clock: immune to /clock (which we publish) and to wall-clock jumps.
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._created = self._wall()    # start_timeout_s counts from here
        # the scaled wall clock the steps follow: rtf * wall seconds, piecewise over
        # real_time_factor changes
        self._rtf, self._scaled_at, self._wall_at = float(v["real_time_factor"]), 0.0, None
        # anchored at the first tick after the start condition
        self.steps = Periodic(v["publish_rate"])
        self._first_tick_wall = None
        # command lag guard: (sim stamp, wall arrival) of the newest command; holds counted for the
        # exit line
        self._max_lag = float(v["max_command_lag_s"])
        self._cmd = None
        self._held_ticks, self._held_steps = 0, 0
        self.timer = self.create_timer(self.period / self._rtf, self._tick, clock=self.steady)
        # after the set: declare_validated's check has accepted the value (an on-set callback
        # added here would run before that check, rclpy calling the newest first)
        self.add_post_set_parameters_callback(self._on_rtf)

    def _wall(self):
        return self.steady.now().nanoseconds * 1e-9

    def _scaled(self, now):
        """Sim seconds that should have passed by wall time `now` (0 at the first tick)."""
        if self._wall_at is None:
            self._wall_at = now
        return self._scaled_at + self._rtf * (now - self._wall_at)

    def _on_rtf(self, params):
        for prm in params:
            if prm.name == "real_time_factor":
                if self._wall_at is not None:
                    now = self._wall()
                    self._scaled_at, self._wall_at = self._scaled(now), now
                self._rtf = float(prm.value)
                self.timer.cancel()
                self.destroy_timer(self.timer)
                self.timer = self.create_timer(self.period / self._rtf, self._tick,
                                               clock=self.steady)

    def _ready(self):
        """True once start_when_matched holds and start_settle_s has passed (always True without
        it)."""
        now = self._wall()
        missing = ["%s %d/%d" % (t, have(), n) for t, n, have in self._wait if have() < n]
        if missing:
            if now - self._created > self._start_timeout_s:
                self.get_logger().error("start_when_matched: after %.0f s still missing: %s"
                                        % (self._start_timeout_s, ", ".join(missing)))
                raise SystemExit(1)
            return False
        self._matched = now if self._matched is None else self._matched
        if now - self._matched < self._settle_s:
            return False
        self.get_logger().info("every endpoint matched after %.2f s: starting"
                               % (self._matched - self._created))
        self._wait = None
        return True

    def _gate_seen(self, topic):
        if self._gate is not None and self._gate.get(topic, 0.0) is None:
            self._gate[topic] = self.world.time

    def _gate_open(self, t):
        """True once every start_gate topic has been arriving for start_gate_s (always True without
        one)."""
        if any(t0 is None or t - t0 < self._gate_s for t0 in self._gate.values()):
            waited = self._wall() - self._created
            if waited > self._start_timeout_s:
                self.get_logger().error("start_gate: after %.0f s nothing arrived on %s" % (
                    self._start_timeout_s,
                    ", ".join(k for k, t0 in self._gate.items() if t0 is None) or "-"))
                raise SystemExit(1)
            return False
        self.get_logger().info("pre-roll done at %.2f s of sim time: %s arriving; starting the "
                               "protocol"
                               % (t, ", ".join(self._gate)))
        self._gate = None
        # the /gaze/aoi subscription only served the gate: 100 messages/s the world need not wake
        # up for
        for sub in [s for s in self.subscriptions if s.topic_name == GAZE_AOI]:
            self.destroy_subscription(sub)
        return True

    def _tick(self):
        if self._wait is not None and not self._ready():
            return
        now = self._wall()
        if self._first_tick_wall is None:
            self._first_tick_wall = now
        if self._behind_commands(now):
            self._held_ticks += 1
            # dropped: sim time yields to the loop
            while self.steps.take(self._scaled(now)) is not None:
                self._held_steps += 1
            return
        budget_end = now + self.period / self._rtf
        for _ in range(MAX_STEPS_PER_CALLBACK):
            if self.steps.take(self._scaled(now)) is None:
                break
            self._step()
            now = self._wall()
            if now >= budget_end:
                break

    def _behind_commands(self, now):
        """True while the controllers' newest command lags the world by more than
        max_command_lag_s."""
        if not self._max_lag or self._cmd is None:
            return False
        stamp, arrived = self._cmd
        return now - arrived < 1.0 and self.world.time - stamp > self._max_lag

    def _step(self):
        """One publish period: physics, protocol, and that step's messages."""
        self.world.step(self.period)
        st = self.world.state()
        if self._gate is not None and not self._gate_open(st.time):
            # pre-roll: the protocol (and the schedule) has not started
            events = []
        else:
            events = self.protocol.update(st)
        # the protocol may have changed the display (disk, colours, reset): read it again
        if events:
            st = self.world.state()
        cdr = self._cdr.serialize
        self.pub_clock.publish(cdr(m.clock_to_msg(st.time)))
        self.pub_scene.publish(cdr(self._scene_msg(st, self.protocol.display,
                                                   self.protocol.trial_id)))
        self.pub_pose.publish(cdr(m.gripper_pose_to_msg(st)))
        for ev in events:
            self.pub_trial.publish(m.trial_event_to_msg(ev))
        self.ticks += 1
        if self.exit_when_done and self.protocol.finished:
            self._done_at = st.time if self._done_at is None else self._done_at
            if st.time - self._done_at >= self.exit_grace_s:
                wall = self._wall() - self._first_tick_wall
                self.get_logger().info("schedule finished (%d trials): shutting down; sim %.2f s "
                                       "in %.2f s wall (sim/wall %.4f); held %d times for "
                                       "/arbitration/command, %.2f s of sim time dropped"
                                       % (self.protocol.trial_id, st.time, wall, st.time / wall,
                                          self._held_ticks, self._held_steps * self.period))
                raise SystemExit(0)
        if self.camera_every and self.ticks % self.camera_every == 0:
            _, jpeg = self.view.frame()
            self.pub_view.publish(cdr(m.view_image_msg(jpeg, st.time)))
            self.pub_view_info.publish(cdr(m.view_info_msg(self.view.camera, st.time)))

    def _on_command(self, msg):
        self._gate_seen(ARBITRATION_COMMAND)
        stamp = stamp_to_sec(msg.header.stamp)
        if stamp > 0.0:                  # an unstamped command (a hand-made one) tells no lag
            self._cmd = (stamp, self._wall())
        check = self.world.set_command(*m.command_from_msg(msg))
        if check.problems:
            verb = "clamped" if check.accepted else "rejected"
            self.get_logger().warning("/arbitration/command %s: %s" % (verb, check.message),
                                      throttle_duration_sec=2.0)

    def _on_start_trial(self, req, res):
        try:
            spec = self.protocol.start_trial(TrialSpec(scene=req.scene, pick=req.pick_target,
                                                       place=req.place_target,
                                                       seed=req.seed, skip_rest=req.skip_rest))
        except (ValueError, ProtocolBusy) as exc:
            res.success, res.message = False, str(exc)
            return res
        res.success, res.trial_id = True, self.protocol.trial_id
        res.pick_target, res.place_target = spec.pick, spec.place
        res.message = "trial %d: pick_%d place_%d in %s" % (res.trial_id, spec.pick, spec.place,
                                                            self.world.scene.name)
        return res

    def _on_reset(self, req, res):
        try:
            self.protocol.reset(req.scene)
        except ValueError as exc:
            res.success, res.message = False, str(exc)
            return res
        res.success, res.message = True, "world reset to scene %s" % self.world.scene.name
        return res

    def destroy_node(self):
        try:
            for ev in self.protocol.abort("world node shut down"):
                self.pub_trial.publish(m.trial_event_to_msg(ev))
        except Exception:  # the context may already be gone at shutdown
            pass
        self.world.close()
        return super().destroy_node()


def main(args=None):
    sys.exit(run_node(GripperWorldNode, args))


if __name__ == "__main__":
    main()
