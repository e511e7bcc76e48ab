"""Benchmark of the fast generator's loop: the fast paths vs the straightforward ones.

One session (op1, lined-up, --trials trials, the smoke spec's seed) is generated
twice in this process into temporary bags: with SessionLoop's fast paths (the
default: SceneMsgBuilder, datagen.cdr, BagWriter's inlined MCAP write) and
with `reference=True` (scene_to_msg, rclpy's serialize_message, rosbags' own
write), which writes the same messages (tests/test_datagen_fast.py). Reported: process CPU seconds
per simulated second of each, their ratio, the load average.

    python bench/bench_dataset.py [--trials 1] [--out bench/results/dataset.json]
"""
import argparse
import json
import os
import sys
import tempfile
import time

sys.path[:0] = [os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src", p)
                 for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")]


def session(path, reference, trials, max_sim_s=1e6):
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.datagen.generate import profile_path, session_seed
    from gaze_intent_experiments.datagen.loop import SessionLoop, SessionSpec
    from teleop_sim_node.world.protocol import Schedule

    seed = session_seed(7, "op1", "lined_up")
    c0, w0 = time.process_time(), time.monotonic()
    with BagWriter(path, inline=not reference) as w:
        loop = SessionLoop(SessionSpec("lined_up", profile_path("op1"), Schedule.cycled(trials, ["lined_up"], seed).trials,
                                       seed, 1.0, participant="op1"), writer=w, reference=reference)
        loop.run(max_sim_s=max_sim_s)
        n = sum(w.counts.values())
    cpu, wall = time.process_time() - c0, time.monotonic() - w0
    return {"reference": reference, "sim_s": round(loop.world.time, 2), "messages": n, "cpu_s": round(cpu, 2),
            "wall_s": round(wall, 2), "cpu_s_per_sim_s": round(cpu / loop.world.time, 4)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results",
                                                   "dataset.json"))
    a = ap.parse_args(argv)
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as d:
        session(os.path.join(d, "warm"), False, 1, max_sim_s=1.0)   # imports, first-call code generation
        runs = [session(os.path.join(d, "fast"), False, a.trials), session(os.path.join(d, "ref"), True, a.trials)]
    fast, ref = runs
    doc = {"trials": a.trials, "runs": runs, "reference_over_fast_cpu": round(ref["cpu_s"] / fast["cpu_s"], 2),
           "load_average": [list(load0), list(os.getloadavg())]}
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as f:
        json.dump(doc, f, indent=2)
    print("fast %.3f CPU s per sim s, reference %.3f: %.2fx (load %.2f)" % (
        fast["cpu_s_per_sim_s"], ref["cpu_s_per_sim_s"], doc["reference_over_fast_cpu"], load0[0]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
