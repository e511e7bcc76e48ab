"""Benchmark of the AoI analysis (paper §3.3) per gaze sample.

Each sample takes a new gaze direction (jittered around the scene's objects) and
a new gripper pose (the gripper moves every sample, /world/gripper/pose), so the
per-sample path does all its work: transform, culling, rasterisation, ray tests,
occlusion, integration. 7 AoIs = the paper's scene (3 cylinders, 3 places, the
gripper, a table); 20 AoIs = 10 cylinders, 9 places, the gripper, a table.

    python bench/bench_aoi.py            # writes bench/results/aoi.json, prints a table
    python bench/bench_aoi.py --out X    # elsewhere

The analyzer keeps each object's view until it moves, so a sample redoes the
gripper, the depth test among overlapping objects and the integration.
"""
import argparse
import json
import os
import platform
import sys
import time

import numpy as np

sys.path[:0] = [os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src", p)
                 for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node",
                           "gaze_intent_experiments")]
from gaze_intent_core.aoi.analysis import AoiAnalyzer  # noqa: E402
from gaze_intent_core.aoi.examples import direction_to, lined_up_scene  # noqa: E402

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "aoi.json")


def bench(scene, n=2000, repeats=5, seed=0):
    """Microseconds per sample (min and median of `repeats` runs of n samples)."""
    rng = np.random.default_rng(seed)
    an = AoiAnalyzer()
    targets = [o.position for o in scene.objects if o.kind != 3]
    gazes = [direction_to(scene, np.asarray(targets[i % len(targets)]) + rng.normal(0, 0.03, 3))
             for i in range(n)]
    grips = [(0.1 * np.sin(0.01 * i), 0.3 * np.cos(0.013 * i), 0.3 + 0.05 * np.sin(0.02 * i))
             for i in range(n)]
    quat = (0.0, 0.0, 0.0, 1.0)
    an.analyze(gazes[0], scene)                     # per-scene preparation, not timed
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for g, p in zip(gazes, grips):
            an.analyze(g, scene.with_effector_pose(p, quat))
        runs.append((time.perf_counter() - t0) / n * 1e6)
    return {"n_aoi": len(scene.aoi_names), "samples": n, "repeats": repeats,
            "us_per_sample_min": round(min(runs), 1),
            "us_per_sample_median": round(float(np.median(runs)), 1)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=OUT, help="JSON file to write (default %(default)s)")
    out = ap.parse_args(argv).out
    scenes = {"7": lined_up_scene(), "20": lined_up_scene(n=10, m=9, spacing=0.1)}
    rows = {key: bench(sc) for key, sc in scenes.items()}
    res = {"what": "AoI analysis, microseconds per gaze sample (new gaze and gripper pose each "
                   "sample)",
           "python": platform.python_version(), "machine": platform.machine(),
           "cpus": os.cpu_count(),
           "load_avg_1min": round(os.getloadavg()[0], 2), "results": rows}
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w") as f:
        json.dump(res, f, indent=2)
    print("| AoIs | us/sample (min of %d) | median |" % rows["7"]["repeats"])
    print("|---:|---:|---:|")
    for r in rows.values():
        print("| %d | %.0f | %.0f |"
              % (r["n_aoi"], r["us_per_sample_min"], r["us_per_sample_median"]))
    print("\n(load average %.2f on %d CPUs; written to %s)"
          % (res["load_avg_1min"], res["cpus"], out))


if __name__ == "__main__":
    main()
