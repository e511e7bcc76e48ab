"""Node `arbitration` in-process: scripted estimates and user commands in, blended commands out;
a destroyed estimate publisher makes the node fall back to off (QoS deadline/liveliness events)."""
import time

import numpy as np
import pytest

import rclpy  # noqa: F401  (make test sources the workspace: a missing rclpy is an error, not a skip)

NAMES = ["pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"]


def _scene_msg():
    from gaze_intent_msgs.msg import SceneObject, SceneState
    from gaze_intent_nodes.messages.std import pose as pose_msg

    objs = []
    for i, x in enumerate((0.3, 0.0, -0.3)):
        objs.append(SceneObject(name="cylinder_%d" % i, kind=SceneObject.KIND_PICKABLE, index=i,
                                pose=pose_msg([x, 0.25, 0.1], [0, 0, 0, 1]), shape=SceneObject.SHAPE_CYLINDER,
                                dimensions=[0.05, 0.05, 0.2], visible=True))
        objs.append(SceneObject(name="place_%d" % i, kind=SceneObject.KIND_PLACE_TARGET, index=i,
                                pose=pose_msg([x, -0.25, 0.001], [0, 0, 0, 1]), shape=SceneObject.SHAPE_DISK,
                                dimensions=[0.06, 0.06, 0.002], visible=True))
    return SceneState(scene_name="lined_up", configuration="lined_up", display=SceneState.DISPLAY_CUE,
                      viewer_pose=pose_msg([-1.1, 0.0, 0.75], [0, 0, 0, 1]), objects=objs)


def _estimate_msg(stamp, goal, p=0.95):
    from gaze_intent_msgs.msg import IntentEstimate

    probs = [(1 - p) / 5] * 6
    k = NAMES.index(goal)
    probs[k] = p
    return IntentEstimate(header=_header(stamp), intent_names=NAMES, log_likelihoods=[1.0] * 6,
                          probabilities=probs, winner=k, winner_name=goal, confident=True, confidence=p)


def _header(stamp):
    from std_msgs.msg import Header
    from builtin_interfaces.msg import Time

    sec = int(stamp)
    return Header(stamp=Time(sec=sec, nanosec=int(round((stamp - sec) * 1e9))), frame_id="world")


def _setup(ros, mode, extra=()):
    from rclpy.parameter import Parameter
    from geometry_msgs.msg import PoseStamped
    from gaze_intent_msgs.msg import ArbitrationState, GripperCommand, IntentEstimate, SceneState
    from gaze_intent_nodes.nodes.arbitration import ArbitrationNode
    from gaze_intent_nodes.qos import ESTIMATE_QOS
    from gaze_intent_nodes.qos import LATCHED, STREAM

    params = [Parameter("mode", value=mode)] + [Parameter(k, value=v) for k, v in extra]
    node = ros.add(ArbitrationNode(context=ros.context, parameter_overrides=params))
    helper = ros.node("arbitration_test_helper")
    pubs = {"pose": helper.create_publisher(PoseStamped, "/teleop/controller/pose", STREAM),
            "scene": helper.create_publisher(SceneState, "/world/scene", LATCHED)}
    est_node = ros.node("fake_intent_estimator")
    pubs["estimate"] = est_node.create_publisher(IntentEstimate, "/intent/estimate", ESTIMATE_QOS)
    got = {"cmd": [], "state": []}
    helper.create_subscription(GripperCommand, "/arbitration/command", got["cmd"].append, STREAM)
    helper.create_subscription(ArbitrationState, "/arbitration/state", lambda m: got["state"].append(
        (time.monotonic(), m)), STREAM)
    pubs["scene"].publish(_scene_msg())
    assert ros.spin_until(lambda: node.core.scene is not None and
                          pubs["estimate"].get_subscription_count() > 0 and
                          pubs["pose"].get_subscription_count() > 0, 10.0)
    return node, est_node, pubs, got


def _pose(stamp, pos):
    from geometry_msgs.msg import PoseStamped
    from gaze_intent_nodes.messages.std import pose as pose_msg

    return PoseStamped(header=_header(stamp), pose=pose_msg(pos, [0, 0, 0, 1]))


def _drive(ros, pubs, got, t0, n, user, goal="pick_1", estimates=True, dt=0.01, p=0.95):
    """Publish n (estimate, pose) pairs at 100 Hz wall rate; return the states received for them."""
    start = len(got["state"])
    for k in range(n):
        t = t0 + k * dt
        if estimates:
            pubs["estimate"].publish(_estimate_msg(t, goal, p))
        pubs["pose"].publish(_pose(t, user))
        ros.spin_for(dt)
    # every state, however far behind a loaded machine holds the node (states[-1] is then the last one)
    assert ros.spin_until(lambda: len(got["state"]) >= start + n, 60.0), "%d of %d states" % (
        len(got["state"]) - start, n)
    return [m for _, m in got["state"][start:]]


def test_node_blends_scripted_estimates_into_the_users_command(ros):
    node, _, pubs, got = _setup(ros, "blend")
    g = np.array([0.0, 0.25, 0.14])          # grasp point of cylinder 1
    user = g + np.array([-0.01, 0.015, 0.0])
    states = _drive(ros, pubs, got, 100.0, 100, user)
    last = states[-1]
    assert last.mode_name == "blend" and last.assisted_goal == "pick_1" and not last.estimate_stale
    assert 0.3 < last.alpha <= node.core.params.pick_alpha_max == 1.0      # the shipped default
    cmd = got["cmd"][-1].pose.position
    c = np.array([cmd.x, cmd.y, cmd.z])
    a = last.alpha
    assist = np.array([last.assist_pose.position.x, last.assist_pose.position.y, last.assist_pose.position.z])
    assert np.allclose(c, (1 - a) * user + a * assist, atol=1e-9)
    assert np.linalg.norm(c - g) < np.linalg.norm(user - g)
    # the user's command and the command are both in the state
    assert last.user_pose.position.x == pytest.approx(user[0])


def test_node_autopilot_state_says_who_is_in_control(ros):
    """Mode autopilot in the node: a confident estimate and a resting hand -> the robot drives (mode 3,
    mode_name autopilot, alpha 1, the reason says so); a pull back -> the user again."""
    from gaze_intent_nodes.messages.arbitration import MODE_AUTOPILOT

    node, _, pubs, got = _setup(ros, "autopilot")
    hand = np.array([0.0, 0.25, 0.14]) + np.array([-0.03, 0.01, 0.06])    # over cylinder 1
    states = _drive(ros, pubs, got, 100.0, 100, hand)
    last = states[-1]
    assert last.mode == MODE_AUTOPILOT and last.mode_name == "autopilot" and last.alpha == 1.0
    assert last.assisted_goal == "pick_1" and last.reason.startswith("autopilot in control")
    back = _drive(ros, pubs, got, 101.0, 40, hand + np.array([-0.15, 0.0, 0.0]))
    assert any(m.reason.startswith("user moves away from pick_1: autopilot handed back") for m in back)
    assert back[-1].alpha < 1.0 and not back[-1].reason.startswith("autopilot in control")


def test_node_hand_fusion_and_centring_help_the_cylinder_the_hand_rests_over(ros):
    """The pick hand fusion and centring in the node: the estimate says pick_1 (0.7), the hand rests 3 cm in front of cylinder 0's axis
    (below its top): the node helps pick_0, onto the axis horizontally, the height the user's."""
    extra = [("pick_hand_sd_m", 0.04), ("pick_free_m", 0.12), ("pick_centre_height_m", 0.02),
             ("pick_max_offset_m", 0.016), ("pick_alpha_max", 0.8)]
    node, _, pubs, got = _setup(ros, "blend", extra)
    user = np.array([0.27, 0.25, 0.14])
    states = _drive(ros, pubs, got, 100.0, 100, user, goal="pick_1", p=0.7)
    last = states[-1]
    assert last.assisted_goal == "pick_0" and 0 < last.alpha <= 0.8
    cmd = got["cmd"][-1].pose.position
    off = np.array([cmd.x, cmd.y, cmd.z]) - user
    assert off[0] > 0.005 and abs(off[2]) < 1e-9 and np.linalg.norm(off) <= 0.016 + 1e-9


def test_node_off_mode_passes_through(ros):
    node, _, pubs, got = _setup(ros, "off")
    user = np.array([0.01, 0.26, 0.15])
    states = _drive(ros, pubs, got, 100.0, 30, user)
    assert all(s.alpha == 0.0 and s.mode_name == "off" for s in states)
    cmd = got["cmd"][-1].pose.position
    assert (cmd.x, cmd.y, cmd.z) == tuple(user)


# The fallback comes from the estimate stream's QoS events (50 ms deadline, 100 ms
# liveliness lease): the stamp-based timeout is set to 100 s, so a node without the
# event fallback never falls back within FALLBACK_WAIT_S. The latency (28-60 ms on an
# idle machine) is printed, not asserted: a test never asserts wall-clock time, and
# a loaded machine can stall the executor that serves both the node and the test.
ATTEMPTS = 3
FALLBACK_WAIT_S = 10.0
ATTEMPTS_BURST = 5


def _drive_until_fresh(ros, pubs, got, t0, user):
    """Drive 100 (estimate, pose) pairs, again until the last state is assisted and fresh (a loaded
    machine can stall the executor past the 50 ms deadline, which makes a state stale for real);
    returns the stamp just after the last pair."""
    for _ in range(10):
        states = _drive(ros, pubs, got, t0, 100, user)
        t0 += 1.0
        if states[-1].alpha > 0.3 and not states[-1].estimate_stale:
            return t0
    raise AssertionError("the estimate stream never became fresh: %s" % states[-1].reason)


def _first_stale_state(ros, pubs, got, t0, since, user):
    """Spin (publishing the user's pose) until a stale state arrives after `since`; (wall time, state) or None."""
    t = t0
    while time.monotonic() - since < FALLBACK_WAIT_S:
        pubs["pose"].publish(_pose(t, user))
        ros.spin_for(0.005)
        t += 0.005
        late = [(tw, m) for tw, m in got["state"] if tw > since and m.estimate_stale]
        if late:
            return late[0]
    return None


def test_killing_the_estimate_publisher_falls_back_to_off(ros):
    from gaze_intent_msgs.msg import IntentEstimate
    from gaze_intent_nodes.qos import ESTIMATE_QOS

    # stamp-based timeout made long: only the QoS deadline / liveliness events can trigger the fallback
    node, est_node, pubs, got = _setup(ros, "blend", [("estimate_timeout_s", 100.0)])
    user = np.array([-0.01, 0.265, 0.14])
    latencies = []
    for attempt in range(ATTEMPTS):
        if attempt:                       # a new estimator, as after a restart
            est_node = ros.node("fake_intent_estimator_%d" % attempt)
            pubs["estimate"] = est_node.create_publisher(IntentEstimate, "/intent/estimate", ESTIMATE_QOS)
            assert ros.spin_until(lambda: pubs["estimate"].get_subscription_count() > 0, 10.0)
        t0 = _drive_until_fresh(ros, pubs, got, 100.0 + 10.0 * attempt, user)
        # kill the estimator: destroy its publisher (and node)
        ros.executor.remove_node(est_node)
        ros.nodes.remove(est_node)
        est_node.destroy_node()
        t_kill = time.monotonic()
        fallback = _first_stale_state(ros, pubs, got, t0, t_kill, user)
        assert fallback is not None, "attempt %d: no fallback within %g s" % (attempt, FALLBACK_WAIT_S)
        tw, m = fallback
        latencies.append(tw - t_kill)
        assert m.alpha == 0.0 and m.mode_name == "off" and m.mode == 0
        assert "deadline" in m.reason or "liveliness" in m.reason
    print("fallback to off %s ms after the estimate publisher was destroyed"
          % " / ".join("%.0f" % (1e3 * x) for x in latencies))
    assert node.stale_events >= ATTEMPTS


def test_a_silent_estimate_publisher_misses_the_deadline_and_falls_back_to_off(ros):
    node, est_node, pubs, got = _setup(ros, "blend", [("estimate_timeout_s", 100.0)])
    user = np.array([-0.01, 0.265, 0.14])
    latencies = []
    for attempt in range(ATTEMPTS):
        t0 = _drive_until_fresh(ros, pubs, got, 100.0 + 10.0 * attempt, user)
        t_stop = time.monotonic()          # the publisher stays alive but publishes nothing more
        late = _first_stale_state(ros, pubs, got, t0, t_stop, user)
        assert late, "attempt %d: no fallback within %g s" % (attempt, FALLBACK_WAIT_S)
        tw, m = late
        latencies.append(tw - t_stop)
        # the deadline event; on a loaded machine the silent publisher's automatic liveliness
        # (100 ms lease) can lapse first, the other QoS event (the stamp timeout is 100 s)
        assert m.alpha == 0.0 and m.mode_name == "off" and ("deadline" in m.reason or "liveliness" in m.reason)
    print("deadline fallback %s ms after the last estimate" % " / ".join("%.0f" % (1e3 * x) for x in latencies))


def _yaml_params():
    import os
    import yaml

    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "config", "arbitration.yaml")
    with open(path) as f:
        return yaml.safe_load(f)["/**"]["ros__parameters"]


def test_every_core_parameter_is_declared_with_the_yaml_value(ros):
    """Each ArbitrationParams field is a node parameter (with a description), and config/arbitration.yaml
    sets each of them (no field left to a code default, no YAML key the node does not know)."""
    from dataclasses import fields
    from rclpy.parameter import Parameter
    from gaze_intent_core.arbitration.core import ArbitrationParams
    from gaze_intent_nodes.nodes.arbitration import ArbitrationNode

    names = {f.name for f in fields(ArbitrationParams)}
    yml = _yaml_params()
    assert set(yml) - {"use_sim_time", "mode"} == names
    # the YAML's values, as the params file gives them to the node, reach the core
    overrides = [Parameter(k, value=v) for k, v in yml.items() if k != "use_sim_time"]
    node = ros.add(ArbitrationNode(context=ros.context, parameter_overrides=overrides))
    for name in names:
        assert node.has_parameter(name), name
        desc = node.describe_parameter(name)
        assert desc.description and desc.read_only, name
        got = getattr(node.core.params, name)
        want = tuple(yml[name]) if isinstance(got, tuple) else yml[name]
        assert got == pytest.approx(want), name
    assert node.core.params == ArbitrationParams.from_dict({k: v for k, v in yml.items()
                                                            if k not in ("use_sim_time", "mode")})


@pytest.mark.parametrize("bad, match", [
    (dict(mode="telepathy"), "'mode'"),
    (dict(alpha_max=1.0), "'alpha_max'"),
    (dict(confidence_threshold=-0.1), "'confidence_threshold'"),
    (dict(pick_far_m=-0.1), "'pick_far_m'"),
    (dict(place_near_m=-0.01), "'place_near_m'"),
    (dict(stable_s=-1.0), "'stable_s'"),
    (dict(max_speed=0.0), "'max_speed'"),
    (dict(disagree_cos=1.5), "'disagree_cos'"),
    (dict(workspace_min=[0.0, 0.0]), "'workspace_min'"),
    (dict(pick_near_m=0.2, pick_far_m=0.1), "pick_near_m < pick_far_m"),
    (dict(place_near_m=0.4), "place_near_m < place_far_m"),
    (dict(confidence_threshold=0.9, confidence_full=0.8), "confidence_threshold < confidence_full"),
    (dict(workspace_min=[0.0, 0.0, 1.0]), "workspace_min"),
    (dict(pick_near_m=1), "pick_near_m"),          # an integer for a float parameter
    (dict(pick_hand_sd_m=-0.04), "'pick_hand_sd_m'"),
    (dict(pick_hand_speed_m_s=0.0), "'pick_hand_speed_m_s'"),
    (dict(pick_free_m=-0.1), "'pick_free_m'"),
    (dict(pick_centre_height_m=-0.02), "'pick_centre_height_m'"),
    (dict(autopilot_speed_m_s=0.0), "'autopilot_speed_m_s'"),
    (dict(autopilot_agree_cos=2.0), "'autopilot_agree_cos'"),
])
def test_bad_parameters_are_refused_at_start_naming_the_parameter(ros, bad, match):
    from rclpy.parameter import Parameter
    from gaze_intent_nodes.nodes.arbitration import ArbitrationNode
    from gaze_intent_nodes.params import ParameterError

    with pytest.raises(ParameterError, match=match):
        ArbitrationNode(context=ros.context, parameter_overrides=[Parameter(k, value=v) for k, v in bad.items()])


def test_a_deadline_event_handled_behind_fresher_estimates_does_not_make_them_stale(ros):
    """A node catching up on a backlog (a late-joined estimator, a loaded machine): the estimate stream paused
    long enough for the DDS deadline to pass, then estimates and poses queued before the executor ran again.
    The executor serves one message per subscription per wake-up and the QoS events after the subscriptions,
    so the deadline event came between fresh estimates and made the next poses stale although newer estimates
    were queued. Every command after the pause must see them: none stale.

    Judged on a burst whose five commands all came within the 50 ms deadline of its last estimate: a machine
    that stalls the executor longer makes the stream miss its deadline for real, and staleness is then right.
    A stalled burst is tried again (up to ATTEMPTS_BURST); the test skips, naming the delays, if none was
    judged."""
    import time

    node, _, pubs, got = _setup(ros, "blend", [("estimate_timeout_s", 100.0)])
    user = np.array([-0.01, 0.265, 0.14])
    t0, delays = 100.0, []
    for _attempt in range(ATTEMPTS_BURST):
        t0 = _drive_until_fresh(ros, pubs, got, t0, user)     # a stream the node keeps up with
        # the pause: no estimate for 0.5 s (ten deadlines) and the executor not spinning, as in a stall
        time.sleep(0.5)
        start = len(got["state"])
        for k in range(5):                      # then a few, queued before the node runs again
            t = t0 + 0.3 + 0.01 * k
            pubs["estimate"].publish(_estimate_msg(t, "pick_1"))
            pubs["pose"].publish(_pose(t, user))
        t_last = time.monotonic()
        assert ros.spin_until(lambda: len(got["state"]) >= start + 5, 10.0)
        delays.append(got["state"][start + 4][0] - t_last)
        t0 += 1.0
        if delays[-1] < 0.05:
            stale = [m.reason for _, m in got["state"][start:start + 5] if m.estimate_stale]
            assert not stale, "%d of 5 commands after the pause stale: %s" % (len(stale), stale[:3])
            return
    pytest.skip("every burst's commands came later than the deadline (%s ms): not judged"
                % ", ".join("%.0f" % (1e3 * d) for d in delays))
