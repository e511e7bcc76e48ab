"""The v5 report's tables from closed_loop runs (paired designs): python tables.py RUN_DIR... (each with
closed_loop.json + trials.json, off and one assisted mode; a run whose trials.json holds only the assisted
trials takes the off trials from its sibling off/ directory). `python tables.py --by-pick RUN_DIR`: the same per operator and
pick position. Per configuration: success, failed grasps per
trial, times, and the paired differences against off (mean +- standard error over the sessions; time to place
over the sessions successful in both modes, failed grasps over all sessions)."""
import json
import os
import sys
from collections import defaultdict

import numpy as np


def paired(recs, mode, key, both_ok):
    by = defaultdict(dict)
    for r in recs:
        by[(r["operator"], r["configuration"], r.get("session", 0))][r["mode"]] = r
    d, base = [], []
    for v in by.values():
        if mode not in v or "off" not in v:
            continue
        a, b = v[mode][key], v["off"][key]
        if both_ok and (a is None or b is None):
            continue
        d.append(float(a) - float(b))
        base.append(float(b))
    d = np.array(d)
    if len(d) < 2:
        return None
    return len(d), d.mean(), d.std(ddof=1) / np.sqrt(len(d)), float(np.mean(base))


def rows(run):
    j = json.load(open(os.path.join(run, "closed_loop.json")))
    recs = json.load(open(os.path.join(run, "trials.json")))
    if not any(r["mode"] == "off" for r in recs):
        # variants stored without the off trials they were run against (--baseline): the sibling off/ run
        recs += json.load(open(os.path.join(run, "..", "off", "trials.json")))
    mode = [m for m in j if m not in ("off", "_meta")][0]
    out = []
    for conf in ("lined_up", "triangle"):
        sel = [r for r in recs if r["configuration"] == conf]
        o, s = j["off"][conf], j[mode][conf]
        tp = paired(sel, mode, "time_to_place_s", True)
        fg = paired(sel, mode, "failed_grasps", False)
        out.append((conf, os.path.basename(run.rstrip("/")), mode, o, s, tp, fg))
    return out


def by_pick(run):
    """Paired time to place and success per (configuration, operator, pick position): where it helps or hurts."""
    recs = json.load(open(os.path.join(run, "trials.json")))
    if not any(r["mode"] == "off" for r in recs):
        recs += json.load(open(os.path.join(run, "..", "off", "trials.json")))
    mode = [r["mode"] for r in recs if r["mode"] != "off"][0]
    print("| configuration | operator | pick | sessions | success off -> %s | failed grasps off -> %s | "
          "paired time to place s |" % (mode, mode))
    print("|---|---|---|---|---|---|---|")
    for conf in ("lined_up", "triangle"):
        for op in sorted({r["operator"] for r in recs}):
            for pick in (0, 1, 2):
                sel = [r for r in recs if r["configuration"] == conf and r["operator"] == op and r["pick"] == pick]
                offs = [r for r in sel if r["mode"] == "off"]
                ass = [r for r in sel if r["mode"] == mode]
                if not offs or not ass:
                    continue
                tp = paired(sel, mode, "time_to_place_s", True)
                print("| %s | %s | %d | %d | %d -> %d | %d -> %d | %s |" % (
                    conf, op, pick, len(offs), sum(r["success"] for r in offs), sum(r["success"] for r in ass),
                    sum(r["failed_grasps"] for r in offs), sum(r["failed_grasps"] for r in ass),
                    "%+.2f +- %.2f (n=%d)" % (tp[1], tp[2], tp[0]) if tp else "-"))


def main(runs):
    print("| configuration | run | n | success off -> assisted | failed grasps / trial off -> assisted (ratio) | "
          "paired failed grasps | time to place off -> assisted s | paired time to place | grasp -> place s | "
          "bumps / trial | wrong-goal share |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for run in runs:
        for conf, name, mode, o, s, tp, fg in rows(run):
            ratio = s["failed_grasps_per_trial"] / o["failed_grasps_per_trial"] if o["failed_grasps_per_trial"] else float("nan")
            tps = "%+.2f +- %.2f s (%+.1f +- %.1f %%, n=%d)" % (tp[1], tp[2], 100 * tp[1] / tp[3], 100 * tp[2] / tp[3], tp[0]) if tp else "-"
            fgs = "%+.2f +- %.2f" % (fg[1], fg[2]) if fg else "-"
            print("| %s | %s (%s) | %d | %.2f -> %.2f | %.2f -> %.2f (x%.2f) | %s | %.2f -> %.2f | %s | %.2f -> %.2f | %.2f -> %.2f | %.3f |" % (
                conf, name, mode, s["trials"], o["success_rate"], s["success_rate"], o["failed_grasps_per_trial"],
                s["failed_grasps_per_trial"], ratio, fgs, o["time_to_place_s"], s["time_to_place_s"], tps,
                o["place_phase_s"], s["place_phase_s"], o["bumps_per_trial"], s["bumps_per_trial"],
                s["wrong_goal_assist_rate"]))


if __name__ == "__main__":
    if sys.argv[1] == "--by-pick":
        by_pick(sys.argv[2])
    else:
        main(sys.argv[1:])
