"""Arbitration core: α in off / blend / expected, disagreement, stale estimates, safety clamps."""
import math

import numpy as np
import pytest

from gaze_intent_core.arbitration.core import (ArbitrationParams, Arbitrator, Cylinder, Disk, EstimateInfo, Load,
                                                SceneInfo, arbitration_alpha)

Q = np.array([0.0, 0.0, 0.0, 1.0])
NAMES = ["pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"]


def lined_up_scene(task_shown=True):
    cyl = [Cylinder(i, np.array([x, 0.25, 0.10]), Q.copy(), 0.05, 0.10) for i, x in enumerate((0.3, 0.0, -0.3))]
    disks = [Disk(j, np.array([x, -0.25, 0.001]), 0.001) for j, x in enumerate((0.3, 0.0, -0.3))]
    return SceneInfo(task_shown=task_shown, viewer_position=np.array([-1.1, 0.0, 0.75]), cylinders=cyl, disks=disks)


def estimate(t, goal, p=0.9):
    probs = np.full(len(NAMES), (1 - p) / (len(NAMES) - 1))
    k = NAMES.index(goal) if goal else -1
    if k >= 0:
        probs[k] = p
    return EstimateInfo(t=t, intent_names=NAMES, probabilities=probs, winner=k)


def grasp_point(i):
    return np.array([(0.3, 0.0, -0.3)[i], 0.25, 0.14])


def run(arb, t0, t1, pos_fn, goal="pick_1", p=0.9, rate=90.0, estimate_until=None):
    """Drive the arbitrator: estimates at 100 Hz (until estimate_until), user poses at `rate`."""
    out, t, te = [], t0, t0
    while t < t1:
        while te <= t and (estimate_until is None or te <= estimate_until):
            arb.set_estimate(estimate(te, goal, p))
            te += 0.01
        out.append(arb.step(t, pos_fn(t), Q))
        t += 1.0 / rate
    return out


# the plain rules: velocity disagreement, gaze-only goals, the sliding pre-grasp pose (the tests of
# the pick's final-alignment options switch each on; the shipped defaults have them on)
PLAIN = dict(pick_free_m=0.0, pick_hand_sd_m=0.0, pick_centre_height_m=0.0)


def make(mode, **kw):
    arb = Arbitrator(mode, ArbitrationParams(**dict(PLAIN, **kw)))
    arb.set_scene(lined_up_scene())
    arb.set_grasp(False)
    return arb


def test_alpha_function_zero_below_threshold_bounded_below_one():
    p = ArbitrationParams()
    assert arbitration_alpha(p.confidence_threshold, p) == 0.0
    assert arbitration_alpha(0.0, p) == 0.0
    assert arbitration_alpha(1.0, p) == pytest.approx(p.alpha_max)
    assert 0 < arbitration_alpha(0.5 * (p.confidence_threshold + p.confidence_full), p) < p.alpha_max
    assert p.alpha_max < 1.0
    with pytest.raises(ValueError, match="alpha_max"):
        ArbitrationParams(alpha_max=1.0)


def test_off_passes_the_user_command_through_with_alpha_zero():
    arb = make("off")
    near = grasp_point(1) + np.array([-0.03, 0.02, 0.0])
    for r in run(arb, 0.0, 1.0, lambda t: near):
        assert r.alpha == 0.0 and r.mode == "off" and r.assisted_goal == ""
        assert np.array_equal(r.position, near) and np.array_equal(r.orientation, Q)


@pytest.mark.parametrize("mode", ["blend", "expected"])
def test_blend_pulls_toward_the_goal_bounded(mode):
    arb = make(mode)
    g = grasp_point(1)
    user = g + np.array([-0.01, 0.015, 0.0])      # near the grasp point, hand at rest
    res = run(arb, 0.0, 1.5, lambda t: user, goal="pick_1", p=0.95)
    alphas = np.array([r.alpha for r in res])
    assert alphas.max() <= ArbitrationParams().pick_alpha_max + 1e-12       # toward a pick goal
    assert alphas[-1] > 0.3                         # assistance on
    last = res[-1]
    assert last.assisted_goal == "pick_1" and last.mode == mode
    # the command is the blend (1 - a) user + a assist, and closer to the grasp point than the user
    assert np.linalg.norm(last.position - g) < np.linalg.norm(user - g)
    expect = (1 - last.alpha) * user + last.alpha * last.assist_position
    assert np.allclose(last.position, expect, atol=1e-9)
    assert not last.estimate_stale


def test_blend_ramps_alpha_at_the_rise_rate_and_not_far_from_the_goal():
    arb = make("blend")
    far = grasp_point(1) + np.array([-0.5, 0.0, 0.1])
    assert all(r.alpha == 0.0 for r in run(arb, 0.0, 0.5, lambda t: far))   # beyond far_m: none
    arb = make("blend")
    res = run(arb, 0.0, 0.2, lambda t: grasp_point(1) + 0.01)
    da = np.diff([r.alpha for r in res])
    assert da.max() <= ArbitrationParams().alpha_rise_per_s / 90.0 + 1e-9


def test_alpha_falls_to_zero_on_disagreement():
    """The velocity rule: the hand moving away from the goal."""
    arb = make("blend")
    g = grasp_point(1)
    start = g + np.array([-0.02, 0.0, 0.0])
    res = run(arb, 0.0, 1.0, lambda t: start, goal="pick_1", p=0.95)
    assert res[-1].alpha > 0.3
    # the hand now moves away from the goal at 0.3 m/s (toward the operator)
    away = lambda t: start + np.array([-0.3, 0.0, 0.1]) * (t - 1.0)
    res = run(arb, 1.0, 1.5, away, goal="pick_1", p=0.95)
    t_zero = next(r.t for r in res if r.alpha == 0.0)
    assert t_zero - 1.0 < 0.15        # quickly
    assert all(r.alpha == 0.0 for r in res if r.t > t_zero)
    assert "moves away" in res[-1].reason


def test_small_corrections_of_the_final_alignment_are_not_disagreement():
    g = grasp_point(1)
    start = g + np.array([-0.02, 0.01, 0.0])
    wiggle = lambda t: start + np.array([-0.04, 0.0, 0.0]) * math.sin(math.pi * min(1.0, (t - 1.0) / 0.4))
    arb = make("blend", pick_free_m=0.12)          # within the free zone nothing is judged
    run(arb, 0.0, 1.0, lambda t: start, goal="pick_1", p=0.95)
    res = run(arb, 1.0, 1.6, wiggle, goal="pick_1", p=0.95)
    assert all(r.alpha > 0.3 for r in res)
    arb = make("blend")        # the velocity rule withdraws as the hand backs off
    run(arb, 0.0, 1.0, lambda t: start, goal="pick_1", p=0.95)
    assert any("moves away" in r.reason for r in run(arb, 1.0, 1.6, wiggle, goal="pick_1", p=0.95))


def test_alpha_falls_when_the_estimate_turns_to_none_and_on_a_stale_estimate():
    arb = make("blend")
    user = grasp_point(1) + np.array([0.0, 0.015, 0.0])
    assert run(arb, 0.0, 1.0, lambda t: user)[-1].alpha > 0.3
    res = run(arb, 1.0, 1.2, lambda t: user, goal="")         # winner none
    assert res[-1].alpha == 0.0 and "no winner" in res[-1].reason
    # stale by stamp: no estimate after t = 2.0
    arb = make("blend")
    res = run(arb, 0.0, 2.3, lambda t: user, estimate_until=2.0)
    late = [r for r in res if r.t > 2.0 + ArbitrationParams().estimate_timeout_s + 1e-6]
    assert late and all(r.alpha == 0.0 and r.estimate_stale and r.mode == "off" for r in late)
    assert "stale" in late[0].reason
    # stale by the node's QoS event: at once
    arb = make("blend")
    assert run(arb, 0.0, 1.0, lambda t: user)[-1].alpha > 0.3
    arb.mark_stale("deadline missed")
    r = arb.step(1.0, user, Q)
    assert r.alpha == 0.0 and r.estimate_stale and r.mode == "off" and "deadline" in r.reason
    arb.set_estimate(estimate(1.01, "pick_1"))              # a new estimate: fresh again
    assert not arb.step(1.02, user, Q).estimate_stale


def test_goals_follow_the_grasp_state_and_the_button_stays_the_users():
    arb = make("blend")
    user = grasp_point(1) + 0.01
    res = run(arb, 0.0, 1.0, lambda t: user, goal="place_1")   # trigger released: place goals are not allowed
    assert all(r.alpha == 0.0 for r in res)
    assert all(r.grasp is False for r in res)
    arb.set_grasp(True)
    r = arb.step(1.0, user, Q)
    assert r.grasp is True


def test_command_stays_in_the_workspace_and_under_the_speed_limit():
    p = ArbitrationParams(max_speed=1.0)
    arb = Arbitrator("blend", p)
    arb.set_scene(lined_up_scene())
    rng = np.random.default_rng(3)
    t, prev = 0.0, None
    for k in range(900):
        # a wild user: jumps across (and out of) the workspace, estimates flipping between goals
        user = rng.uniform([-1.0, -1.0, -0.2], [1.0, 1.0, 1.0]) if k % 7 == 0 else grasp_point(k % 3) + 0.01
        arb.set_estimate(estimate(t, NAMES[(k // 30) % 3], 0.95))
        r = arb.step(t, user, Q)
        assert np.all(r.position >= np.array(p.workspace_min) - 1e-12)
        assert np.all(r.position <= np.array(p.workspace_max) + 1e-12)
        if prev is not None:
            assert np.linalg.norm(r.position - prev) <= p.max_speed / 90.0 + 1e-9
        assert 0.0 <= r.alpha <= max(p.alpha_max, p.pick_alpha_max)
        prev = r.position
        t += 1.0 / 90.0


def test_expected_mode_blends_toward_the_probability_weighted_goal():
    arb = make("expected", pick_max_offset_m=1.0, pick_far_m=0.2)   # the hand 15 cm from both axes
    probs = np.array([0.0, 0.6, 0.4, 0.0, 0.0, 0.0])
    user = 0.5 * (grasp_point(1) + grasp_point(2))
    t = 0.0
    for _ in range(120):
        arb.set_estimate(EstimateInfo(t, NAMES, probs, 1))
        r = arb.step(t, user, Q)
        t += 1 / 90
    # the assist target is the probability-weighted mean of the two goals' poses
    assert r.assisted_goal == "pick_1" and r.alpha > 0
    g1, g2 = (arb.geometry.goal_pose(g, user, False, -1, None)[0] for g in ("pick_1", "pick_2"))
    assert np.allclose(r.assist_position, 0.6 * g1 + 0.4 * g2)


def test_alpha_waits_for_a_stable_estimate():
    p = ArbitrationParams()
    assert p.stable_s > 0
    arb = make("blend")
    user = grasp_point(1) + np.array([0.0, 0.015, 0.0])
    res = run(arb, 0.0, 1.0, lambda t: user)
    assert all(r.alpha == 0.0 and "not yet stable" in r.reason for r in res if r.t < p.stable_s - 0.02)
    assert res[-1].alpha > 0.3
    # the estimate flips to another goal and back: each new leader waits again
    res = run(arb, 1.0, 1.1, lambda t: user, goal="pick_0")
    assert res[-1].alpha == 0.0
    res = run(arb, 1.1, 1.1 + p.stable_s - 0.03, lambda t: user, goal="pick_1")
    assert all(r.alpha == 0.0 for r in res)
    assert run(arb, 1.1 + p.stable_s - 0.03, 2.5, lambda t: user, goal="pick_1")[-1].alpha > 0.3


def test_pick_assistance_only_in_the_final_alignment():
    p = ArbitrationParams()
    g = grasp_point(1)
    # 3 cm above the cylinder top but beside it by more than pick_far_m: nothing, however confident
    beside = g + np.array([-(p.pick_far_m + 0.01), 0.0, 0.13])
    assert all(r.alpha == 0.0 for r in run(make("blend"), 0.0, 1.5, lambda t: beside, p=0.99))
    # over the cylinder (within pick_near_m of its axis): full assistance, offset capped
    over = g + np.array([-0.02, 0.02, 0.08])
    last = run(make("blend"), 0.0, 1.5, lambda t: over, p=0.99)[-1]
    assert last.alpha == pytest.approx(p.pick_alpha_max)
    assert np.linalg.norm(last.position - over) <= p.pick_max_offset_m + 1e-9
    assert np.linalg.norm((last.position - g)[:2]) < np.linalg.norm((over - g)[:2])


def test_place_assistance_is_horizontal_and_leaves_the_height_to_the_user():
    p = ArbitrationParams()
    arb = make("blend")
    arb.set_grasp(True)
    disk = np.array([0.0, -0.25, 0.001])
    user = disk + np.array([0.06, 0.04, 0.25])
    res = run(arb, 0.0, 1.5, lambda t: user, goal="place_1", p=0.95)
    last = res[-1]
    assert last.alpha > 0.3 and last.assisted_goal == "place_1"
    assert last.position[2] == pytest.approx(user[2])
    assert np.linalg.norm((last.position - disk)[:2]) < np.linalg.norm((user - disk)[:2]) - 0.02
    # far from the disk (beyond place_far_m horizontally): no assistance
    arb = make("blend")
    arb.set_grasp(True)
    far = disk + np.array([p.place_far_m + 0.02, 0.0, 0.2])
    assert all(r.alpha == 0.0 for r in run(arb, 0.0, 1.0, lambda t: far, goal="place_1", p=0.95))


def test_place_assistance_never_carries_the_load_into_another_cylinder():
    p = ArbitrationParams()
    sc = lined_up_scene()
    sc.disks[1] = Disk(1, np.array([0.0, 0.38, 0.001]), 0.001)     # beyond cylinder 1 as seen from the hand
    held = sc.cylinders[2]
    arb = Arbitrator("blend", p)
    arb.set_scene(sc)
    arb.set_grasp(True)
    arb.set_gripper(0.0, held.position + np.array([0.0, 0.0, 0.04]), Q)   # holding cylinder 2
    low = np.array([0.0, 0.11, 0.20])          # the load's bottom is below cylinder 1's top, just beside it
    res = run(arb, 0.0, 1.5, lambda t: low, goal="place_1", p=0.95)
    assert arb._held_index == 2
    assert res[-1].alpha > 0 and res[-1].assisted_goal == "place_1"
    load = Load(arb.scene, arb._held_index, arb._held_offset, arb.params.obstacle_clearance_m)
    assert all(load.clear_at(r.position) for r in res)
    shift_low = res[-1].position[1] - low[1]
    # high enough above cylinder 1 the same pull is not shrunk
    arb = Arbitrator("blend", p)
    arb.set_scene(sc)
    arb.set_grasp(True)
    arb.set_gripper(0.0, held.position + np.array([0.0, 0.0, 0.04]), Q)
    high = low + np.array([0.0, 0.0, 0.2])
    res = run(arb, 0.0, 1.5, lambda t: high, goal="place_1", p=0.95)
    assert res[-1].position[1] - high[1] > shift_low + 0.005


def test_no_assistance_without_a_task_on_the_screen_and_bad_input():
    arb = make("blend")
    arb.set_scene(lined_up_scene(task_shown=False))
    assert all(r.alpha == 0.0 for r in run(arb, 0.0, 1.0, lambda t: grasp_point(1) + 0.01))
    with pytest.raises(ValueError, match="not finite"):
        arb.step(2.0, [np.nan, 0, 0], Q)
    with pytest.raises(ValueError, match="unknown"):
        Arbitrator("autonomous")


def _carrying(p, held=2):
    """An arbitrator in blend mode holding cylinder `held` (its centre 4 cm below the TCP)."""
    arb = Arbitrator("blend", p)
    arb.set_scene(lined_up_scene())
    arb.set_grasp(True)
    arb.set_gripper(0.0, arb.scene.cylinders[held].position + np.array([0.0, 0.0, 0.04]), Q)
    return arb


def _place_tcp(disk_xy):
    """The TCP that puts the held cylinder (centre 4 cm below the TCP) over the disk, as core._place_pose does."""
    return np.array([disk_xy[0], disk_xy[1], 0.0])


def test_place_alpha_max_and_offset_cap_over_the_disk():
    p = ArbitrationParams(place_alpha_max=0.85, place_max_offset_m=0.15, place_near_m=0.10, place_far_m=0.30)
    arb = _carrying(p)
    disk = np.array([0.0, -0.25])
    user = np.array([0.08, -0.25, 0.12])               # 8 cm short of the disk in depth, load above the table
    res = run(arb, 0.0, 1.5, lambda t: user, goal="place_1", p=0.95)
    last = res[-1]
    assert last.alpha == pytest.approx(0.85) and last.assisted_goal == "place_1"
    assert max(r.alpha for r in res) <= 0.85 + 1e-12
    # horizontal blend toward the place pose, the height stays the user's
    assert last.position[2] == pytest.approx(user[2])
    assert np.linalg.norm(last.position[:2] - disk) == pytest.approx(0.15 * 0.08, abs=2e-3)
    # the cap binds for a larger error
    arb = _carrying(p)
    user2 = np.array([0.29, -0.25, 0.12])              # 29 cm off: proximity small, still capped
    last = run(arb, 0.0, 1.5, lambda t: user2, goal="place_1", p=0.95)[-1]
    assert np.linalg.norm((last.position - user2)[:2]) <= 0.15 + 1e-9


def test_place_offset_changes_at_a_bounded_speed_when_alpha_falls():
    p = ArbitrationParams(place_alpha_max=0.85, place_max_offset_m=0.15, place_offset_speed_m_s=0.4)
    arb = _carrying(p)
    user = np.array([0.12, -0.25, 0.12])
    res = run(arb, 0.0, 1.5, lambda t: user, goal="place_1", p=0.95)
    off0 = np.linalg.norm(res[-1].position - user)
    assert off0 > 0.08
    # the estimate turns to no winner: alpha falls within 0.1 s, the load's offset decays at <= 0.4 m/s
    res = run(arb, 1.5, 2.0, lambda t: user, goal="")
    assert all(r.alpha == 0.0 for r in res if r.t > 1.6)
    offs = [np.linalg.norm(r.position - user) for r in res]
    steps = np.abs(np.diff([off0] + offs))
    assert steps.max() <= 0.4 / 90.0 + 1e-9
    assert offs[-1] == pytest.approx(0.0, abs=1e-9)         # gone after off0 / 0.4 s


def test_place_disagreement_is_the_hand_over_another_disk_not_a_small_correction():
    p = ArbitrationParams(place_alpha_max=0.85, place_max_offset_m=0.15)
    arb = _carrying(p)
    user = np.array([0.08, -0.25, 0.12])
    assert run(arb, 0.0, 1.5, lambda t: user, goal="place_1", p=0.95)[-1].alpha > 0.8
    # corrections of 4 cm away from the disk at 0.13 m/s, back and forth (the velocity rule would withdraw): kept
    corr = lambda t: user + np.array([0.04, 0.0, 0.0]) * math.sin(math.pi * min(1.0, (t - 1.5) / 0.6))
    res = run(arb, 1.5, 2.5, corr, goal="place_1", p=0.95)
    assert all(r.alpha > 0.5 for r in res) and res[-1].assisted_goal == "place_1"
    # the hand heads for disk 0 (x = 0.3): withdrawn once it is over it (within place_near_m, nearer than disk 1)
    away = lambda t: user + np.array([0.5 * (t - 2.5), 0.0, 0.0])
    res = run(arb, 2.5, 3.2, away, goal="place_1", p=0.95)
    t_refused = next(r.t for r in res if "moves away" in r.reason)
    assert away(t_refused)[0] == pytest.approx(0.3 - p.place_near_m, abs=0.01)
    assert res[-1].alpha == 0.0


def test_the_cylinder_just_put_down_is_no_pick_goal_until_the_task_ends():
    arb = _carrying(ArbitrationParams(), held=1)
    tcp = arb.scene.cylinders[1].position + np.array([0.0, 0.0, 0.04])
    run(arb, 0.0, 0.5, lambda t: tcp, goal="place_1", p=0.95)
    assert arb._held_index == 1
    arb.set_grasp(False)                               # released: the hand retracts from the cylinder
    res = run(arb, 0.5, 1.5, lambda t: tcp, goal="pick_1", p=0.99)
    assert all(r.alpha == 0.0 and r.assisted_goal != "pick_1" for r in res) and "pick_1" not in res[-1].reason
    arb.set_scene(lined_up_scene(task_shown=False))    # the task is over
    arb.set_scene(lined_up_scene())                    # a new one: cylinder 1 may be the target again
    assert run(arb, 1.5, 2.5, lambda t: grasp_point(1) + 0.01, goal="pick_1", p=0.99)[-1].alpha > 0.3


# ---- the slow hand's position informs pick goals; the final alignment is not judged ------------------------

def test_hand_fusion_names_the_cylinder_the_slow_hand_is_over():
    """The gaze says pick_1 (0.6), the hand rests 3 cm from cylinder 0's axis: the fused goal is pick_0."""
    over0 = grasp_point(0) + np.array([-0.03, 0.0, 0.06])
    arb = make("blend", pick_hand_sd_m=0.04)
    res = run(arb, 0.0, 1.5, lambda t: over0, goal="pick_1", p=0.6)
    assert res[-1].assisted_goal == "pick_0" and 0 < res[-1].alpha <= arb.params.pick_alpha_max
    # without the fusion the gaze's pick_1 leads and is too far away to be helped
    plain = make("blend")
    res = run(plain, 0.0, 1.5, lambda t: over0, goal="pick_1", p=0.6)
    assert res[-1].alpha == 0.0


def test_hand_fusion_ignores_a_hand_passing_by_and_a_far_hand():
    p = ArbitrationParams(pick_hand_sd_m=0.04)
    # passing over cylinder 0 at 1 m/s (a primary movement): the gaze's pick_1 stays the goal, not helped from afar
    arb = make("blend", pick_hand_sd_m=0.04)
    res = run(arb, 0.0, 0.3, lambda t: grasp_point(0) + np.array([-0.15 + 1.0 * t, 0.0, 0.06]), goal="pick_1")
    assert all(r.assisted_goal != "pick_0" for r in res)
    # far from every cylinder (beyond pick_far_m) the hand says nothing: the probabilities are the gaze's
    arb = make("blend", pick_hand_sd_m=0.04)
    arb._vel = np.zeros(3)
    goals = arb._allowed(estimate(0.0, "pick_1", 0.6), np.array([-0.4, 0.0, 0.3]))
    by = {g.name: g.probability for g in goals}
    assert by["pick_1"] == pytest.approx(0.6 / (0.6 + 2 * 0.08), abs=1e-9)
    assert p.pick_hand_speed_m_s > 0


def test_hand_fusion_helps_without_a_gaze_winner_and_alpha_stays_bounded():
    over0 = grasp_point(0) + np.array([-0.02, 0.01, 0.03])
    arb = make("blend", pick_hand_sd_m=0.04)
    res = run(arb, 0.0, 1.5, lambda t: over0, goal=None)        # the estimator abstains (winner -1)
    assert res[-1].assisted_goal == "pick_0" and 0 < res[-1].alpha <= arb.params.pick_alpha_max
    assert np.linalg.norm(res[-1].position - over0) <= arb.params.pick_max_offset_m + 1e-9
    off = make("off", pick_hand_sd_m=0.04)
    assert all(r.alpha == 0.0 for r in run(off, 0.0, 1.0, lambda t: over0, goal=None))


def test_pick_free_zone_keeps_help_through_corrections_and_retreat_still_disagrees():
    gp = grasp_point(1)
    # corrections over the axis (2 cm either way, up to 0.19 m/s): within the free zone they are not disagreement
    wiggle = lambda t: gp + np.array([0.02 * math.sin(2 * math.pi * 1.5 * t), 0.0, 0.04])
    free = run(make("blend", pick_free_m=0.05), 0.0, 2.0, wiggle)
    assert min(r.alpha for r in free[90:]) > 0
    # heading away horizontally beyond the free zone: withdrawn (alpha -> 0 quickly)
    arb = make("blend", pick_free_m=0.05)
    run(arb, 0.0, 1.0, lambda t: gp + np.array([-0.02, 0.0, 0.04]))
    assert arb.alpha > 0
    res = run(arb, 1.0, 1.4, lambda t: gp + np.array([-0.02 - 0.3 * (t - 1.0), 0.0, 0.04]))
    assert res[-1].alpha == 0.0 and "moves away" in res[-1].reason


def test_new_pick_parameters_are_checked():
    for kw, msg in ((dict(pick_hand_sd_m=-0.01), "pick_hand_sd_m"), (dict(pick_hand_speed_m_s=0.0), "pick_hand_speed"),
                    (dict(pick_free_m=float("nan")), "pick_free_m")):
        with pytest.raises(ValueError, match=msg):
            ArbitrationParams(**kw)


def test_pick_centre_target_across_the_line_of_sight_above_the_top_and_onto_the_axis_below():
    gp = grasp_point(0)
    top = 0.20
    arb = make("blend", pick_centre_height_m=0.02, pick_max_offset_m=0.03)
    # above the top (lining up the pre-grasp 8 cm behind it, 2 cm to the side): only the sideways error is helped
    above = gp + np.array([-0.08, 0.02, 0.10])
    res = run(arb, 0.0, 1.5, lambda t: above, goal="pick_0")
    off = res[-1].position - above
    assert res[-1].alpha > 0 and off[1] < -0.005 and abs(off[0]) < 0.004 and abs(off[2]) < 1e-9
    # below the top (fingers beside the cylinder, 2 cm short in depth): centred horizontally, the height is the user's
    low = gp + np.array([-0.02, 0.0, 0.0])
    assert low[2] < top
    res = run(arb, 1.5, 3.0, lambda t: low, goal="pick_0")
    off = res[-1].position - low
    assert off[0] > 0.005 and abs(off[2]) < 1e-9
    assert np.linalg.norm(off) <= arb.params.pick_max_offset_m + 1e-9
