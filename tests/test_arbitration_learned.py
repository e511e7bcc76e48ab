"""Arbitration mode `learned` (arbitration.learned): blends toward the policy's target as blend
blends toward a goal, in the grasp state's phase, off when the target is stale."""
import numpy as np
import pytest

from gaze_intent_core.arbitration.core import ArbitrationParams, Cylinder, Disk, EstimateInfo, SceneInfo
from gaze_intent_core.arbitration.learned import LearnedArbitrator

Q = np.array([0.0, 0.0, 0.0, 1.0])


def scene():
    cyl = [Cylinder(i, np.array([x, 0.25, 0.10]), Q.copy(), 0.05, 0.10)
           for i, x in enumerate((0.3, 0.0, -0.3))]
    disks = [Disk(j, np.array([x, -0.25, 0.001]), 0.001) for j, x in enumerate((0.3, 0.0, -0.3))]
    return SceneInfo(True, np.array([-1.1, 0.0, 0.75]), cyl, disks)


def drive(arb, target, user, t0=0.0, t1=1.5, rate=90.0, target_until=None, grasp=False):
    arb.set_grasp(grasp)
    out, t = [], t0
    while t < t1:
        if target_until is None or t <= target_until:
            assert arb.set_learned(t, target, True) is None
        out.append(arb.step(t, user, Q))
        t += 1.0 / rate
    return out


def test_the_command_is_pulled_toward_the_learned_target_near_it_and_left_alone_far_away():
    arb = LearnedArbitrator(ArbitrationParams())
    arb.set_scene(scene())
    target = np.array([0.0, 0.25, 0.14])            # the middle cylinder's grasp point
    user = np.array([0.03, 0.22, 0.16])              # near it, still
    res = drive(arb, target, user)
    last = res[-1]
    assert last.mode == "learned" and last.assisted_goal == "learned_pick"
    assert last.alpha == pytest.approx(arb.params.alpha_max)
    assert np.linalg.norm(last.position - target) < np.linalg.norm(user - target) - 0.01
    far = LearnedArbitrator(ArbitrationParams())
    far.set_scene(scene())
    res = drive(far, target, np.array([-0.4, -0.3, 0.30]))
    assert res[-1].alpha == 0.0 and np.allclose(res[-1].position, [-0.4, -0.3, 0.30])


def test_holding_a_cylinder_the_place_help_is_horizontal_only():
    arb = LearnedArbitrator(ArbitrationParams())
    arb.set_scene(scene())
    user = np.array([0.02, -0.22, 0.25])
    res = drive(arb, np.array([0.0, -0.25, 0.12]), user, grasp=True)
    last = res[-1]
    assert last.assisted_goal == "learned_place" and last.alpha > 0
    assert last.position[2] == pytest.approx(user[2]) and last.position[1] < user[1]


def test_a_stale_or_missing_target_means_off_and_the_ghmm_estimate_is_ignored():
    arb = LearnedArbitrator(ArbitrationParams(), target_timeout_s=0.3)
    arb.set_scene(scene())
    user = np.array([0.03, 0.22, 0.16])
    assert arb.step(0.0, user, Q).mode == "off"      # no target yet
    res = drive(arb, np.array([0.0, 0.25, 0.14]), user, t1=2.0, target_until=1.0)
    assert res[int(1.2 * 90)].mode == "learned"      # 0.2 s old: still within the timeout
    assert res[-1].mode == "off" and res[-1].alpha == 0.0 and "stale" in res[-1].reason
    arb.set_estimate(EstimateInfo(2.0, ["pick_0"], np.ones(1), 0))
    assert arb.step(2.01, user, Q).mode == "off"
    assert arb.set_learned(2.0, [np.nan, 0, 0], False) is not None
    with pytest.raises(ValueError, match="target_timeout_s"):
        LearnedArbitrator(ArbitrationParams(), target_timeout_s=0.0)
