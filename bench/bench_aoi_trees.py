"""bench_aoi.py of two checkouts side by side: the same scenes, alternating processes.

Each round runs each checkout's bench_aoi.bench() in a fresh process on its own
sources (bench_aoi puts its checkout's src first on sys.path), the order swapped
every round so that both see the same machine load. Reported per scene, each as
the median over rounds with the ratio of this checkout to the other: bench_aoi's
median and min wall-clock microseconds per sample, and the process CPU time per
sample over the whole bench() call (less sensitive to other load on the machine).

    python bench/bench_aoi_trees.py OTHER_CHECKOUT [--rounds 6] [--out FILE]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_CHILD = """
import json, sys, time
sys.path.insert(0, sys.argv[1])
import bench_aoi
from bench_aoi import lined_up_scene
analysis = sys.modules[bench_aoi.AoiAnalyzer.__module__].__file__
assert analysis.startswith(sys.argv[2]), analysis
scenes = {"7": lined_up_scene(), "20": lined_up_scene(n=10, m=9, spacing=0.1)}
out = {}
for k, sc in scenes.items():
    n = int(sys.argv[3])
    t0 = time.process_time()
    out[k] = bench_aoi.bench(sc, n=n, repeats=5)
    out[k]["cpu_us_per_sample"] = (time.process_time() - t0) / (5 * n) * 1e6
print(json.dumps(out))
"""


def run(tree, samples):
    """{scene: bench_aoi.bench result} of one process on checkout `tree`."""
    tree = os.path.abspath(tree)
    out = subprocess.run([sys.executable, "-c", _CHILD, os.path.join(tree, "bench"), tree,
                          str(samples)], check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("other", help="the other checkout (e.g. a worktree of the reference commit)")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--out", help="JSON file to write")
    a = ap.parse_args(argv)
    trees = {"this": HERE, "other": os.path.abspath(a.other)}
    runs = {"this": [], "other": []}
    for i in range(a.rounds):
        for name in (("this", "other") if i % 2 == 0 else ("other", "this")):
            runs[name].append(run(trees[name], a.samples))
    summary = {}
    for k in runs["this"][0]:
        summary[k] = {}
        for what in ("us_per_sample_median", "us_per_sample_min", "cpu_us_per_sample"):
            med = {n: statistics.median(r[k][what] for r in runs[n]) for n in runs}
            summary[k][what] = {"this": med["this"], "other": med["other"],
                                "this_over_other": med["this"] / med["other"]}
            print("%s AoIs, %s: this %.1f, other %.1f (medians of %d rounds): %.3f"
                  % (k, what, med["this"], med["other"], a.rounds, med["this"] / med["other"]))
    commits = {n: subprocess.run(["git", "-C", t, "rev-parse", "--short", "HEAD"],
                                 capture_output=True, text=True).stdout.strip()
               for n, t in trees.items()}
    res = {"trees": trees, "commits": commits, "rounds": a.rounds, "samples": a.samples,
           "load_avg_1min": os.getloadavg()[0], "summary": summary, "runs": runs}
    if a.out:
        with open(a.out, "w") as f:
            json.dump(res, f, indent=2)


if __name__ == "__main__":
    main()
