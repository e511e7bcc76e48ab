"""Node `arbitration`: blends assistance into the user's command (shared autonomy).

Modes (parameter `mode`): off, blend, expected and autopilot (blend, and the
robot takes the final approach when it is sure and the user agrees; the state's
mode is 3, mode_name "autopilot", its reason says who is in control), and learned
(blend toward the imitation policy's /imitation/target instead of the estimate's
goal, arbitration.learned; the state's mode is 4).

Subscribes /teleop/controller/pose (PoseStamped), /teleop/controller/joy (Joy,
buttons[0] = trigger), /intent/estimate (IntentEstimate), /world/scene
(SceneState, latched) and /world/gripper/pose (PoseStamped); publishes
/arbitration/command (GripperCommand) for every controller pose, and
/arbitration/state (ArbitrationState). The policy is in
gaze_intent_core.arbitration.core; its messages are converted by
messages.arbitration, as the in-process loop (datagen.loop) converts them.

QoS: /intent/estimate is subscribed with the estimator's ESTIMATE_QOS (50 ms
deadline, automatic liveliness, 100 ms lease). A missed deadline or a lost
publisher marks the estimate stale: the next command is teleoperation (mode
off, α = 0) and the state says why, until a new estimate arrives. Everything
else is STREAM / LATCHED as in gaze_intent_nodes.qos.

A QoS event reports a gap that may be over by the time the executor hands it
over: the executor serves the QoS events after the subscriptions, one message
per subscription per wake-up, so a node catching up on a backlog (a
late-joined estimator, a loaded machine) got the deadline or liveliness event
after the estimates that ended the gap and called them stale until the next
one. So each controller pose and each event first takes the estimates
already queued (nodes.common.take_pending), and an event marks the stream
stale only if no estimate has been handled for its period (the 50 ms
deadline, the 100 ms lease) on the monotonic clock, the clock the DDS timers
run on. A dead estimator is still noticed by the next deadline event.

Bad input: every estimate gives a command. One the core cannot use
(core.check_estimate: probabilities not one per intent, not finite or
negative) or one whose input the estimator refused (input_status) makes the
commands mode off until a usable estimate comes, the state's reason saying
why; it is logged (throttled) and counted on /diagnostics
(NodeDiagnostics.count, "topic: reason"), as is a controller pose that is
not finite (no command for it). The
speed limit runs on the node's clock (sim time in the graph), whatever the
pose stamps say.

Parameters (config/arbitration.yaml, all read-only): `mode` and every field of
arbitration.params.ArbitrationParams, declared from its one description
(default, range and text in the field's metadata: `param_specs`). A bad value (out of its
range, the wrong type, or a broken relation such as pick_near_m >= pick_far_m) is refused at
start-up with a ParameterError naming the parameter.
"""
import math
import time
from dataclasses import fields

from geometry_msgs.msg import PoseStamped
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from sensor_msgs.msg import Joy

from gaze_intent_msgs.msg import ArbitrationState, GripperCommand, IntentEstimate, SceneState
from gaze_intent_core.arbitration.core import MODES, ArbitrationParams, Arbitrator
from gaze_intent_core.arbitration.learned import LEARNED, LearnedArbitrator
from gaze_intent_core.arbitration.params import check_field, param_doc
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.common import clock_s, run_node, take_pending
from gaze_intent_nodes.diagnostics import NodeDiagnostics
from gaze_intent_nodes.messages.arbitration import (command_to_msg, estimate_from_msg, joy_pressed,
                                                    scene_from_msg, state_to_msg)
from gaze_intent_nodes.messages.std import pose_arrays
from gaze_intent_nodes.params import Param, ParameterError, declare_validated, one_of
from gaze_intent_nodes.qos import (ESTIMATE_DEADLINE_S, ESTIMATE_LEASE_S, ESTIMATE_QOS, LATCHED,
                                   STREAM)
from gaze_intent_nodes.bag.schema import (ARBITRATION_COMMAND, ARBITRATION_STATE, CONTROLLER_JOY,
                                          CONTROLLER_POSE, IMITATION_TARGET, INTENT_ESTIMATE,
                                          WORLD_GRIPPER_POSE, WORLD_SCENE)


def param_specs():
    """Every parameter of the node: `mode` and one per ArbitrationParams field (its default, the
    description and range check of its field's metadata; an error names the parameter)."""
    d = ArbitrationParams()
    modes = MODES + (LEARNED,)
    specs = [Param("mode", "off", "arbitration mode: " + " | ".join(modes), one_of(*modes),
                   read_only=True)]
    for f in fields(ArbitrationParams):
        default = getattr(d, f.name)
        default = [float(x) for x in default] if isinstance(default, tuple) else float(default)
        specs.append(Param(f.name, default, param_doc(f.name),
                           lambda v, name=f.name: _range_error(name, v), read_only=True))
    return specs


def _range_error(name, value):
    err = check_field(name, list(value) if not isinstance(value, (int, float, str,
                                                                  bool)) else value)
    # check_field's text starts with the name; declare_validated names the parameter itself
    return None if err is None else err[len(name) + 1:]


class ArbitrationNode(Node):
    def __init__(self, **kwargs):
        super().__init__("arbitration", **kwargs)
        try:
            p = declare_validated(self, param_specs())
        except InvalidParameterTypeException as exc:
            # e.g. an integer in the YAML for a float parameter: rclpy's message names the
            # parameter
            raise ParameterError("node arbitration: %s" % exc)
        mode = p.pop("mode")
        # the relations between parameters (near < far, threshold < full, workspace min < max)
        try:
            params = ArbitrationParams.from_dict(p)
        except ValueError as exc:
            raise ParameterError("node arbitration: %s" % exc)
        self.core = LearnedArbitrator(params) if mode == LEARNED else Arbitrator(mode, params)
        self.diag = NodeDiagnostics(self)   # /diagnostics: losses per subscription, counters
        self.pub_cmd = self.create_publisher(GripperCommand, ARBITRATION_COMMAND, STREAM)
        self.pub_state = self.create_publisher(ArbitrationState, ARBITRATION_STATE, STREAM)
        self.diag.subscribe(PoseStamped, CONTROLLER_POSE, self.on_pose, STREAM)
        self.diag.subscribe(Joy, CONTROLLER_JOY, self.on_joy, STREAM)
        self.diag.subscribe(SceneState, WORLD_SCENE, self.on_scene, LATCHED)
        self.diag.subscribe(PoseStamped, WORLD_GRIPPER_POSE, self.on_gripper, STREAM)
        events = SubscriptionEventCallbacks(deadline=self.on_deadline,
                                            liveliness=self.on_liveliness)
        self.sub_estimate = self.diag.subscribe(IntentEstimate, INTENT_ESTIMATE, self.on_estimate,
                                                ESTIMATE_QOS, event_callbacks=events)
        if mode == LEARNED:
            self.diag.subscribe(GripperCommand, IMITATION_TARGET, self.on_learned, STREAM)
        self.n_estimates = 0
        self.stale_events = 0
        self._estimate_mono = -math.inf   # monotonic time the last estimate was handled
        self.get_logger().info("mode %s" % mode)

    def on_joy(self, msg):
        pressed = joy_pressed(msg)
        if pressed is None:
            self.get_logger().warn("/teleop/controller/joy: message has no buttons[0] (trigger); "
                                   "ignored",
                                   throttle_duration_sec=2.0)
            return
        self.core.set_grasp(pressed)

    def on_scene(self, msg):
        self.core.set_scene(scene_from_msg(msg))

    def on_gripper(self, msg):
        self.core.set_gripper(stamp_to_sec(msg.header.stamp), *pose_arrays(msg.pose))

    def on_estimate(self, msg):
        self.n_estimates += 1
        self._estimate_mono = time.monotonic()
        error = self.core.set_estimate(estimate_from_msg(msg))
        if error:
            kind = "input_status" if msg.input_status else "unusable"
            self.diag.count("/intent/estimate: " + kind)
            self.get_logger().warn("/intent/estimate: %s; assistance off until a usable estimate"
                                   % error, throttle_duration_sec=2.0)

    def on_learned(self, msg):
        error = self.core.set_learned(stamp_to_sec(msg.header.stamp), pose_arrays(msg.pose)[0],
                                      msg.grasp)
        if error:
            self.diag.count("/imitation/target: not_finite")
            self.get_logger().warn("/imitation/target: %s; ignored" % error,
                                   throttle_duration_sec=2.0)

    def _take_estimates(self):
        """Handle every estimate already queued (see the module docstring)."""
        while (msg := take_pending(self.sub_estimate)) is not None:
            self.on_estimate(msg)

    def _quiet_for(self, period_s):
        """Whether no estimate has been handled for period_s (queued ones first): a QoS event is
        current."""
        self._take_estimates()
        return time.monotonic() - self._estimate_mono >= period_s

    def on_deadline(self, info):
        if not self._quiet_for(ESTIMATE_DEADLINE_S):
            return                        # estimates ended the gap the event reports
        self.stale_events += 1
        deadline_ms = 1e3 * ESTIMATE_QOS.deadline.nanoseconds * 1e-9
        self.core.mark_stale("/intent/estimate deadline %.0f ms missed" % deadline_ms)

    def on_liveliness(self, info):
        if info.alive_count == 0 and self._quiet_for(ESTIMATE_LEASE_S):
            self.stale_events += 1
            self.core.mark_stale("/intent/estimate publisher not alive (liveliness)")

    def on_pose(self, msg):
        self._take_estimates()
        try:
            position, orientation = pose_arrays(msg.pose)
            result = self.core.step(stamp_to_sec(msg.header.stamp), position, orientation,
                                    clock_s(self))
        except ValueError as exc:
            self.diag.count("/teleop/controller/pose: not_finite")
            self.get_logger().warn("/teleop/controller/pose: %s; ignored" % exc,
                                   throttle_duration_sec=2.0)
            return
        self.pub_cmd.publish(command_to_msg(result, msg.header))
        self.pub_state.publish(state_to_msg(result, msg.header))


def main(args=None):
    return run_node(ArbitrationNode, args)
