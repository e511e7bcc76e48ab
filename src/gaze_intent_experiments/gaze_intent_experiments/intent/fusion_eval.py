"""Fit and evaluate the fused gaze + hand estimator (issue 17, seed 003) beside the naive GHMM.

    python -m gaze_intent_core.intent.fusion_eval --bags BAGS [--models models] \
        [--out models/fused.npz] [--report reports/fusion] [--cache FILE.npz] [--jobs 2]

Protocol (config/training.yaml's split, `dataset.split_trials`): the naive
GHMM (`models/naive.npz`, trained on the first 40 clean lined-up trials of
op1 and op2) gives the gaze likelihood at each configuration's Δt
(`paper.DEFAULT_WINDOW_S`). The fusion's weights, hand horizon and κ are fitted
on the calibration sets only (op1 and op2's clean trials that are neither the
GHMM's training nor test, both configurations): the GHMM's scores on its own
training trials are better than on any other, and weights fitted there would
trust the gaze too much. κ is the posterior threshold at which the
calibration set's predictability is TARGET_PREDICTABILITY. Everything is
reported on the test sets, split into the training operators' held-out trials
("seen") and op3 / op4 ("unseen"), through the GHMMs' evaluation code
(`kappa.ScoredSet`, `kappa.curve`, `metrics.Tally`). The GHMM is scored at its
calibrated κ (the paper's predictability on the same calibration set, as
`make eval`).

Time to the first stable correct prediction: per action, the time from the
phase start to the first sample from which the prediction is right for
STABLE_S without a break (the arbitration's `stable_s`); an action where that
never happens counts as never (above every time, in the median).

Prior (seed 003): per test trial the prior learned by EM from the same
operator's clean trials recorded before it (`prior.OperatorPrior`, features
of the chosen cylinder and place disk against those of every candidate offered),
against the uniform prior the weights were fitted with; and the synthetic known-preference sweep
over the number of
candidates (`prior_synthetic.sweep`).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

from gaze_intent_core.intent.kappa import ScoredSet, curve, kappa_for_predictability, trial_indices
from gaze_intent_core.intent.models import load_model
from gaze_intent_core.intent.scoring import StreamScores
from gaze_intent_core.learned import prior_synthetic
from gaze_intent_core.learned.fusion import (AOI_MEMORY_S, FEATURES, Candidates, FusionModel,
                                             aoi_columns,
                                             aoi_features, fit_weights, gaze_features,
                                             hand_features, log_posterior, stack_features)
from gaze_intent_core.learned.prior import OperatorPrior

from . import paper
from .dataset import find_bags
from .fusion_data import load_fusion_trials
from .train import load_config, split_of

CONFIGS = ("lined_up", "triangle")
HORIZONS_S = (0.2, 0.4, 0.7, 1.0, 1.5)
# the distance term's caps tried (None: uncapped); a hand beyond the cap from every goal is equally
# far from all of them (fusion.hand_features)
DISTANCE_CAPS_M = (0.15, 0.2, 0.25, 0.3, 0.4, None)
AOI_WINDOW_S = 0.3              # the AoI term's window: a fixation's span, short beside the GHMM's
TARGET_PREDICTABILITY = 0.8     # the goal: accuracy >= 95 % at predictability >= 80 %
STABLE_S = 0.3                  # arbitration core's stable_s default
RATE_HZ = 100.0
# every 3rd calibration sample enters the fit (neighbours are near copies)
FIT_STRIDE = 3
RELIABILITY_BINS = 10


def trial_block(ft, model, window_s):
    """The arrays of one trial's action samples: GHMM log-likelihoods, hand, grasp, truth."""
    tr, s = ft.trial, ft.trial.stream
    ks = trial_indices(tr)
    sc = StreamScores(model, s, ks, window_s, RATE_HZ)
    ll, n = sc.logliks(window_s)
    index = {name: i for i, name in enumerate(sc.intents)}
    truth = np.concatenate([np.full(p.n_samples, index[p.label]) for p in tr.phases])
    phase = np.concatenate([np.full(p.n_samples, j) for j, p in enumerate(tr.phases)])
    t0 = np.concatenate([np.full(p.n_samples, p.t0) for p in tr.phases])
    # the history the features reach back into: the hand horizon, and the AoI window at any
    # validity (2 s before the first action sample)
    lo = int(np.searchsorted(s.t, s.t[ks[0]] - max(max(HORIZONS_S) + 0.5, 2.0)))
    hi = ks[-1] + 1
    cols = aoi_columns(s.layout, sc.intents)
    return dict(key=tr.key, participant=tr.participant, configuration=tr.configuration,
                intents=sc.intents,
                labels=[p.label for p in tr.phases], t=s.t[ks], t_rel=s.t[ks] - t0, ll=ll, n=n,
                grasp=s.grasp[ks], hand=ft.hand[ks], truth=truth, phase=phase, kpos=ks - lo,
                hist_t=s.t[lo:hi], hist_hand=ft.hand[lo:hi], hist_aoi=s.likelihoods[lo:hi][:,
                                                                                           cols],
                hist_valid=s.valid[lo:hi], cands=ft.candidates, start=tr.t_start)


def hand_then(b, horizon_s):
    """The hand position horizon_s before each sample (latest at or before; NaN before the
    history)."""
    k = np.searchsorted(b["hist_t"], b["t"] - horizon_s, side="right") - 1
    out = np.full((len(k), 3), np.nan)
    ok = k >= 0
    out[ok] = b["hist_hand"][k[ok]]
    return out


def features(b, horizon_s, distance_cap_m=None):
    """(N, K, F) signed fusion features of a trial block."""
    K = len(b["intents"])
    aoi = [aoi_features(b["hist_aoi"], b["hist_valid"], np.arange(K),
                        round(w * RATE_HZ))[b["kpos"]] for w in (AOI_WINDOW_S,) + AOI_MEMORY_S]
    return stack_features(gaze_features(b["ll"], b["n"]), aoi[0],
                          hand_features(b["hand"], hand_then(b, horizon_s), b["grasp"],
                                        b["cands"], distance_cap_m), np.stack(aoi[1:], axis=2))


_ARRAYS = ("t", "t_rel", "ll", "n", "grasp", "hand", "truth", "phase", "kpos", "hist_t",
           "hist_hand", "hist_aoi", "hist_valid")
_CANDS = ("xy", "color", "size", "action")


def save_blocks(path, blocks):
    """A list of trial blocks as an .npz of arrays plus a JSON member (no pickle)."""
    arrays, meta = {}, []
    for i, b in enumerate(blocks):
        for k in _ARRAYS:
            arrays["%d/%s" % (i, k)] = np.asarray(b[k])
        for k in _CANDS:
            arrays["%d/c_%s" % (i, k)] = getattr(b["cands"], k)
        meta.append({k: b[k] for k in ("key", "participant", "configuration", "intents", "labels",
                                       "start")})
    arrays["blocks.json"] = np.array(json.dumps(meta))
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    np.savez(path, **arrays)


def load_blocks_file(path):
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["blocks.json"]))
        out = []
        for i, m in enumerate(meta):
            b = dict(m, **{k: z["%d/%s" % (i, k)] for k in _ARRAYS})
            b["cands"] = Candidates(list(m["intents"]), *[z["%d/c_%s" % (i, k)] for k in _CANDS])
            out.append(b)
    return out


def fit(blocks, log=print):
    """(weights, horizon_s, distance_cap_m, {"horizon/cap": NLL}) on the fitting blocks (uniform
    prior): the pair of HORIZONS_S x DISTANCE_CAPS_M of the lowest NLL."""
    best, table = None, {}
    y = np.concatenate([b["truth"][::FIT_STRIDE] for b in blocks])
    for h in HORIZONS_S:
        for cap in DISTANCE_CAPS_M:
            X = np.concatenate([features(b, h, cap)[::FIT_STRIDE] for b in blocks])
            w, nll = fit_weights(X, y, np.zeros(X.shape[:2]))
            table["%g/%s" % (h, cap)] = nll
            log("  horizon %.1f s, distance cap %s m: NLL %.4f, weights %s"
                % (h, cap, nll, np.round(w, 3).tolist()))
            if best is None or nll < best[3]:
                best = (w, h, cap, nll)
    return best[0], best[1], best[2], table


def posterior(b, weights, horizon_s, distance_cap_m, log_prior=None):
    lp = np.zeros(len(b["intents"])) if log_prior is None else log_prior
    return np.exp(log_posterior(features(b, horizon_s, distance_cap_m), weights, lp))


def scored(blocks, best, top, training_ops):
    """A kappa.ScoredSet of per-sample (best, top) arrays of the blocks, window key 0."""
    truth, seq, labels, groups = [], [], [], []
    for b in blocks:
        truth.append(b["truth"])
        seq.append(b["phase"] + len(labels))
        labels += b["labels"]
        groups += ["seen" if b["participant"] in training_ops else "unseen"] * len(b["labels"])
    return ScoredSet(list(blocks[0]["intents"]), np.concatenate(truth), np.concatenate(seq),
                     labels, groups, {0: np.concatenate(best)}, {0: np.concatenate(top)})


def ghmm_best_top(b):
    ll = np.where(np.isfinite(b["ll"]), b["ll"], -np.inf)
    best = np.argmax(ll, axis=1)
    top = np.where(b["n"] > 0, ll[np.arange(len(ll)), best], -np.inf)
    return best, top


def first_stable(b, pred, stable_n):
    """Per phase: seconds from its start to the first sample right for stable_n samples in a row,
    inf
    if none."""
    out = []
    for j in range(len(b["labels"])):
        m = b["phase"] == j
        ok = (pred[m] == b["truth"][m]).astype(int)
        run = np.convolve(ok, np.ones(stable_n, int),
                          "valid") if len(ok) >= stable_n else np.zeros(0)
        hit = np.flatnonzero(run == stable_n)
        out.append(float(b["t_rel"][m][hit[0]]) if len(hit) else float("inf"))
    return out


def timing(blocks, preds):
    stable_n = int(round(STABLE_S * RATE_HZ))
    ts = np.array([x for b, p in zip(blocks, preds) for x in first_stable(b, p, stable_n)])
    fin = np.isfinite(ts)
    return {"median_s": float(np.median(ts)) if len(ts) else float("nan"),
            "mean_reached_s": float(ts[fin].mean()) if fin.any() else float("nan"),
            "reached": float(fin.mean()) if len(ts) else float("nan"), "actions": int(len(ts))}


def reliability(probs, truth, bins=RELIABILITY_BINS):
    """Reliability diagram of the top posterior: per bin (confidence, accuracy, samples) and
    ECE."""
    conf = probs.max(axis=1)
    hit = probs.argmax(axis=1) == truth
    edges = np.linspace(1.0 / probs.shape[1], 1.0, bins + 1)
    idx = np.clip(np.searchsorted(edges, conf, side="right") - 1, 0, bins - 1)
    rows, ece = [], 0.0
    for i in range(bins):
        m = idx == i
        if not m.any():
            continue
        c, a = float(conf[m].mean()), float(hit[m].mean())
        rows.append({"lo": float(edges[i]), "hi": float(edges[i + 1]), "confidence": c,
                     "accuracy": a, "samples": int(m.sum())})
        ece += m.sum() / len(conf) * abs(a - c)
    return {"bins": rows, "ece": float(ece)}


# fewer earlier trials: the uniform prior (a mixture of a few points is noise)
PRIOR_MIN_TRIALS = 10


def learned_log_priors(blocks_all, floor=0.05):
    """{trial key: log prior (K,)}: per trial, the prior learned from the clean trials its operator
    recorded before it in the same configuration (one bag: the scene's positions), the features of
    the
    chosen pick cylinder and place disk against those of every candidate offered; uniform before
    PRIOR_MIN_TRIALS such trials."""
    out = {}
    groups = {}
    for b in blocks_all:
        groups.setdefault((b["participant"], b["configuration"]), []).append(b)
    for (op, _), bs in groups.items():
        chosen, offered = [], []
        for n, b in enumerate(sorted(bs, key=lambda b: b["start"])):
            pr = (OperatorPrior.fit(np.array(chosen), floor=floor, operator=op,
                                    offered_features=np.array(offered))
                  if n >= PRIOR_MIN_TRIALS else OperatorPrior())
            F = b["cands"].features()
            out[b["key"]] = np.log(pr.probabilities(F))
            offered.extend(F)
            for lab in b["labels"]:
                chosen.append(F[b["intents"].index(lab)])
    return out


def summary_block(ss, kappa, training_ops, blocks, probs_or_pred):
    """Accuracy / predictability of seen / unseen / all at κ, the κ curve, time to first stable."""
    talls = ss.tallies(0, kappa)
    out = {"kappa": float(kappa)}
    for g, t in talls.items():
        if t is not None:
            s = t.summary()
            out[g] = {k: s[k] for k in ("accuracy", "predictability", "samples", "sequences",
                                        "labels", "confusion", "no_prediction")}
    pred = ss.predictions(0, kappa)
    cuts = np.cumsum([0] + [len(b["t"]) for b in blocks])
    preds = [pred[cuts[i]:cuts[i + 1]] for i in range(len(blocks))]
    for g in ("all", "unseen", "seen"):
        sel = [i for i, b in enumerate(blocks)
               if g == "all" or (b["participant"] in training_ops) == (g == "seen")]
        out.setdefault(g,
                       {})["first_stable_correct"] = timing([blocks[i] for i in sel],
                                                            [preds[i] for i in sel])
    unseen = np.concatenate([np.full(len(b["t"]),
                                     b["participant"] not in training_ops) for b in blocks])
    out["kappa_curve_unseen"] = curve(ss.top[0][unseen], (ss.best[0] == ss.truth)[unseen],
                                      extra=[kappa])
    return out


def load_blocks(bags, models_dir, cfg, jobs, log, cache=""):
    """({(role, configuration): [block]}, every clean trial's block). `cache`: an .npz of the
    blocks
    (and a .roles.json of the split beside it) read if it exists, else written."""
    model = load_model(os.path.join(models_dir, "naive.npz"), expect_kind="naive")
    roles_path = cache + ".roles.json" if cache else ""
    if cache and os.path.exists(cache) and os.path.exists(roles_path):
        every = load_blocks_file(cache)
        with open(roles_path, encoding="utf-8") as f:
            roles = json.load(f)
        log("read %d trial blocks from %s" % (len(every), cache))
    else:
        t0 = time.time()
        fts = load_fusion_trials(find_bags(bags), jobs=jobs)
        log("read %d trials in %.0f s" % (len(fts), time.time() - t0))
        split = split_of([ft.trial for ft in fts], cfg)
        trained = set(model.metadata.get("training", {}).get("trials", []))
        roles = {"%s/%s" % (role, c): [t.key for t in sets.get(c, []) if t.key not in trained]
                 for role, sets in (("calibration", split.calibration),
                                    ("test", split.test)) for c in CONFIGS}
        every = [trial_block(ft, model, paper.DEFAULT_WINDOW_S.get(ft.trial.configuration, 0.9))
                 for ft in fts if ft.trial.clean]
        if cache:
            save_blocks(cache, every)
            with open(roles_path, "w", encoding="utf-8") as f:
                json.dump(roles, f)
    by_key = {b["key"]: b for b in every}
    blocks = {tuple(k.split("/", 1)): [by_key[key] for key in keys] for k, keys in roles.items()}
    return model, blocks, every


def run(bags, models_dir, out_path, report_dir, jobs=1, log=print, cache=""):
    cfg = load_config(None)
    training_ops = set(cfg["training_operators"])
    model, blocks, every = load_blocks(bags, models_dir, cfg, jobs, log, cache)
    fit_blocks = blocks[("calibration", "lined_up")] + blocks[("calibration", "triangle")]
    if any(b["participant"] not in training_ops for b in fit_blocks):
        raise RuntimeError("a fitting trial is not a training operator's")
    log("fitting on %d calibration trials of %s"
        % (len(fit_blocks), sorted({b["participant"] for b in fit_blocks})))
    weights, horizon, cap, nll = fit(fit_blocks, log)
    cal_top = np.concatenate([posterior(b, weights, horizon, cap).max(axis=1)
                              for b in fit_blocks])
    kappa = kappa_for_predictability(cal_top, TARGET_PREDICTABILITY)
    log("weights %s, horizon %.1f s, distance cap %s m, kappa %.4f"
        % (np.round(weights, 3).tolist(), horizon, cap, kappa))
    log_priors = learned_log_priors(every)
    results = {"weights": dict(zip(FEATURES, weights.tolist())), "horizon_s": horizon,
               "distance_cap_m": cap, "kappa": kappa,
               "fit_nll": {str(k): v for k, v in nll.items()},
               "fit_trials": len(fit_blocks), "target_predictability": TARGET_PREDICTABILITY,
               "stable_s": STABLE_S, "configs": {}}
    for c in CONFIGS:
        test, cal = blocks[("test", c)], blocks[("calibration", c)]
        # GHMM at its calibrated κ (the paper's predictability on this configuration's calibration
        # set)
        gb = [ghmm_best_top(b) for b in test]
        k_ghmm = kappa_for_predictability(np.concatenate([ghmm_best_top(b)[1] for b in cal]),
                                          paper.predictability("naive", c))
        ss_g = scored(test, [x[0] for x in gb], [x[1] for x in gb], training_ops)
        entry = {"ghmm_naive": summary_block(ss_g, k_ghmm, training_ops, test, None),
                 "window_s": paper.DEFAULT_WINDOW_S[c]}
        for name, lp in (("fused_uniform", None), ("fused_learned_prior", log_priors)):
            P = [posterior(b, weights, horizon, cap,
                           None if lp is None else lp[b["key"]]) for b in test]
            ss = scored(test, [p.argmax(axis=1) for p in P], [p.max(axis=1) for p in P],
                        training_ops)
            e = summary_block(ss, kappa, training_ops, test, None)
            unseen = np.concatenate([np.full(len(b["t"]),
                                             b["participant"] not in training_ops) for b in test])
            e["reliability_unseen"] = reliability(np.concatenate(P)[unseen], ss.truth[unseen])
            # the GHMM's operating point, for a like-for-like time comparison
            k_same = kappa_for_predictability(ss.top[0][unseen],
                                              entry["ghmm_naive"]["unseen"]["predictability"])
            e["at_ghmm_predictability"] = summary_block(ss, k_same, training_ops, test,
                                                        None)["unseen"]
            e["at_ghmm_predictability"]["kappa"] = k_same
            entry[name] = e
        results["configs"][c] = entry
    results["synthetic_prior_sweep"] = {str(k): {"learned": v[0], "uniform": v[1]}
                                        for k, v in prior_synthetic.sweep().items()}
    gaze_file = os.path.join(models_dir, "naive.npz")
    gaze_rel = (os.path.relpath(gaze_file, os.path.dirname(os.path.abspath(out_path)))
                if out_path else gaze_file)
    fm = FusionModel(weights, horizon, kappa, gaze_rel, paper.DEFAULT_WINDOW_S["lined_up"],
                     AOI_WINDOW_S,
                     metadata={"fit": "calibration sets of %s" % sorted(training_ops),
                               "fit_trials": sorted(b["key"] for b in fit_blocks),
                               "window_s_by_configuration": dict(paper.DEFAULT_WINDOW_S)},
                     distance_cap_m=cap)
    if out_path:
        fm.save(out_path)
        log("wrote %s" % out_path)
    if report_dir:
        from .fusion_report import write_report
        write_report(results, report_dir)
        log("wrote %s" % report_dir)
    return results


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bags", required=True)
    ap.add_argument("--models", default="models")
    ap.add_argument("--out", default="models/fused.npz", help="fusion model file ('' = none)")
    ap.add_argument("--report", default="reports/fusion", help="report folder ('' = none)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--cache", default="", help="trial blocks .npz: read if it exists, else "
                                                "written")
    a = ap.parse_args(argv)
    try:
        res = run(a.bags, a.models, a.out, a.report, a.jobs, cache=a.cache)
    except (ValueError, FileNotFoundError) as exc:
        print("fusion_eval: %s" % exc, file=sys.stderr)
        return 2
    json.dump({c: {m: {g: res["configs"][c][m].get(g, {}).get("accuracy") for g in ("unseen",)}
                   for m in ("ghmm_naive", "fused_uniform")} for c in CONFIGS}, sys.stdout)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
