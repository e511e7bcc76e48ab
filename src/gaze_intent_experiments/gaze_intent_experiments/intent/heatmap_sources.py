"""Where the heat map's distance error comes from (issue 17): a breakdown of the thesis' metric.

    python -m gaze_intent_experiments.intent.heatmap_sources --bags BAGS --models MODELS \
        --out OUT.json [--cache DIR] [--only M1,M3] [--stride 4]     (and OUT.md, a table)

The same test samples and the same metric as `evaluate_heatmap` (the peak's
distance to the goal in cells, every STRIDE-th sample of every phase of the
GHMM split's test trials), cut by what could explain it:

- the operator and the action (pick / place);
- the phase's progress: the first 30 % against the rest;
- whether the operator's gaze has reached the goal yet in this phase (a valid
  gaze point within REVEAL_M of the goal at or before the sample: the ray's
  point at the cylinders' mid-height for a pick, on the table for a place,
  `inputs.GAZE_MID_Z`): before that the gaze has not named the goal, and the
  simulated operator's hand sets off toward it only after its eye, so little
  in the inputs tells the goal from the other candidates yet;
- where the peak lies: on the goal's candidate (its mask, the readout's), on
  another candidate of the same action, or on none.

Per group it reports the mean distance and each part's share of the samples
and of the summed error; the mean after the reveal is the part of the error a
better network could still remove.
"""
import argparse
import json
import os
import sys

import numpy as np

from gaze_intent_core.learned.heatmap import HeatmapModel, peak_error_cells
from gaze_intent_core.learned.heatmap_estimator import masks_of
from gaze_intent_core.learned.heatmap_train import window_set
from gaze_intent_core.learned.inputs import FEATURES, TABLE_HALF_X, TABLE_HALF_Y

from .evaluate_heatmap import STRIDE
from .train import load_config
from .train_heatmap import DEFAULT_CACHE, MODELS, load_features, model_path, split_keys

# a cylinder's radius (5 cm) and a little: the gaze point is on the object
REVEAL_M = 0.06
EARLY = 0.3
GV = FEATURES.index("gaze_valid")
# the gaze point on the goal's height: a cylinder's body (pick), a disk on the table (place)
GAZE_XY = {"pick": (FEATURES.index("gaze_mx"), FEATURES.index("gaze_my")),
           "place": (FEATURES.index("gaze_x"), FEATURES.index("gaze_y"))}


def revealed_rows(X, i0, i1, goal_xy, action, radius_m=REVEAL_M):
    """(i1 - i0,) bool: the gaze has been within `radius_m` of the goal at or before each row of
    the phase [i0, i1) (rows of `heatmap_data.BagFeatures.X`; `action` pick or place)."""
    g = X[i0:i1]
    gx, gy = GAZE_XY[action]
    xy = np.stack([g[:, gx] * TABLE_HALF_X, g[:, gy] * TABLE_HALF_Y], axis=1)
    on = (g[:, GV] > 0.5) & (np.hypot(*(xy - np.asarray(goal_xy)).T) <= radius_m)
    return np.maximum.accumulate(on) if len(on) else on


def sample_table(model, bfs, trials, stride=STRIDE, batch=4096):
    """Per scored sample: err, action, progress, operator, revealed, peak_on (0 goal, 1 other
    candidate of the action, 2 none)."""
    keys = {t.key for t in trials}
    data = window_set(bfs, lambda g: g.key in keys, stride=stride)
    phases = [(bf, g, action, i0, i1) for bf in bfs for g in bf.trials if g.key in keys
              for action, _label, i0, i1 in g.phases if len(range(i0, i1, stride))]
    n = len(data)
    err, peak_on = np.empty(n), np.empty(n, dtype=int)
    revealed = np.zeros(n, dtype=bool)
    operator = np.empty(n, dtype=object)
    for i in range(0, n, batch):
        idx = np.arange(i, min(i + batch, n))
        hm = model.predict(data.windows(idx, model.history)).reshape(len(idx), -1)
        err[idx] = peak_error_cells(hm, data.goal[idx])
        peak = hm.argmax(axis=1)
        for ph in np.unique(data.phase[idx]):
            sel = idx[data.phase[idx] == ph]
            _bf, g, action, _i0, _i1 = phases[ph]
            masks = masks_of(g.pick, g.place)
            own = range(len(g.pick)) if action == "pick" else range(len(g.pick), len(masks))
            goal = g.pick_target if action == "pick" else len(g.pick) + g.place_target
            hit = masks[:, peak[sel - i]] > 0.5           # (K, len(sel))
            other = hit[[k for k in own if k != goal]].any(axis=0)
            peak_on[sel] = np.where(hit[goal], 0, np.where(other, 1, 2))
    for ph, (bf, g, action, i0, i1) in enumerate(phases):
        sel = np.flatnonzero(data.phase == ph)
        rev = revealed_rows(bf.X, i0, i1, g.goal(action), action)
        revealed[sel] = rev[data.row[sel] - i0]
        operator[sel] = g.participant
    return dict(err=err, action=data.action, progress=data.progress, operator=operator,
                revealed=revealed, peak_on=peak_on)


def _part(err, m, total):
    return {"share_samples": float(m.mean()) if len(m) else None,
            "share_error": float(err[m].sum() / total) if total > 0 else None,
            "mean": float(err[m].mean()) if m.any() else None}


def breakdown(s):
    """The module docstring's cuts of one sample table (`sample_table`)."""
    err = s["err"]
    total = float(err.sum())
    out = {"n": int(len(err)), "mean": float(err.mean()) if len(err) else None,
           "before_reveal": _part(err, ~s["revealed"], total),
           "after_reveal": _part(err, s["revealed"], total),
           "early": _part(err, s["progress"] < EARLY, total),
           "late": _part(err, s["progress"] >= EARLY, total),
           "peak_on_goal": _part(err, s["peak_on"] == 0, total),
           "peak_on_other_candidate": _part(err, s["peak_on"] == 1, total),
           "peak_on_no_candidate": _part(err, s["peak_on"] == 2, total)}
    for a, name in ((0, "pick"), (1, "place")):
        m = s["action"] == a
        out[name] = {"mean": float(err[m].mean()) if m.any() else None,
                     "after_reveal": float(err[m & s["revealed"]].mean())
                     if (m & s["revealed"]).any() else None,
                     "before_reveal_share": float((~s["revealed"][m]).mean()) if m.any()
                     else None}
    out["by_operator"] = {str(op): float(err[s["operator"] == op].mean())
                          for op in sorted(set(s["operator"]))}
    return out


def analyse(bags, models_dir, cfg, names, cache=DEFAULT_CACHE, stride=STRIDE, log=print):
    """{model: {configuration: {"unseen"|"seen": breakdown}}} on the GHMM split's test trials."""
    import torch

    torch.set_num_threads(1)
    bfs = load_features(bags, cache, 1, log)
    _train, test = split_keys(bfs, cfg)
    ops = set(cfg["training_operators"])
    res = {}
    for name in names:
        model = HeatmapModel.load(model_path(models_dir, name))
        for c, keys in sorted(test.items()):
            trials = [g for bf in bfs for g in bf.trials if g.key in set(keys)]
            s = sample_table(model, bfs, trials, stride)
            seen = np.isin(s["operator"].astype(str), sorted(ops))
            res.setdefault(name, {})[c] = {
                grp: breakdown({k: v[m] for k, v in s.items()})
                for grp, m in (("unseen", ~seen), ("seen", seen)) if m.any()}
            u = res[name][c].get("unseen", {})
            log("%s %-9s unseen: mean %.2f cells; before the gaze reached the goal %.0f %% of "
                "samples, %.0f %% of the error; after it %.2f cells"
                % (name, c, u.get("mean", np.nan), 100 * u["before_reveal"]["share_samples"],
                   100 * u["before_reveal"]["share_error"], u["after_reveal"]["mean"]))
    return res


def report_lines(res, command):
    """A markdown table of `analyse`'s result, the unseen operators' rows."""
    pct = (lambda v: "-" if v is None else "%.0f" % (100 * v))  # noqa: E731
    num = (lambda v: "-" if v is None else "%.2f" % v)  # noqa: E731
    L = ["# Where the heat map's distance error comes from (op3/op4)", "", "    " + command, "",
         "Distance from the peak to the goal [cells], mean over the scored samples. 'revealed': "
         "the gaze has come within %.0f cm of the goal in this phase (pick: the ray's point at "
         "the cylinders' mid-height; place: on the table). Peak on another candidate: the wrong "
         "object (a decision error), on none: between objects." % (100 * REVEAL_M), "",
         "| model | configuration | mean | before revealed: samples % / error % | "
         "after revealed | first 30 % of the action | rest | pick | place | "
         "peak on another candidate: samples % / error % | peak on none: samples % | "
         "per operator |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name in sorted(res):
        for c, groups in sorted(res[name].items()):
            b = groups.get("unseen")
            if not b:
                continue
            L.append("| %s | %s | %s | %s / %s | %s | %s | %s | %s | %s | %s / %s | %s | %s |" % (
                name, c, num(b["mean"]), pct(b["before_reveal"]["share_samples"]),
                pct(b["before_reveal"]["share_error"]), num(b["after_reveal"]["mean"]),
                num(b["early"]["mean"]), num(b["late"]["mean"]), num(b["pick"]["mean"]),
                num(b["place"]["mean"]), pct(b["peak_on_other_candidate"]["share_samples"]),
                pct(b["peak_on_other_candidate"]["share_error"]),
                pct(b["peak_on_no_candidate"]["share_samples"]),
                ", ".join("%s %.2f" % kv for kv in b["by_operator"].items())))
    return L


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bags", required=True)
    ap.add_argument("--models", required=True)
    ap.add_argument("--out", required=True, help="the breakdown as JSON")
    ap.add_argument("--config", default=None)
    ap.add_argument("--cache", default=DEFAULT_CACHE)
    ap.add_argument("--only", default=None, help="comma-separated subset of M1..M6")
    ap.add_argument("--stride", type=int, default=STRIDE)
    a = ap.parse_args(argv)
    try:
        cfg = load_config(a.config)
        names = a.only.split(",") if a.only else [m[0] for m in MODELS]
        res = analyse(a.bags, a.models, cfg, names, a.cache, a.stride)
    except (FileNotFoundError, ValueError) as exc:
        print("error: %s" % exc, file=sys.stderr)
        return 2
    with open(a.out, "w", encoding="utf-8") as f:
        json.dump(res, f, indent=1, sort_keys=True)
    md = os.path.splitext(a.out)[0] + ".md"
    command = "python -m gaze_intent_experiments.intent.heatmap_sources " + " ".join(
        sys.argv[1:] if argv is None else argv)
    with open(md, "w", encoding="utf-8") as f:
        f.write("\n".join(report_lines(res, command)) + "\n")
    print("wrote %s and %s" % (a.out, md))
    return 0


if __name__ == "__main__":
    sys.exit(main())
