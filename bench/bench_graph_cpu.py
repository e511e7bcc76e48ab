"""Benchmark of the live graph (not a test): CPU per node and the sim/wall factor of a scripts/graph.sh session.

Runs `scripts/graph.sh` (every node its own process, the recorder, and an outside
observer: a process subscribed to /clock that records each sim time against its
own wall clock), optionally beside K CPU hogs (busy shell loops, `while :; do :; done`),
and samples every process of the graph with psutil every 0.25 s. Per node: CPU
seconds and CPU share (% of one core) over the session, from the world's first
/clock to its exit. The sim/wall factor comes two ways: the world's own count
(its exit log line: sim seconds over wall seconds since its first tick) and the
observer's (/clock sim span over its own wall clock). The bag cannot tell: the
recorder stamps messages with the node clock, which is sim time.

--checkout DIR (repeatable) runs the same session from other checkouts of the
repository (e.g. a `git worktree` of the commit before a change, built with
`make setup`), alternating them repeat by repeat, so that a before/after
comparison shares the machine's load.

    python bench/bench_graph_cpu.py --hogs 2 --repeats 3 --out bench/results/graph_cpu.json
    python bench/bench_graph_cpu.py --checkout /tmp/before --checkout . --hogs 2 --repeats 3
"""
import argparse
import json
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import time

import psutil

TOP = pathlib.Path(__file__).resolve().parents[1]

OBSERVER = r"""
import sys, time, json, rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from gaze_intent_nodes import qos
rclpy.init()
n = Node("bench_observer")
pairs = []
n.create_subscription(Clock, "/clock", lambda m: pairs.append((m.clock.sec + 1e-9 * m.clock.nanosec,
                                                               time.monotonic())), qos.CLOCK)
import signal
stop = []
signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
signal.signal(signal.SIGINT, lambda *a: stop.append(1))
while not stop:
    rclpy.spin_once(n, timeout_sec=0.1)
pairs = [p for p in pairs if p[0] > 0]
out = {"n": len(pairs)}
if len(pairs) > 1:
    out.update(sim_s=pairs[-1][0] - pairs[0][0], wall_s=pairs[-1][1] - pairs[0][1])
    out["sim_over_wall"] = out["sim_s"] / out["wall_s"]
open(sys.argv[1], "w").write(json.dumps(out))
"""


def node_name(proc):
    """The node a process runs: the executable of `.../lib/PKG/EXE` or `python -m MODULE`; None for others."""
    try:
        cmd = proc.cmdline()
    except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
        return None
    for i, a in enumerate(cmd):
        if re.search(r"/lib/[a-z_]+/[a-z_]+$", a):
            return a.rsplit("/", 1)[1]
        if a == "-m" and i + 1 < len(cmd):
            return cmd[i + 1].rsplit(".", 1)[-1]
        if a == "-c" and "bench_observer" in (cmd[i + 1] if i + 1 < len(cmd) else ""):
            return "observer"
    return None


def cpu_of(proc):
    t = proc.cpu_times()
    return t.user + t.system


def session(repo, trials, rest, hogs, tmp, label, domain):
    repo = pathlib.Path(repo).resolve()
    bag = os.path.join(tmp, "bag_%s_%d" % (label, int(time.time() * 1000)))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("GAZE_INTENT_ROOT", None)   # each checkout's scripts source their own tools/env.sh
    env.pop("PYTHONPATH", None)
    hog_procs = [subprocess.Popen(["bash", "-c", "while :; do :; done"]) for _ in range(hogs)]
    obs_out = os.path.join(tmp, "observer_%s.json" % label)
    obs = subprocess.Popen(["bash", "-c", 'source "%s/tools/env.sh" && exec python -c "$0" "$1"' % repo,
                            "# bench_observer\n" + OBSERVER, obs_out], env=env)
    time.sleep(0.5)
    t_start = time.monotonic()
    g = subprocess.Popen([str(repo / "scripts" / "graph.sh"), "--trials", str(trials), "--rest", str(rest),
                          "--bag", bag], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    gp = psutil.Process(g.pid)
    procs = {}              # pid -> (name, psutil.Process)
    samples = []            # (t, world alive, {pid: cpu s})
    hog_ps = [psutil.Process(h.pid) for h in hog_procs]
    hog0 = sum(cpu_of(p) for p in hog_ps)
    world_seen = False
    while g.poll() is None:
        try:
            kids = gp.children(recursive=True)
        except psutil.NoSuchProcess:
            break
        for k in kids:
            if k.pid not in procs:
                name = node_name(k)
                if name:
                    procs[k.pid] = (name, k)
        now, cpu, world = time.monotonic(), {}, False
        for pid, (name, p) in list(procs.items()):
            try:
                cpu[pid] = cpu_of(p)
                world |= name == "gripper_world" and p.is_running() and p.status() != psutil.STATUS_ZOMBIE
            except (psutil.NoSuchProcess, psutil.ZombieProcess):
                pass
        try:
            cpu["observer"] = cpu_of(psutil.Process(obs.pid))
        except psutil.NoSuchProcess:
            pass
        world_seen |= world
        samples.append((now, world, cpu))
        time.sleep(0.25)
    out, err = g.communicate()
    wall_total = time.monotonic() - t_start
    hog1 = sum(cpu_of(p) for p in hog_ps)
    for h in hog_procs:
        h.kill()
        h.wait()
    obs.send_signal(2)
    try:
        obs.wait(timeout=20)
    except subprocess.TimeoutExpired:
        obs.kill()
    res = {"label": label, "repo": str(repo), "trials": trials, "hogs": hogs, "returncode": g.returncode,
           "wall_s": wall_total, "load_average": os.getloadavg()}
    if g.returncode != 0:
        res["stderr"] = err[-2000:]
    # the session: the samples while the world ran (from its first tick the graph is in steady state)
    log = pathlib.Path(bag + ".logs") / "gripper_world.log"
    text = log.read_text() if log.exists() else ""
    mt = re.search(r"sim ([0-9.]+) s in ([0-9.]+) s wall", text)
    if mt:
        res["world_sim_s"], res["world_wall_s"] = float(mt.group(1)), float(mt.group(2))
        res["world_sim_over_wall"] = res["world_sim_s"] / res["world_wall_s"]
    mh = re.search(r"held (\d+) times for /arbitration/command, ([0-9.]+) s of sim time dropped", text)
    if mh:   # sim time the world gave up waiting for its controller chain (max_command_lag_s)
        res["world_held_ticks"], res["world_held_sim_s"] = int(mh.group(1)), float(mh.group(2))
    win = [s for s in samples if s[1]]
    if len(win) > 2:
        a, b = win[0], win[-1]
        dt = b[0] - a[0]
        per = {}
        for pid, (name, _) in procs.items():
            if pid in a[2] and pid in b[2]:
                per[name] = per.get(name, 0.0) + b[2][pid] - a[2][pid]
        if "observer" in a[2] and "observer" in b[2]:
            per["observer"] = b[2]["observer"] - a[2]["observer"]
        res["window_s"] = dt
        res["cpu_s"] = per
        res["cpu_percent"] = {k: 100.0 * v / dt for k, v in per.items()}
        res["graph_cpu_percent"] = sum(v for k, v in res["cpu_percent"].items()
                                       if k not in ("observer", "wait_for_graph"))
    res["hogs_cpu_percent"] = 100.0 * (hog1 - hog0) / wall_total if hogs else 0.0
    try:
        res["observer"] = json.loads(pathlib.Path(obs_out).read_text())
    except (OSError, ValueError):
        res["observer"] = None
    # CPU per sim second (% of one core the node would need at sim/wall 1): load-independent, unlike the share
    factor = res.get("world_sim_over_wall") or (res["observer"] or {}).get("sim_over_wall")
    if factor and "cpu_percent" in res:
        res["sim_over_wall"] = factor
        res["cpu_percent_at_real_time"] = {k: v / factor for k, v in res["cpu_percent"].items()}
        res["graph_cpu_percent_at_real_time"] = res["graph_cpu_percent"] / factor
    shutil.rmtree(bag, ignore_errors=True)
    shutil.rmtree(bag + ".logs", ignore_errors=True)
    return res


def summary(runs):
    by = {}
    for r in runs:
        by.setdefault(r["label"], []).append(r)
    out = {}
    for label, rs in by.items():
        ok = [r for r in rs if r["returncode"] == 0 and "cpu_percent" in r]

        def rng(key):
            v = [r[key] for r in ok if r.get(key) is not None]
            return [min(v), max(v)] if v else None
        nodes = sorted({k for r in ok for k in r["cpu_percent"]})
        out[label] = {"runs": len(rs), "ok": len(ok), "world_sim_over_wall": rng("world_sim_over_wall"),
                      "observer_sim_over_wall": ([min(r["observer"]["sim_over_wall"] for r in ok if r["observer"]),
                                                  max(r["observer"]["sim_over_wall"] for r in ok if r["observer"])]
                                                 if any(r["observer"] for r in ok) else None),
                      "graph_cpu_percent": rng("graph_cpu_percent"),
                      "graph_cpu_percent_at_real_time": rng("graph_cpu_percent_at_real_time"),
                      "load_average_1min": [min(r["load_average"][0] for r in rs), max(r["load_average"][0] for r in rs)],
                      "cpu_percent": {n: [min(r["cpu_percent"].get(n, 0) for r in ok),
                                          max(r["cpu_percent"].get(n, 0) for r in ok)] for n in nodes},
                      "cpu_percent_at_real_time": {n: [min(r.get("cpu_percent_at_real_time", {}).get(n, 0) for r in ok),
                                                       max(r.get("cpu_percent_at_real_time", {}).get(n, 0) for r in ok)]
                                                   for n in nodes}}
    return out


def markdown(doc):
    L = ["| checkout | hogs | runs | world sim/wall | observer sim/wall | graph CPU % of one core | "
         "graph CPU % at sim/wall 1 | load (1 min) |", "|---|---:|---:|---:|---:|---:|---:|---:|"]

    def r2(v, fmt="%.3f"):
        return "-" if not v else (fmt % v[0] if abs(v[0] - v[1]) < 1e-9 else (fmt + " - " + fmt) % tuple(v))
    for label, s in doc["summary"].items():
        L.append("| %s | %d | %d/%d | %s | %s | %s | %s | %s |" % (
            label, doc["hogs"], s["ok"], s["runs"], r2(s["world_sim_over_wall"]),
            r2(s["observer_sim_over_wall"]), r2(s["graph_cpu_percent"], "%.0f"),
            r2(s.get("graph_cpu_percent_at_real_time"), "%.0f"), r2(s.get("load_average_1min"), "%.1f")))
    nodes = sorted({n for s in doc["summary"].values() for n in s["cpu_percent"]})
    L += ["", "CPU per node, % of one core: over the session / scaled to sim/wall 1 (CPU s per sim s)", "",
          "| node | " + " | ".join("%s" % k for k in doc["summary"]) + " |",
          "|---|" + "---:|" * len(doc["summary"])]
    for n in nodes:
        L.append("| %s | %s |" % (n, " | ".join("%s / %s" % (r2(s["cpu_percent"].get(n), "%.1f"),
                                                             r2((s.get("cpu_percent_at_real_time") or {}).get(n), "%.1f"))
                                               for s in doc["summary"].values())))
    return "\n".join(L) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkout", action="append", default=[], help="repository checkout(s) to run, alternating "
                                                                     "(default: this one)")
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--rest", type=float, default=2.0)
    ap.add_argument("--hogs", type=int, default=2, help="busy processes beside the graph (default 2: the cores)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "74")))
    ap.add_argument("--out", default=str(TOP / "bench" / "results" / "graph_cpu.json"))
    a = ap.parse_args(argv)
    checkouts = a.checkout or [str(TOP)]
    labels = []
    for c in checkouts:
        p = pathlib.Path(c).resolve()
        rev = subprocess.run(["git", "-C", str(p), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(p), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        labels.append("%s@%s%s" % (p.name, rev, "+" if dirty else ""))
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench_graph_") as tmp:
        for i in range(a.repeats):
            order = list(zip(checkouts, labels))
            if i % 2:
                order.reverse()
            for c, label in order:
                r = session(c, a.trials, a.rest, a.hogs, tmp, label, a.domain)
                runs.append(r)
                print("%s: world %s (held for commands: %s s) observer %s graph CPU %s%% load %.1f" % (
                    label, r.get("world_sim_over_wall"), r.get("world_held_sim_s"),
                    (r.get("observer") or {}).get("sim_over_wall"), r.get("graph_cpu_percent"),
                    r["load_average"][0]), flush=True)
    doc = {"trials": a.trials, "rest_s": a.rest, "hogs": a.hogs, "repeats": a.repeats, "cpu_count": os.cpu_count(),
           "runs": runs, "summary": summary(runs)}
    pathlib.Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(a.out).write_text(json.dumps(doc, indent=2) + "\n")
    print(markdown(doc))
    return 0 if all(r["returncode"] == 0 for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
