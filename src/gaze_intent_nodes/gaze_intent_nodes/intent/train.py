"""Train the naive and semantic GHMMs from bags (paper §4.1, §4.3, §4.4).

    python -m gaze_intent_nodes.intent.train --bags BAGS --models MODELS \
        [--config config/training.yaml] [--operators op1,op2] [--restarts 5] [--seed 2021]

Protocol (defaults in config/training.yaml):
- training data: clean trials (successful, one grasp attempt, no topple/drop)
  of the training operators in the lined-up configuration, and of those the
  deterministic `train_fraction` split (`dataset.in_train_split`); the others
  are test data for `intent.evaluate`, which reads the list of training trials
  from the model metadata;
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

from ..hmm import GaussianHMM
from ..yaml_file import YamlFileError, read_yaml
from .dataset import in_train_split, load_trials
from .models import MODEL_NAMES, IntentModel, git_commit, model_spec, save_model

DEFAULT_CONFIG = os.path.join(os.environ.get("GAZE_INTENT_ROOT", os.getcwd()), "config", "training.yaml")
DEFAULTS = dict(training_operators=["op1", "op2"], train_configuration="lined_up", train_fraction=0.7,
                n_states={"naive": 5, "semantic": 4}, restarts=5, n_iter=100, tol=0.01, min_covar=1e-3,
                seed=2021, window_s=0.9, rate_hz=None, kappa=0.0)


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
        ok = (not isinstance(v, bool) and isinstance(v, int if integer else (int, float)) and math.isfinite(v)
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


CONFIG_CHECKS = dict(
    training_operators=_names,
    train_configuration=lambda v: None if isinstance(v, str) and v else "must be a scene name, got %r" % (v,),
    train_fraction=_number(0.0, 1.0, lo_open=True), n_states=_n_states,
    restarts=_number(1, 1000, integer=True), n_iter=_number(1, 100000, integer=True),
    tol=_number(0.0), min_covar=_number(0.0, lo_open=True), seed=_number(0, 2**32 - 1, integer=True),
    window_s=_number(0.0, 60.0, lo_open=True), rate_hz=_number(0.0, 2000.0, lo_open=True, allow_none=True),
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
        raise ValueError("training config %s: expected a mapping of keys, got a %s" % (path, type(data).__name__))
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


def training_trials(trials, cfg):
    ops = set(cfg["training_operators"])
    return [t for t in trials if t.clean and t.participant in ops and t.configuration == cfg["train_configuration"]
            and in_train_split(t, cfg["train_fraction"])]


def phase_sequences(model_kind, grasp_state, trials):
    """{hmm name: [X (T, D)]} training sequences: naive per intention, semantic per action (target arrangement)."""
    from .features import FeatureBuilder, model_of_intent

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
        h = GaussianHMM(n_components=int(n_states), covariance_type="diag", n_iter=int(cfg["n_iter"]),
                        tol=float(cfg["tol"]), random_state=seed + 1000 * r, min_covar=float(cfg["min_covar"]))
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
    expected = ["pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"] if kind == "naive" else ["pick", "place"]
    missing = [k for k in expected if not seqs.get(k)]
    if missing:
        raise ValueError("no training sequences for %s (%s): check --operators and the bags" % (name, ", ".join(missing)))
    hmms, summary = {}, {}
    for k, key in enumerate(expected):
        h, scores, iters = fit_best(seqs[key], cfg["n_states"][kind], cfg, int(cfg["seed"]) + 97 * k)
        hmms[key] = h
        summary[key] = {"sequences": len(seqs[key]), "samples": int(sum(len(x) for x in seqs[key])),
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
            "train_fraction": float(cfg["train_fraction"]),
            "restarts": int(cfg["restarts"]), "seed": int(cfg["seed"]),
            "trials": sorted(t.key for t in trials),
            "per_hmm": summary,
        },
        "git_commit": git_commit(),
        "created_unix": time.time(),
    }
    return IntentModel(kind, gs, hmms, meta, model_id=name, window_s=float(cfg["window_s"]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bags", required=True, help="folder of bags (searched recursively)")
    ap.add_argument("--models", required=True, help="output folder for the model files")
    ap.add_argument("--config", default=None, help="training config (default config/training.yaml)")
    ap.add_argument("--operators", default=None, help="comma-separated training operators (default from config)")
    ap.add_argument("--restarts", type=int, default=None)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--only", default=None, help="comma-separated subset of %s" % ",".join(MODEL_NAMES))
    a = ap.parse_args(argv)
    try:
        cfg = load_config(a.config)
    except ValueError as exc:
        print("error: %s" % exc, file=sys.stderr)
        return 2
    if a.operators:
        cfg["training_operators"] = [s for s in a.operators.split(",") if s]
    if a.restarts is not None:
        cfg["restarts"] = a.restarts
    if a.seed is not None:
        cfg["seed"] = a.seed
    t0 = time.time()
    trials = load_trials(a.bags)
    train = training_trials(trials, cfg)
    print("bags %s: %d trials, %d clean; training on %d (operators %s, %s, fraction %.2f)"
          % (a.bags, len(trials), sum(t.clean for t in trials), len(train), ",".join(cfg["training_operators"]),
             cfg["train_configuration"], cfg["train_fraction"]))
    if not train:
        print("error: no training trials (operators in the bags: %s)"
              % ", ".join(sorted({t.participant for t in trials})), file=sys.stderr)
        return 2
    names = a.only.split(",") if a.only else MODEL_NAMES
    for name in names:
        model = train_model(name, train, cfg)
        path = os.path.join(a.models, name + ".npz")
        save_model(path, model)
        print("wrote %s" % path)
    print("trained in %.1f s" % (time.time() - t0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
