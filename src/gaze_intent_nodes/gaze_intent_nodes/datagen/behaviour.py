"""The operator calibration's behavioural statistics, measured on generated bags.

    python -m gaze_intent_nodes.datagen.behaviour --bags BAGS [--json out.json]

`teleop_sim_node.operator.calibration` computes pick success per position,
picking times and gaze shares from plain `TrialRecord`s; this turns the trials
of a dataset (`intent.dataset.load_trials`) into those records, so that the
table of docs/CALIBRATION.md can be read off the very data the models are
trained and tested on (the full graph's device noise included), per operator
and pooled. A gaze sample goes to the AoI with the highest likelihood (§3.4),
to none when it is invalid or below calibration.looked_at's floor.
"""
import argparse
import json
import sys

import numpy as np


def records_from_trials(trials):
    from teleop_sim_node.operator.calibration import TrialRecord, looked_at

    out = []
    for t in trials:
        s = t.stream
        end = t.t_end if np.isfinite(t.t_end) else s.t[-1]
        lo, hi = np.searchsorted(s.t, t.t_start), np.searchsorted(s.t, end, side="right")
        names = list(s.layout.names)
        aoi = [looked_at(names, s.likelihoods[k], bool(s.valid[k])) for k in range(lo, hi)]
        out.append(TrialRecord(operator=t.participant, configuration=t.configuration, pick_target=t.pick_target,
                               place_target=t.place_target, success=t.success, failure_reason=t.failure_reason,
                               grasp_attempts=t.grasp_attempts, grasped=bool(np.isfinite(t.t_grasp)),
                               t_start=t.t_start, t_grasp=t.t_grasp, t_end=end,
                               gaze_t=s.t[lo:hi].tolist(), gaze_aoi=aoi))
    return out


def main(argv=None):
    from teleop_sim_node.operator.calibration import report

    from ..intent.dataset import load_trials

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bags", required=True)
    ap.add_argument("--json", default="")
    a = ap.parse_args(argv)
    recs = records_from_trials(load_trials(a.bags))
    scenes_n = {c: 3 for c in sorted({r.configuration for r in recs})}
    print(report(recs, scenes_n))
    for op in sorted({r.operator for r in recs}):
        print("\n[%s]" % op)
        print(report([r for r in recs if r.operator == op], scenes_n))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump([{k: v for k, v in r.__dict__.items() if not k.startswith("gaze")} for r in recs], fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
