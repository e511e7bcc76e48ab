"""`make dataset`: generate a dataset of rosbag2 bags from a spec file, fast.

    python -m gaze_intent_experiments.datagen.generate --spec config/datasets/paper.yaml --out bags/dataset [--jobs 2]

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

from gaze_intent_core.yaml_file import YamlFileError, read_yaml
from .loop import REPO


class SpecError(ValueError):
    pass


SPEC_KEYS = ("name", "operators", "scenes", "seed", "rest_s")   # rest_s is optional (1 s)


def load_spec(path):
    """The dataset spec at `path`, checked; SpecError naming the file and the key otherwise."""
    from teleop_sim_node.world.scene import resolve_scene_path

    def fail(problem):
        raise SpecError("dataset spec %s: %s" % (path, problem))

    try:
        spec = read_yaml(path)
    except YamlFileError as exc:
        raise SpecError("dataset spec %s: %s" % (path, exc.problem)) from None
    unknown = sorted(set(map(str, spec)) - set(SPEC_KEYS))
    if unknown:
        fail("unknown key '%s' (keys: %s)" % (unknown[0], ", ".join(SPEC_KEYS)))
    for key in SPEC_KEYS[:4]:
        if key not in spec:
            fail("missing key '%s'" % key)
    if not isinstance(spec["name"], str) or not spec["name"]:
        fail("'name' must be a non-empty string, got %r" % (spec["name"],))
    ops = spec["operators"]
    if not isinstance(ops, list) or not ops or not all(isinstance(op, str) and op for op in ops):
        fail("'operators' must be a list of profile names (config/operators/<name>.yaml), got %r" % (ops,))
    if not isinstance(spec["scenes"], dict) or not spec["scenes"]:
        fail("'scenes' must map scene names to trials per operator")
    for op in ops:
        if not os.path.isfile(profile_path(op)):
            fail("operators: no profile %s" % profile_path(op))
    for scene, n in spec["scenes"].items():
        if not isinstance(scene, str) or not os.path.isfile(resolve_scene_path(scene)):
            fail("scenes: no scene file %s" % (resolve_scene_path(scene) if isinstance(scene, str) else scene))
        per_op = n if isinstance(n, dict) else {op: n for op in ops}
        if set(per_op) != set(ops):
            fail("scenes.%s must give trials for exactly the operators %s, got %s"
                 % (scene, ", ".join(ops), ", ".join(map(str, per_op))))
        for op, k in per_op.items():
            if isinstance(k, bool) or not isinstance(k, int) or k < 1:
                where = "scenes.%s" % scene + (".%s" % op if isinstance(n, dict) else "")
                fail("%s must be a positive number of trials, got %r" % (where, k))
    if isinstance(spec["seed"], bool) or not isinstance(spec["seed"], int) or spec["seed"] < 0:
        fail("'seed' must be an integer >= 0, got %r" % (spec["seed"],))
    rest = spec.get("rest_s", 1.0)
    if isinstance(rest, bool) or not isinstance(rest, (int, float)) or not 0 <= rest < 1e6:
        fail("'rest_s' must be a number of seconds >= 0, got %r" % (rest,))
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
