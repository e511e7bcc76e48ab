"""Benchmark of make dataset's executors: local multiprocessing vs a local 2-worker Ray cluster.

The same spec (default: 2 operators x 1 scene x --trials trials, 2 sessions) is generated
into temporary directories alternately by each executor, --repeat times, in this one
run: wall time of generate() per run, the sessions' own wall time (inside the workers),
and the overhead = run wall - the longest session (what the executor adds around the
work: process start, imports, scheduling). Ray's cluster start (ray.init) and stop are
timed apart from the runs, because a cluster outlives one dataset. The bags of every run
are checked byte-identical to the first local run's.

    python bench/bench_executors.py [--trials 1] [--repeat 2] [--out bench/results/dataset_executors.json]
"""
import argparse
import filecmp
import json
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src", "gaze_intent_nodes"))


def _same_bags(a, b):
    names = sorted(n for n in os.listdir(a) if n != "index.json")
    if names != sorted(n for n in os.listdir(b) if n != "index.json"):
        return False
    for n in names:
        files = sorted(os.listdir(os.path.join(a, n)))
        _, mismatch, errors = filecmp.cmpfiles(os.path.join(a, n), os.path.join(b, n), files, shallow=False)
        if mismatch or errors:
            return False
    return True


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1, help="trials per session")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results",
                                                   "dataset_executors.json"))
    a = ap.parse_args(argv)
    import ray
    from gaze_intent_experiments.datagen.generate import generate

    load0 = os.getloadavg()
    runs, first = [], None
    with tempfile.TemporaryDirectory(prefix="bench_executors_") as d:
        spec = os.path.join(d, "spec.yaml")
        with open(spec, "w") as f:
            f.write("name: bench\noperators: [op1, op3]\nscenes:\n  lined_up: %d\nseed: 5\nrest_s: 1.0\n" % a.trials)
        t = time.monotonic()
        ray.init(num_cpus=a.workers, include_dashboard=False)
        ray_start = time.monotonic() - t
        try:
            for k in range(a.repeat):
                for ex in ("local", "ray"):
                    out = os.path.join(d, "%s_%d" % (ex, k))
                    t = time.monotonic()
                    index = generate(spec, out, jobs=a.workers, progress=False, executor=ex)
                    wall = time.monotonic() - t
                    longest = max(s["wall_s"] for s in index["sessions"])
                    first = first or out
                    runs.append({"executor": ex, "repeat": k, "wall_s": round(wall, 2),
                                 "session_wall_s": [s["wall_s"] for s in index["sessions"]],
                                 "overhead_s": round(wall - longest, 2),
                                 "sim_s": round(sum(s["sim_s"] for s in index["sessions"]), 2),
                                 "bags_identical_to_first_local": _same_bags(first, out)})
                    print("%-5s run %d: %.1f s wall, sessions %s s, overhead %.1f s, identical %s" % (
                        ex, k, wall, runs[-1]["session_wall_s"], runs[-1]["overhead_s"],
                        runs[-1]["bags_identical_to_first_local"]), flush=True)
        finally:
            t = time.monotonic()
            ray.shutdown()
            ray_stop = time.monotonic() - t

    def mean(ex, key):
        v = [r[key] for r in runs if r["executor"] == ex]
        return round(sum(v) / len(v), 2)

    doc = {"spec": "op1, op3 x lined_up x %d trial(s)" % a.trials, "workers": a.workers, "runs": runs,
           "ray_init_s": round(ray_start, 2), "ray_shutdown_s": round(ray_stop, 2),
           "mean_wall_s": {ex: mean(ex, "wall_s") for ex in ("local", "ray")},
           "mean_overhead_s": {ex: mean(ex, "overhead_s") for ex in ("local", "ray")},
           "load_average": [list(load0), list(os.getloadavg())]}
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as f:
        json.dump(doc, f, indent=2)
    print("local %.1f s, ray %.1f s mean wall (overhead %.1f vs %.1f s); ray.init %.1f s (load %.1f)" % (
        doc["mean_wall_s"]["local"], doc["mean_wall_s"]["ray"], doc["mean_overhead_s"]["local"],
        doc["mean_overhead_s"]["ray"], ray_start, load0[0]))
    return 0 if all(r["bags_identical_to_first_local"] for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
