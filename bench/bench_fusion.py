"""CPU per estimate of the fused estimator's core beside the naive GHMM core it runs on (issue 17).

Both cores get the same 100 Hz AoI stream (7 AoIs, 10 % invalid), 90 Hz Joy
and, for the fused one, 90 Hz controller poses and one scene, in the same
process and run, interleaved in rounds so that the machine's load hits both
alike. Per estimate: the time of `step` (FusedCore: the GHMM step plus the
hand, prior and posterior), excluding message conversion, as wall time and
as the thread's CPU time (on a loaded machine the wall time's tail is other
processes' turn). Goal: <= 1 ms CPU per estimate at 100 Hz.

    python bench/bench_fusion.py [--models models] [--fusion models/fused.npz] [--samples 3000]
        [--rounds 5] [--out bench/results/fusion.json]
"""
import argparse
import json
import os
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / p) for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node",
                                             "gaze_intent_experiments")]

from gaze_intent_core.intent.estimator import IntentEstimator  # noqa: E402
from gaze_intent_core.intent.models import load_model  # noqa: E402
from gaze_intent_core.learned.fusion import FusionModel  # noqa: E402
from gaze_intent_core.learned.fusion_estimator import FusedCore  # noqa: E402
from gaze_intent_core.learned.prior import OperatorPrior  # noqa: E402

NAMES = ["a0", "a1", "a2", "b0", "b1", "b2", "R"]
KINDS = [0, 0, 0, 1, 1, 1, 2]
INDICES = [0, 1, 2, 0, 1, 2, 0]


def scene():
    from types import SimpleNamespace as NS
    xy = [(0.3, 0.25), (0.0, 0.25), (-0.3, 0.25), (0.3, -0.25), (0.0, -0.25), (-0.3, -0.25)]
    return NS(trial_id=1, objects=[NS(kind=k, index=i, pose=NS(position=NS(x=x, y=y, z=0.1)),
                                      dimensions=[0.05, 0.05, 0.2], color=NS(r=0.2, g=0.5, b=0.8, a=1.0))
                                   for k, i, (x, y) in zip(KINDS[:6], INDICES[:6], xy)])


def inputs(n, seed=0):
    rng = np.random.default_rng(seed)
    t = 0.01 * np.arange(n)
    L = rng.dirichlet(np.ones(7), n)
    valid = rng.random(n) > 0.1
    tj = np.arange(int(n * 0.9)) / 90.0
    hand = np.column_stack([np.sin(tj), np.cos(tj), 0.2 + 0.0 * tj]) * 0.3
    return t, L, valid, tj, (tj % 8.0) > 4.0, hand


def run(core, data, fused):
    t, L, valid, tj, pressed, hand = data
    times = np.empty(len(t))
    cpu = np.empty(len(t))
    j = 0
    if fused:
        core.on_scene(scene())
    for k in range(len(t)):
        while j < len(tj) and tj[j] <= t[k]:
            core.on_joy(tj[j], bool(pressed[j]))
            if fused:
                core.on_hand(tj[j], hand[j])
            j += 1
        a, c = time.perf_counter(), time.thread_time()
        core.step(t[k], NAMES, KINDS, INDICES, L[k], bool(valid[k]))
        times[k], cpu[k] = time.perf_counter() - a, time.thread_time() - c
    return times, cpu


def stats(x):
    x = np.asarray(x) * 1e6
    return {"median_us": float(np.median(x)), "p99_us": float(np.percentile(x, 99)), "mean_us": float(x.mean()),
            "max_us": float(x.max()), "samples": int(len(x))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", default=str(ROOT / "models"))
    ap.add_argument("--fusion", default=str(ROOT / "models" / "fused.npz"))
    ap.add_argument("--samples", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", default="")
    a = ap.parse_args(argv)
    naive = load_model(os.path.join(a.models, "naive.npz"), expect_kind="naive")
    fusion = (FusionModel.load(a.fusion) if os.path.exists(a.fusion)
              else FusionModel(np.array([3.0, 0.7, 6.0, 2.0, 4.0, 0.4, 0.6]), 0.4, 0.5, "naive.npz",
                               0.9, distance_cap_m=0.3))
    rng = np.random.default_rng(1)
    prior = OperatorPrior.fit(rng.uniform(0, 1, (40, 7)) * [1, 1, 1, 0.05, 0.2, 0.6, 0.5], n_components=3)
    data = inputs(a.samples)
    ghmm, fused = [], []
    for _ in range(a.rounds):
        ghmm.append(run(IntentEstimator(naive, window_s=0.9, kappa=0.0, rate_hz=100.0), data, False))
        fused.append(run(FusedCore(fusion, naive, prior, window_s=0.9), data, True))
    res = {"ghmm_naive_step": stats(np.concatenate([g[0] for g in ghmm])),
           "fused_step": stats(np.concatenate([f[0] for f in fused])),
           # CPU time of the calling thread: what the step costs, without the other processes' share
           "ghmm_naive_step_cpu": stats(np.concatenate([g[1] for g in ghmm])),
           "fused_step_cpu": stats(np.concatenate([f[1] for f in fused])),
           "fusion_file": a.fusion if os.path.exists(a.fusion) else "built-in weights", "rate_hz": 100.0,
           "load_avg": os.getloadavg(), "goal_us": 1000.0}
    res["fused_over_ghmm_median"] = res["fused_step"]["median_us"] / res["ghmm_naive_step"]["median_us"]
    res["fused_over_ghmm_cpu_mean"] = res["fused_step_cpu"]["mean_us"] / res["ghmm_naive_step_cpu"]["mean_us"]
    print(json.dumps(res, indent=1))
    if a.out:
        with open(a.out, "w", encoding="utf-8") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
