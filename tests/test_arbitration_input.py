"""Bad input to the arbitration (issue 14, "Arbitration"): estimates whose probabilities overflow a sum, are
not finite, negative or of the wrong length still give a command (assisted, or off with the reason in the
state); the speed limit holds on the node's clock whatever the pose stamps say. Core, then the node."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from gaze_intent_core.arbitration.core import ArbitrationParams, Arbitrator, EstimateInfo
from test_arbitration import NAMES, Q, grasp_point, lined_up_scene

USER = grasp_point(1) + np.array([0.0, 0.015, 0.0])


def _arb(mode="blend", **kw):
    arb = Arbitrator(mode, ArbitrationParams(**kw))
    arb.set_scene(lined_up_scene())
    arb.set_grasp(False)
    return arb


def _good(t):
    return EstimateInfo(t=t, intent_names=NAMES, probabilities=np.array([0.02, 0.9, 0.02, 0.02, 0.02, 0.02]),
                        winner=1)


def _commands(arb, probs, names=NAMES, n=82, t0=0.0, winner=1):
    out = []
    for k in range(n):
        t = t0 + k / 90.0
        arb.set_estimate(EstimateInfo(t=t, intent_names=list(names), probabilities=np.asarray(probs, float),
                                      winner=winner))
        out.append(arb.step(t, USER, Q))
    return out


@pytest.mark.parametrize("probs, usable", [
    ([1e308] * 6, True), ([1e308, 1e308, 1e308, 0, 0, 0], True), ([1e-320, 1e308, 0, 0, 0, 0], True),
    ([0.0] * 6, True), ([math.inf] * 6, False), ([0.9, math.inf, 0, 0, 0, 0], False),
    ([math.nan] * 6, False), ([-0.5, 0.9, 0, 0, 0, 0], False), ([0.9] * 5, False), ([0.9] * 7, False), ([], False)])
def test_every_estimate_gives_a_command(probs, usable):
    """The issue's probe: probabilities of [1e308] x 3 or inf overflowed the sum and math.log failed, and 1
    command of 82 went out. Now 82 of 82: assisted for a finite, non-negative estimate of any scale, off with
    the reason in the state for one the arbitration cannot use."""
    arb = _arb(pick_hand_sd_m=0.04)              # the hand fusion takes logs of the renormalised probabilities
    out = _commands(arb, probs)
    assert len(out) == 82 and all(np.all(np.isfinite(r.position)) for r in out)
    if usable:
        assert not any(r.estimate_stale for r in out)
        if max(probs) > 0:
            assert out[-1].alpha > 0.3 and out[-1].assisted_goal in ("pick_0", "pick_1")
    else:
        assert all(r.mode == "off" and r.alpha == 0.0 and r.estimate_stale for r in out)
        assert all("unusable" in r.reason and "fallback to off" in r.reason for r in out)
        assert "must be finite and >= 0" in out[0].reason or "probabilities for 6 intents" in out[0].reason
    # a usable estimate afterwards: assistance comes back
    back = [arb.step(1.0 + k / 90.0, USER, Q) for k in range(60) if arb.set_estimate(_good(1.0 + k / 90.0)) or 1]
    assert not back[-1].estimate_stale and back[-1].alpha > 0.3


def test_an_estimate_of_refused_input_turns_assistance_off_and_says_why():
    arb = _arb()
    assert _commands(arb, _good(0).probabilities, n=90)[-1].alpha > 0.3
    e = _good(1.0)
    e.input_error = "input_status 2, out_of_range"
    assert arb.set_estimate(e) == "the estimator refused its input (input_status 2, out_of_range)"
    r = arb.step(1.0, USER, Q)
    assert r.mode == "off" and r.alpha == 0.0 and r.estimate_stale and "out_of_range" in r.reason


FLOATS = st.floats(allow_nan=True, allow_infinity=True)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.lists(FLOATS, max_size=8), st.integers(-2, 9), st.booleans()), min_size=1,
                max_size=25),
       st.sampled_from(["blend", "expected"]), st.sampled_from([0.0, 0.04]))
def test_any_probabilities_the_message_can_carry_give_a_command(estimates, mode, hand_sd):
    """Arbitrary float64 arrays (nan, inf, huge, negative, any length) and winners: every step commands a finite
    pose inside the workspace, and a usable estimate afterwards gives assistance again."""
    arb = _arb(mode, pick_hand_sd_m=hand_sd)
    p = arb.params
    for k, (probs, winner, grasp) in enumerate(estimates):
        t = k / 90.0
        arb.set_grasp(grasp)
        names = NAMES[:len(probs)] if len(probs) <= 6 else NAMES + ["other_%d" % j for j in range(len(probs) - 6)]
        arb.set_estimate(EstimateInfo(t=t, intent_names=names, probabilities=np.array(probs, float), winner=winner))
        r = arb.step(t, USER, Q)
        assert np.all(np.isfinite(r.position)) and np.all(np.isfinite(r.orientation))
        assert np.all(r.position >= np.array(p.workspace_min) - 1e-12)
        assert np.all(r.position <= np.array(p.workspace_max) + 1e-12)
        assert 0.0 <= r.alpha < 1.0 and r.reason
        assert r.mode in ("off", mode) and (r.mode == "off") == r.estimate_stale
    arb.set_grasp(False)
    t = len(estimates) / 90.0
    for k in range(60):
        arb.set_estimate(_good(t + k / 90.0))
        r = arb.step(t + 1.0 + k / 90.0 - 1.0, USER, Q)
    assert not r.estimate_stale and r.alpha > 0.0


def test_the_speed_limit_holds_when_a_pose_is_not_newer_than_the_last():
    """The issue's probe: a pose whose stamp was not newer than the last skipped the speed limit, a 0.48 m jump
    in one command. On the node's clock (`now`) the jump is limited to max_speed x the clock's elapsed time;
    without a clock, a stamp that does not advance holds the command."""
    p = ArbitrationParams()
    jump = USER + np.array([0.48, 0.0, 0.0])
    for now in (True, False):
        arb = _arb()
        for k in range(90):
            arb.set_estimate(_good(k / 90.0))
            r = arb.step(k / 90.0, USER, Q, now=100.0 + k / 90.0 if now else None)
        prev = r.position
        # the same stamp again (and an older one), the hand 0.48 m away; the clock moved on by 11 ms
        for stamp in (89 / 90.0, 80 / 90.0):
            r = arb.step(stamp, jump, Q, now=100.0 + 90 / 90.0 if now else None)
            limit = p.max_speed * (1 / 90.0) if now else 0.0
            assert np.linalg.norm(r.position - prev) <= limit + 1e-12 and r.clamped
            prev = r.position
            if now:
                break
        # a stamp far ahead: the clock still bounds the step
        if now:
            r2 = arb.step(1000.0, jump, Q, now=100.0 + 91 / 90.0)
            assert np.linalg.norm(r2.position - prev) <= p.max_speed / 90.0 + 1e-12


# -- the node --------------------------------------------------------------------

def _setup(ros, extra=()):
    from test_arbitration_node import _setup as setup

    return setup(ros, "blend", list(extra))


def _estimate_msg(stamp, probs, names=NAMES):
    from gaze_intent_msgs.msg import IntentEstimate
    from test_arbitration_node import _header

    m = IntentEstimate(check_fields=False)
    m.header, m.intent_names, m.probabilities = _header(stamp), list(names), [float(x) for x in probs]
    m.log_likelihoods = [0.0] * len(names)
    m.winner, m.winner_name, m.confident, m.confidence = 1, names[1] if len(names) > 1 else "", True, 0.9
    return m


@pytest.mark.parametrize("probs", [[1e308] * 3 + [0.0] * 3, [math.inf] * 6, [math.nan] * 6, [-1.0] * 6, [0.5] * 5])
def test_node_commands_for_every_pose_whatever_the_estimate(ros, probs):
    """The node's side of the probe: 82 poses with such estimates, 82 commands (with config/arbitration.yaml's
    hand fusion, whose log of a NaN probability stopped the commands)."""
    from test_arbitration_node import _pose

    node, _, pubs, got = _setup(ros, [("pick_hand_sd_m", 0.04)])
    n0 = len(got["cmd"])
    for k in range(82):
        t = 100.0 + k / 90.0
        pubs["estimate"].publish(_estimate_msg(t, probs))
        pubs["pose"].publish(_pose(t, USER))
        ros.spin_for(0.005)
    assert ros.spin_until(lambda: len(got["cmd"]) >= n0 + 82, 10.0), "%d commands of 82" % (len(got["cmd"]) - n0)
    states = [m for _, m in got["state"]][-82:]
    usable = all(math.isfinite(x) and x >= 0 for x in probs) and len(probs) == 6
    if not usable:
        assert all(s.mode_name == "off" and s.estimate_stale and "unusable" in s.reason for s in states[1:])
        assert sum(node.diag.counts.values()) >= 82


def test_node_limits_the_speed_on_its_clock_whatever_the_stamps(ros):
    """The probe through the node: a pose with the stamp of the last one, the hand 0.48 m away. The command
    moves at most max_speed x the time that passed on the node's clock (here the wall clock; bounded by the
    test's own measurement of it), not 0.48 m."""
    import time

    from test_arbitration_node import _pose

    max_speed = 0.05                        # 0.48 m would take 9.6 s: a jump shows whatever the machine's load
    node, _, pubs, got = _setup(ros, [("max_speed", max_speed)])
    for k in range(60):
        t = 100.0 + k / 90.0
        pubs["estimate"].publish(_estimate_msg(t, [0.02, 0.9, 0.02, 0.02, 0.02, 0.02]))
        pubs["pose"].publish(_pose(t, USER))
        ros.spin_for(0.005)
    assert ros.spin_until(lambda: len(got["cmd"]) >= 60, 10.0)
    before = got["cmd"][-1].pose.position
    w0 = time.monotonic()
    pubs["pose"].publish(_pose(100.0 + 59 / 90.0, USER + np.array([0.48, 0.0, 0.0])))
    assert ros.spin_until(lambda: len(got["cmd"]) >= 61 and len(got["state"]) >= 61, 10.0)
    elapsed = time.monotonic() - w0 + 0.1          # + the time since the last command, generously
    after = got["cmd"][-1].pose.position
    step = math.dist((before.x, before.y, before.z), (after.x, after.y, after.z))
    assert step <= max_speed * elapsed + 1e-9, "the command jumped %.3f m" % step
    assert got["state"][-1][1].clamped
