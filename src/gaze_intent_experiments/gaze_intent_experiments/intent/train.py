"""Train the naive and semantic GHMMs from bags (paper §4.1, §4.3, §4.4).

    python -m gaze_intent_experiments.intent.train --bags BAGS --models MODELS \
        [--config config/training.yaml] [--operators op1,op2] [--restarts 5] [--seed 2021]

Protocol (defaults in config/training.yaml):
- training data: the count-based split of the paper (`dataset.split_trials`,
  config `split`): the first `train_trials` clean trials (successful, one grasp
  attempt, no topple/drop) of each training operator in the lined-up
  configuration (2 x 40 trials = 160 sequences, as the paper); the test and
  calibration sets of `intent.evaluate` come from the same split, and the list
  of training trials goes into the model metadata;
- κ: after training, each model's κ per configuration is chosen on the
  calibration set (`kappa.calibrate`) so that its predictability is the
  paper's; the values go into the model metadata (`kappa` = the training
  configuration's, which the live estimator uses unless given one);
- naive: one 5-state GHMM per intention on the 8-D vectors of that intention's
  phases (6 models); semantic: one 4-state GHMM for pick on the eq. 2
  arrangement of the *target* object of every pick phase, one for place on eq. 3
  (2 models, each with 3x the naive models' data);
- naive_no_gs, semantic_no_gs: the same without the grasp column (§4.4);
- each GHMM: an `hmm.GaussianHMM` (diagonal covariances, variances floored at
  `min_covar`), Baum-Welch from `restarts` random initialisations (seeds
  seed + 97 k + 1000 r), the best training log-likelihood kept; all restarts'
  log-likelihoods go into the model metadata.

Training sequences are the valid samples of each phase (invalid ones are
skipped, as in every window: `features` docstring); no window is involved, so
the models do not depend on Δt or on the eye-tracker rate beyond the data.

Writes MODELS/{naive,semantic,naive_no_gs,semantic_no_gs}.npz, one
`hmm.ModelBank` each (`models` docstring).
"""
import argparse
import collections
import difflib
import math
import os
import sys
import time

import numpy as np

from gaze_intent_core.hmm import GaussianHMM
from gaze_intent_core.yaml_file import YamlFileError, read_yaml
from .dataset import load_trials, run_jobs, split_trials
from gaze_intent_core.intent.models import (MODEL_NAMES, IntentModel, git_commit, model_spec,
                                            save_model)

DEFAULT_CONFIG = os.path.join(os.environ.get("GAZE_INTENT_ROOT", os.getcwd()), "config",
                              "training.yaml")
DEFAULT_SPLIT = {"train_trials": 40,
                 "test_trials": {"lined_up": {"op1": 8, "op2": 8, "op3": 24, "op4": 24},
                                 "triangle": {"op1": 20, "op2": 20, "op3": 19, "op4": 19}}}
DEFAULTS = dict(training_operators=["op1", "op2"], train_configuration="lined_up",
                split=DEFAULT_SPLIT, n_states={"naive": 5, "semantic": 4}, restarts=5, n_iter=100,
                tol=0.01, min_covar=1e-3,
                seed=2021, window_s=0.9, rate_hz=None, kappa=0.0, kappa_calibration="paper")


def _fmt(x):
    return "%d" % x if float(x).is_integer() else "%g" % x


def _number(lo=None, hi=None, lo_open=False, allow_none=False, integer=False):
    """A check: a finite number (an integer) within the bounds given (lo exclusive if lo_open)."""
    what = "an integer" if integer else "a finite number"
    if lo is not None:
        what += " %s %s" % (">" if lo_open else ">=", _fmt(lo))
    if hi is not None:
        what += " and <= %s" % _fmt(hi)
    what += " or null" if allow_none else ""

    def check(v):
        if v is None and allow_none:
            return None
        kinds = int if integer else (int, float)
        ok = (not isinstance(v, bool) and isinstance(v, kinds) and math.isfinite(v)
              and (lo is None or v > lo or (v == lo and not lo_open)) and (hi is None or v <= hi))
        return None if ok else "must be %s, got %r" % (what, v)
    return check


def _names(v):
    ok = isinstance(v, list) and v and all(isinstance(s, str) and s for s in v)
    return None if ok else "must be a non-empty list of names, got %r" % (v,)


def _n_states(v):
    ok = isinstance(v, dict) and set(v) == {"naive", "semantic"} and all(
        isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= 100 for n in v.values())
    return None if ok else "must be {naive: N, semantic: N} with 1 <= N <= 100, got %r" % (v,)


def _split(v):
    """{train_trials: N, test_trials: {configuration: {operator: N}}} with counts >= 0."""
    count = _number(0, 100000, integer=True)
    keys = {"train_trials", "test_trials"}
    if not isinstance(v, dict) or set(v) - keys or "train_trials" not in v:
        return ("must be {train_trials: N, test_trials: {configuration: {operator: N}}}, got %r"
                % (v,))
    if count(v["train_trials"]):
        return "train_trials %s" % count(v["train_trials"])
    tests = v.get("test_trials") or {}
    if not isinstance(tests, dict) or not all(isinstance(per, dict) for per in tests.values()):
        return "test_trials must map configurations to {operator: N}, got %r" % (tests,)
    for conf, per in tests.items():
        for op, n in per.items():
            if count(n):
                return "test_trials.%s.%s %s" % (conf, op, count(n))
    return None


CONFIG_CHECKS = dict(
    training_operators=_names,
    train_configuration=lambda v: None if isinstance(v, str) and v else "must be a scene name, "
                                                                        "got %r" % (v,),
    split=_split, n_states=_n_states,
    kappa_calibration=lambda v: None if v in ("paper",
                                              None) else "must be 'paper' or null, got %r" % (v,),
    restarts=_number(1, 1000, integer=True), n_iter=_number(1, 100000, integer=True),
    tol=_number(0.0), min_covar=_number(0.0,
                                        lo_open=True), seed=_number(0, 2**32 - 1, integer=True),
    window_s=_number(0.0, 60.0,
                     lo_open=True), rate_hz=_number(0.0, 2000.0, lo_open=True, allow_none=True),
    kappa=_number())


def load_config(path=None):
    """DEFAULTS updated by the training config at `path` (default: config/training.yaml, used if it
    exists); ValueError naming the file and the key for a bad one."""
    cfg = dict(DEFAULTS)
    if path is None:
        path = DEFAULT_CONFIG
        if not os.path.exists(path):
            return cfg
    try:
        data = read_yaml(path, mapping=False)
    except YamlFileError as exc:
        raise ValueError("training config %s: %s" % (path, exc.problem)) from None
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise ValueError("training config %s: expected a mapping of keys, got a %s"
                         % (path, type(data).__name__))
    for key, value in data.items():
        if key not in CONFIG_CHECKS:
            close = difflib.get_close_matches(str(key), list(CONFIG_CHECKS), n=1)
            raise ValueError("training config %s: unknown key '%s'%s" % (
                path, key, " (did you mean '%s'?)" % close[0] if close else ""))
        err = CONFIG_CHECKS[key](value)
        if err:
            raise ValueError("training config %s: %s %s" % (path, key, err))
    cfg.update(data)
    return cfg


def cli_config(path):
    """load_config for a command line: the config, or None after the one-line error on stderr
    (the command then exits with 2)."""
    try:
        return load_config(path)
    except ValueError as exc:
        print("error: %s" % exc, file=sys.stderr)
        return None


def split_of(trials, cfg):
    """The protocol's train / test / calibration sets (`dataset.split_trials`) for a config."""
    sp = cfg.get("split") or DEFAULT_SPLIT
    return split_trials(trials, cfg["training_operators"], cfg["train_configuration"],
                        sp["train_trials"], sp.get("test_trials") or {})


def training_trials(trials, cfg):
    return split_of(trials, cfg).train


def phase_sequences(model_kind, grasp_state, trials):
    """{hmm name: [X (T, D)]} training sequences: naive per intention, semantic per action (target
    arrangement)."""
    from gaze_intent_core.intent.features import FeatureBuilder, model_of_intent

    fb = FeatureBuilder(model_kind, grasp_state)
    out = collections.defaultdict(list)
    for tr in trials:
        s = tr.stream
        fb.check_layout(s.layout)
        for ph in tr.phases:
            sl = slice(ph.i0, ph.i1)
            v = s.valid[sl]
            if v.sum() < 2:
                continue
            # invalid samples are skipped, as in every window (features docstring)
            X = fb.for_intent(s.likelihoods[sl][v], s.grasp[sl][v], s.layout, ph.label)
            out[model_of_intent(model_kind, ph.label)].append(X)
    return out


def fit_best(seqs, n_states, cfg, seed):
    """Baum-Welch from `restarts` random initialisations; the best training log-likelihood wins."""
    X = np.vstack(seqs)
    lengths = [len(x) for x in seqs]
    best, scores, iters = None, [], []
    for r in range(int(cfg["restarts"])):
        h = GaussianHMM(n_components=int(n_states), covariance_type="diag",
                        n_iter=int(cfg["n_iter"]), tol=float(cfg["tol"]),
                        random_state=seed + 1000 * r, min_covar=float(cfg["min_covar"]))
        h.fit(X, lengths)
        ll = h.score(X, lengths)
        scores.append(ll)
        iters.append(int(h.monitor_.iter))
        if best is None or ll > best[0]:
            best = (ll, h)
    return best[1], scores, iters


def train_model(name, trials, cfg, log=print):
    kind, gs = model_spec(name)
    seqs = phase_sequences(kind, gs, trials)
    naive = ["pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"]
    expected = naive if kind == "naive" else ["pick", "place"]
    missing = [k for k in expected if not seqs.get(k)]
    if missing:
        raise ValueError("no training sequences for %s (%s): check --operators and the bags"
                         % (name, ", ".join(missing)))
    hmms, summary = {}, {}
    for k, key in enumerate(expected):
        h, scores, iters = fit_best(seqs[key], cfg["n_states"][kind], cfg,
                                    int(cfg["seed"]) + 97 * k)
        hmms[key] = h
        summary[key] = {"sequences": len(seqs[key]),
                        "samples": int(sum(len(x) for x in seqs[key])),
                        "restart_log_likelihoods": [float(s) for s in scores],
                        "restart_em_iterations": iters}
        log("  %-16s %-8s %3d sequences, %6d samples, best log-likelihood %.1f of %d restarts"
            % (name, key, len(seqs[key]), summary[key]["samples"], max(scores), len(scores)))
    meta = {
        "kappa": float(cfg["kappa"]),
        "n_states": int(cfg["n_states"][kind]),
        "training": {
            "operators": sorted(set(cfg["training_operators"])),
            "configuration": cfg["train_configuration"],
            "split": cfg.get("split") or DEFAULT_SPLIT,
            "restarts": int(cfg["restarts"]), "seed": int(cfg["seed"]),
            "trials": sorted(t.key for t in trials),
            "per_hmm": summary,
        },
        "git_commit": git_commit(),
        "created_unix": time.time(),
    }
    return IntentModel(kind, gs, hmms, meta, model_id=name, window_s=float(cfg["window_s"]))


def kappa_target(name, configuration):
    """The paper's predictability (Table 2) for a model and configuration, or None."""
    from . import paper

    return paper.predictability(name, configuration)


def calibrate_model(model, calibration, cfg, rate_hz, log=print):
    """Choose κ per configuration on the calibration sets ({configuration: [Trial]}, never test
    trials): the predictability there is the paper's at the configuration's Δt (`kappa.calibrate`).
    Writes metadata kappa_calibrated {configuration: {...}} and kappa = the training
    configuration's κ (what the live estimator uses unless given one). Returns the dict."""
    from . import paper
    from gaze_intent_core.intent.kappa import calibrate

    out = {}
    for c, trials in sorted(calibration.items()):
        target = kappa_target(model.name, c)
        if target is None or not trials:
            continue
        r = calibrate(model, trials, paper.DEFAULT_WINDOW_S.get(c, float(cfg["window_s"])), target,
                      rate_hz)
        if r is None:
            continue
        out[c] = r
        log("  %-16s κ %-9s %10.2f at Δt %.1f s: calibration predictability %.3f (paper %.3f), "
            "accuracy %.3f, "
            "%d trials" % (model.name, c, r["kappa"], r["window_s"],
                           r["calibration_predictability"], target,
                           r["calibration_accuracy"], r["calibration_trials"]))
    model.metadata["kappa_calibrated"] = out
    tc = cfg["train_configuration"]
    if tc in out:
        model.metadata["kappa"] = out[tc]["kappa"]
        model.metadata["kappa_source"] = (
            "calibrated on the %s calibration set at Δt %.1f s to the paper's predictability %.3f"
            % (tc, out[tc]["window_s"], out[tc]["target_predictability"]))
    return out


_JOB_STATE = None


def _train_job(name):
    st = _JOB_STATE
    model = train_model(name, st["train"], st["cfg"])
    if st["cfg"].get("kappa_calibration") == "paper":
        calibrate_model(model, st["calibration"], st["cfg"], st["rate_hz"])
    path = os.path.join(st["models"], name + ".npz")
    save_model(path, model)
    print("wrote %s" % path, flush=True)
    return name


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bags", required=True, help="folder of bags (searched recursively)")
    ap.add_argument("--models", required=True, help="output folder for the model files")
    ap.add_argument("--config", default=None,
                    help="training config (default config/training.yaml)")
    ap.add_argument("--operators", default=None, help="comma-separated training operators "
                                                      "(default from config)")
    ap.add_argument("--restarts", type=int, default=None)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--jobs", type=int, default=1, help="train the models in this many processes")
    ap.add_argument("--only", default=None,
                    help="comma-separated subset of %s" % ",".join(MODEL_NAMES))
    a = ap.parse_args(argv)
    cfg = cli_config(a.config)
    if cfg is None:
        return 2
    if a.operators:
        cfg["training_operators"] = [s for s in a.operators.split(",") if s]
    if a.restarts is not None:
        cfg["restarts"] = a.restarts
    if a.seed is not None:
        cfg["seed"] = a.seed
    t0 = time.time()
    trials = load_trials(a.bags, a.jobs)
    split = split_of(trials, cfg)
    train = split.train
    print("bags %s: %d trials, %d clean; training on %d (operators %s, %s, %d each)"
          % (a.bags, len(trials), sum(t.clean for t in trials), len(train),
             ",".join(cfg["training_operators"]),
             cfg["train_configuration"], (cfg.get("split") or DEFAULT_SPLIT)["train_trials"]))
    for s in split.shortfall:
        print("warning: fewer clean trials than the split asks for: %s" % s, file=sys.stderr)
    if not train:
        print("error: no training trials (operators in the bags: %s)"
              % ", ".join(sorted({t.participant for t in trials})), file=sys.stderr)
        return 2
    from .evaluate import eye_tracker_rate_hz

    rate_hz = float(cfg["rate_hz"]) if cfg.get("rate_hz") is not None else eye_tracker_rate_hz()
    names = a.only.split(",") if a.only else MODEL_NAMES
    global _JOB_STATE
    _JOB_STATE = dict(train=train, calibration=split.calibration, cfg=cfg, rate_hz=rate_hz,
                      models=a.models)
    run_jobs(_train_job, names, a.jobs, "train", unit="model")
    print("trained in %.1f s" % (time.time() - t0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
