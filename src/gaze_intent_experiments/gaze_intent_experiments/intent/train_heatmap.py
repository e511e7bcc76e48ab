"""Train the thesis' six LSTM heat-map models (seed 001, issue 17) from bags.

    python -m gaze_intent_experiments.intent.train_heatmap --bags BAGS --models MODELS \
        [--config config/training.yaml] [--cache DIR] [--jobs 2] [--only M1,M3]

The six models (thesis §4): M1 hand only, M2 gaze only, M3 both, each on all
training operators (config training_operators: op1, op2); M4-M6 the same on
the first training operator alone. Inputs are `gaze_intent_core.learned.inputs` rows (extracted
once per bag, `heatmap_data`, cached in --cache), 25 steps of 10 ms.

Training data: every clean trial of the training operators in every
configuration except the trials the GHMM split (`dataset.split_trials`,
config `split`) sets aside as their test trials, so no trial any evaluation
scores is trained on, and the unseen operators (op3, op4) never enter.
Training uses both configurations because the heat map names no objects: it
learns where the goal is on the table, and two arrangements show it more
goal positions. Each epoch draws SAMPLES_PER_EPOCH windows (without
replacement, seeded) from the phases' samples; neighbouring 10 ms windows are
nearly the same, so an epoch of a fraction of them loses little and keeps
`make train` within its time budget on a shared machine.

Writes MODELS/heatmap_M1.npz ... heatmap_M6.npz (`gaze_intent_core.learned.heatmap` format),
with the trained-on trials' count, the loss per epoch and the wall time in
their metadata.
"""
import argparse
import os
import sys
import time
from types import SimpleNamespace

from .dataset import find_bags, run_jobs, split_trials
from .train import DEFAULT_SPLIT, cli_config

MODELS = (("M1", "hand", "all"), ("M2", "gaze", "all"), ("M3", "both", "all"),
          ("M4", "hand", "one"), ("M5", "gaze", "one"), ("M6", "both", "one"))
EPOCHS = 4
SAMPLES_PER_EPOCH = 24000
BATCH = 256
LR = 2e-3
LOSS = "mse"
SEED = 17
DEFAULT_CACHE = os.path.join(os.environ.get("GAZE_INTENT_ROOT", os.getcwd()), ".stamps",
                             "heatmap_features")


def _log(text):
    print(text, flush=True)


def model_path(models_dir, name):
    return os.path.join(models_dir, "heatmap_%s.npz" % name)


def as_split_trial(g, bag):
    """A TrialGoals in the shape dataset.split_trials orders and filters (trial ids rise with
    time)."""
    trial_id = int(g.key.rsplit("/", 1)[1])
    return SimpleNamespace(goals=g, clean=g.clean, configuration=g.configuration,
                           participant=g.participant, bag=bag, t_start=float(trial_id),
                           trial_id=trial_id, phases=g.phases)


def split_keys(bag_features, cfg):
    """(training trial keys, {configuration: [test trial keys]}) by the module docstring's rule."""
    trials = [as_split_trial(g, bf.bag) for bf in bag_features for g in bf.trials]
    sp = cfg.get("split") or DEFAULT_SPLIT
    split = split_trials(trials, cfg["training_operators"], cfg["train_configuration"],
                         sp["train_trials"], sp["test_trials"])
    test = {c: [t.goals.key for t in ts] for c, ts in split.test.items()}
    held = {k for ks in test.values() for k in ks}
    ops = set(cfg["training_operators"])
    train = [t.goals.key for t in trials
             if t.clean and t.participant in ops and t.goals.key not in held]
    return train, test


def load_features(bags_dir, cache, jobs=1, log=_log):
    paths = find_bags(bags_dir)
    t0 = time.time()
    out = run_jobs(_features_job, [(p, cache) for p in paths], jobs, "inputs", unit="bag",
                   note=lambda bf: os.path.basename(bf.bag))
    log("inputs of %d bags in %.0f s (cache %s)" % (len(paths), time.time() - t0, cache))
    return out


def _features_job(args):
    from .heatmap_data import bag_features

    return bag_features(*args)


def train_one(name, inputs, operators, train_keys, bfs, models_dir, k, n, log=_log, **kw):
    import torch

    from gaze_intent_core.learned.heatmap import HeatmapModel
    from gaze_intent_core.learned.heatmap_train import train, window_set

    torch.set_num_threads(1)
    keys = set(train_keys)
    data = window_set(bfs, lambda g: g.key in keys and g.participant in operators)
    model = HeatmapModel(inputs, seed=SEED, meta={"name": name})
    t0 = time.time()
    losses = train(model, data, epochs=kw.get("epochs", EPOCHS), batch=BATCH, lr=LR,
                   loss=kw.get("loss", LOSS),
                   samples_per_epoch=kw.get("samples", SAMPLES_PER_EPOCH),
                   log=lambda s: log("[%d/%d] %s" % (k, n, s.strip())))
    model.meta.update(trained_on=sorted(operators), train_trials=len({g for g in keys}),
                      train_samples=len(data),
                      epochs=len(losses), samples_per_epoch=kw.get("samples",
                                                                   SAMPLES_PER_EPOCH), batch=BATCH,
                      lr=LR, loss=kw.get("loss",
                                         LOSS), loss_per_epoch=[round(x, 5) for x in losses],
                      train_wall_s=round(time.time() - t0, 1))
    path = model_path(models_dir, name)
    model.save(path)
    log("[%d/%d] wrote %s (%s inputs, %s, %d windows, %.0f s)"
        % (k, n, path, inputs, "+".join(sorted(operators)), len(data), time.time() - t0))
    return path


def _job(args):
    return train_one(*args[0], **args[1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bags", required=True)
    ap.add_argument("--models", required=True)
    ap.add_argument("--config", default=None)
    ap.add_argument("--cache", default=DEFAULT_CACHE, help="per-bag input cache (default "
                                                           ".stamps/heatmap_features)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--only", default=None, help="comma-separated subset of M1..M6")
    ap.add_argument("--epochs", type=int, default=EPOCHS)
    ap.add_argument("--samples", type=int, default=SAMPLES_PER_EPOCH, help="windows per epoch")
    ap.add_argument("--loss", default=LOSS, choices=("mse", "ce"))
    a = ap.parse_args(argv)
    cfg = cli_config(a.config)
    if cfg is None:
        return 2
    t0 = time.time()
    bfs = load_features(a.bags, a.cache, a.jobs)
    train_keys, _test = split_keys(bfs, cfg)
    ops = list(cfg["training_operators"])
    names = a.only.split(",") if a.only else [m[0] for m in MODELS]
    jobs = [((name, inputs, set(ops) if who == "all" else {ops[0]}, train_keys, bfs, a.models,
              k + 1, len(names)),
             dict(epochs=a.epochs, samples=a.samples, loss=a.loss))
            for k, (name, inputs, who) in enumerate(m for m in MODELS if m[0] in names)]
    print("training %d heat-map models on %d trials of %s" % (len(jobs), len(train_keys),
                                                              ",".join(ops)), flush=True)
    run_jobs(_job, jobs, a.jobs, "train_heatmap", unit="model", note=os.path.basename)
    print("heat-map models trained in %.1f s" % (time.time() - t0), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
