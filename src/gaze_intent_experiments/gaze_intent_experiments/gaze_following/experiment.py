"""Seed 004's experiment: train the actor-critic on random scenes, store the
parameters every 5 K iterations, and test each stored copy with adaptation
frozen (Kim et al., Sec. III-B, Figs. 6-7).

A test trial: the caregiver and the robot look at each other with no objects
in the scene, then the caregiver turns its head to a randomly chosen bin it
can look at; the robot's first head turn (an action other than staying on the
caregiver, who habituates while the robot stays) is correct when it goes to a
bin on the caregiver's line of sight (``BinWorld.line_of_sight`` of the shown
head pose). Performance is the share
of correct first turns in 100 trials, the test repeated 10 times (mean and
standard error), at several test inverse temperatures beta.

    python -m gaze_intent_experiments.gaze_following.experiment [--report reports/gaze_following]
    [--quick]
"""
import argparse
import dataclasses
import json
import os
import time
from dataclasses import dataclass, field

import numpy as np

from gaze_intent_core.gaze_following.learner import ActorCritic, softmax_policy
from gaze_intent_core.gaze_following.world import (HEAD_POSES_DEG, BinWorld, GazeFollowingEnv,
                                                   WorldConfig, habituation_step)


@dataclass(frozen=True)
class ExperimentConfig:
    iterations: int = 100_000          # seed: 100 K
    checkpoint_every: int = 5_000      # seed: parameters stored every 5 K
    eta: float = 0.05
    beta_train: float = 1.0
    test_betas: tuple = (1.0, 3.0, 10.0)
    test_trials: int = 100             # seed: 100 test trials
    test_repeats: int = 10             # seed: repeated 10 times
    shifts_per_scene: int = 8
    world: WorldConfig = field(default_factory=WorldConfig)


def train(cfg, seed):
    """[(iteration, M, w)] every checkpoint_every iterations (iteration 0 included)."""
    rng = np.random.default_rng(seed)
    world = BinWorld(cfg.world)
    env = GazeFollowingEnv(world, rng, cfg.shifts_per_scene)
    agent = ActorCritic(world.n_state, world.n_bins, cfg.eta, cfg.beta_train)
    stored = [(0, agent.M.copy(), agent.w.copy())]
    u = env.state()
    for it in range(1, cfg.iterations + 1):
        a, p = agent.act(u, rng)
        r = env.step(a)
        agent.update(u, a, r, p)
        if env.scene_over():
            env.new_scene()
        u = env.state()
        if it % cfg.checkpoint_every == 0:
            stored.append((it, agent.M.copy(), agent.w.copy()))
    return stored


TEST_STAYS = 40   # shifts after which the habituated caregiver's saliency is taken as settled


def trial_state(world, pose, caregiver_saliency):
    """`u` in a test trial: only the caregiver in the saliency map (no objects), pose h shown."""
    u = np.zeros(world.n_state)
    u[world.caregiver_bin] = caregiver_saliency
    u[world.n_bins + pose] = 1.0
    return u


def first_turn_policy(M, world, pose, beta, stays=TEST_STAYS):
    """P(the first head turn goes to each bin | pose).

    The robot starts on the unhabituated caregiver and stays or turns at each
    shift by its policy; while it stays, the caregiver habituates (eq. 7),
    which is all that changes in a scene with no objects. So the first turn's
    distribution is exact: sum over k of P(stayed k times) P_k(turn to a),
    with the settled state's turn distribution for every k >= `stays`.
    """
    cfg = world.config
    phi_c = cfg.caregiver_saliency
    c = world.caregiver_bin
    out = np.zeros(world.n_bins)
    still = 1.0
    for _ in range(stays):
        p = softmax_policy(M @ trial_state(world, pose, phi_c), beta)
        out += still * p
        still *= p[c]
        phi_c = float(habituation_step(phi_c, cfg.caregiver_saliency, True, cfg.shift_s,
                                       cfg.tau_h_s,
                                       cfg.alpha_h))   # looked at for one more shift
    p[c] = 0.0
    if p.sum() > 0:
        out += still * p / p.sum()
    out[c] = 0.0
    return out / out.sum() if out.sum() > 0 else np.where(np.arange(world.n_bins) == c, 0.0,
                                                          1.0 / (world.n_bins - 1))


def first_turn_performance(M, world, beta, rng, trials=100, repeats=10):
    """(mean, standard error, per-repeat shares) of correct first turns."""
    targets = np.flatnonzero(world.gaze_target)
    policies = [first_turn_policy(M, world, h, beta) for h in range(world.n_poses)]
    on_line = [np.isin(np.arange(world.n_bins), world.line_of_sight[h])
               for h in range(world.n_poses)]
    cdf = np.cumsum(policies, axis=1)
    cdf /= cdf[:, -1:]
    on_line = np.asarray(on_line)
    poses = world.bin_pose[rng.choice(targets, size=(repeats, trials))]
    turns = np.minimum((cdf[poses] <= rng.random((repeats, trials))[..., None]).sum(axis=-1),
                       world.n_bins - 1)
    shares = on_line[poses, turns].mean(axis=1)
    return float(shares.mean()), float(shares.std(ddof=1) / np.sqrt(len(shares))), shares.tolist()


def chance_level(world):
    """The share of correct first turns of a robot that turns to any other bin at random."""
    targets = np.flatnonzero(world.gaze_target)
    n_other = world.n_bins - 1
    return float(np.mean([len(world.line_of_sight[world.bin_pose[t]]) / n_other for t in targets]))


def run_condition(cfg, seed):
    """Train once and test every stored copy at every test beta."""
    world = BinWorld(cfg.world)
    stored = train(cfg, seed)
    rng = np.random.default_rng(seed + 10_000)
    curve = []
    for it, M, _w in stored:
        row = {"iteration": it}
        for beta in cfg.test_betas:
            mean, se, _ = first_turn_performance(M, world, beta, rng, cfg.test_trials,
                                                 cfg.test_repeats)
            row["beta_%g" % beta] = {"mean": mean, "se": se}
        curve.append(row)
    return world, stored, curve


def line_of_sight_weights(M, world, pose):
    """The weights from head-pose input `pose` to every action value (the seed's Fig. 7)."""
    return M[:, world.n_bins + pose]


def main(argv=None):
    ap = argparse.ArgumentParser(description="Seed 004: learning gaze following by actor-critic")
    ap.add_argument("--report", default="reports/gaze_following", help="output folder")
    ap.add_argument("--quick", action="store_true", help="20 K iterations (a smoke run)")
    ap.add_argument("--seed", type=int, default=4)
    ap.add_argument("--seeds", type=int, default=3, help="training runs per condition")
    args = ap.parse_args(argv)
    base = ExperimentConfig()
    if args.quick:
        base = dataclasses.replace(base, iterations=20_000, checkpoint_every=2_000)
    conditions = {
        "mean_objects_1": base,
        "mean_objects_4": dataclasses.replace(base, world=dataclasses.replace(base.world,
                                                                              mean_objects=4.0)),
    }
    os.makedirs(args.report, exist_ok=True)
    out = {"config": {name: dataclasses.asdict(c) for name, c in conditions.items()},
           "conditions": {}}
    figures = {}
    t0 = time.monotonic()
    for name, cfg in conditions.items():
        runs = []
        for k in range(args.seeds):
            world, stored, curve = run_condition(cfg, args.seed + 101 * k)
            runs.append(curve)
            if k == 0:
                figures[name] = (world, stored)
        sight = {str(HEAD_POSES_DEG[h]): world.line_of_sight[h].tolist()
                 for h in range(world.n_poses)}
        out["conditions"][name] = {"runs": runs, "chance": chance_level(world),
                                   "line_of_sight": sight}
    out["seconds"] = time.monotonic() - t0
    with open(os.path.join(args.report, "metrics.json"), "w") as f:
        json.dump(out, f, indent=1)
    from .report import write_report
    write_report(out, figures, args.report)
    print("wrote %s (%.0f s)" % (os.path.join(args.report, "report.md"), out["seconds"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
