"""Model files for the latency benchmarks: trained ones if given, else random ones of the paper's shapes.

Latency depends on the shapes of the GHMMs, not their values: naive = 6 HMMs
x 5 states x 8-D (7 AoI likelihoods + grasp, §4.1), semantic = 2 HMMs x 4
states x 5-D (§4.3), diagonal covariances. The random models are built with
the project's library (`hmm.GaussianHMM`) and written with `intent.models.save_model`,
so the estimator node and the reference load the same file the same way.
Values are gaze-like (per state one AoI near 0.85, the rest near 0.02,
variances near the 1e-3 floor) so the forward recursion sees realistic
log-likelihood spreads.

    python bench/bench_models.py --out /tmp/bench_models      # writes naive.npz, semantic.npz
"""
import argparse
import os
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / p) for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")]

from gaze_intent_core.hmm import GaussianHMM  # noqa: E402
from gaze_intent_core.intent.models import IntentModel, load_model, save_model  # noqa: E402

SHAPES = {"naive": (["pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"], 5, 8),
          "semantic": (["pick", "place"], 4, 5)}


def random_hmm(rng, k, d, grasp):
    m = GaussianHMM(k, "diag")
    m.startprob_ = rng.dirichlet(np.ones(k))
    tm = rng.dirichlet(np.ones(k), size=k) * 0.1 + np.eye(k) * 0.9
    m.transmat_ = tm / tm.sum(axis=1, keepdims=True)
    means = np.full((k, d), 0.02) + rng.uniform(0, 0.05, (k, d))
    means[np.arange(k), rng.integers(0, d - 1, k)] = 0.85
    means[:, -1] = grasp
    m.means_ = means
    m.covars_ = rng.uniform(0.002, 0.02, (k, d))
    return m


def make_models(out, seed=0, window_s=0.9):
    """Write out/naive.npz and out/semantic.npz with random parameters; return their paths."""
    rng = np.random.default_rng(seed)
    os.makedirs(out, exist_ok=True)
    paths = {}
    for kind, (names, k, d) in SHAPES.items():
        hmms = {n: random_hmm(rng, k, d, float(n.startswith("place"))) for n in names}
        meta = {"kappa": 0.0, "n_states": k, "source": "bench/bench_models.py random parameters, seed %d" % seed}
        path = os.path.join(out, kind + ".npz")
        save_model(path, IntentModel(kind, True, hmms, meta, model_id=kind + ".npz", window_s=window_s))
        load_model(path, expect_kind=kind)          # the node must accept it
        paths[kind] = path
    return paths


def models_for_bench(trained_dir, tmp_dir, seed=0):
    """({kind: path}, description): trained files from trained_dir when both load, else random ones in tmp_dir."""
    if trained_dir:
        try:
            paths = {k: os.path.join(trained_dir, k + ".npz") for k in SHAPES}
            shapes = {}
            for k, p in paths.items():
                m = load_model(p, expect_kind=k)
                shapes[k] = {n: [h.n_components, h.n_features] for n, h in m.hmms.items()}
            return paths, "trained (%s): %s" % (trained_dir, shapes)
        except (OSError, ValueError) as exc:
            print("bench: trained models in %s not usable (%s); using random parameters" % (trained_dir, exc),
                  file=sys.stderr)
    return make_models(tmp_dir, seed), ("random parameters of the paper's shapes (naive 6 x 5 states x 8-D, "
                                        "semantic 2 x 4 states x 5-D, diag), bench/bench_models.py seed %d" % seed)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    for kind, path in make_models(a.out, a.seed).items():
        print(kind, path)


if __name__ == "__main__":
    main()
