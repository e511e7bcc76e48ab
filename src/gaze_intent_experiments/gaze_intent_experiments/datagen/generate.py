"""`make dataset`: generate a dataset of rosbag2 bags from a spec file, fast.

    python -m gaze_intent_experiments.datagen.generate --spec config/datasets/paper.yaml --out
    bags/dataset \
        [--jobs 2] [--executor local|ray] [--limit N] [--view-rate HZ]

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
The sessions run in local processes, or on Ray (`--executor ray`, or RAY_ADDRESS set):
datagen.executor; the bags are the same either way. `--view-rate HZ` adds the
operator's view images (/operator/view, world.view) at that rate; without it the bags are
those of a generator without images, byte for byte.
"""
import argparse
import io
import json
import os
import sys
import time
import zlib
from dataclasses import dataclass

from gaze_intent_core.yaml_file import YamlFileError, read_yaml
from ..progress import Progress
from .executor import EXECUTORS, ExecutorError, pick_executor, run_jobs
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
        fail("'operators' must be a list of profile names (config/operators/<name>.yaml), got %r"
             % (ops,))
    if not isinstance(spec["scenes"], dict) or not spec["scenes"]:
        fail("'scenes' must map scene names to trials per operator")
    for op in ops:
        if not os.path.isfile(profile_path(op)):
            fail("operators: no profile %s" % profile_path(op))
    for scene, n in spec["scenes"].items():
        if not isinstance(scene, str) or not os.path.isfile(resolve_scene_path(scene)):
            fail("scenes: no scene file %s"
                 % (resolve_scene_path(scene) if isinstance(scene, str) else scene))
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
    return name if name.endswith(".yaml") else os.path.join(REPO, "config", "operators",
                                                            name + ".yaml")


def session_seed(base, operator, scene):
    return int(base) * 1_000_003 + zlib.crc32(("%s/%s" % (operator, scene)).encode()) % 1_000_000


@dataclass(frozen=True)
class BagJob:
    """One bag of a dataset: `trials` trials of `operator` in `scene`, written to `path`."""

    operator: str
    scene: str
    trials: int
    seed: int
    rest_s: float
    path: str
    view_rate: float = 0.0           # the operator's view images (Hz; 0: none)

    def session(self):
        """The SessionSpec of this bag (targets balanced over the pick/place pairs)."""
        from teleop_sim_node.world.protocol import Schedule
        from .loop import SessionSpec

        return SessionSpec(self.scene, profile_path(self.operator),
                           tuple(Schedule.cycled(self.trials, [self.scene], self.seed).trials),
                           self.seed, self.rest_s, participant=self.operator,
                           view_rate=self.view_rate)


def run_session(job: BagJob) -> dict:
    """Write the bag of `job`; its summary (trial counts, sim and wall time)."""
    from gaze_intent_nodes.bag.writer import BagWriter
    from .loop import SessionLoop

    t0 = time.monotonic()
    with BagWriter(job.path) as w:
        w.set_metadata("participant", job.operator)
        w.set_metadata("scene", job.scene)
        w.set_metadata("generator", "gaze_intent_nodes.datagen seed=%d" % job.seed)
        loop = SessionLoop(job.session(), writer=w)
        events = loop.run()
        sim_s = loop.world.time
    ends = [e for e in events if e.event == 6]  # TRIAL_END
    return {"bag": os.path.basename(job.path), "participant": job.operator, "scene": job.scene,
            "trials": len(ends), "successes": sum(bool(e.success) for e in ends),
            "sim_s": round(sim_s, 2), "wall_s": round(time.monotonic() - t0, 2)}


def generate(spec_path, out, jobs=2, progress=True, executor="local", limit=None, view_rate=0.0):
    """Write the bags of the spec at `spec_path` under `out` and its index.json; the index.

    `executor`: datagen.executor's `local` or `ray`. `limit`: only the first `limit` sessions
    (in the spec's order: operators, then scenes), to time a fraction of a large spec.
    `view_rate`: the operator's view images at this rate (Hz; 0: none).
    """
    spec = load_spec(spec_path)
    rest_s = float(spec.get("rest_s", 1.0))
    todo = []
    for op in spec["operators"]:
        for scene in spec["scenes"]:
            n = trials_per_session(spec, op, scene)
            path = os.path.join(out, "%s_%s" % (os.path.basename(op).replace(".yaml", ""), scene))
            if os.path.exists(path):
                raise FileExistsError("%s exists already; a bag is never overwritten (choose "
                                      "another --out)" % path)
            todo.append(BagJob(op, scene, n, session_seed(spec["seed"], op, scene), rest_s, path,
                               float(view_rate)))
    if limit is not None:
        todo = todo[:max(0, int(limit))]
    os.makedirs(out, exist_ok=True)
    t0 = time.monotonic()
    results = []
    # longest sessions first so the workers' tail is short
    todo.sort(key=lambda j: -j.trials)
    bar = Progress(sum(j.trials for j in todo), "dataset %s" % spec["name"], unit="trial",
                   stream=None if progress else io.StringIO())
    with bar:
        for res in run_jobs(run_session, todo, jobs, executor):
            results.append(res)
            bar.update(res["trials"], "%s %d trials (%d ok), %.0f s sim in %.1f s" % (
                res["bag"], res["trials"], res["successes"], res["sim_s"], res["wall_s"]))
    wall = time.monotonic() - t0
    index = {"spec": os.path.relpath(os.path.abspath(spec_path), REPO), "name": spec["name"],
             "wall_s": round(wall, 1),
             "jobs": jobs, "executor": executor,
             "sessions": sorted(results, key=lambda r: r["bag"])}
    with open(os.path.join(out, "index.json"), "w") as f:
        json.dump(index, f, indent=2)
    return index


def main(argv=None):
    ap = argparse.ArgumentParser(description="Generate a dataset of rosbag2 bags from a spec "
                                 "file.")
    ap.add_argument("--spec", default=os.path.join(REPO, "config", "datasets", "paper.yaml"))
    ap.add_argument("--out", default=os.path.join(REPO, "bags", "dataset"))
    ap.add_argument("--jobs", type=int, default=2,
                    help="worker processes (local) or CPUs of a local Ray instance")
    ap.add_argument("--executor", choices=EXECUTORS, default=None,
                    help="local multiprocessing, or ray (the default when RAY_ADDRESS is set)")
    ap.add_argument("--limit", type=int, default=None,
                    help="only the first LIMIT sessions of the spec")
    ap.add_argument("--view-rate", type=float, default=0.0,
                    help="also record the operator's view at this sim-time rate [Hz, 0-30]; 0 = "
                    "no images")
    a = ap.parse_args(argv)
    if not 0.0 <= a.view_rate <= 30.0:
        print("dataset: --view-rate must be in 0..30 Hz, got %g" % a.view_rate, file=sys.stderr)
        return 2
    try:
        index = generate(a.spec, a.out, a.jobs, executor=pick_executor(a.executor), limit=a.limit,
                         view_rate=a.view_rate)
    except (SpecError, FileExistsError, ExecutorError) as exc:
        print("dataset: %s" % exc, file=sys.stderr)
        return 2
    n = sum(s["trials"] for s in index["sessions"])
    ok = sum(s["successes"] for s in index["sessions"])
    print("dataset %s: %d trials (%d successful) in %d bags under %s, %.1f s wall" % (
        index["name"], n, ok, len(index["sessions"]), a.out, index["wall_s"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
