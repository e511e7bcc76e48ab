"""gripper_world node in-process: services, commands in, scene/pose/trial events out.

The world runs in the test's executor with a large real-time factor; a helper
node drives it like the arbitration node would, from what it receives.
"""
import math

import numpy as np
import pytest

pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402


@pytest.fixture
def world_node(ros):
    from teleop_sim_node.nodes.gripper_world import GripperWorldNode
    node = GripperWorldNode(context=ros.context, parameter_overrides=[
        Parameter("real_time_factor", Parameter.Type.DOUBLE, 50.0),
        Parameter("rest_duration", Parameter.Type.DOUBLE, 0.5),
        Parameter("seed", Parameter.Type.INTEGER, 3),
    ])
    return ros.add(node)


class Probe:
    """What another node sees: latched scene, TCP pose, trial events; publishes commands."""

    def __init__(self, ros):
        from gaze_intent_msgs.msg import GripperCommand, SceneState, TrialEvent
        from gaze_intent_msgs.srv import ResetWorld, StartTrial
        from geometry_msgs.msg import PoseStamped
        from gaze_intent_nodes import qos

        self.ros = ros
        self.node = ros.node("probe")
        self.scene, self.pose, self.events = None, None, []
        self.node.create_subscription(SceneState, "/world/scene", lambda m: setattr(self, "scene", m), qos.LATCHED)
        self.node.create_subscription(PoseStamped, "/world/gripper/pose", self._on_pose, qos.STREAM)
        self.node.create_subscription(TrialEvent, "/world/trial", self.events.append, qos.EVENTS)
        self.cmd_pub = self.node.create_publisher(GripperCommand, "/arbitration/command", qos.STREAM)
        self.start_cli = self.node.create_client(StartTrial, "/world/start_trial")
        self.reset_cli = self.node.create_client(ResetWorld, "/world/reset")
        self.GripperCommand, self.StartTrial, self.ResetWorld = GripperCommand, StartTrial, ResetWorld
        self.driver = None

    def _on_pose(self, msg):
        self.pose = msg
        if self.driver is None:
            return
        p = msg.pose.position
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        pos, quat, grasp = self.driver.command(t, np.array([p.x, p.y, p.z]))
        self.send(pos, quat, grasp, msg.header.stamp)

    def send(self, pos, quat, grasp, stamp=None):
        cmd = self.GripperCommand(grasp=bool(grasp))
        cmd.header.frame_id = "world"
        if stamp is not None:
            cmd.header.stamp = stamp
        cmd.pose.position.x, cmd.pose.position.y, cmd.pose.position.z = (float(v) for v in pos)
        (cmd.pose.orientation.x, cmd.pose.orientation.y, cmd.pose.orientation.z,
         cmd.pose.orientation.w) = (float(v) for v in quat)
        self.cmd_pub.publish(cmd)

    def call(self, client, request, timeout_s=5.0):
        assert self.ros.spin_until(client.service_is_ready, timeout_s)
        future = client.call_async(request)
        assert self.ros.spin_until(future.done, timeout_s)
        return future.result()

    def start(self, **fields):
        return self.call(self.start_cli, self.StartTrial.Request(**fields))


def test_trial_through_the_service_and_commands(ros, world_node):
    from gaze_intent_msgs.msg import SceneObject, SceneState, TrialEvent
    from teleop_sim_node.world.scripted import ScriptedPickPlace

    probe = Probe(ros)
    assert ros.spin_until(lambda: probe.scene is not None and probe.pose is not None, 10.0)
    sc = probe.scene
    kinds = [o.kind for o in sc.objects]
    assert kinds.count(SceneObject.KIND_PICKABLE) == 3 and kinds.count(SceneObject.KIND_PLACE_TARGET) == 3
    grip = next(o for o in sc.objects if o.kind == SceneObject.KIND_EFFECTOR)
    assert grip.shape == SceneObject.SHAPE_MESH and len(grip.mesh_triangles) // 3 >= 12
    assert not any(o.visible for o in sc.objects if o.kind == SceneObject.KIND_PLACE_TARGET)
    assert sc.viewer_hfov == pytest.approx(math.radians(44.0))

    res = probe.start(scene="lined_up", pick_target=1, place_target=0, seed=42, skip_rest=False)
    assert res.success, res.message
    assert (res.pick_target, res.place_target) == (1, 0)
    trial_id = res.trial_id
    # Rest, then fixation: hold the controller at the rest pose until the cue appears.
    rest = sc.rest_pose.position
    rest_xyz = np.array([rest.x, rest.y, rest.z])
    probe.driver = ScriptedPickPlace(rest_xyz)
    started = lambda: any(e.event == TrialEvent.EVENT_TRIAL_START for e in probe.events)
    assert ros.spin_until(started, 20.0), [e.event for e in probe.events]
    assert ros.spin_until(lambda: probe.scene.display == SceneState.DISPLAY_CUE, 5.0)
    shown = [o for o in probe.scene.objects if o.kind == SceneObject.KIND_PLACE_TARGET and o.visible]
    assert [o.index for o in shown] == [0]
    cyl = next(o for o in probe.scene.objects if o.kind == SceneObject.KIND_PICKABLE and o.index == 1)
    assert (cyl.color.r, cyl.color.g, cyl.color.b) == pytest.approx((shown[0].color.r, shown[0].color.g, shown[0].color.b))
    c = cyl.pose.position
    probe.driver.plan([c.x, c.y, c.z], cyl.dimensions[2], [shown[0].pose.position.x, shown[0].pose.position.y])

    ended = lambda: any(e.event == TrialEvent.EVENT_TRIAL_END for e in probe.events)
    assert ros.spin_until(ended, 30.0), [e.event for e in probe.events]
    ev = {e.event: e for e in probe.events}
    seq = [e.event for e in probe.events]
    assert seq == [TrialEvent.EVENT_REST, TrialEvent.EVENT_FIXATION, TrialEvent.EVENT_TRIAL_START,
                   TrialEvent.EVENT_GRASP, TrialEvent.EVENT_RELEASE, TrialEvent.EVENT_TRIAL_END]
    end = ev[TrialEvent.EVENT_TRIAL_END]
    assert end.success, end.failure_detail
    assert (end.trial_id, end.pick_target, end.place_target, end.seed) == (trial_id, 1, 0, 42)
    assert ev[TrialEvent.EVENT_TRIAL_START].intention == "pick_1"
    assert ev[TrialEvent.EVENT_GRASP].intention == "place_0" and end.grasp_attempts == 1


def test_bad_requests_fail_and_change_nothing(ros, world_node):
    from gaze_intent_msgs.msg import SceneState

    probe = Probe(ros)
    assert ros.spin_until(lambda: probe.scene is not None, 10.0)
    before = world_node.protocol.trial_id
    res = probe.start(scene="no_such_scene", pick_target=-1, place_target=-1)
    assert not res.success and "no_such_scene.yaml" in res.message
    res = probe.start(scene="", pick_target=7, place_target=0)
    assert not res.success and "pick_target 7" in res.message
    res = probe.start(scene="lined_up", pick_target=0, place_target=3)
    assert not res.success and "place_target 3" in res.message
    res = probe.call(probe.reset_cli, probe.ResetWorld.Request(scene="no_such_scene"))
    assert not res.success and "no_such_scene.yaml" in res.message
    ros.spin_for(0.2)
    assert world_node.protocol.trial_id == before and probe.events == []
    assert probe.scene.scene_name == "lined_up" and probe.scene.display == SceneState.DISPLAY_REST

    # A NaN command is refused; the world keeps stepping and the gripper stays.
    p0 = probe.pose.pose.position
    t0 = probe.pose.header.stamp.sec + probe.pose.header.stamp.nanosec * 1e-9
    probe.send([float("nan"), 0.0, 0.3], [0, 0, 0, 1], True)
    stamp = lambda: probe.pose.header.stamp.sec + probe.pose.header.stamp.nanosec * 1e-9
    assert ros.spin_until(lambda: stamp() > t0 + 1.0, 10.0)
    p1 = probe.pose.pose.position
    assert abs(p1.x - p0.x) < 2e-3 and abs(p1.z - p0.z) < 2e-3

    # A good request still works afterwards, and a reset to another scene too.
    assert probe.start(pick_target=-1, place_target=-1, skip_rest=True).success
    res = probe.call(probe.reset_cli, probe.ResetWorld.Request(scene="triangle"))
    assert res.success, res.message
    assert ros.spin_until(lambda: probe.scene.scene_name == "triangle", 5.0)


def test_start_when_matched_holds_the_clock_until_the_endpoints_match(ros):
    """With start_when_matched the world publishes nothing (sim time stays 0) until its endpoints have
    their DDS matches, then starts at sim time 0, so a node that matched late misses no sample."""
    from rosgraph_msgs.msg import Clock
    from teleop_sim_node.nodes.gripper_world import GripperWorldNode
    from gaze_intent_nodes import qos

    world = ros.add(GripperWorldNode(context=ros.context, parameter_overrides=[
        Parameter("real_time_factor", Parameter.Type.DOUBLE, 20.0),
        Parameter("start_when_matched", Parameter.Type.STRING, "/clock:1, /arbitration/command:1"),
        Parameter("start_settle_s", Parameter.Type.DOUBLE, 0.1),
    ]))
    clocks = []
    listener = ros.node("clock_listener")
    listener.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock), qos.CLOCK)
    ros.spin_for(1.0)   # /clock is matched, /arbitration/command has no publisher yet
    assert clocks == [] and world.world.state().time == 0.0
    probe = Probe(ros)  # publishes /arbitration/command
    assert ros.spin_until(lambda: len(clocks) >= 5, 10.0)
    first = clocks[0].sec + 1e-9 * clocks[0].nanosec
    assert first == pytest.approx(world.period)   # the first tick is the first step from 0
    assert probe.cmd_pub.get_subscription_count() == 1


@pytest.mark.parametrize("spec, named", [("/clock", "'/clock'"), ("/clock:x", "'/clock:x'"),
                                         ("/nope:1", "'/nope:1'")])
def test_start_when_matched_refuses_a_bad_spec(ros, spec, named):
    from gaze_intent_nodes.params import ParameterError
    from teleop_sim_node.nodes.gripper_world import GripperWorldNode

    with pytest.raises(ParameterError, match="start_when_matched.*%s" % named):
        GripperWorldNode(context=ros.context, parameter_overrides=[
            Parameter("start_when_matched", Parameter.Type.STRING, spec)])


def test_start_gate_runs_a_pre_roll_until_commands_arrive(ros):
    """With start_gate the clock runs but the protocol (and its schedule) waits until
    /arbitration/command has been arriving for start_gate_s; then the first REST comes."""
    from rosgraph_msgs.msg import Clock
    from teleop_sim_node.nodes.gripper_world import GripperWorldNode
    from gaze_intent_nodes import qos

    world = ros.add(GripperWorldNode(context=ros.context, parameter_overrides=[
        Parameter("real_time_factor", Parameter.Type.DOUBLE, 20.0),
        Parameter("schedule_trials", Parameter.Type.INTEGER, 1),
        Parameter("rest_duration", Parameter.Type.DOUBLE, 0.5),
        Parameter("start_gate", Parameter.Type.STRING, "/arbitration/command"),
        Parameter("start_gate_s", Parameter.Type.DOUBLE, 0.3),
    ]))
    probe = Probe(ros)
    clocks = []
    probe.node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec + 1e-9 * m.clock.nanosec),
                                   qos.CLOCK)
    assert ros.spin_until(lambda: len(clocks) > 50, 10.0)      # the clock runs: a pre-roll
    assert probe.events == [] and world.protocol.trial_id == 0
    rest = probe.scene.rest_pose.position
    sent = []

    def command():
        probe.send([rest.x, rest.y, rest.z], [0, 0, 0, 1], False)
        sent.append(world.world.time)

    probe.node.create_timer(0.005, command)
    assert ros.spin_until(lambda: probe.events, 10.0)
    first = probe.events[0]
    t = first.header.stamp.sec + 1e-9 * first.header.stamp.nanosec
    assert first.event == first.EVENT_REST
    assert t >= sent[0] + 0.3 - 0.02          # not before the commands had been arriving for start_gate_s


def test_start_gate_refuses_an_unknown_topic(ros):
    from gaze_intent_nodes.params import ParameterError
    from teleop_sim_node.nodes.gripper_world import GripperWorldNode

    with pytest.raises(ParameterError, match="start_gate.*'/operator/hand'"):
        GripperWorldNode(context=ros.context, parameter_overrides=[
            Parameter("start_gate", Parameter.Type.STRING, "/arbitration/command,/operator/hand")])
