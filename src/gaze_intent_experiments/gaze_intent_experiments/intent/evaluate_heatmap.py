"""Evaluate the six LSTM heat-map models (seed 001, issue 17) on bags, beside the GHMMs.

    python -m gaze_intent_experiments.intent.evaluate_heatmap --bags BAGS --models MODELS --report
    NAME \
        [--extra-bags DIR] [--cache DIR]

Test trials: the GHMM split's (`train_heatmap.split_keys`: the same clean test
trials per configuration and operator as intent.evaluate), scored per sample
of every pick and place phase (every STRIDE-th) with the window ending there. Groups: the unseen
operators (not training operators: op3, op4) and the seen ones (op1, op2's
test trials, never trained on). `--extra-bags` adds bags of other arrangements
(arc_5x4), every clean trial of them a test trial, scored by models never
trained on that arrangement.

The thesis' metrics per model: the distance from the heat map's most probable
cell to the goal, in cells, and KL(label || prediction), mean and standard
deviation over samples, per action, and over time within the action (10 bins
of the phase's progress, the thesis' Fig. 4.5).

The readout to intentions (`heatmap_estimator.readout`, the live code): each
candidate's mass, the action's candidates only (the grasp state), a winner
when its mass exceeds the threshold; accuracy, predictability and confusion
come from the GHMMs' code (`kappa.ScoredSet`, `metrics.Tally`), at the fixed
DEFAULT_THRESHOLD (chosen a priori: more than half the mass on one candidate;
the training trials are the training operators' only calibration data, so no
threshold is fitted) and over thresholds (the κ curve).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

from gaze_intent_core.intent.kappa import ScoredSet, curve
from gaze_intent_core.learned.heatmap import (HeatmapModel, gaussian_labels, kl_divergence,
                                              peak_error_cells)
from gaze_intent_core.learned.heatmap_estimator import (DEFAULT_THRESHOLD, GRASP_COLUMN, masks_of,
                                                        readout)
from gaze_intent_core.learned.heatmap_train import window_set

from .train import load_config
from .train_heatmap import DEFAULT_CACHE, MODELS, load_features, model_path, split_keys

PROGRESS_BINS = 10
# Every STRIDE-th sample of a phase is scored (25 Hz of the 100 Hz stream): neighbouring windows
# share 24 of 25 rows, so the pooled rates change little, and six models stay within minutes.
STRIDE = 4
# the ScoredSet's key for the heat map's one "window" (25 steps of 10 ms)
READOUT_WINDOW = 0.25


def score_trials(model, bfs, trials, training_ops, stride=1, batch=4096):
    """Per scored sample of the trials' phases (every `stride`-th): err, kl, progress, action,
    group; and
    the readout's ScoredSet."""
    keys = {t.key for t in trials}
    data = window_set(bfs, lambda g: g.key in keys, stride=stride)
    by_key = {t.key: t for t in trials}
    # which trial / phase each sample belongs to, in window_set's order
    phase_info = [(g, action, label) for bf in bfs for g in bf.trials if g.key in keys
                  for action, label, i0, i1 in g.phases if len(range(i0, i1, stride))]
    n = len(data)
    err, kl = np.empty(n), np.empty(n)
    best, top = np.empty(n, dtype=int), np.empty(n)
    for i in range(0, n, batch):
        idx = np.arange(i, min(i + batch, n))
        hm = model.predict(data.windows(idx, model.history))
        err[idx] = peak_error_cells(hm, data.goal[idx])
        kl[idx] = kl_divergence(gaussian_labels(data.goal[idx]), hm)
        for ph in np.unique(data.phase[idx]):
            sel = idx[data.phase[idx] == ph]
            g = phase_info[ph][0]
            grasp = np.array([data.rows[b][r, GRASP_COLUMN] for b,
                              r in zip(data.bag[sel], data.row[sel])]) >= 0.5
            mass, _ = readout(hm[sel - i], grasp, len(g.pick), masks_of(g.pick, g.place),
                              DEFAULT_THRESHOLD)
            best[sel] = mass.argmax(axis=1)
            top[sel] = mass.max(axis=1)
    intents = None
    truth = np.empty(n, dtype=int)
    labels, groups = [], []
    for ph, (g, action, label) in enumerate(phase_info):
        names = (["pick_%d" % k for k in range(len(g.pick))]
                 + ["place_%d" % k for k in range(len(g.place))])
        if intents is None:
            intents = names
        elif names != intents:
            raise ValueError("trials with different candidates in one set (%s vs %s)" % (names,
                                                                                         intents))
        truth[data.phase == ph] = intents.index(label)
        labels.append(label)
        groups.append("seen" if by_key[g.key].participant in training_ops else "unseen")
    st = ScoredSet(intents or [], truth, data.phase.copy(), labels, groups, {READOUT_WINDOW: best},
                   {READOUT_WINDOW: top})
    group = np.array([groups[p] for p in data.phase]) if n else np.zeros(0, dtype=str)
    return dict(err=err, kl=kl, progress=data.progress, action=data.action, group=group, scored=st)


def _stats(x):
    x = np.asarray(x, dtype=float)
    return {"mean": float(x.mean()), "std": float(x.std()), "median": float(np.median(x)),
            "n": int(len(x))} \
        if len(x) else None


def _over_time(v, bins):
    """The mean of `v` per progress bin (None where a bin has no sample)."""
    return [float(v[bins == b].mean()) if (bins == b).any() else None
            for b in range(PROGRESS_BINS)]


def summarize(s, threshold=DEFAULT_THRESHOLD):
    """The metrics block of one model on one configuration (see the module docstring)."""
    from .evaluate import _block

    out = {}
    for grp in ("unseen", "seen"):
        m = s["group"] == grp
        if not m.any():
            continue
        g = {"distance_cells": _stats(s["err"][m]), "kl": _stats(s["kl"][m])}
        for a, name in ((0, "pick"), (1, "place")):
            ma = m & (s["action"] == a)
            bins = np.minimum((s["progress"][ma] * PROGRESS_BINS).astype(int), PROGRESS_BINS - 1)
            g[name] = {"distance_cells": _stats(s["err"][ma]), "kl": _stats(s["kl"][ma]),
                       "over_time": {"distance_cells": _over_time(s["err"][ma], bins),
                                     "kl": _over_time(s["kl"][ma], bins)}}
        out[grp] = g
    st = s["scored"]
    if len(st):
        block = _block(st.tallies(READOUT_WINDOW, threshold))
        block["threshold"] = threshold
        block["kappa_curve"] = curve(st.top[READOUT_WINDOW], st.best[READOUT_WINDOW] == st.truth,
                                     extra=[threshold])
        out["readout"] = block
    return out


def evaluate(bags, models_dir, cfg, extra_bags=None, cache=DEFAULT_CACHE, jobs=1, log=print,
             stride=STRIDE):
    """{"models": {name: {configuration: block}}, "dataset": {...}} for every heat-map model file
    found."""
    import torch

    torch.set_num_threads(1)     # a shared machine: one core for the evaluation's torch
    t0 = time.time()
    models = {name: HeatmapModel.load(model_path(models_dir, name)) for name, _, _ in MODELS
              if os.path.exists(model_path(models_dir, name))}
    if not models:
        return None
    bfs = load_features(bags, cache, jobs, log)
    _train, test = split_keys(bfs, cfg)
    sets = {c: [g for bf in bfs for g in bf.trials if g.key in set(keys)] for c,
            keys in test.items()}
    all_bfs = list(bfs)
    if extra_bags:
        xb = load_features(extra_bags, cache, jobs, log)
        all_bfs += xb
        for bf in xb:
            for g in bf.trials:
                if g.clean:
                    sets.setdefault(g.configuration, []).append(g)
    ops = set(cfg["training_operators"])
    res = {}
    for name, model in models.items():
        for c, trials in sorted(sets.items()):
            if not trials:
                continue
            b = summarize(score_trials(model, all_bfs, trials, ops, stride))
            b["trials"] = len(trials)
            res.setdefault(name, {})[c] = b
            u = b.get("unseen") or {}
            r = b.get("readout") or {}
            log("  %s %-9s unseen: distance %.2f cells, KL %.2f | readout accuracy %.3f "
                "predictability %.3f"
                % (name, c, (u.get("distance_cells") or {}).get("mean", float("nan")),
                   (u.get("kl") or {}).get("mean",
                                           float("nan")), r.get("accuracy") or float("nan"),
                   r.get("predictability") or float("nan")))
    meta = {n: {k: m.meta.get(k) for k in ("inputs", "trained_on", "train_trials", "train_samples",
                                           "epochs",
                                           "loss", "train_wall_s")} for n, m in models.items()}
    return {"models": res, "model_files": meta, "threshold": DEFAULT_THRESHOLD, "stride": stride,
            "elapsed_s": round(time.time() - t0, 1)}


def _fmt(v, f="%.2f"):
    return "-" if v is None else f % v


def fig_over_time(path, res, configuration, names):
    from .report import _plt

    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    x = (np.arange(PROGRESS_BINS) + 0.5) / PROGRESS_BINS
    for ax, key, label in ((axes[0], "distance_cells", "distance error [cells]"),
                           (axes[1], "kl", "KL(target||pred)")):
        for name in names:
            u = ((res.get(name) or {}).get(configuration) or {}).get("unseen")
            if not u:
                continue
            both = u["pick"]["over_time"][key] + u["place"]["over_time"][key]
            y = [v if v is not None else np.nan for v in both]
            ax.plot(np.concatenate([x, 1 + x]), y, marker=".", label=name)
        ax.axvline(1.0, color="grey", lw=0.8, ls="--")
        ax.set_xlabel("pick progress | place progress")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7)
    fig.suptitle("%s, unseen operators (thesis Fig. 4.5)" % configuration, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report_lines(report_dir, hm, ghmm_metrics=None):
    """report.md section: the thesis' metrics per model and the readout beside the GHMMs."""
    from .report import figure

    res = hm["models"]
    L = ["", "## LSTM heat map (thesis, seed 001): six models on unseen operators", "",
         "Distance from the heat map's peak to the goal in cells of the 28 x 28 grid and "
         "KL(target || prediction), "
         "mean ± sd and median over the scored samples (every %d-th) of the test phases of the "
         "unseen operators (thesis: under one cell, KL about 0.4; M3 best). M1 hand, M2 gaze, "
         "M3 both on %s; M4-M6 the same on one operator. arc_5x4: models never trained on it." % (
             hm.get("stride", 1), "+".join(sorted({o for m in hm["model_files"].values()
                                                   for o in (m.get("trained_on") or [])}))), "",
         "| model | inputs | trained on | configuration | distance [cells] | median | KL | median "
         "| pick distance | place distance | last 30 % of the pick |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
    configs = sorted({c for r in res.values() for c in r})
    for name in sorted(res):
        mf = hm["model_files"][name]
        for c in configs:
            u = (res[name].get(c) or {}).get("unseen")
            if not u:
                continue
            late = [v for v in u["pick"]["over_time"]["distance_cells"][-3:] if v is not None]
            L.append("| %s | %s | %s | %s | %s ± %s | %s | %s ± %s | %s | %s | %s | %s |" % (
                name, mf["inputs"], "+".join(mf["trained_on"] or []), c,
                _fmt(u["distance_cells"]["mean"]), _fmt(u["distance_cells"]["std"]),
                _fmt(u["distance_cells"]["median"]), _fmt(u["kl"]["mean"]), _fmt(u["kl"]["std"]),
                _fmt(u["kl"]["median"]), _fmt(u["pick"]["distance_cells"]["mean"]),
                _fmt(u["place"]["distance_cells"]["mean"]),
                _fmt(float(np.mean(late)) if late else None)))
    L += ["", "Over time within the action (unseen operators; the thesis' Fig. 4.5):", ""]
    for c in configs:
        for names, tag in ((["M1", "M2", "M3"], "all"), (["M4", "M5", "M6"], "one")):
            L.append(figure(report_dir, "heatmap_over_time_%s_%s.png" % (c, tag), fig_over_time,
                            res, c, names, alt="heat map over time %s %s" % (c, tag)))
    L += ["", "### Readout to intentions beside the GHMMs", "",
          "Each candidate's probability is its heat-map mass (the action's candidates, by the "
          "grasp state); a "
          "prediction when the top mass exceeds %.2f (fixed a priori). Accuracy and "
          "predictability over all test "
          "samples (seen + unseen operators) by the GHMMs' evaluation code; GHMM = semantic at "
          "its calibrated κ "
          "(the paper's predictability) from this report." % hm["threshold"], "",
          "| model | configuration | accuracy | predictability | unseen acc | unseen pred | "
          "semantic GHMM acc | "
          "GHMM pred |", "|---|---|---|---|---|---|---|---|"]
    for name in sorted(res):
        for c in configs:
            r = (res[name].get(c) or {}).get("readout")
            if not r:
                continue
            semantic = ((ghmm_metrics or {}).get("semantic") or {}).get(c) or {}
            g = semantic.get("kappa_calibrated") or {}
            un = (r.get("by_operator") or {}).get("unseen") or {}
            L.append("| %s | %s | %s | %s | %s | %s | %s | %s |" % (
                name, c, _fmt(r["accuracy"], "%.3f"), _fmt(r["predictability"], "%.3f"),
                _fmt(un.get("accuracy"), "%.3f"), _fmt(un.get("predictability"), "%.3f"),
                _fmt(g.get("accuracy_at_paper_predictability"), "%.3f"),
                _fmt(g.get("predictability_at_kappa"), "%.3f")))
    return L


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bags", required=True)
    ap.add_argument("--models", required=True)
    ap.add_argument("--report", required=True, help="writes <reports-dir>/<name>/heatmap.json and "
                                                    "heatmap.md")
    ap.add_argument("--reports-dir",
                    default=os.path.join(os.environ.get("GAZE_INTENT_ROOT", os.getcwd()),
                                         "reports"))
    ap.add_argument("--extra-bags", default=None, help="bags of other arrangements (every clean "
                                                       "trial tested)")
    ap.add_argument("--config", default=None)
    ap.add_argument("--cache", default=DEFAULT_CACHE)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--stride", type=int, default=STRIDE,
                    help="score every n-th sample of a phase")
    a = ap.parse_args(argv)
    try:
        cfg = load_config(a.config)
        hm = evaluate(a.bags, a.models, cfg, a.extra_bags, a.cache, a.jobs, stride=a.stride)
    except (FileNotFoundError, ValueError) as exc:
        print("error: %s" % exc, file=sys.stderr)
        return 2
    if hm is None:
        print("error: no heat-map model files in %s" % a.models, file=sys.stderr)
        return 2
    out = os.path.join(a.reports_dir, a.report)
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "heatmap.json"), "w", encoding="utf-8") as f:
        json.dump(hm, f, indent=1, sort_keys=True)
    ghmm = None
    if os.path.exists(os.path.join(out, "metrics.json")):
        with open(os.path.join(out, "metrics.json"), encoding="utf-8") as f:
            ghmm = json.load(f)
    with open(os.path.join(out, "heatmap.md"), "w", encoding="utf-8") as f:
        f.write("\n".join(report_lines(out, hm, ghmm)).lstrip() + "\n")
    print("wrote %s/heatmap.json and heatmap.md" % out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
