"""Estimator cost per sample against window length and number of objects, ours and the reference.

In process, no DDS: ``intent.estimator.IntentEstimator.step`` (the product
core: features, SlidingWindowScorer, decision) against
``bench/reference_estimator.ReferenceEstimator.step`` (hmmlearn ``score()`` of
every window under every model, the paper's method), on the same AoI stream.

1. Window length W = 30 ... 2000 samples, naive (6 HMMs x 5 states x 8-D) and
   semantic (2 x 4 x 5-D, 3 + 3 candidates) on the lined-up scene's 7 AoIs.
2. Number of objects n = m = 3 ... 20, semantic model, W = 90, a scene-like
   layout of n + m + 1 AoIs (a_0..a_{n-1}, b_0..b_{m-1}, R): n + m channels.

Each point: the window is filled first (the reference's by filling its buffer
without scoring, which would take minutes at W = 2000), then the median over
repeats of the per-sample thread-CPU and wall time. Before timing, both give
the same log-likelihoods (relative 1e-9). The slope of log(cost) against
log(W) or log(n) says how cost grows: 0 = constant, 1 = linear.
Writes bench/results/cost_growth.json and bench/results/cost_growth.png.

    python bench/bench_cost_growth.py --models DIR [--quick]
"""
import argparse
import json
import os
import pathlib
import statistics
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / p) for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")]
sys.path.insert(0, str(ROOT / "bench"))

from gaze_intent_core.intent.estimator import IntentEstimator  # noqa: E402
from gaze_intent_core.intent.models import load_model  # noqa: E402
from reference_estimator import ReferenceEstimator  # noqa: E402

RESULTS = ROOT / "bench" / "results"


def layout(n, m):
    names = ["a%d" % i for i in range(n)] + ["b%d" % j for j in range(m)] + ["R"]
    kinds = [0] * n + [1] * m + [2]
    indices = list(range(n)) + list(range(m)) + [0]
    return names, kinds, indices


def stream(width, count, seed=0):
    """Gaze-like AoI likelihoods: one fixated AoI per 30 samples, the rest small."""
    rng = np.random.default_rng(seed)
    target = np.repeat(rng.integers(0, width, count // 30 + 1), 30)[:count]
    L = rng.exponential(0.02, (count, width))
    L[np.arange(count), target] = rng.uniform(0.4, 1.0, count)
    return L


def per_sample(est, lay, L, t0, n, repeats):
    """(median thread-CPU us, median wall us) per step over repeats of n steps."""
    cpu, wall = [], []
    k = t0
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.thread_time()
        for i in range(n):
            est.step(k * 0.01, *lay, L[k % len(L)], True)
            k += 1
        cpu.append((time.thread_time() - c0) / n * 1e6)
        wall.append((time.perf_counter() - w0) / n * 1e6)
    return statistics.median(cpu), statistics.median(wall)


def point(model, W, n_obj, n_ours, n_ref, repeats):
    lay = layout(n_obj, n_obj)
    L = stream(len(lay[0]), max(4 * W, 4000), seed=W + n_obj)
    ours = IntentEstimator(model, window_s=W / 100.0, rate_hz=100.0)
    ref = ReferenceEstimator(model, window_s=W / 100.0, rate_hz=100.0)
    for k in range(W):                                    # fill our window
        ours.step(k * 0.01, *lay, L[k], True)
    # the reference's buffer gets the same rows without scoring (same features)
    ref.step(0.0, *lay, L[0], True)
    for k in range(1, W):
        f = model.builder.build(L[k][None, :], [0.0], ref.layout)
        ref._rows.append(np.stack([f[name][0] for name in ref.intents]))
    # same numbers for the next samples
    for k in range(W, W + 3):
        a = ours.step(k * 0.01, *lay, L[k], True).log_likelihoods
        b = ref.step(k * 0.01, *lay, L[k], True)[1]
        np.testing.assert_allclose(a, b, rtol=1e-9)
    o = per_sample(ours, lay, L, W + 3, n_ours, repeats)
    r = per_sample(ref, lay, L, W + 3, n_ref, repeats)
    return {"window": W, "n": n_obj, "m": n_obj, "aois": len(lay[0]), "channels": len(ours.intents),
            "ours_us": {"cpu": o[0], "wall": o[1]}, "reference_us": {"cpu": r[0], "wall": r[1]},
            "reference_over_ours_cpu": r[0] / o[0]}


def slope(xs, ys):
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", required=True, help="directory with naive.npz and semantic.npz")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(RESULTS / "cost_growth.json"))
    ap.add_argument("--plot", default=str(RESULTS / "cost_growth.png"))
    a = ap.parse_args(argv)
    models = {k: load_model(os.path.join(a.models, k + ".npz"), expect_kind=k) for k in ("naive", "semantic")}
    n_ours, n_ref, repeats = (200, 4, 3) if a.quick else (1000, 12, 5)
    windows = [30, 90, 300, 1000, 2000] if a.quick else [30, 60, 90, 200, 500, 1000, 2000]
    objects = [3, 6, 12, 20] if a.quick else [3, 4, 6, 8, 10, 14, 20]
    res = {"load_average_start": os.getloadavg(), "by_window": {}, "by_objects": [], "slopes": {}}
    for kind, model in models.items():
        rows = [point(model, W, 3, n_ours, n_ref, repeats) for W in windows]
        res["by_window"][kind] = rows
        for who in ("ours", "reference"):
            res["slopes"]["%s_%s_vs_window" % (who, kind)] = slope(
                [r["window"] for r in rows], [r[who + "_us"]["cpu"] for r in rows])
        print(kind, ["W %d: %.0f / %.0f us" % (r["window"], r["ours_us"]["cpu"], r["reference_us"]["cpu"])
                     for r in rows], flush=True)
    rows = [point(models["semantic"], 90, n, n_ours, max(2, n_ref // 2), repeats) for n in objects]
    res["by_objects"] = rows
    for who in ("ours", "reference"):
        res["slopes"]["%s_semantic_vs_objects" % who] = slope([r["n"] for r in rows],
                                                              [r[who + "_us"]["cpu"] for r in rows])
    print("objects", ["n %d: %.0f / %.0f us" % (r["n"], r["ours_us"]["cpu"], r["reference_us"]["cpu"])
                      for r in rows], flush=True)
    res["load_average_end"] = os.getloadavg()
    pathlib.Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(a.out).write_text(json.dumps(res, indent=2) + "\n")
    plot(res, a.plot)
    print(json.dumps(res["slopes"], indent=1))
    return res


def plot(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for kind, rows, mk in (("naive", res["by_window"]["naive"], "o"), ("semantic", res["by_window"]["semantic"], "s")):
        W = [r["window"] for r in rows]
        for who, ls in (("ours", "-"), ("reference", "--")):
            key = "%s_%s_vs_window" % (who, kind)
            ax1.loglog(W, [r[who + "_us"]["cpu"] for r in rows], ls, marker=mk,
                       label="%s %s (slope %.2f)" % ("ours" if who == "ours" else "hmmlearn", kind, res["slopes"][key]))
    ax1.axvline(90, color="0.8", lw=0.8)
    ax1.axvline(900, color="0.8", lw=0.8)
    ax1.set_xlabel("window W (samples); 90 = 0.9 s at 100 Hz, 900 at 1 kHz")
    ax1.set_ylabel("CPU us per sample (all intents)")
    ax1.set_title("cost vs window length (3 + 3 objects)")
    ax1.legend(fontsize=8)
    rows = res["by_objects"]
    n = [r["n"] for r in rows]
    for who, ls in (("ours", "-"), ("reference", "--")):
        ax2.loglog(n, [r[who + "_us"]["cpu"] for r in rows], ls, marker="s",
                   label="%s semantic (slope %.2f)" % ("ours" if who == "ours" else "hmmlearn",
                                                       res["slopes"]["%s_semantic_vs_objects" % who]))
    ax2.set_xlabel("objects n = m (n + m + 1 AoIs, n + m intents)")
    ax2.set_title("cost vs number of objects (semantic, W = 90)")
    ax2.legend(fontsize=8)
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
