"""Mode autopilot: takes over only when confident and agreeing, drives at its speed, hands back on a
deliberate opposite motion or a change of the estimate within one control period; the grasp stays
the user's; the clamps hold in every mode."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gaze_intent_core.arbitration.core import MODES, ArbitrationParams, Arbitrator
from test_arbitration import NAMES, Q, estimate, grasp_point, lined_up_scene

DT = 1 / 90.0


def make(**kw):
    arb = Arbitrator("autopilot", ArbitrationParams(**kw))
    arb.set_scene(lined_up_scene())
    arb.set_grasp(False)
    return arb


def drive(arb, t0, t1, pos_fn, goal="pick_1", p=0.95):
    """Estimates at 100 Hz, controller poses at 90 Hz; the world follows the command exactly."""
    out, t, te = [], t0, t0
    while t < t1 - 1e-9:
        while te <= t:
            arb.set_estimate(estimate(te, goal, p))
            te += 0.01
        r = arb.step(t, pos_fn(t), Q)
        arb.set_gripper(t, r.position, r.orientation)
        out.append(r)
        t += DT
    return out


def engaged(r):
    return r.mode == "autopilot" and r.alpha == 1.0 and r.reason.startswith("autopilot in control")


HAND = grasp_point(1) + np.array([-0.06, 0.02, 0.10])     # resting over cylinder 1, above and in front


def test_takes_over_when_confident_and_resting_and_drives_to_the_grasp_pose_at_its_speed():
    arb = make()
    p = arb.params
    res = drive(arb, 0.0, 4.0, lambda t: HAND)
    first = next(k for k, r in enumerate(res) if engaged(r))
    assert res[first].t >= p.stable_s and res[first].assisted_goal == "pick_1"
    assert all(not engaged(r) and r.alpha < 1.0 for r in res[:first])
    steps = np.linalg.norm(np.diff([r.position for r in res[first - 1:]], axis=0), axis=1)
    assert steps.max() <= p.autopilot_speed_m_s * DT + 1e-9          # a speed a person can follow
    last = res[-1]
    assert engaged(last) and np.linalg.norm(last.position - grasp_point(1)) < 1e-3     # at the grasp pose
    assert "grasp pose" in last.reason and last.grasp is False                         # the press is the user's


@pytest.mark.parametrize("goal, p, hand_sd, hand_fn", [
    ("pick_1", 0.6, 0.0, lambda t: HAND),        # renormalised 0.79 < autopilot_confidence (gaze only)
    (None, 0.0, 0.04, lambda t: HAND),           # no gaze winner: the slow hand alone is not enough
    ("pick_1", 0.95, 0.04, lambda t: HAND + np.array([0.0, 0.08, 0.0]) * t),    # confident, hand going past
])
def test_no_take_over_unless_confident_and_agreeing(goal, p, hand_sd, hand_fn):
    arb = make(pick_hand_sd_m=hand_sd)
    res = drive(arb, 0.0, 1.0, hand_fn, goal=goal, p=p)
    assert not any(engaged(r) for r in res)
    assert any(0 < r.alpha < 1.0 for r in res)                               # the blend still helps


def test_the_hand_heading_toward_the_goal_agrees():
    arb = make()
    start = HAND + np.array([-0.05, 0.0, 0.0])
    res = drive(arb, 0.0, 1.5, lambda t: start + np.array([0.03, 0.0, 0.0]) * t)    # 3 cm/s toward it
    assert any(engaged(r) for r in res)


def test_hands_back_within_one_period_of_a_deliberate_opposite_motion():
    arb = make()
    p = arb.params
    near = grasp_point(1) + np.array([-0.03, 0.01, 0.06])
    res = drive(arb, 0.0, 2.0, lambda t: near)
    assert engaged(res[-1])
    away = np.array([-0.3, 0.0, 0.0])                                        # pulls back toward the viewer
    hand = lambda t: near + away * (t - 2.0)
    res2 = drive(arb, 2.0, 2.6, hand)
    final = grasp_point(1)
    closest = np.linalg.norm(final - near)
    cross = next(k for k, r in enumerate(res2)
                 if np.linalg.norm(final - r.user.position) > closest + p.autopilot_handback_m)
    assert all(engaged(r) for r in res2[:cross])
    back = res2[cross]                                                       # that very command
    assert not engaged(back) and back.alpha == 0.0
    assert back.reason.startswith("user moves away from pick_1: autopilot handed back")
    assert np.linalg.norm(back.position - res2[cross - 1].position) < 1e-9   # holds, then follows the hand
    for a, b in zip(res2[cross:], res2[cross + 1:cross + 10]):   # the latch holds for latch_release_m
        assert np.allclose(b.position - a.position, b.user.position - a.user.position, atol=1e-9)
        assert b.alpha == 0.0 and not engaged(b)                              # pick_1 refused for a while


def test_hands_back_when_the_estimate_changes():
    arb = make()
    drive(arb, 0.0, 2.0, lambda t: HAND)
    assert arb.autopilot.engaged is not None
    arb.set_estimate(estimate(2.0, "pick_2", 0.95))
    r = arb.step(2.0, HAND, Q)
    assert not engaged(r) and r.reason.startswith("autopilot handed back: the estimate changed to pick_2")
    arb = make()
    drive(arb, 0.0, 2.0, lambda t: HAND)
    arb.set_estimate(estimate(2.0, None))                                    # no winner any more
    r = arb.step(2.0, HAND, Q)
    assert not engaged(r) and r.reason.startswith("autopilot handed back")
    arb = make()
    drive(arb, 0.0, 2.0, lambda t: HAND)
    arb.mark_stale("deadline missed")
    r = arb.step(2.0, HAND, Q)
    assert not engaged(r) and r.estimate_stale and r.mode == "off"


def test_a_press_ends_the_take_over_and_place_goes_above_the_disk_then_down():
    arb = make(autopilot_place=1.0)
    drive(arb, 0.0, 4.0, lambda t: HAND)
    cyl = arb.scene.cylinders[1]
    arb.set_gripper(4.0, grasp_point(1), Q)
    arb.set_grasp(True)                                                      # the user presses
    r = arb.step(4.0, HAND, Q)
    assert not engaged(r) and arb.autopilot.engaged is None and r.grasp
    # carrying over disk 1 (below cylinder 1), the load lifted above the other cylinders
    cyl.position = grasp_point(1) + np.array([0.0, 0.0, -0.04])
    over = np.array([0.02, -0.22, 0.30])
    res = drive(arb, 4.0 + DT, 9.0, lambda t: over, goal="place_1")
    k = next(k for k, r in enumerate(res) if engaged(r))
    assert res[k].assisted_goal == "place_1"
    z = np.array([r.position[2] for r in res[k:]])
    xy = np.array([r.position[:2] for r in res[k:]])
    final = res[-1].assist_position
    assert engaged(res[-1]) and np.linalg.norm(res[-1].position - final) < 1e-3
    above = next(j for j in range(len(xy)) if np.linalg.norm(xy[j] - final[:2]) < 1e-3)
    assert z[above] >= final[2] + arb.params.autopilot_place_above_m - 1e-6   # over the disk first ...
    assert np.all(np.diff(z[above:]) <= 1e-12)                                   # ... then down


def test_pick_above_goes_onto_the_axis_first_then_straight_down():
    """autopilot_pick_above_m > 0: the gripper's horizontal motion only ever heads for the axis (the
    operator judges a pull by it), then it descends on the axis into the grasp pose."""
    arb = make(autopilot_pick_above_m=0.03)
    cyl = arb.scene.cylinders[1]
    res = drive(arb, 0.0, 5.0, lambda t: HAND)
    k = next(k for k, r in enumerate(res) if engaged(r))
    gp = grasp_point(1)
    pos = np.array([r.position for r in res[k - 1:]])
    to_axis = gp[:2] - pos[:-1, :2]
    step = np.diff(pos[:, :2], axis=0)
    moving = np.linalg.norm(step, axis=1) > 1e-9
    cos = np.sum(step * to_axis, axis=1)[moving] / (
        np.linalg.norm(step, axis=1)[moving] * np.linalg.norm(to_axis, axis=1)[moving])
    assert moving.any() and np.all(cos > 0.999)                          # straight at the axis
    on_axis = np.linalg.norm(pos[:, :2] - gp[:2], axis=1) < 1e-3
    first = int(np.argmax(on_axis))
    assert pos[first, 2] >= min(HAND[2], cyl.position[2] + cyl.half_height + 0.03) - 1e-6
    assert np.all(on_axis[first:]) and np.all(np.diff(pos[first:, 2]) <= 1e-12)   # then down
    assert engaged(res[-1]) and np.linalg.norm(res[-1].position - gp) < 1e-3
    assert np.any(on_axis & (pos[:, 2] > gp[2] + 0.05))
    # via the pre-grasp point the approach comes in diagonally: on the axis only at the grasp pose
    arb = make(autopilot_pick_above_m=0.0)
    res = drive(arb, 0.0, 5.0, lambda t: HAND)
    pos = np.array([r.position for r in res if engaged(r)])
    on_axis = np.linalg.norm(pos[:, :2] - gp[:2], axis=1) < 1e-3
    assert not np.any(on_axis & (pos[:, 2] > gp[2] + 0.01))


def test_autopilot_place_off_leaves_the_place_to_the_blend():
    """autopilot_place = 0: while carrying the robot never takes over; the blend's place help pulls
    the load over the disk (alpha < 1)."""
    arb = make(autopilot_place=0.0)
    drive(arb, 0.0, 4.0, lambda t: HAND)
    cyl = arb.scene.cylinders[1]
    arb.set_gripper(4.0, grasp_point(1), Q)
    arb.set_grasp(True)
    arb.step(4.0, HAND, Q)
    cyl.position = grasp_point(1) + np.array([0.0, 0.0, -0.04])
    over = np.array([0.02, -0.22, 0.30])
    res = drive(arb, 4.0 + DT, 9.0, lambda t: over, goal="place_1")
    assert not any(engaged(r) for r in res)
    assert any(0 < r.alpha < 1.0 and r.assisted_goal == "place_1" for r in res)


@settings(max_examples=12, deadline=None)
@given(mode=st.sampled_from(MODES), seed=st.integers(0, 2 ** 31 - 1))
def test_workspace_and_speed_clamps_hold_in_every_mode(mode, seed):
    """Random hand paths (jumps, far outside the workspace), estimates and presses: every command lies in
    the workspace box and moves at most max_speed x the elapsed time (off passes the user through)."""
    rng = np.random.default_rng(seed)
    arb = Arbitrator(mode, ArbitrationParams())
    arb.set_scene(lined_up_scene())
    p = arb.params
    lo, hi = np.array(p.workspace_min), np.array(p.workspace_max)
    hand, prev, t = grasp_point(int(rng.integers(3))) + rng.normal(0, 0.05, 3), None, 0.0
    for k in range(300):
        if rng.random() < 0.02:
            hand = rng.uniform(lo - 0.5, hi + 0.5)                          # a jump, maybe outside
        hand = hand + rng.normal(0, 0.004, 3)
        if rng.random() < 0.01:
            arb.set_grasp(not arb._grasp)
        if k % 3 == 0:
            goal = NAMES[int(rng.integers(len(NAMES)))] if rng.random() < 0.9 else None
            arb.set_estimate(estimate(t, goal, float(rng.uniform(0.3, 1.0))))
        r = arb.step(t, hand, Q)
        arb.set_gripper(t, r.position, Q)
        if mode == "off":
            assert np.array_equal(r.position, hand)
        else:
            assert np.all(r.position >= lo - 1e-12) and np.all(r.position <= hi + 1e-12)
            if prev is not None:
                assert np.linalg.norm(r.position - prev) <= p.max_speed * DT + 1e-9
        prev = r.position
        t += DT


def test_the_node_knows_every_mode():
    from gaze_intent_nodes.messages.arbitration import MODE_IDS
    from gaze_intent_nodes.nodes.arbitration import param_specs

    from gaze_intent_core.arbitration.learned import LEARNED

    assert set(MODE_IDS) == set(MODES) | {LEARNED} and len(set(MODE_IDS.values())) == len(MODE_IDS)
    mode = next(s for s in param_specs() if s.name == "mode")
    assert "autopilot" in mode.description
