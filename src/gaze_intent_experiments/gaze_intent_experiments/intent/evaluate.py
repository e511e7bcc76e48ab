"""Evaluate the trained GHMMs and the fixation baseline on bags; reproduce §4.2-4.5.

    python -m gaze_intent_experiments.intent.evaluate --bags BAGS --models MODELS --report NAME \
        [--reports-dir reports] [--config config/training.yaml] [--window-s 0.9] [--kappa 0]
        [--rate-hz 100]

Test sequences (§4.1): the count-based split of config/training.yaml
(`dataset.split_trials`): lined-up = 8 unseen clean trials of each training
operator plus 24 of op3 and of op4 (128 sequences), triangle = 20 + 20 + 19 + 19
clean trials (156 sequences); a trial a model was trained on (its metadata
lists them) is never tested. Each trial gives a pick and a place sequence;
every sample of a sequence is scored with the window ending at it (windows
reach back before the phase start, as online).

Operating point: the top-level numbers of each model and configuration are at
κ = `kappa` (the paper's κ = 0, the second table); `kappa_calibrated` holds the
like-for-like numbers: κ chosen on the calibration set (the training operators'
other clean trials of that configuration, never a test trial) so that the
predictability there is the paper's (Table 2), and the test accuracy and
predictability at that κ (`kappa` module). `kappa_curve` is the test set's
accuracy-predictability curve over κ; `counts` the sequences per intention of
training, test and calibration. The Fig. 12 sweep (`window_sweep`) gives each
Δt at κ0, at the main window's calibrated κ (`at_kappa_calibrated`) and at κ
recalibrated for that Δt (`at_paper_predictability`); `optimum` gives where
each peaks and the tables at our optimal Δt.

Windows: the GHMM window of a Δt is the live estimator's (`features`
docstring): the last W = round(Δt x rate_hz) valid AoI samples, invalid ones
skipped and not counted, fewer before W have arrived in the stream. rate_hz
is the eye-tracker rate: --rate-hz, else `rate_hz` of the training config,
else rate_hz of config/eye_tracker.yaml (100 Hz); a warning is logged if the
bags' median sample rate differs from it by more than 10 %. Tables 1-2 use
each configuration's optimal Δt of Fig. 12 (`paper.DEFAULT_WINDOW_S`: 0.9 s
= 90 samples lined-up, 1.3 s triangle, 0.9 s otherwise) unless --window-s
fixes one; Fig. 12's sweep runs Δt = 0.3 ... 2.0 s (W = 30 ... 200).

The fixation baseline (Table 3, `fixation`) stays time-based on purpose: the
same AoI most likely since at least t - Δt (seconds, invalid samples
skipped), the paper's definition of a fixation of length Δt.

Writes reports/<NAME>/metrics.json and reports/<NAME>/report.md with PNG figures
(confusion matrices as Figs. 13/16/17, likelihood traces as Fig. 10, the window
sweep as Fig. 12), the paper's numbers (`paper`) beside ours in every table.
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np
import yaml

from . import paper
from .dataset import load_trials, split_counts
from gaze_intent_core.intent.features import window_length
from gaze_intent_core.intent.fixation import fixation_predictions
from gaze_intent_core.intent.kappa import curve, kappa_for_predictability, score_set
from gaze_intent_core.intent.metrics import Tally
from gaze_intent_core.intent.models import MODEL_NAMES, load_model
from ..progress import Progress
from .train import load_config, split_of

CONFIGS = ("lined_up", "triangle")
DEFAULT_RATE_HZ = 100.0     # Pupil Core, config/eye_tracker.yaml


def eye_tracker_rate_hz(config_dir=None):
    """rate_hz of config/eye_tracker.yaml (DEFAULT_RATE_HZ if there is no such file)."""
    root = os.environ.get("GAZE_INTENT_ROOT", os.getcwd())
    path = os.path.join(config_dir or os.path.join(root, "config"), "eye_tracker.yaml")
    if not os.path.exists(path):
        return DEFAULT_RATE_HZ
    with open(path, encoding="utf-8") as f:
        data = yaml.safe_load(f) or {}
    try:
        return float(data["eye_tracker"]["ros__parameters"]["rate_hz"])
    except (KeyError, TypeError, ValueError):
        raise ValueError("%s: no eye_tracker.ros__parameters.rate_hz" % path) from None


def measured_rate_hz(trials):
    """Median AoI sample rate of the trials' streams (NaN without samples)."""
    dts = [np.diff(s.t) for s in {id(t.stream): t.stream for t in trials}.values() if len(s.t) > 1]
    dt = np.concatenate(dts) if dts else np.zeros(0)
    dt = dt[dt > 0]
    return float(1.0 / np.median(dt)) if len(dt) else float("nan")


def test_trials(trials, models, cfg):
    """{configuration: [trial]}: the split's test sets (`train.split_of`), without any trial a
    model was trained on (its metadata lists them)."""
    return split_sets(trials, models, cfg)[0]


def split_sets(trials, models, cfg, log=None):
    """(test, calibration, split) per the protocol: `train.split_of`; a trial a model was trained
    on is never tested or used for κ, and a model trained on another split is reported."""
    split = split_of(trials, cfg)
    trained = set()
    for name, m in models.items():
        keys = set(m.metadata.get("training", {}).get("trials", []))
        trained |= keys
        if log and keys and keys != {t.key for t in split.train}:
            log("warning: %s was trained on %d trials that are not this split's %d training "
                "trials (retrain, or evaluate with its training config)"
                % (name, len(keys), len(split.train)))

    def keep(d):
        return {c: [t for t in ts if t.key not in trained] for c, ts in d.items()}

    return keep(split.test), keep(split.calibration), split


def operator_group(trial, training_ops):
    return "seen" if trial.participant in training_ops else "unseen"


def evaluate_fixation(trials, window_s, training_ops):
    """Table 3 baseline; time-based (Δt seconds, `fixation` docstring), unlike the GHMM sample
    window."""
    out = {g: None for g in ("all", "seen", "unseen")}
    for tr in trials:
        s = tr.stream
        intents = s.layout.intent_names()
        # the whole stream up to the trial end, so that a fixation may have begun before the phase
        hi = max(p.i1 for p in tr.phases)
        lo = int(np.searchsorted(s.t, tr.t_start - window_s - 5.0))
        preds = fixation_predictions(s.t[lo:hi], s.likelihoods[lo:hi], s.valid[lo:hi], s.layout,
                                     window_s)
        group = operator_group(tr, training_ops)
        for g in ("all", group):
            if out[g] is None:
                out[g] = Tally(intents)
        for ph in tr.phases:
            seg = preds[ph.i0 - lo:ph.i1 - lo]
            for g in ("all", group):
                out[g].add(ph.label, seg)
    return out


def sequence_counts(trials):
    """{intention: sequences} of a trial list, plus the total."""
    c = {}
    for t in trials:
        for p in t.phases:
            c[p.label] = c.get(p.label, 0) + 1
    return dict(sorted(c.items()), total=sum(c.values()))


def evaluate_model_config(name, configuration, model, test, cal, w_main, windows, kappa0,
                          training_ops, rate_hz, keep_traces=0,
                          train_counts=None):
    """One model on one configuration: the metrics.json block (κ = kappa0 at the top level, as the
    paper's κ = 0 table; `kappa_calibrated`, `kappa_curve`, `counts`), its window sweep and traces.
    None if the model cannot score the configuration's scene."""
    st = score_set(model, test, windows, rate_hz, training_ops, keep_traces)
    if st is None:
        return None
    target = paper.predictability(name, configuration)
    sc = score_set(model, cal, windows, rate_hz,
                   training_ops) if (cal and target is not None) else None
    kcal = {w: kappa_for_predictability(sc.top[w], target)
            for w in windows} if sc is not None else {}
    block = dict(_block(st.tallies(w_main, kappa0)), window_s=w_main, kappa=kappa0)
    block["counts"] = {"train": train_counts or {}, "test": sequence_counts(test),
                       "calibration": sequence_counts(cal or [])}
    correct = st.best[w_main] == st.truth
    k_main = kcal.get(w_main)
    block["kappa_curve"] = curve(st.top[w_main], correct,
                                 extra=[kappa0] + ([k_main] if k_main is not None else []))
    if k_main is not None:
        b = _block(st.tallies(w_main, k_main))
        ca, cp = sc.rates(w_main, k_main)
        block["kappa_calibrated"] = dict(
            kappa=k_main, window_s=w_main, paper_predictability=target,
            accuracy_at_paper_predictability=b["accuracy"],
            predictability_at_kappa=b["predictability"],
            calibration={"accuracy": ca, "predictability": cp, "trials": len(cal),
                         "samples": len(sc),
                         "operators": sorted({t.participant for t in cal})},
            **{k: b[k]
               for k in ("samples", "delivered", "correct", "sequences", "per_intention", "labels",
                         "confusion", "no_prediction", "per_sequence", "by_operator")})
    else:
        block["kappa_calibrated"] = None
    sweep = {}
    if len(windows) > 1:
        for w in windows:
            a0, p0 = st.rates(w, kappa0)
            e = {"accuracy": a0, "predictability": p0}
            if k_main is not None:
                a1, p1 = st.rates(w, k_main)
                a2, p2 = st.rates(w, kcal[w])
                e["at_kappa_calibrated"] = {"kappa": k_main, "accuracy": a1, "predictability": p1}
                e["at_paper_predictability"] = {"kappa": kcal[w], "accuracy": a2,
                                                "predictability": p2}
            sweep["%.1f" % w] = e
    for tr in st.traces:
        k = k_main if k_main is not None else kappa0
        ll = np.asarray(tr["ll"], dtype=float)
        best = np.argmax(np.where(np.isfinite(ll), ll, -np.inf),
                         axis=1) if ll.size else np.zeros(0, int)
        top = ll[np.arange(len(ll)), best] if ll.size else np.zeros(0)
        tr.update(kappa=k, winner=np.where(top > k, best, -1).tolist())
    return dict(block=block, sweep=sweep, traces=st.traces, scored=st, kcal=kcal)


# a Δt that predicts (almost) nothing has no accuracy worth a peak
OPTIMUM_MIN_PREDICTABILITY = 0.1


def _optimum(sweep, key):
    """(window_s, entry) of the highest accuracy in a sweep under `key` (None: the κ0 numbers),
    among the windows with a predictability of at least OPTIMUM_MIN_PREDICTABILITY."""
    best = None
    for w, e in sweep.items():
        v = e if key is None else e.get(key)
        if not v or v.get("accuracy") is None or not math.isfinite(v["accuracy"]) \
                or v["predictability"] < OPTIMUM_MIN_PREDICTABILITY:
            continue
        if best is None or v["accuracy"] > best[1]["accuracy"]:
            best = (float(w), v)
    return best


def _block(tallies):
    if tallies["all"] is None:
        return None
    b = tallies["all"].summary()
    b["by_operator"] = {g: ({k: v for k, v in tallies[g].summary().items()
                             if k in ("accuracy", "predictability", "samples", "sequences")}
                            if tallies[g] is not None else None) for g in ("seen", "unseen")}
    return b


def _clean(x):
    """`NaN` -> None for JSON."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.generic):
        return _clean(x.item())
    return x


_JOB_STATE = None   # what the evaluation jobs read (inherited by forked workers)


from .dataset import _own_session as _worker_init  # noqa: E402


def _evaluate_job(job):
    """One (model, configuration): its block, sweep, optimum and traces (picklable)."""
    name, c, w_main = job
    st = _JOB_STATE
    model = st["models"][name]
    swept = name in ("naive", "semantic")
    windows = sorted({w_main} | ({float(w) for w in st["sweep"]} if swept else set()))
    r = evaluate_model_config(name, c, model, st["tests"][c], st["cals"].get(c, []), w_main,
                              windows, st["kappa"],
                              st["training_ops"], st["rate_hz"], keep_traces=2 if swept else 0,
                              train_counts=st["train_counts"])
    if r is None:
        return None
    opt = {}
    if r["sweep"]:
        for key, label in ((None, "kappa_0"),
                           ("at_paper_predictability", "at_paper_predictability"),
                           ("at_kappa_calibrated", "at_kappa_calibrated")):
            o = _optimum(r["sweep"], key)
            if o:
                opt[label] = dict(o[1], window_s=o[0])
        # the tables at our own optimum Δt (at the paper's predictability, else κ0)
        o = opt.get("at_paper_predictability") or opt.get("kappa_0")
        if o:
            w_opt = o["window_s"]
            k_opt = r["kcal"].get(w_opt, st["kappa"])
            b = _block(r["scored"].tallies(w_opt, k_opt))
            b0 = _block(r["scored"].tallies(w_opt, st["kappa"]))
            opt["tables"] = {"window_s": w_opt, "kappa": k_opt,
                             "at_paper_predictability": {
                                 k: b[k] for k in ("accuracy", "predictability", "per_intention",
                                                   "by_operator")},
                             "kappa_0": {k: b0[k]
                                         for k in ("accuracy", "predictability", "by_operator")}}
    return dict(block=r["block"], sweep=r["sweep"], optimum=opt, traces=r["traces"])


def run(bags, models_dir, report_dir, cfg, window_s=None, kappa=None, sweep=paper.WINDOW_SWEEP_S,
        log=print,
        rate_hz=None, jobs=1):
    t0 = time.time()
    if rate_hz is None:
        rate_hz = cfg.get("rate_hz")
    rate_hz = float(eye_tracker_rate_hz() if rate_hz is None else rate_hz)
    trials = load_trials(bags, jobs)
    measured = measured_rate_hz(trials)
    if math.isfinite(measured) and abs(measured - rate_hz) > 0.1 * rate_hz:
        log("warning: the bags' AoI rate is %.1f Hz, the windows assume rate_hz %.1f Hz (use "
            "--rate-hz)"
            % (measured, rate_hz))
    models = {}
    for name in MODEL_NAMES:
        path = os.path.join(models_dir, name + ".npz")
        if os.path.exists(path):
            models[name] = load_model(path)
        else:
            log("warning: %s missing; %s not evaluated" % (path, name))
    if not models:
        raise FileNotFoundError("no model files in %s (run intent.train)" % models_dir)
    trained_on = next(iter(models.values())).metadata.get("training", {})
    training_ops = set(trained_on.get("operators", cfg["training_operators"]))
    kappa = float(cfg["kappa"] if kappa is None else kappa)
    tests, cals, split = split_sets(trials, models, cfg, log)
    for sh in split.shortfall:
        log("warning: fewer clean trials than the split asks for: %s" % sh)
    configs = [c for c in CONFIGS if c in tests] + sorted(c for c in tests if c not in CONFIGS)
    train_counts = sequence_counts(split.train)
    metrics = {"window_sweep": {}, "optimum": {}, "dataset": {
        "bags": bags, "trials": len(trials), "clean_trials": sum(t.clean for t in trials),
        "training_operators": sorted(training_ops),
        "operators": sorted({t.participant for t in trials}),
        "counts": split_counts(split),
        "paper_counts": {"train_sequences": paper.TRAIN_SEQUENCES,
                         "test_sequences": paper.TEST_SEQUENCES},
        "test_sequences": {c: {"trials": len(tests[c]),
                               "sequences": sum(len(t.phases) for t in tests[c]),
                               "seen_operator_trials": sum(t.participant in training_ops
                                                           for t in tests[c])}
                           for c in configs},
        "training_sequences": {n: {k: v["sequences"]
                                   for k, v in m.metadata.get("training", {}).get("per_hmm",
                                                                                  {}).items()}
                               for n, m in models.items()},
        "kappa": kappa, "windows_s": {}, "window_samples": {},
        "rate_hz": rate_hz, "measured_rate_hz": measured,
        "window_rule": "the last round(window_s * rate_hz) valid AoI samples; invalid samples "
        "skipped",
        "kappa_rule": "kappa_calibrated: κ per model and configuration such that the "
        "predictability on the "
                      "calibration set (the training operators' clean trials in neither training "
        "nor test) "
                      "is the paper's (Table 2); the test set is scored at that κ"}}
    traces = {}
    jobs_list = []
    for c in configs:
        w_main = float(window_s if window_s is not None else paper.DEFAULT_WINDOW_S.get(c, 0.9))
        metrics["dataset"]["windows_s"][c] = w_main
        metrics["dataset"]["window_samples"][c] = window_length(w_main, rate_hz)
        for name in models:
            jobs_list.append((name, c, w_main))
    global _JOB_STATE
    _JOB_STATE = dict(models=models, tests=tests, cals=cals, sweep=sweep, kappa=kappa,
                      training_ops=training_ops,
                      rate_hz=rate_hz, train_counts=train_counts)
    if int(jobs) > 1 and len(jobs_list) > 1:
        import multiprocessing as mp

        # fork: the workers share the loaded trials; each in its own session so that it gets its
        # own
        # share of a loaded machine's CPU (scheduler autogroups) instead of splitting this one's
        with Progress(len(jobs_list), "eval", unit="job") as bar, \
                mp.get_context("fork").Pool(int(jobs), initializer=_worker_init) as pool:
            results = []
            for job, r in zip(jobs_list, pool.imap(_evaluate_job, jobs_list, chunksize=1)):
                results.append(r)
                bar.update(1, "%s %s" % job[:2])
    else:
        results = []
        with Progress(len(jobs_list), "eval", unit="job") as bar:
            for job in jobs_list:
                results.append(_evaluate_job(job))
                bar.update(1, "%s %s" % job[:2])
    _JOB_STATE = None
    for (name, c, w_main), r in zip(jobs_list, results):
        if r is None:
            log("  %s cannot score %s (scene layout); skipped" % (name, c))
            continue
        metrics.setdefault(name, {})[c] = r["block"]
        traces[(name, c)] = r["traces"]
        if r["sweep"]:
            metrics["window_sweep"].setdefault(name, {})[c] = r["sweep"]
            metrics["optimum"].setdefault(name, {})[c] = r["optimum"]
        m = metrics[name][c]
        kc = m.get("kappa_calibrated") or {}
        log("  %-15s %-9s Δt %.1f (%d samples)  κ0: accuracy %.3f predictability %.3f | κ %.1f: "
            "accuracy %s predictability %s (%d sequences)"
            % (name, c, w_main, window_length(w_main, rate_hz), m["accuracy"], m["predictability"],
               kc.get("kappa", float("nan")),
               "%.3f" % kc["accuracy_at_paper_predictability"] if kc else "-",
               "%.3f" % kc["predictability_at_kappa"] if kc else "-", m["sequences"]))
    for c in configs:
        for w in paper.FIXATION_WINDOWS_S:
            name = "fixation_%.1f" % w
            metrics.setdefault(name,
                               {})[c] = dict(_block(evaluate_fixation(tests[c], w, training_ops)),
                                             window_s=w)
    metrics["dataset"]["elapsed_s"] = time.time() - t0
    metrics = _clean(metrics)
    os.makedirs(report_dir, exist_ok=True)
    with open(os.path.join(report_dir, "metrics.json"), "w", encoding="utf-8") as f:
        json.dump(metrics, f, indent=1, sort_keys=True)
    from .report import write_report

    write_report(report_dir, metrics, traces)
    log("wrote %s/metrics.json and report.md in %.1f s" % (report_dir, time.time() - t0))
    _heatmap_section(bags, models_dir, report_dir, cfg, metrics, jobs, log)
    return metrics


def _heatmap_section(bags, models_dir, report_dir, cfg, metrics, jobs, log):
    """The LSTM heat maps (evaluate_heatmap), when their model files are in `models_dir`:
    heatmap.json and a section of report.md beside the GHMMs' numbers."""
    from .evaluate_heatmap import evaluate as evaluate_heatmaps, report_lines

    hm = evaluate_heatmaps(bags, models_dir, cfg, jobs=jobs, log=log)
    if hm is None:
        return
    with open(os.path.join(report_dir, "heatmap.json"), "w", encoding="utf-8") as f:
        json.dump(_clean(hm), f, indent=1, sort_keys=True)
    with open(os.path.join(report_dir, "report.md"), "a", encoding="utf-8") as f:
        f.write("\n".join(report_lines(report_dir, hm, metrics)) + "\n")
    log("added the heat-map models to %s/report.md (heatmap.json)" % report_dir)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bags", required=True)
    ap.add_argument("--models", required=True)
    ap.add_argument("--report", required=True, help="report name: writes <reports-dir>/<name>/")
    ap.add_argument("--reports-dir", default=os.path.join(os.environ.get("GAZE_INTENT_ROOT",
                                                                         os.getcwd()), "reports"))
    ap.add_argument("--config", default=None)
    ap.add_argument("--window-s", type=float, default=None, help="one Δt for every configuration")
    ap.add_argument("--kappa", type=float, default=None)
    ap.add_argument("--jobs", type=int, default=1,
                    help="evaluate models x configurations in this many processes")
    ap.add_argument("--rate-hz", type=float, default=None,
                    help="eye-tracker AoI rate (default: config rate_hz, else "
                    "config/eye_tracker.yaml)")
    a = ap.parse_args(argv)
    try:
        run(a.bags, a.models, os.path.join(a.reports_dir, a.report), load_config(a.config),
            a.window_s, a.kappa,
            rate_hz=a.rate_hz, jobs=a.jobs)
    except (FileNotFoundError, ValueError) as exc:
        print("error: %s" % exc, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
