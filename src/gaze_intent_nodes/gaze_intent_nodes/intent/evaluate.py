"""Evaluate the trained GHMMs and the fixation baseline on bags; reproduce §4.2-4.5.

    python -m gaze_intent_nodes.intent.evaluate --bags BAGS --models MODELS --report NAME \
        [--reports-dir reports] [--config config/training.yaml] [--window-s 0.9] [--kappa 0] [--rate-hz 100]

Test sequences (§4.1): lined-up = the clean trials of the training operators
that were not used for training (the list is in the model metadata) plus every
clean lined-up trial of the other (unseen) operators; triangle (and any other
configuration) = the clean trials of all operators. Each trial gives a pick and
a place sequence; every sample of a sequence is scored with the window ending
at it (windows reach back before the phase start, as online).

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
from .dataset import load_trials
from .features import window_length
from .fixation import fixation_predictions
from .metrics import Tally, normalized_confusion
from .models import MODEL_NAMES, load_model
from .scoring import StreamScores
from .train import load_config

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
    """{configuration: [trial]} per the protocol in the module docstring."""
    trained = set()
    for m in models.values():
        trained |= set(m.metadata.get("training", {}).get("trials", []))
    out = {}
    for t in trials:
        if not t.clean or t.key in trained:
            continue
        out.setdefault(t.configuration, []).append(t)
    return out


def operator_group(trial, training_ops):
    return "seen" if trial.participant in training_ops else "unseen"


def _names(idx, intents):
    return [intents[i] if i >= 0 else None for i in idx]


def trial_indices(trial):
    return np.concatenate([np.arange(p.i0, p.i1) for p in trial.phases])


def evaluate_model(model, trials, windows, kappa, training_ops, rate_hz, keep_traces=0):
    """-> ({window: {"all": Tally, "seen": Tally, "unseen": Tally}}, traces) for one model on one configuration."""
    out = {w: {g: None for g in ("all", "seen", "unseen")} for w in windows}
    traces = []
    labels = None
    for tr in trials:
        try:
            model.check_layout(tr.stream.layout)
        except ValueError:
            return None, []
        ks = trial_indices(tr)
        sc = StreamScores(model, tr.stream, ks, max(windows), rate_hz)
        labels = labels or sc.intents
        group = operator_group(tr, training_ops)
        for w in windows:
            pred, LL, n = sc.predictions(w, kappa)
            names = _names(pred, sc.intents)
            for g in ("all", group):
                if out[w][g] is None:
                    out[w][g] = Tally(sc.intents)
            off = 0
            for ph in tr.phases:
                seg = names[off:off + ph.n_samples]
                off += ph.n_samples
                for g in ("all", group):
                    out[w][g].add(ph.label, seg)
            if w == windows[0] and len(traces) < keep_traces:
                traces.append(dict(trial=tr.key, t=(tr.stream.t[ks] - tr.t_start).tolist(), intents=sc.intents,
                                   ll=LL.tolist(), winner=pred.tolist(), t_grasp=tr.t_grasp - tr.t_start,
                                   labels=[p.label for p in tr.phases], kappa=kappa, window_s=w,
                                   window_samples=sc.window(w)))
    return out, traces


def evaluate_fixation(trials, window_s, training_ops):
    """Table 3 baseline; time-based (Δt seconds, `fixation` docstring), unlike the GHMM sample window."""
    out = {g: None for g in ("all", "seen", "unseen")}
    for tr in trials:
        s = tr.stream
        intents = s.layout.intent_names()
        # the whole stream up to the trial end, so that a fixation may have begun before the phase
        hi = max(p.i1 for p in tr.phases)
        lo = int(np.searchsorted(s.t, tr.t_start - window_s - 5.0))
        preds = fixation_predictions(s.t[lo:hi], s.likelihoods[lo:hi], s.valid[lo:hi], s.layout, window_s)
        group = operator_group(tr, training_ops)
        for g in ("all", group):
            if out[g] is None:
                out[g] = Tally(intents)
        for ph in tr.phases:
            seg = preds[ph.i0 - lo:ph.i1 - lo]
            for g in ("all", group):
                out[g].add(ph.label, seg)
    return out


def _block(tallies):
    if tallies["all"] is None:
        return None
    b = tallies["all"].summary()
    b["by_operator"] = {g: ({k: v for k, v in tallies[g].summary().items()
                             if k in ("accuracy", "predictability", "samples", "sequences")}
                            if tallies[g] is not None else None) for g in ("seen", "unseen")}
    return b


def _clean(x):
    """NaN -> None for JSON."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.generic):
        return _clean(x.item())
    return x


def run(bags, models_dir, report_dir, cfg, window_s=None, kappa=None, sweep=paper.WINDOW_SWEEP_S, log=print,
        rate_hz=None):
    t0 = time.time()
    if rate_hz is None:
        rate_hz = cfg.get("rate_hz")
    rate_hz = float(eye_tracker_rate_hz() if rate_hz is None else rate_hz)
    trials = load_trials(bags)
    measured = measured_rate_hz(trials)
    if math.isfinite(measured) and abs(measured - rate_hz) > 0.1 * rate_hz:
        log("warning: the bags' AoI rate is %.1f Hz, the windows assume rate_hz %.1f Hz (use --rate-hz)"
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
    training_ops = set(next(iter(models.values())).metadata.get("training", {}).get("operators",
                                                                                   cfg["training_operators"]))
    kappa = float(cfg["kappa"] if kappa is None else kappa)
    tests = test_trials(trials, models, cfg)
    configs = [c for c in CONFIGS if c in tests] + sorted(c for c in tests if c not in CONFIGS)
    metrics = {"window_sweep": {}, "dataset": {
        "bags": bags, "trials": len(trials), "clean_trials": sum(t.clean for t in trials),
        "training_operators": sorted(training_ops),
        "operators": sorted({t.participant for t in trials}),
        "test_sequences": {c: {"trials": len(tests[c]),
                               "sequences": sum(len(t.phases) for t in tests[c]),
                               "seen_operator_trials": sum(t.participant in training_ops for t in tests[c])}
                           for c in configs},
        "training_sequences": {n: {k: v["sequences"] for k, v in m.metadata.get("training", {}).get("per_hmm", {}).items()}
                               for n, m in models.items()},
        "kappa": kappa, "windows_s": {}, "window_samples": {},
        "rate_hz": rate_hz, "measured_rate_hz": measured,
        "window_rule": "the last round(window_s * rate_hz) valid AoI samples; invalid samples skipped"}}
    traces = {}
    for c in configs:
        w_main = float(window_s if window_s is not None else paper.DEFAULT_WINDOW_S.get(c, 0.9))
        metrics["dataset"]["windows_s"][c] = w_main
        metrics["dataset"]["window_samples"][c] = window_length(w_main, rate_hz)
        for name, model in models.items():
            windows = [w_main] + ([w for w in sweep if abs(w - w_main) > 1e-9] if name in ("naive", "semantic") else [])
            res, tr = evaluate_model(model, tests[c], windows, kappa, training_ops, rate_hz,
                                     keep_traces=2 if name in ("naive", "semantic") else 0)
            if res is None:
                log("  %s cannot score %s (scene layout); skipped" % (name, c))
                continue
            metrics.setdefault(name, {})[c] = dict(_block(res[w_main]), window_s=w_main)
            traces[(name, c)] = tr
            if len(windows) > 1:
                sw = metrics["window_sweep"].setdefault(name, {}).setdefault(c, {})
                for w in sorted(windows):
                    s = res[w]["all"].summary()
                    sw["%.1f" % w] = {"accuracy": s["accuracy"], "predictability": s["predictability"]}
            m = metrics[name][c]
            log("  %-15s %-9s Δt %.1f (%d samples)  accuracy %.3f  predictability %.3f  (%d sequences)"
                % (name, c, w_main, window_length(w_main, rate_hz), m["accuracy"], m["predictability"], m["sequences"]))
        for w in paper.FIXATION_WINDOWS_S:
            name = "fixation_%.1f" % w
            metrics.setdefault(name, {})[c] = dict(_block(evaluate_fixation(tests[c], w, training_ops)), window_s=w)
    metrics["dataset"]["elapsed_s"] = time.time() - t0
    metrics = _clean(metrics)
    os.makedirs(report_dir, exist_ok=True)
    with open(os.path.join(report_dir, "metrics.json"), "w", encoding="utf-8") as f:
        json.dump(metrics, f, indent=1, sort_keys=True)
    from .report import write_report

    write_report(report_dir, metrics, traces)
    log("wrote %s/metrics.json and report.md in %.1f s" % (report_dir, time.time() - t0))
    return metrics


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bags", required=True)
    ap.add_argument("--models", required=True)
    ap.add_argument("--report", required=True, help="report name: writes <reports-dir>/<name>/")
    ap.add_argument("--reports-dir", default=os.path.join(os.environ.get("GAZE_INTENT_ROOT", os.getcwd()), "reports"))
    ap.add_argument("--config", default=None)
    ap.add_argument("--window-s", type=float, default=None, help="one Δt for every configuration")
    ap.add_argument("--kappa", type=float, default=None)
    ap.add_argument("--rate-hz", type=float, default=None,
                    help="eye-tracker AoI rate (default: config rate_hz, else config/eye_tracker.yaml)")
    a = ap.parse_args(argv)
    try:
        run(a.bags, a.models, os.path.join(a.reports_dir, a.report), load_config(a.config), a.window_s, a.kappa,
            rate_hz=a.rate_hz)
    except (FileNotFoundError, ValueError) as exc:
        print("error: %s" % exc, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
