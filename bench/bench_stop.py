"""Benchmark of Ctrl-C (not a test): SIGINT to scripts/graph.sh mid-session, beside K CPU hogs.

Per repeat: start graph.sh (every node its own process, the estimator included),
wait for the protocol to start, let it run 3 s, send SIGINT to graph.sh's own
PID, and measure per node the wall time until its process is gone and the CPU
seconds it spent after the signal (psutil), and graph.sh's exit status and time.

    python bench/bench_stop.py --hogs 2 --repeats 3 --out bench/results/stop.json
"""
import argparse
import json
import os
import pathlib
import signal
import subprocess
import tempfile
import time

import psutil

TOP = pathlib.Path(__file__).resolve().parents[1]
NODES = ("gripper_world", "bag_recorder", "eye_tracker", "synthetic_operator", "vr_teleop",
         "arbitration", "intent_estimator")


def _cmdline(proc):
    try:
        return " ".join(proc.cmdline())
    except psutil.Error:
        return ""


def one_stop(bag):
    p = subprocess.Popen([str(TOP / "scripts" / "graph.sh"), "--trials", "6", "--rest", "1.0",
                          "--scenes", "lined_up", "--bag", bag, "--estimator"], cwd=TOP,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                         start_new_session=True)
    log = os.path.join(bag + ".logs", "gripper_world.log")
    t0 = time.monotonic()
    while time.monotonic() - t0 < 120:
        if os.path.exists(log) and "starting the protocol" in open(log).read():
            break
        time.sleep(0.2)
    time.sleep(3.0)
    procs = {}
    for k in psutil.Process(p.pid).children(recursive=True):
        cl = _cmdline(k)
        for n in NODES:
            if "python" in cl and ("/" + n in cl or "." + n in cl):
                procs[n] = (k, sum(k.cpu_times()[:2]))
    load = os.getloadavg()[0]
    ts = time.monotonic()
    os.kill(p.pid, signal.SIGINT)
    last = {n: c for n, (_k, c) in procs.items()}
    gone = {}
    while len(gone) < len(procs) and time.monotonic() - ts < 60:
        for n, (k, _c0) in procs.items():
            if n in gone:
                continue
            try:
                last[n] = sum(k.cpu_times()[:2])
                if k.status() == psutil.STATUS_ZOMBIE:
                    raise psutil.NoSuchProcess(k.pid)
            except psutil.NoSuchProcess:
                gone[n] = time.monotonic() - ts
        time.sleep(0.01)
    p.wait(60)
    return {"load_1min": load, "graph_sh_exit": p.returncode, "graph_sh_gone_s": time.monotonic() - ts,
            "nodes": {n: {"gone_s": gone.get(n), "cpu_after_sigint_s": last[n] - c0}
                      for n, (_k, c0) in procs.items()}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--hogs", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    hogs = [subprocess.Popen(["bash", "-c", "while :; do :; done"]) for _ in range(a.hogs)]
    runs = []
    try:
        with tempfile.TemporaryDirectory(prefix="bench_stop_") as tmp:
            for i in range(a.repeats):
                r = one_stop(os.path.join(tmp, "run%d" % i))
                runs.append(r)
                slowest = max((v["gone_s"] or 99, n) for n, v in r["nodes"].items())
                print("run %d: graph.sh exit %s, gone %.2f s after SIGINT (last node %s %.2f s), load %.1f"
                      % (i, r["graph_sh_exit"], r["graph_sh_gone_s"], slowest[1], slowest[0],
                         r["load_1min"]), flush=True)
    finally:
        for h in hogs:
            h.kill()
    if a.out:
        with open(a.out, "w") as f:
            json.dump({"hogs": a.hogs, "runs": runs}, f, indent=1)


if __name__ == "__main__":
    main()
