"""`make run`, the main job: the live graph (every node its own process over Fast
DDS, scripts/graph.sh) with the default operator and the intent estimator on the
default model (models/semantic.npz, config/intent_estimator.yaml) for a short
session — two trials of each configuration — recorded to a new bag, then a
per-trial summary (outcome, times, when the right intention was first
recognised and the share of samples with a correct estimate, topic rates) and
where the bag is.

    python -m gaze_intent_nodes.tools.run_main [--trials 4] [--rest 2.0] [graph.sh options...]
"""
import argparse
import os
import subprocess
import sys

from gaze_intent_nodes.datagen.loop import REPO
from gaze_intent_nodes.tools.session_summary import summarize


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--rest", type=float, default=2.0, help="rest before each trial [s] (paper: 5 s)")
    a, extra = ap.parse_known_args(argv)
    cmd = [os.path.join(REPO, "scripts", "graph.sh"), "--trials", str(a.trials), "--rest", str(a.rest),
           "--estimator"] + extra
    print("make run: live graph, %d trials (lined_up and triangle alternating), every node a process" % a.trials,
          flush=True)
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        print("make run: the graph failed (exit %d)" % proc.returncode, file=sys.stderr)
        return 1
    bag = proc.stdout.strip().splitlines()[-1]
    rows = summarize(bag, rates=True)
    print("bag: %s (node logs in %s.logs/)" % (bag, bag))
    return 0 if rows else 1


if __name__ == "__main__":
    sys.exit(main())
