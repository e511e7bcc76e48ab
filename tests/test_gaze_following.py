"""Seed 004's actor-critic gaze following (gaze_intent_core.gaze_following)."""
import dataclasses

import numpy as np
import pytest

from gaze_intent_experiments.gaze_following.experiment import (ExperimentConfig, chance_level, first_turn_policy,
                                                         run_condition, first_turn_performance)
from gaze_intent_core.gaze_following.learner import ActorCritic, softmax_policy
from gaze_intent_core.gaze_following.world import (HEAD_POSES_DEG, BinWorld, GazeFollowingEnv, WorldConfig,
                                                    habituation_step)


def test_td_update_on_a_two_state_case_by_hand():
    """Two state inputs, two actions, eta = 0.5, beta = 1, from zero weights:
    P = (1/2, 1/2), v = 0, delta = r - v = 2; w += eta delta u; M[a'] += eta (1[a=a'] - P[a']) delta u."""
    ac = ActorCritic(n_state=2, n_actions=2, eta=0.5, beta=1.0)
    u = np.array([1.0, 0.0])
    delta = ac.update(u, action=1, reward=2.0)
    assert delta == 2.0
    np.testing.assert_allclose(ac.w, [1.0, 0.0])
    np.testing.assert_allclose(ac.M, [[-0.5, 0.0], [0.5, 0.0]])
    # second step in the other state: v = 0 there, the first state's weights untouched
    delta = ac.update(np.array([0.0, 1.0]), action=0, reward=-1.0)
    assert delta == -1.0
    np.testing.assert_allclose(ac.w, [1.0, -0.5])
    np.testing.assert_allclose(ac.M, [[-0.5, -0.25], [0.5, 0.25]])
    # back in the first state the critic predicts 1: reward 1 gives delta 0 and no change
    before = ac.M.copy(), ac.w.copy()
    assert ac.update(u, action=0, reward=1.0) == 0.0
    np.testing.assert_array_equal(ac.M, before[0])
    np.testing.assert_array_equal(ac.w, before[1])


@pytest.mark.parametrize("looked", [True, False])
def test_habituation_step_solves_its_equation(looked):
    """eq. 7, d phi/dt = alpha/tau (Phi - phi) - S/tau, integrated with small Euler steps."""
    Phi, tau, alpha, dt = 1.7, 0.8, 1.5, 0.5
    phi0 = 0.9
    S = Phi if looked else 0.0
    phi, h = phi0, 1e-5
    for _ in range(int(round(dt / h))):
        phi += h * (alpha / tau * (Phi - phi) - S / tau)
    exact = habituation_step(np.array([phi0]), np.array([Phi]), np.array([looked]), dt, tau, alpha)[0]
    assert exact == pytest.approx(phi, abs=1e-5)
    # and its fixed points: Phi when not looked at, Phi (1 - 1/alpha) while looked at
    far = habituation_step(np.array([phi0]), np.array([Phi]), np.array([looked]), 100.0, tau, alpha)[0]
    assert far == pytest.approx(Phi * (1 - 1 / alpha) if looked else Phi)


def test_softmax_at_large_beta_picks_the_argmax():
    m = np.array([0.3, 1.2, -0.5, 1.1])
    for beta in (1e3, 1e6, np.inf):
        p = softmax_policy(m, beta)
        assert p.argmax() == 1 and p[1] == pytest.approx(1.0)
        assert np.isfinite(p).all()
    np.testing.assert_allclose(softmax_policy(m, 0.0), 0.25)
    np.testing.assert_allclose(softmax_policy(np.array([2.0, 2.0, 0.0]), np.inf), [0.5, 0.5, 0.0])


def test_the_world_geometry_gives_each_head_pose_a_line_of_sight():
    w = BinWorld()
    assert w.n_bins == 15 and w.n_poses == 5 and w.n_state == 20
    assert not w.gaze_target[w.caregiver_bin]
    covered = np.concatenate(w.line_of_sight)
    assert len(covered) == len(set(covered.tolist())) == int(w.gaze_target.sum())
    for h, pose in enumerate(HEAD_POSES_DEG):
        assert len(w.line_of_sight[h]) >= 1, pose
        # a pose's bins lie on its side: right of the caregiver for +, left for -
        x = w.bin_xy[w.line_of_sight[h], 0]
        assert np.all(np.sign(x) == np.sign(pose)) if pose else np.all(np.abs(x) <= 0.25)
    assert 0 < chance_level(w) < 0.5


def test_the_robot_sees_only_the_front_most_object_and_memory_decays():
    w = BinWorld(WorldConfig(decay=0.5, object_jitter_deg=0.0))
    env = GazeFollowingEnv(w, np.random.default_rng(0))
    sc = env.scene
    d = 1                                        # direction -60 deg, no caregiver there
    near, far = w.bin_index(d, 0), w.bin_index(d, 2)
    sc.original[:] = 0.0
    sc.original[w.caregiver_bin] = 2.0
    sc.original[[near, far]] = [0.8, 1.5]
    sc.perceived = sc.original.copy()
    sc.present = sc.original > 0
    from gaze_intent_core.gaze_following.world import _visibility
    sc.visible = _visibility(w, sc.present)
    sc.foveation = np.where(sc.present, 1.0, 0.0)[None, :].repeat(w.n_dirs, 0)
    r = env.step(far)                           # looking at the far one: hidden behind the near one
    assert env.s[near] > 0 and r == 0.0
    remembered = env.s[near]
    env.step(w.caregiver_bin)                   # looking away: the near object's saliency decays
    assert env.s[near] == pytest.approx(0.5 * remembered)
    assert env.state()[w.n_bins:].sum() == 1.0  # the caregiver's head pose is in view again


def test_a_short_training_run_beats_chance():
    cfg = ExperimentConfig(iterations=20_000, checkpoint_every=20_000, test_betas=(10.0,))
    world, stored, curve = run_condition(cfg, seed=11)
    chance = chance_level(world)
    start, end = curve[0]["beta_10"], curve[-1]["beta_10"]
    assert start["mean"] < chance + 0.1
    assert end["mean"] > chance + 0.2 and end["mean"] - 3 * end["se"] > chance


def test_first_turn_distribution_matches_a_simulated_test():
    """The closed-form first-turn distribution equals sampling the test trial shift by shift."""
    rng = np.random.default_rng(3)
    w = BinWorld()
    M = rng.normal(0, 1, (w.n_bins, w.n_state))
    M[w.caregiver_bin, w.n_bins:] += 1.0        # the robot likes to stay a while
    h, beta = 3, 2.0
    exact = first_turn_policy(M, w, h, beta)
    from gaze_intent_experiments.gaze_following.experiment import trial_state
    cfg = w.config
    counts = np.zeros(w.n_bins)
    for _ in range(4000):
        phi = cfg.caregiver_saliency
        while True:
            p = softmax_policy(M @ trial_state(w, h, phi), beta)
            a = rng.choice(w.n_bins, p=p)
            if a != w.caregiver_bin:
                counts[a] += 1
                break
            phi = float(habituation_step(phi, cfg.caregiver_saliency, True, cfg.shift_s, cfg.tau_h_s, cfg.alpha_h))
    np.testing.assert_allclose(counts / counts.sum(), exact, atol=0.03)
    mean, se, shares = first_turn_performance(M, w, beta, rng, trials=100, repeats=10)
    assert len(shares) == 10 and se > 0


def test_bad_learner_settings_are_refused():
    with pytest.raises(ValueError, match="eta"):
        ActorCritic(3, 2, eta=0.0)
    with pytest.raises(ValueError, match="beta"):
        ActorCritic(3, 2, beta=-1.0)
    assert dataclasses.replace(ExperimentConfig(), iterations=10).iterations == 10
