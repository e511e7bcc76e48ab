"""Benchmark: gaze_intent_core.hmm against hmmlearn on the paper's shapes.

Fuchs & Belardinelli (2021): the naive model is 6 HMMs x 5 states on 8
features (7 AoI likelihoods + grasp button, diag covariances, section 4.1);
the semantic model is 2 HMMs x 4 states on 5 features, and every sample
scores n + m = 3 + 3 candidate arrangements (section 4.3), i.e. 6 windows.
The window is 0.9 s: W = 90 samples at 100 Hz (the eye tracker), W = 900 at
1 kHz. As in the paper, hmmlearn scores every window with ``score()`` at
every sample; ours updates a SlidingWindowScorer. Fit is timed on the same
data from the same initial parameters, for a fixed number of EM iterations.

Data are synthetic, gaze-like: per state one dominant AoI near 0.85, the
others near 0.02, clipped to [0, 1], and a 0/1 grasp button, so variances
hit the floor as on real AoI features.

Timing: the median of interleaved repeats of wall-clock and of this
thread's CPU time (``time.thread_time``), which is steadier when other
processes share the machine. Every case first checks that both libraries
give the same numbers. Prints a markdown table and writes
bench/results/hmm.json.

Where the streaming time goes: at W = 90 every top-level statement of
``SlidingWindowScorer.update`` is timed on its own (the method's source with
a clock read after each statement), next to the 100x budget (hmmlearn's
per-sample cost of the same run / 100). The sum is a few numpy calls of
0.4-2.6 us each: the cost of a numpy call, not of the arithmetic, is the
floor at this size.

    python bench/bench_hmm.py [--quick]
"""

import argparse
import ast
import inspect
import json
import logging
import os
import pathlib
import platform
import statistics
import sys
import textwrap
import time
import types

import numpy as np

from machine import cpu_model  # bench/machine.py (the script's directory is on sys.path)

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / p) for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")]

import hmmlearn  # noqa: E402
from hmmlearn import hmm as hl  # noqa: E402

from gaze_intent_core.hmm import GaussianHMM, SlidingWindowScorer  # noqa: E402

logging.getLogger("hmmlearn").setLevel(logging.ERROR)


# -- data ---------------------------------------------------------------------------

def true_model(rng, k, d, grasp):
    """A left-to-right-ish gaze HMM: state s looks at AoI s % (d - 1)."""
    m = GaussianHMM(k, "diag")
    m.startprob_ = np.eye(k)[0]
    tm = np.full((k, k), 0.01 / k) + np.diag(np.full(k, 0.95))
    tm[np.arange(k), (np.arange(k) + 1) % k] += 0.05 - 0.01
    m.transmat_ = tm / tm.sum(axis=1, keepdims=True)
    means = np.full((k, d), 0.02)
    means[np.arange(k), rng.permutation(np.arange(k) % (d - 1))] = 0.85
    means[:, -1] = grasp                 # pick: button up all along, place: down
    m.means_ = means
    m.covars_ = np.full((k, d), 0.004)
    return m


def gaze_sequences(rng, model, n_seq, lo=150, hi=450):
    lengths = rng.integers(lo, hi, n_seq)
    X = np.concatenate([model.sample(n, random_state=rng)[0] for n in lengths])
    X = np.clip(X, 0.0, 1.0)
    X[:, -1] = np.round(X[:, -1])
    return X, lengths


def to_hmmlearn(m):
    h = hl.GaussianHMM(m.n_components, m.covariance_type, init_params="")
    h.startprob_, h.transmat_, h.means_, h.covars_ = m.startprob_, m.transmat_, m.means_, m._covars_
    return h


# -- timing ---------------------------------------------------------------------------

def timed(fn, repeats):
    """(median wall s, median thread-CPU s) of fn() over repeats."""
    wall, cpu = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.thread_time()
        fn()
        cpu.append(time.thread_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(wall), statistics.median(cpu)


def interleaved(fns, repeats):
    """Repeat each fn in turn so they share the machine's conditions."""
    runs = {name: ([], []) for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            w, c = timed(fn, 1)
            runs[name][0].append(w)
            runs[name][1].append(c)
    return {name: (statistics.median(w), statistics.median(c)) for name, (w, c) in runs.items()}


# -- where the scorer's time goes ------------------------------------------------------

def statement_costs(obj, method, feed, n=3000):
    """Median ns of each top-level statement of ``obj.method``, over n calls.

    The method's source is instrumented with a clock read after each
    top-level statement (a compound statement counts as one) and bound to
    ``obj``; ``feed(fn, n_calls)`` calls it. The clock's own cost, measured
    the same way, is subtracted. Returns ([(first line, ns)], clock ns).
    """
    func = getattr(type(obj), method)
    tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    fdef = tree.body[0]
    labels, body = [], []

    def mark(i):
        return ast.parse(f"_marks.append(({i}, _clock()))").body[0]

    body.append(mark(-1))
    for stmt in fdef.body:
        if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant):
            continue                                            # the docstring
        label = ast.unparse(stmt).split("\n")[0]
        if isinstance(stmt, ast.Return):                        # time the value, then return it
            body += [ast.parse(f"_value = {ast.unparse(stmt.value)}").body[0], mark(len(labels)),
                     ast.parse("return _value").body[0]]
        else:
            body += [stmt, mark(len(labels))]
        labels.append(label)
    fdef.body, fdef.decorator_list = body, []
    marks = []
    scope = dict(func.__globals__, _marks=marks, _clock=time.perf_counter_ns)
    exec(compile(ast.fix_missing_locations(tree), "<instrumented>", "exec"), scope)
    fn = types.MethodType(scope[fdef.name], obj)
    feed(fn, 200)                                               # warm-up
    per = [[] for _ in labels]
    for _ in range(n):
        marks.clear()
        feed(fn, 1)
        for (_, prev), (i, t) in zip(marks, marks[1:]):
            per[i].append(t - prev)
    clock = []
    for _ in range(n):
        a = time.perf_counter_ns()
        marks.append((0, a))
        clock.append(time.perf_counter_ns() - a)
    marks.clear()
    oh = statistics.median(clock)
    return [(lab, max(statistics.median(p) - oh, 0.0)) for lab, p in zip(labels, per) if p], oh


def update_breakdown(name, channels, stream, window, hmmlearn_us):
    """SlidingWindowScorer.update statement by statement, against the 100x budget."""
    scorer = SlidingWindowScorer(channels, window)
    for x in stream[:window]:
        scorer.update(x)
    pos = [window]

    def feed(fn, n_calls):
        for _ in range(n_calls):
            pos[0] = pos[0] + 1 if pos[0] + 1 < len(stream) else window
            fn(stream[pos[0]])

    rows, clock = statement_costs(scorer, "update", feed)
    total = sum(ns for _, ns in rows) / 1e3
    return {"case": name, "window": window, "clock_ns": clock, "total_us": total,
            "hmmlearn_us_per_sample": hmmlearn_us, "budget_100x_us": hmmlearn_us / 100.0,
            "statements": [{"statement": lab, "us": ns / 1e3} for lab, ns in rows]}


# -- cases ----------------------------------------------------------------------------

def streaming_case(name, channels, stream, window, n_ours, n_theirs, repeats):
    """Per-sample cost of the window log-likelihoods of all channels."""
    theirs = [to_hmmlearn(m) for m in channels]
    per_channel = stream.ndim == 3
    scorer = SlidingWindowScorer(channels, window)
    for x in stream[:window]:
        scorer.update(x)
    # same numbers first: the window stream[1:window + 1]
    ref = [h.score(stream[1:window + 1, c] if per_channel else stream[1:window + 1])
           for c, h in enumerate(theirs)]
    np.testing.assert_allclose(scorer.update(stream[window]), ref, rtol=1e-9)
    pos = [window + 1]

    def ours():
        i = pos[0] if pos[0] + n_ours <= len(stream) else window + 1
        for x in stream[i:i + n_ours]:
            scorer.update(x)
        pos[0] = i + n_ours

    def hmmlearn_():
        for t in range(window, window + n_theirs):
            for c, h in enumerate(theirs):
                h.score(stream[t - window + 1:t + 1, c] if per_channel else stream[t - window + 1:t + 1])

    res = interleaved({"ours": ours, "hmmlearn": hmmlearn_}, repeats)
    us = {k: (w / n * 1e6, c / n * 1e6) for (k, (w, c)), n in zip(res.items(), (n_ours, n_theirs))}
    return {"case": name, "window": window, "channels": len(channels),
            "ours_us_per_sample": {"wall": us["ours"][0], "cpu": us["ours"][1]},
            "hmmlearn_us_per_sample": {"wall": us["hmmlearn"][0], "cpu": us["hmmlearn"][1]},
            "speedup": {"wall": us["hmmlearn"][0] / us["ours"][0], "cpu": us["hmmlearn"][1] / us["ours"][1]}}


def fit_case(name, X, lengths, k, n_iter, repeats, seed=0):
    init = GaussianHMM(k, "diag", n_iter=0, random_state=seed).fit(X, lengths)
    models = {}

    def make(kind):
        if kind == "ours":
            m = GaussianHMM(k, "diag", init_params="", n_iter=n_iter, tol=-np.inf)
        else:
            m = hl.GaussianHMM(k, "diag", init_params="", n_iter=n_iter, tol=-np.inf)
        m.startprob_, m.transmat_, m.means_, m.covars_ = init.startprob_, init.transmat_, init.means_, init._covars_
        return m

    def run(kind):
        def fit():
            models[kind] = make(kind).fit(X, lengths)
        return fit

    res = interleaved({"ours": run("ours"), "hmmlearn": run("hmmlearn")}, repeats)
    ours, theirs = models["ours"], models["hmmlearn"]
    # First EM step starts from the same parameters: the same likelihood.
    np.testing.assert_allclose(ours.monitor_.history[0], theirs.monitor_.history[0], rtol=1e-9)
    return {"case": name, "n_sequences": len(lengths), "n_samples": int(len(X)),
            "longest": int(max(lengths)), "n_components": k, "n_features": X.shape[1], "n_iter": n_iter,
            "ours_ms": {"wall": res["ours"][0] * 1e3, "cpu": res["ours"][1] * 1e3},
            "hmmlearn_ms": {"wall": res["hmmlearn"][0] * 1e3, "cpu": res["hmmlearn"][1] * 1e3},
            "hmmlearn_over_ours": {"wall": res["hmmlearn"][0] / res["ours"][0],
                                   "cpu": res["hmmlearn"][1] / res["ours"][1]},
            "final_loglik": {"ours": ours.monitor_.history[-1], "hmmlearn": theirs.monitor_.history[-1]}}


def machine():
    cpu = cpu_model()
    import scipy
    return {"platform": platform.platform(), "python": platform.python_version(), "cpu_model": cpu,
            "cpu_count": os.cpu_count(), "numpy": np.__version__, "scipy": scipy.__version__,
            "hmmlearn": hmmlearn.__version__,
            "blas_env": {k: v for k, v in os.environ.items() if k.startswith(("OPENBLAS", "OMP", "MKL"))},
            "load_average_start": os.getloadavg()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer samples and repeats (about 1 min)")
    parser.add_argument("--out", default=str(ROOT / "bench" / "results" / "hmm.json"))
    args = parser.parse_args(argv)
    q = args.quick
    rng = np.random.default_rng(0)

    # naive: 6 intentions, 5 states, 8 features; semantic: pick/place, 4 states, 5 features
    naive = []
    for i in range(6):
        X, lengths = gaze_sequences(rng, true_model(rng, 5, 8, grasp=float(i >= 3)), 25)
        naive.append(GaussianHMM(5, "diag", n_iter=10, random_state=i).fit(X, lengths))
    naive_train = (X, lengths)
    semantic = []
    for i in range(2):
        X, lengths = gaze_sequences(rng, true_model(rng, 4, 5, grasp=float(i)), 80)
        semantic.append(GaussianHMM(4, "diag", n_iter=10, random_state=i).fit(X, lengths))
    semantic_train = (X, lengths)

    n_stream = 4000 if q else 20000
    naive_stream = gaze_sequences(rng, true_model(rng, 5, 8, grasp=0.0), 1, n_stream, n_stream + 1)[0]
    sem_stream = np.stack([gaze_sequences(rng, true_model(rng, 4, 5, grasp=float(c >= 3)), 1,
                                          n_stream, n_stream + 1)[0] for c in range(6)], axis=1)
    repeats = 3 if q else 7
    results = {"machine": machine(), "streaming": [], "fit": []}
    for window in (90, 900):
        n_ours = (1000 if q else 3000)
        n_theirs = (30 if q else 100) if window == 90 else (10 if q else 40)
        results["streaming"].append(streaming_case(
            "naive: 6 HMMs x 5 states x 8-D diag", naive, naive_stream, window, n_ours, n_theirs, repeats))
        results["streaming"].append(streaming_case(
            "semantic: 2 HMMs x 4 states x 5-D diag, 3+3 arrangements", [semantic[0]] * 3 + [semantic[1]] * 3,
            sem_stream, window, n_ours, n_theirs, repeats))

    # where the per-sample time goes at W = 90, against hmmlearn's cost in the same run
    results["breakdown"] = [
        update_breakdown(r["case"], channels, stream, 90, r["hmmlearn_us_per_sample"]["cpu"])
        for r, channels, stream in zip(results["streaming"][:2], (naive, [semantic[0]] * 3 + [semantic[1]] * 3),
                                       (naive_stream, sem_stream))]

    n_iter = 10 if q else 20
    fit_repeats = 3 if q else 5
    results["fit"].append(fit_case("naive: 5 states x 8-D, 25 sequences", *naive_train, 5, n_iter, fit_repeats))
    results["fit"].append(fit_case("semantic: 4 states x 5-D, 80 sequences", *semantic_train, 4, n_iter, fit_repeats))
    long_X = gaze_sequences(rng, true_model(rng, 5, 8, grasp=0.0), 1, 20000, 20001)[0]
    results["fit"].append(fit_case("one sequence of 20000 samples (not the paper's shape)",
                                   long_X, [len(long_X)], 5, 3 if q else 5, 2 if q else 3))
    results["machine"]["load_average_end"] = os.getloadavg()

    print(f"machine: {results['machine']['cpu_model']}, {results['machine']['cpu_count']} cpus, "
          f"numpy {np.__version__}, hmmlearn {hmmlearn.__version__}, "
          f"load {results['machine']['load_average_start'][0]:.1f}\n")
    print("| streaming, per sample | W | channels | ours us (cpu / wall) | hmmlearn us (cpu / wall) "
          "| speedup (cpu / wall) |")
    print("|---|---|---|---|---|---|")
    for r in results["streaming"]:
        o, h, s = r["ours_us_per_sample"], r["hmmlearn_us_per_sample"], r["speedup"]
        print(f"| {r['case']} | {r['window']} | {r['channels']} | {o['cpu']:.1f} / {o['wall']:.1f} "
              f"| {h['cpu']:.0f} / {h['wall']:.0f} | {s['cpu']:.0f}x / {s['wall']:.0f}x |")
    for b in results["breakdown"]:
        print(f"\nSlidingWindowScorer.update, {b['case']}, W = {b['window']}: statements "
              f"(median us, clock read {b['clock_ns']:.0f} ns subtracted)")
        print("| us | statement |\n|---:|---|")
        for st in b["statements"]:
            print(f"| {st['us']:.2f} | `{st['statement'][:90]}` |")
        print(f"| **{b['total_us']:.1f}** | sum; 100x budget = hmmlearn {b['hmmlearn_us_per_sample']:.0f} us / 100 "
              f"= {b['budget_100x_us']:.1f} us |")
    print("\n| fit, same data and init | samples | EM iterations | ours ms (cpu / wall) "
          "| hmmlearn ms (cpu / wall) | hmmlearn / ours (cpu / wall) |")
    print("|---|---|---|---|---|---|")
    for r in results["fit"]:
        o, h, s = r["ours_ms"], r["hmmlearn_ms"], r["hmmlearn_over_ours"]
        print(f"| {r['case']} | {r['n_samples']} | {r['n_iter']} | {o['cpu']:.0f} / {o['wall']:.0f} "
              f"| {h['cpu']:.0f} / {h['wall']:.0f} | {s['cpu']:.2f} / {s['wall']:.2f} |")
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
