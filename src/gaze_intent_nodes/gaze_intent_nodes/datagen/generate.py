"""`make dataset`: generate a dataset of rosbag2 bags from a spec file, fast.

    python -m gaze_intent_nodes.datagen.generate --spec config/datasets/paper.yaml --out bags/dataset [--jobs 2]

A spec names operator profiles (config/operators/<name>.yaml), scenes
(config/scenes/<name>.yaml) with a number of trials per operator (one number for
every operator, or a mapping operator -> number that names each operator), a
seed and the rest time between trials. Each (operator, scene) pair is one session = one bag
`<out>/<operator>_<scene>/`, written by the in-process loop (datagen.loop) with the
same topics, types, stamps and parameter files as a live recording. Targets are
balanced over the n x m pick/place pairs (Schedule.cycled, as the world node's
automatic schedule).
The output directory must not hold those bags already: nothing is overwritten.
`<out>/index.json` lists the sessions with their trial outcomes.
"""
import argparse
import json
import multiprocessing as mp
import os
import sys
import time
import zlib

import yaml

from .loop import REPO


class SpecError(ValueError):
    pass


def load_spec(path):
    try:
        with open(path, encoding="utf-8") as f:
            spec = yaml.safe_load(f)
    except OSError as exc:
        raise SpecError("dataset spec %s: %s" % (path, exc.strerror))
    for key in ("name", "operators", "scenes", "seed"):
        if key not in spec:
            raise SpecError("dataset spec %s: missing key '%s'" % (path, key))
    if not isinstance(spec["scenes"], dict) or not spec["scenes"]:
        raise SpecError("dataset spec %s: 'scenes' must map scene names to trials per operator" % path)
    for op in spec["operators"]:
        if not os.path.isfile(profile_path(op)):
            raise SpecError("dataset spec %s: operators: no profile %s" % (path, profile_path(op)))
    for scene, n in spec["scenes"].items():
        per_op = n if isinstance(n, dict) else {op: n for op in spec["operators"]}
        if set(per_op) != set(spec["operators"]):
            raise SpecError("dataset spec %s: scenes.%s must give trials for exactly the operators %s, got %s"
                            % (path, scene, ", ".join(spec["operators"]), ", ".join(map(str, per_op))))
        for op, k in per_op.items():
            if not isinstance(k, int) or isinstance(k, bool) or k < 1:
                where = "scenes.%s" % scene + (".%s" % op if isinstance(n, dict) else "")
                raise SpecError("dataset spec %s: %s must be a positive number of trials" % (path, where))
    return spec


def trials_per_session(spec, operator, scene):
    """Trials of one (operator, scene) session of a loaded spec."""
    n = spec["scenes"][scene]
    return n[operator] if isinstance(n, dict) else n


def profile_path(name):
    return name if name.endswith(".yaml") else os.path.join(REPO, "config", "operators", name + ".yaml")


def session_seed(base, operator, scene):
    return int(base) * 1_000_003 + zlib.crc32(("%s/%s" % (operator, scene)).encode()) % 1_000_000


def run_session(job):
    """One bag: (operator, scene, n, seed, rest_s, out_dir) -> summary dict."""
    from teleop_sim_node.world.protocol import Schedule
    from gaze_intent_nodes.bag.writer import BagWriter
    from .loop import SessionLoop

    operator, scene, n, seed, rest_s, path = job
    t0 = time.monotonic()
    with BagWriter(path) as w:
        w.set_metadata("participant", operator)
        w.set_metadata("scene", scene)
        w.set_metadata("generator", "gaze_intent_nodes.datagen seed=%d" % seed)
        trials = Schedule.cycled(n, [scene], seed).trials
        loop = SessionLoop(scene, profile_path(operator), trials, seed, rest_s,
                           writer=w, participant=operator)
        events = loop.run()
        sim_s = loop.world.time
    ends = [e for e in events if e.event == 6]  # TRIAL_END
    return {"bag": os.path.basename(path), "participant": operator, "scene": scene, "trials": len(ends),
            "successes": sum(bool(e.success) for e in ends), "sim_s": round(sim_s, 2),
            "wall_s": round(time.monotonic() - t0, 2)}


def generate(spec_path, out, jobs=2, progress=True):
    spec = load_spec(spec_path)
    rest_s = float(spec.get("rest_s", 1.0))
    todo = []
    for op in spec["operators"]:
        for scene in spec["scenes"]:
            n = trials_per_session(spec, op, scene)
            path = os.path.join(out, "%s_%s" % (os.path.basename(op).replace(".yaml", ""), scene))
            if os.path.exists(path):
                raise FileExistsError("%s exists already; a bag is never overwritten (choose another --out)" % path)
            todo.append((op, scene, n, session_seed(spec["seed"], op, scene), rest_s, path))
    os.makedirs(out, exist_ok=True)
    total = sum(j[2] for j in todo)
    t0 = time.monotonic()
    done, results = 0, []
    # longest sessions first so the pool's tail is short
    todo.sort(key=lambda j: -j[2])
    ctx = mp.get_context("spawn")
    with ctx.Pool(max(1, int(jobs))) as pool:
        for res in pool.imap_unordered(run_session, todo):
            results.append(res)
            done += res["trials"]
            if progress:
                el = time.monotonic() - t0
                print("[%5.1f s] %-22s %3d trials (%d ok), %.0f s sim in %.1f s | %d/%d trials" % (
                    el, res["bag"], res["trials"], res["successes"], res["sim_s"], res["wall_s"], done, total),
                    flush=True)
    wall = time.monotonic() - t0
    index = {"spec": os.path.relpath(os.path.abspath(spec_path), REPO), "name": spec["name"], "wall_s": round(wall, 1),
             "jobs": jobs, "sessions": sorted(results, key=lambda r: r["bag"])}
    with open(os.path.join(out, "index.json"), "w") as f:
        json.dump(index, f, indent=2)
    return index


def main(argv=None):
    ap = argparse.ArgumentParser(description="Generate a dataset of rosbag2 bags from a spec file.")
    ap.add_argument("--spec", default=os.path.join(REPO, "config", "datasets", "paper.yaml"))
    ap.add_argument("--out", default=os.path.join(REPO, "bags", "dataset"))
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    try:
        index = generate(a.spec, a.out, a.jobs)
    except (SpecError, FileExistsError) as exc:
        print("dataset: %s" % exc, file=sys.stderr)
        return 2
    n = sum(s["trials"] for s in index["sessions"])
    ok = sum(s["successes"] for s in index["sessions"])
    print("dataset %s: %d trials (%d successful) in %d bags under %s, %.1f s wall" % (
        index["name"], n, ok, len(index["sessions"]), a.out, index["wall_s"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
