"""`make run`, the main job: the live graph (every node its own process over Fast
DDS, scripts/graph.sh) with the default operator, the intent estimator on the
default model (models/semantic.npz, config/intent_estimator.yaml) and
arbitration in `blend` mode, for a short session — two trials of each
configuration — recorded to a new bag, then a per-trial summary (outcome, times,
the mean arbitration α from /arbitration/state, when the right intention was
first recognised and the share of samples with a correct estimate, topic rates),
where the bag is, and the operator video beside it (BAG.mp4, tools.render_video).

    python -m gaze_intent_experiments.run_main [--trials 4] [--rest 2.0] [--mode blend] [graph.sh
    options...]
"""
import argparse
import os
import subprocess
import sys

import numpy as np
from rosbags.rosbag2 import Reader

from gaze_intent_core.arbitration.core import MODES
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.bag.schema import ARBITRATION_STATE, TOPIC_BY_NAME, deserialize
from gaze_intent_experiments.datagen.loop import REPO
from gaze_intent_nodes.tools import render_video
from gaze_intent_nodes.tools.session_summary import read_session, recognition_line, trials

# alpha at or above which a command counts as assisted (as in arbitration.closed_loop)
ASSISTED = 0.05


def read_alpha(bag):
    """(stamps, alphas) of /arbitration/state in `bag` (empty arrays if it has none)."""
    t, a = [], []
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic == ARBITRATION_STATE]
        for c, _, raw in r.messages(connections=conns):
            m = deserialize(raw, c.msgtype)
            t.append(stamp_to_sec(m.header.stamp))
            a.append(m.alpha)
    return np.asarray(t, float), np.asarray(a, float)


def alpha_stats(t, alpha, t0, t1):
    """Mean α over the controller samples in [t0, t1], and the share of them with α >= ASSISTED."""
    m = (t >= t0) & (t <= t1)
    if not np.any(m):
        return None, None
    return float(np.mean(alpha[m])), float(np.mean(alpha[m] >= ASSISTED))


def summarize(bag, out=sys.stdout):
    """The per-trial table of `make run` (with the mean α) and the topic rates; returns the trial
    rows."""
    events, estimates, counts, duration = read_session(bag)
    at, aa = read_alpha(bag)
    rows = trials(events)
    w = out.write
    w("session %s: %d trials, %.1f s\n" % (bag, len(rows), duration))
    w("%-5s %-9s %-5s %-6s %-8s %-8s %-8s %-8s %-8s %-10s %s\n" % (
        "trial", "scene", "pick", "place", "success", "attempts", "grasp_s", "place_s", "alpha",
        "assisted", "failure"))
    for tr in rows:
        tg = "%.2f" % (tr["t_grasp"] - tr["t_start"]) if tr["t_grasp"] else "-"
        tp = "%.2f" % (tr["t_end"] - tr["t_grasp"]) if tr["t_grasp"] else "-"
        mean_a, share = alpha_stats(at, aa, tr["t_start"], tr["t_end"])
        ma = "-" if mean_a is None else "%.3f" % mean_a
        sh = "-" if share is None else "%.0f %%" % (100 * share)
        w("%-5d %-9s %-5d %-6d %-8s %-8d %-8s %-8s %-8s %-10s %s\n" % (
            tr["id"], tr["scene"], tr["pick"], tr["place"], "yes" if tr["success"] else "no",
            tr["attempts"],
            tg, tp, ma, sh, tr["failure"]))
        if estimates:
            w(recognition_line(tr, estimates))
    w("grasp_s: cue -> grasp; place_s: grasp -> end of trial; alpha: mean arbitration alpha over "
      "the trial's commands (cue -> end); assisted: share of them with alpha >= %.2f\n" % ASSISTED)
    if duration > 0:
        w("topic rates over %.1f s:\n" % duration)
        for topic in sorted(counts):
            nominal = TOPIC_BY_NAME[topic].rate_hz if topic in TOPIC_BY_NAME else 0
            w("  %-26s %7d msgs %7.1f Hz (nominal %g)\n"
              % (topic, counts[topic], counts[topic] / duration, nominal))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--rest", type=float, default=2.0,
                    help="rest before each trial [s] (paper: 5 s)")
    ap.add_argument("--mode", default="blend", help="arbitration mode: off | blend | expected")
    a, extra = ap.parse_known_args(argv)
    if a.mode not in MODES:
        print("make run: arbitration mode %r unknown (one of %s)" % (a.mode, ", ".join(MODES)),
              file=sys.stderr)
        return 2
    cmd = [os.path.join(REPO, "scripts", "graph.sh"), "--trials", str(a.trials), "--rest",
           str(a.rest),
           "--estimator", "--mode", a.mode] + extra
    print("make run: live graph, %d trials (lined_up and triangle alternating), every node a "
          "process, arbitration %s" % (a.trials, a.mode), flush=True)
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)
    if proc.returncode != 0:
        print("make run: the graph failed (exit %d)" % proc.returncode, file=sys.stderr)
        return 1
    bag = proc.stdout.strip().splitlines()[-1]
    rows = summarize(bag)
    print("bag: %s (node logs in %s.logs/)" % (bag, bag))
    render_video.main([bag])     # the operator video beside the bag: BAG.mp4
    return 0 if rows else 1


if __name__ == "__main__":
    sys.exit(main())
