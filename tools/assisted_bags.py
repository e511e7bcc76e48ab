"""Assisted sessions as bags, to hold the arbitration's outputs equal across a refactor.

    python tools/assisted_bags.py OUT [--modes blend expected] [--ops op1 op3]
        [--scenes lined_up triangle] [--trials 3] [--estimator model|oracle]
        [--set NAME=VALUE ...] [--jobs 2]

Writes OUT/<op>_<scene>_<mode>/ with every topic of the in-process loop
(gaze_intent_experiments.datagen.loop.SessionLoop), /intent/estimate, /arbitration/command and
/arbitration/state included, the estimator the committed models/semantic.npz at
its calibrated kappa (or the trial's ground truth with --estimator oracle) and
config/arbitration.yaml with the --set overrides (gaze_intent_experiments.closed_loop's
validation). The datagen generator writes unassisted sessions only; this is its
assisted twin for comparisons. Before/after a change of the arbitration:

    git archive <old> src config models | tar -x -C /tmp/old
    GAZE_INTENT_ROOT=/tmp/old PYTHONPATH=/tmp/old/src/gaze_intent_nodes:/tmp/old/src/teleop_sim_node:$PYTHONPATH \\
        python tools/assisted_bags.py /tmp/bags_old
    python tools/assisted_bags.py /tmp/bags_new
    python -m gaze_intent_experiments.datagen.compare /tmp/bags_old /tmp/bags_new --tol 0
"""
import argparse
import multiprocessing as mp
import os
import sys


def one(job):
    """One session -> (its bag directory, successful trials)."""
    op, scene, mode, n, seed, path, which, overrides = job
    from teleop_sim_node.world.protocol import Schedule
    from gaze_intent_experiments import closed_loop as cl
    from gaze_intent_core.arbitration.core import Arbitrator
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.datagen.generate import profile_path
    from gaze_intent_experiments.datagen.loop import REPO, SessionLoop, SessionSpec, node_params
    from gaze_intent_nodes.estimation import EstimatorCore

    ip = node_params("intent_estimator")
    est = EstimatorCore.from_file(os.path.join(REPO, "models", "semantic.npz"), "semantic",
                                  window_s=float(ip["window_s"]), kappa=ip.get("kappa"))
    with BagWriter(path) as w:
        w.set_metadata("participant", op)
        trials = Schedule.cycled(n, [scene], seed).trials
        loop = SessionLoop(SessionSpec(scene, profile_path(op), trials, seed, 1.0, participant=op,
                                       arbitration_mode=mode), writer=w, estimator=est)
        if overrides:
            loop.arbitrator = Arbitrator(mode, cl.arbitration_params(overrides))
        if which == "oracle":
            loop.estimator = cl.OracleEstimator(loop.protocol)
        events = loop.run()
    return path, sum(bool(e.success) for e in events if e.event == 6)     # TRIAL_END


def main(argv=None):
    ap = argparse.ArgumentParser(description="Assisted sessions as bags (before/after comparisons).")
    ap.add_argument("out")
    ap.add_argument("--modes", nargs="+", default=["blend", "expected"])
    ap.add_argument("--ops", nargs="+", default=["op1", "op3"])
    ap.add_argument("--scenes", nargs="+", default=["lined_up", "triangle"])
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--seed", type=int, default=77)
    ap.add_argument("--estimator", default="model", choices=["model", "oracle"])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--set", nargs="*", default=[], metavar="NAME=VALUE")
    a = ap.parse_args(argv)
    from gaze_intent_experiments.closed_loop import parse_overrides
    from gaze_intent_experiments.datagen.generate import session_seed

    try:
        overrides = parse_overrides(a.set)
    except ValueError as exc:
        print("assisted_bags: %s" % exc, file=sys.stderr)
        return 2
    todo = []
    for op in a.ops:
        for sc in a.scenes:
            for m in a.modes:
                path = os.path.join(a.out, "%s_%s_%s" % (op, sc, m))
                if os.path.exists(path):
                    print("assisted_bags: %s exists; a bag is never overwritten" % path, file=sys.stderr)
                    return 2
                todo.append((op, sc, m, a.trials, session_seed(a.seed, op, sc), path, a.estimator,
                             overrides))
    os.makedirs(a.out, exist_ok=True)
    with mp.get_context("spawn").Pool(max(1, a.jobs)) as pool:
        for path, ok in pool.imap_unordered(one, todo):
            print("%s: %d trials successful" % (path, ok), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
