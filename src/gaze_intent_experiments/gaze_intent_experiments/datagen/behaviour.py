"""The operator calibration's behavioural statistics, measured on generated bags.

    python -m gaze_intent_experiments.datagen.behaviour --bags BAGS [--markdown] [--json out.json]
    [--jobs 4]

`gaze_intent_experiments.calibration` computes pick success per position,
picking times and gaze shares from plain `TrialRecord`s; this turns the trials
of a dataset (`intent.dataset.load_trials`) into those records, so that the
table of docs/CALIBRATION.md can be read off the very data the models are
trained and tested on (the full graph's device noise included), per operator
and pooled. A gaze sample goes to the AoI with the highest likelihood (§3.4),
to none when it is invalid or below calibration.looked_at's floor.
"""
import argparse
import sys

import numpy as np


def records_from_trials(trials):
    from gaze_intent_experiments.calibration import TrialRecord, looked_at

    out = []
    for t in trials:
        s = t.stream
        end = t.t_end if np.isfinite(t.t_end) else s.t[-1]
        lo, hi = np.searchsorted(s.t, t.t_start), np.searchsorted(s.t, end, side="right")
        names = list(s.layout.names)
        aoi = [looked_at(names, s.likelihoods[k], bool(s.valid[k])) for k in range(lo, hi)]
        out.append(TrialRecord(operator=t.participant, configuration=t.configuration,
                               pick_target=t.pick_target,
                               place_target=t.place_target, success=t.success,
                               failure_reason=t.failure_reason,
                               grasp_attempts=t.grasp_attempts,
                               grasped=bool(np.isfinite(t.t_grasp)),
                               t_start=t.t_start, t_grasp=t.t_grasp, t_end=end,
                               gaze_t=s.t[lo:hi].tolist(), gaze_aoi=aoi))
    return out


def markdown(recs):
    """docs/CALIBRATION.md's tables, per operator and pooled."""
    from gaze_intent_experiments.calibration import (PAPER_PICK_SUCCESS, SEMANTIC, gaze_shares,
                                                     pick_success, picking_times)

    ops = sorted({r.operator for r in recs})
    confs = [c for c in ("lined_up", "triangle") if any(r.configuration == c for r in recs)]
    groups = [(op, [r for r in recs if r.operator == op]) for op in ops] + [("all", recs)]
    L = ["| operator | configuration | pick success % pos 0 / 1 / 2 (n) | picking time s pos 0 / "
         "1 / 2 | whole-trial success % | clean % |", "|---|---|---|---|---|---|"]
    for op, rs in groups:
        for c in confs:
            rc = [r for r in rs if r.configuration == c]
            ps = pick_success(rc, c, 3)
            pt = picking_times(rc, c, 3)
            clean = [r.success and r.grasp_attempts == 1 and r.failure_reason == 0 for r in rc]
            L.append("| %s | %s | %s | %s | %.0f | %.0f |" % (
                op, c, " / ".join("%.0f (%d)" % (v, n) for v, n in ps),
                " / ".join("%.1f" % m for m, _, _ in pt),
                100.0 * np.mean([r.success for r in rc]), 100.0 * np.mean(clean)))
    for c in confs:
        L.append("| paper | %s | %s | | | |"
                 % (c, " / ".join("%.1f" % v for v in PAPER_PICK_SUCCESS[c])))
    for phase in ("pick", "place"):
        L += ["", "Gaze share in the %s phase, %% (%s):" % (phase, ", ".join(SEMANTIC)), "",
              "| operator | configuration | " + " | ".join(SEMANTIC) + " |",
              "|---|---|" + "---|" * len(SEMANTIC)]
        for op, rs in groups:
            for c in confs:
                sh = gaze_shares([r for r in rs if r.configuration == c], phase)
                L.append("| %s | %s | %s |"
                         % (op, c, " | ".join("%.1f" % sh[k] for k in SEMANTIC)))
    return "\n".join(L)


def main(argv=None):
    from gaze_intent_experiments.calibration import print_reports

    from ..intent.dataset import load_trials

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bags", required=True)
    ap.add_argument("--json", default="")
    ap.add_argument("--markdown", action="store_true",
                    help="print docs/CALIBRATION.md's tables instead")
    ap.add_argument("--jobs", type=int, default=1, help="read the bags in this many processes")
    a = ap.parse_args(argv)
    recs = records_from_trials(load_trials(a.bags, a.jobs))
    if a.markdown:
        print(markdown(recs))
        return 0
    print_reports(recs, {c: 3 for c in sorted({r.configuration for r in recs})}, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
