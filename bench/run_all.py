"""`make bench`: every benchmark in bench/, one entry point, one results table.

Runs, in this order (the contention-sensitive end-to-end run last):

  cost_growth  bench_cost_growth.py  estimator cost per sample vs window length and objects, vs hmmlearn
  hmm          bench_hmm.py          sliding scorer and fit vs hmmlearn (paper shapes)
  aoi          bench_aoi.py          AoI analysis per sample
  world        bench_world.py        simulation real-time factor (core loop and node)
  dataset      datagen.generate      config/datasets/smoke.yaml into a temp dir: sim s per wall s and per CPU s;
               bench_dataset.py      fast vs straightforward generator paths (CPU ratio, same messages)
  recorder     bench_recorder.py     messages/s a bag_recorder process writes without loss
  graph        bench_graph_cpu.py    scripts/graph.sh beside two CPU hogs: CPU per node (psutil), sim/wall factor
  imitation    bench_imitation.py    seed 000: MDN + policy per image on one core vs the render of that image;
                                     the generator with / without the view (full run only)
  e2e          bench_e2e.py          estimator over DDS at 100 Hz and 1 kHz vs the hmmlearn reference node

and writes <results>/latest.json (every step's JSON, wall time, load average
before and after, the machine) and <results>/latest.md (the tables). Each
figure is a ratio against a reference measured in the same run (hmmlearn,
real time, the offered rate), a latency distribution, or (the AoI analysis) a time per sample.

    python bench/run_all.py            # full: about 10-15 min on 2 cores; results in bench/results/
    python bench/run_all.py --quick    # smoke run, about 2 min; results in bench/results/quick/
    python bench/run_all.py --only e2e,cost_growth --models models   # trained models instead of random ones
    python bench/run_all.py --render bench/results/latest.json       # the tables again, no measurement

Models: trained files from --models if both naive.npz and semantic.npz load,
else random parameters of the paper's shapes (bench/bench_models.py); the
table says which.
"""
import argparse
import json
import os
import pathlib
import platform
import random
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
sys.path[:0] = [str(ROOT / "src" / p) for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")]
sys.path.insert(0, str(BENCH))

from machine import cpu_model  # noqa: E402  (bench/ is on sys.path from here)

STEPS = ("cost_growth", "hmm", "aoi", "world", "dataset", "recorder", "graph", "imitation", "e2e")


def machine():
    import numpy as np
    cpu = cpu_model()
    blas = {}
    try:
        cfg = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        blas = {k: cfg.get(k) for k in ("name", "version", "openblas configuration")}
    except Exception:  # noqa: BLE001  (older numpy: no dict mode)
        pass
    return {"platform": platform.platform(), "cpu_model": cpu, "cpu_count": os.cpu_count(),
            "python": platform.python_version(), "numpy": np.__version__, "numpy_blas": blas,
            "blas_env": {k: v for k, v in os.environ.items() if k.startswith(("OPENBLAS", "OMP_", "MKL_"))},
            "estimator_nodes_blas_threads": 1}


def run(cmd, env, timeout):
    t0 = time.monotonic()
    p = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    return p, time.monotonic() - t0


def read_json(path):
    try:
        return json.loads(pathlib.Path(path).read_text())
    except (OSError, ValueError):
        return None


# -- quick variants of the scripts that have no --quick flag (same functions, fewer samples) --

def quick_aoi():
    import bench_aoi
    from gaze_intent_core.aoi.examples import lined_up_scene
    scenes = {"7": lined_up_scene(), "20": lined_up_scene(n=10, m=9, spacing=0.1)}
    out = {"results": {}}
    for k, sc in scenes.items():
        out["results"][k] = bench_aoi.bench(sc, n=200, repeats=2)
    print(json.dumps(out))


def quick_world():
    import bench_world
    print(json.dumps({"core": [], "node": [bench_world.bench_node(1e6, 2.0), bench_world.bench_node(1.0, 1.0)]}))


# -- steps -------------------------------------------------------------------------------

def step(name, a, env, res_dir, models, tmp):
    py = sys.executable
    q = ["--quick"] if a.quick else []
    if name == "cost_growth":
        out = res_dir / "cost_growth.json"
        p, wall = run([py, str(BENCH / "bench_cost_growth.py"), "--models", models, "--out", str(out),
                       "--plot", str(res_dir / "cost_growth.png")] + q, env, 1800)
        return p, wall, read_json(out)
    if name == "hmm":
        out = res_dir / "hmm.json"
        p, wall = run([py, str(BENCH / "bench_hmm.py"), "--out", str(out)] + q, env, 3600)
        return p, wall, read_json(out)
    if name in ("aoi", "world"):
        if a.quick:
            p, wall = run([py, str(BENCH / "run_all.py"), "_quick_" + name], env, 600)
            data = json.loads(p.stdout.strip().splitlines()[-1]) if p.returncode == 0 else None
            return p, wall, data
        p, wall = run([py, str(BENCH / ("bench_%s.py" % name))], env, 3600)   # writes bench/results/<name>.json
        return p, wall, read_json(BENCH / "results" / ("%s.json" % name))
    if name == "dataset":
        spec = ROOT / "config" / "datasets" / "smoke.yaml"
        if a.quick:
            spec = pathlib.Path(tmp) / "quick.yaml"
            spec.write_text("name: quick\noperators: [op1]\nscenes:\n  lined_up: 1\nseed: 7\nrest_s: 1.0\n")
        out = pathlib.Path(tmp) / "dataset"
        import resource
        load = os.getloadavg()
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        p, wall = run([py, "-m", "gaze_intent_experiments.datagen.generate", "--spec", str(spec), "--out", str(out),
                       "--jobs", "1"], env, 3600)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        index = read_json(out / "index.json")
        if index is None:
            return p, wall, None
        sim = sum(s["sim_s"] for s in index["sessions"])
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        # the fast paths against the straightforward ones, in one process (bench_dataset.py)
        cmp_out = pathlib.Path(tmp) / "dataset_paths.json"
        pc, _ = run([py, str(BENCH / "bench_dataset.py"), "--out", str(cmp_out)], env, 1800)
        paths = read_json(cmp_out) if pc.returncode == 0 else None
        return p, wall, {"spec": str(spec.relative_to(ROOT)) if spec.is_relative_to(ROOT) else "quick (1 trial)",
                         "jobs": 1, "sessions": len(index["sessions"]),
                         "trials": sum(s["trials"] for s in index["sessions"]), "sim_s": sim,
                         "generator_wall_s": index["wall_s"], "process_wall_s": wall,
                         "sim_s_per_wall_s": sim / index["wall_s"], "cpu_s": cpu, "sim_s_per_cpu_s": sim / cpu,
                         "load_average_before": list(load),
                         "bag_mb": sum(f.stat().st_size for f in out.rglob("*") if f.is_file()) / 1e6,
                         "fast_vs_reference": paths}
    if name == "recorder":
        out = res_dir / "recorder.json"
        p, wall = run([py, str(BENCH / "bench_recorder.py"), "--out", str(out)] + q, env, 1800)
        return p, wall, read_json(out)
    if name == "graph":
        out = res_dir / "graph_cpu.json"
        p, wall = run([py, str(BENCH / "bench_graph_cpu.py"), "--hogs", "2", "--repeats", "1" if a.quick else "3",
                       "--trials", "1" if a.quick else "2", "--domain", env["ROS_DOMAIN_ID"], "--out", str(out)],
                      env, 3600)
        return p, wall, read_json(out)
    if name == "imitation":
        out = res_dir / "imitation.json"
        p, wall = run([py, str(BENCH / "bench_imitation.py"), "--models", str(ROOT / "models" / "imitation"),
                       "--out", str(out)] + (["--no-generation"] if a.quick else []), env, 1800)
        return p, wall, read_json(out)
    if name == "e2e":
        out = res_dir / "e2e.json"
        dur = str(a.e2e_duration if a.e2e_duration else (8.0 if a.quick else 60.0))
        p, wall = run([py, str(BENCH / "bench_e2e.py"), "run", "--models", models, "--duration", dur,
                       "--kinds", a.e2e_kinds, "--out", str(out)], env, 7200)
        return p, wall, read_json(out)
    raise ValueError(name)


# -- the tables -------------------------------------------------------------------------

def f(v, nd=1):
    return "-" if v is None else ("%.*f" % (nd, v))


def markdown(doc):
    m, s = doc["machine"], doc["steps"]
    L = ["# Benchmarks (%s run, %s)" % ("quick" if doc["quick"] else "full", doc["started"]), "",
         "Machine: %s, %d cores, Python %s, numpy %s (BLAS %s), BLAS env %s; estimator nodes run with "
         "OPENBLAS_NUM_THREADS=1. Load average (1/5/15 min) at start %s, at end %s. Total %.0f s."
         % (m["cpu_model"], m["cpu_count"], m["python"], m["numpy"], (m.get("numpy_blas") or {}).get("name"),
            m["blas_env"] or "{}", "/".join("%.2f" % x for x in doc["load_average_start"]),
            "/".join("%.2f" % x for x in doc["load_average_end"]), doc["wall_s"]),
         "", "Models: %s." % doc["models"], ""]
    e2e = (s.get("e2e") or {}).get("result")
    if e2e:
        L += ["## End to end over DDS (publisher, estimator, listener: three processes)", "",
              "Latency = arrival of /intent/estimate in the listener - stamp of the AoI sample (wall clock at "
              "publication). Lost = no estimate by the end of the replay + drain; late = over %g ms (the "
              "estimate QoS deadline)." % e2e["late_threshold_ms"], "",
              "| estimator | model | rate (window) | samples | p50 ms | p99 ms | max ms | lost | late | goal p99 | "
              "goal met | CPU ms/sample | publisher lag p99 / max ms | load (1 min) |",
              "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|"]
        by = {}
        for r in e2e["cases"]:
            if "error" in r:
                L.append("| %s | %s | %d Hz | error: %s |" % (r["impl"], r["kind"], r["rate_hz"], r["error"][:120]))
                continue
            by[(r["impl"], r["kind"], r["rate_hz"])] = r
            lm = r["latency_ms"]
            met = lm["p99"] <= r["goal_p99_ms"] and r["lost"] == 0 and r["late_over_50ms"] == 0
            lag = r["publisher_lag_ms"]
            L.append("| %s | %s | %d Hz (W %d) | %d | %.2f | %.2f | %.1f | %d | %d | %g ms | %s | %s | %.1f / %.0f | %.1f |"
                     % ("product node" if r["impl"] == "ours" else "hmmlearn reference", r["kind"], r["rate_hz"],
                        r["window_samples"], r["samples"], lm["p50"], lm["p99"], lm["max"], r["lost"],
                        r["late_over_50ms"], r["goal_p99_ms"], "yes" if met else "**no**",
                        f(r["estimator_cpu_ms_per_sample"], 2), lag["p99"], lag["max"], r["load_average"][0][0]))
        ratios = []
        for (impl, kind, rate), r in sorted(by.items()):
            ref = by.get(("reference", kind, rate))
            if impl == "ours" and ref:
                ratios.append("%s %d Hz: reference p99 / ours p99 = %.1fx (goal >= 10x), lost %d vs %d"
                              % (kind, rate, ref["latency_ms"]["p99"] / r["latency_ms"]["p99"],
                                 ref["lost"], r["lost"]))
        L += [""] + ["- " + x for x in ratios] + [
            "", "Publisher lag = how late the replay published against its schedule (it shares the machine); "
            "after a stall it publishes the overdue samples at once, so the estimator sees a burst.", ""]
    cg = (s.get("cost_growth") or {}).get("result")
    if cg:
        L += ["## Cost growth (in process, CPU us per sample, all intents; plot: cost_growth.png)", "",
              "| model | variable | range | ours us | hmmlearn us | hmmlearn / ours | slope ours | slope hmmlearn |",
              "|---|---|---|---|---|---|---:|---:|"]
        for kind, rows in cg["by_window"].items():
            a, b = rows[0], rows[-1]
            L.append("| %s | window W | %d ... %d | %.0f ... %.0f | %.0f ... %.0f | %.0fx ... %.0fx | %.2f | %.2f |"
                     % (kind, a["window"], b["window"], a["ours_us"]["cpu"], b["ours_us"]["cpu"],
                        a["reference_us"]["cpu"], b["reference_us"]["cpu"], a["reference_over_ours_cpu"],
                        b["reference_over_ours_cpu"], cg["slopes"]["ours_%s_vs_window" % kind],
                        cg["slopes"]["reference_%s_vs_window" % kind]))
        rows = cg["by_objects"]
        a, b = rows[0], rows[-1]
        L += ["| semantic, W 90 | objects n = m | %d ... %d | %.0f ... %.0f | %.0f ... %.0f | %.0fx ... %.0fx | %.2f | %.2f |"
              % (a["n"], b["n"], a["ours_us"]["cpu"], b["ours_us"]["cpu"], a["reference_us"]["cpu"],
                 b["reference_us"]["cpu"], a["reference_over_ours_cpu"], b["reference_over_ours_cpu"],
                 cg["slopes"]["ours_semantic_vs_objects"], cg["slopes"]["reference_semantic_vs_objects"]), ""]
    im = (s.get("imitation") or {}).get("result")
    if im:
        inf = im["inference"]
        L += ["## Seed 000: per image on one core (bench_imitation.py, median CPU ms)", "",
              "| what | ms | / render |", "|---|---:|---:|"]
        ref = inf["render_ms (reference)"]
        L += ["| %s | %.2f | %.2f |" % (k, v, v / ref) for k, v in inf.items()]
        g = im.get("generation")
        if g:
            L += ["", "Generator, one trial, view off / on (10 Hz): CPU x%.3f, bag bytes x%.3f."
                  % (g["ratio"]["cpu"], g["ratio"]["bytes"])]
        L.append("")
    hm = (s.get("hmm") or {}).get("result")
    if hm:
        L += ["## HMM library vs hmmlearn (bench_hmm.py)", "",
              "| case | W | ours us/sample (cpu) | hmmlearn us/sample (cpu) | speedup (cpu / wall) |",
              "|---|---:|---:|---:|---:|"]
        for r in hm["streaming"]:
            L.append("| %s | %d | %.1f | %.0f | %.0fx / %.0fx |" % (
                r["case"], r["window"], r["ours_us_per_sample"]["cpu"], r["hmmlearn_us_per_sample"]["cpu"],
                r["speedup"]["cpu"], r["speedup"]["wall"]))
        L += ["", "| fit (same data and init) | samples | EM iterations | ours ms (cpu) | hmmlearn ms (cpu) | "
              "hmmlearn / ours (cpu / wall) |", "|---|---:|---:|---:|---:|---:|"]
        for r in hm["fit"]:
            L.append("| %s | %d | %d | %.0f | %.0f | %.2f / %.2f |" % (
                r["case"], r["n_samples"], r["n_iter"], r["ours_ms"]["cpu"], r["hmmlearn_ms"]["cpu"],
                r["hmmlearn_over_ours"]["cpu"], r["hmmlearn_over_ours"]["wall"]))
        bd = hm.get("breakdown") or []
        if bd:
            L += ["", "SlidingWindowScorer.update at W = 90, statement by statement (median us, bench_hmm.py): "
                  "the sum against the 100x budget (hmmlearn's CPU per sample in this run / 100)", "",
                  "| statement | " + " | ".join(b["case"].split(":")[0] + " us" for b in bd) + " |",
                  "|---|" + "---:|" * len(bd)]
            for i, st in enumerate(bd[0]["statements"]):
                L.append("| `%s` | %s |" % (st["statement"][:80], " | ".join(
                    "%.2f" % b["statements"][i]["us"] for b in bd)))
            L.append("| **sum** | %s |" % " | ".join("**%.1f**" % b["total_us"] for b in bd))
            L.append("| 100x budget | %s |" % " | ".join("%.1f" % b["budget_100x_us"] for b in bd))
        L.append("")
    ao = (s.get("aoi") or {}).get("result")
    if ao:
        L += ["## AoI analysis per gaze sample (bench_aoi.py)", "",
              "| AoIs | us per sample (median) |", "|---:|---:|"]
        for r in ao["results"].values():
            L.append("| %d | %.0f |" % (r["n_aoi"], r["us_per_sample_median"]))
        L.append("")
    wo = (s.get("world") or {}).get("result")
    if wo:
        L += ["## Simulation real-time factor (bench_world.py)", "", "| what | real-time factor |", "|---|---:|"]
        for r in wo.get("core", []):
            L.append("| core loop in scripted trials, %d substeps (physics alone %.0f) | %.0f |"
                     % (r["substeps"], r["rtf_physics_during_trials"], r["rtf_core_loop_during_trials"]))
        for r in wo.get("node", []):
            L.append("| gripper_world node, requested %s | %.2f |" % (
                "flat out" if r["requested_rtf"] > 1e3 else "%.1f" % r["requested_rtf"], r["reached_rtf"]))
        L.append("")
    ds = (s.get("dataset") or {}).get("result")
    if ds:
        L += ["## Dataset generation (datagen.generate, --jobs 1)", "",
              "| spec | sessions | trials | sim s | wall s | sim s per wall s | CPU s | sim s per CPU s | load (1 min) "
              "| bag MB |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
              "| %s | %d | %d | %.0f | %.1f | %.1f | %s | %s | %s | %.1f |" % (
                  ds["spec"], ds["sessions"], ds["trials"], ds["sim_s"], ds["generator_wall_s"],
                  ds["sim_s_per_wall_s"], f(ds.get("cpu_s")), f(ds.get("sim_s_per_cpu_s"), 2),
                  f((ds.get("load_average_before") or [None])[0], 2), ds["bag_mb"]), ""]
        fr = ds.get("fast_vs_reference")
        if fr:
            fa, re_ = fr["runs"]
            L += ["Fast paths vs the straightforward ones (`SessionLoop(reference=True)`: scene_to_msg, rclpy "
                  "serialisation; the same messages), one op1 lined-up session of %d trial(s), "
                  "%.0f s sim: %.3f vs %.3f CPU s per sim s, **%.2fx** (bench_dataset.py)."
                  % (fr["trials"], fa["sim_s"], fa["cpu_s_per_sim_s"], re_["cpu_s_per_sim_s"],
                     fr["reference_over_fast_cpu"]), ""]
    rc = (s.get("recorder") or {}).get("result")
    if rc:
        L += ["## Recorder throughput (bag_recorder process, MCAP, /gaze/aoi + Joy at 100 Hz)", "",
              "| asked msgs/s | reached msgs/s | sent | written | written / sent | Joy written / sent |",
              "|---:|---:|---:|---:|---:|---:|"]
        for r in rc["cases"]:
            if "error" in r:
                L.append("| %d | error: %s |" % (r["rate_hz"], r["error"][:120]))
                continue
            L.append("| %d | %.0f | %d | %d | %.4f | %d / %d |" % (r["rate_hz"], r["reached_rate_hz"], r["sent"],
                                                                 r["written"], r["written_over_sent"],
                                                                 r["joy_written"], r["joy_sent"]))
        L += ["", "Highest rate written without loss: %.0f msgs/s (the publisher's limit may come first)."
              % rc["max_lossless_msgs_per_s"], ""]
    gr = (s.get("graph") or {}).get("result")
    if gr:
        import bench_graph_cpu
        L += ["## The live graph beside %d CPU hogs (bench_graph_cpu.py, scripts/graph.sh, %d trial(s) per session)"
              % (gr["hogs"], gr["trials"]), "",
              "sim/wall: sim seconds the world ran per wall second (its own count, and an outside /clock "
              "observer's); CPU: % of one core over the session, ranges over the sessions.", "",
              bench_graph_cpu.markdown(gr)]
    L += ["## Steps", "", "| step | wall s | exit | load before | load after |", "|---|---:|---:|---:|---:|"]
    for name, r in s.items():
        L.append("| %s | %.0f | %d | %.2f | %.2f |" % (name, r["wall_s"], r["returncode"], r["load_before"][0],
                                                      r["load_after"][0]))
    return "\n".join(L) + "\n"


def main(argv=None):
    if argv is None and len(sys.argv) > 1 and sys.argv[1] in ("_quick_aoi", "_quick_world"):
        return {"_quick_aoi": quick_aoi, "_quick_world": quick_world}[sys.argv[1]]()
    if argv is None and len(sys.argv) == 3 and sys.argv[1] == "--render":
        # re-write latest.md from a latest.json (no measurement)
        path = pathlib.Path(sys.argv[2])
        (path.parent / "latest.md").write_text(markdown(json.loads(path.read_text())))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="short smoke run (results in bench/results/quick/)")
    ap.add_argument("--only", default=",".join(STEPS), help="comma-separated steps, from: " + ", ".join(STEPS))
    ap.add_argument("--models", default="", help="directory with trained naive.npz and semantic.npz "
                                                 "(default: random models of the paper's shapes)")
    ap.add_argument("--e2e-kinds", default="semantic", help="model kinds for the DDS run: naive,semantic")
    ap.add_argument("--e2e-duration", type=float, default=0.0, help="seconds per DDS case (default 60, quick 8)")
    ap.add_argument("--results", default="", help="output directory (default bench/results[/quick])")
    a = ap.parse_args(argv)
    only = [x for x in a.only.split(",") if x]
    bad = [x for x in only if x not in STEPS]
    if bad:
        ap.error("unknown steps %s (known: %s)" % (bad, ", ".join(STEPS)))
    res_dir = pathlib.Path(a.results or (BENCH / "results" / ("quick" if a.quick else "")))
    res_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(random.randint(150, 200)))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src" / p) for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")] + [env.get("PYTHONPATH", "")])
    from bench_models import models_for_bench
    from gaze_intent_experiments.progress import Progress
    doc = {"quick": a.quick, "started": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "machine": machine(),
           "ros_domain_id": int(env["ROS_DOMAIN_ID"]), "load_average_start": os.getloadavg(), "steps": {}}
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="bench_all_") as tmp:
        paths, doc["models"] = models_for_bench(a.models, os.path.join(tmp, "models"))
        models = os.path.dirname(paths["semantic"])
        bar = Progress(sum(name in only for name in STEPS), "bench", unit="step")
        for name in STEPS:
            if name not in only:
                continue
            bar.write("[%5.0f s] %s ..." % (time.monotonic() - t0, name))
            load0 = os.getloadavg()
            try:
                p, wall, data = step(name, a, env, res_dir, models, tmp)
                rc, out, err = p.returncode, p.stdout, p.stderr
            except subprocess.TimeoutExpired as exc:
                rc, wall, data, out, err = -1, exc.timeout, None, "", "timeout after %s s" % exc.timeout
            doc["steps"][name] = {"wall_s": wall, "returncode": rc, "load_before": load0,
                                  "load_after": os.getloadavg(), "result": data}
            if rc != 0 or data is None:
                doc["steps"][name]["stderr_tail"] = (err or "")[-3000:]
                bar.write("  %s failed (exit %s):\n%s" % (name, rc, (err or out or "")[-1500:]))
            else:
                bar.write("  %s done in %.0f s" % (name, wall))
            bar.update(1, name)
        bar.close()
    doc["wall_s"] = time.monotonic() - t0
    doc["load_average_end"] = os.getloadavg()
    (res_dir / "latest.json").write_text(json.dumps(doc, indent=2) + "\n")
    md = markdown(doc)
    (res_dir / "latest.md").write_text(md)
    print(md)
    print("wrote %s and %s" % (res_dir / "latest.json", res_dir / "latest.md"))
    return 0 if all(r["returncode"] == 0 and r["result"] is not None for r in doc["steps"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
