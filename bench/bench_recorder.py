"""Recorder throughput: messages per second a bag_recorder process writes without loss.

A bag_recorder process (scripts/bag_recorder.sh, MCAP, use_sim_time false)
records /gaze/aoi and /teleop/controller/joy while the replay process of
bench/bench_e2e.py publishes AoiLikelihoods at a rising rate (plus Joy at
100 Hz) for a few seconds each; after SIGINT (the recorder closes the bag) the
bag is read back with rosbags and its messages counted against those sent.
The figure is written / sent per offered rate (1.0 = no loss) and the highest
rate with no loss. The publisher is Python too, so the rate it reaches is
reported next to the one asked for.

    python bench/bench_recorder.py [--quick]      # writes bench/results/recorder.json
"""
import argparse
import json
import os
import pathlib
import random
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / p) for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")]


def count_bag(path):
    from rosbags.rosbag2 import Reader
    counts = {}
    with Reader(path) as r:
        for conn, _t, _raw in r.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def case(rate, duration, tmp, env):
    bag = os.path.join(tmp, "bag_%d" % rate)
    ready, done, pub_out = (os.path.join(tmp, "%d.%s" % (rate, k)) for k in ("ready", "done", "pub.npz"))
    rec = subprocess.Popen([str(ROOT / "scripts" / "bag_recorder.sh"), "--ros-args", "-p", "output:=%s" % bag,
                            "-p", "use_sim_time:=false", "-p", "topics:=['/gaze/aoi','/teleop/controller/joy']"],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    pathlib.Path(ready).write_text("1")
    t0 = time.monotonic()
    pub = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_e2e.py"), "publish", "--rate", str(rate),
                          "--duration", str(duration), "--warmup", "0", "--ready", ready, "--done", done,
                          "--out", pub_out], env=env, capture_output=True, text=True, timeout=duration + 120)
    wall = time.monotonic() - t0
    time.sleep(1.0)
    rec.send_signal(signal.SIGINT)
    try:
        _, err = rec.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        rec.kill()
        _, err = rec.communicate()
    if pub.returncode != 0 or not os.path.exists(pub_out):
        return {"rate_hz": rate, "error": "publisher: %s %s" % (pub.stderr[-500:], err[-500:])}
    P = np.load(pub_out)
    sent = len(P["stamps"])
    span = (P["stamps"][-1] - P["stamps"][0]) / 1e9 if sent > 1 else float("nan")
    sent_joy = len(range(0, sent, max(1, int(round(rate / 100.0)))))
    try:
        got = count_bag(bag)
    except Exception as exc:  # noqa: BLE001  (a bag that cannot be read is the result)
        return {"rate_hz": rate, "error": "bag %s unreadable: %s; recorder: %s" % (bag, exc, err[-500:])}
    written = got.get("/gaze/aoi", 0)
    return {"rate_hz": rate, "duration_s": duration, "sent": sent, "reached_rate_hz": (sent - 1) / span,
            "written": written, "lost": sent - written, "written_over_sent": written / sent,
            "joy_sent": sent_joy, "joy_written": got.get("/teleop/controller/joy", 0),
            "bag_mb": sum(f.stat().st_size for f in pathlib.Path(bag).glob("*")) / 1e6, "wall_s": wall,
            "recorder_exit": rec.returncode}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--rates", default=None, help="comma-separated AoI rates (default 1000,2000,5000,10000)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "recorder.json"))
    a = ap.parse_args(argv)
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(random.randint(150, 200)))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    rates = [int(r) for r in (a.rates or ("1000,3000" if a.quick else "1000,2000,5000,10000")).split(",")]
    duration = 2.0 if a.quick else 5.0
    res = {"load_average_start": os.getloadavg(), "cases": []}
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        for rate in rates:
            r = case(rate, duration, tmp, env)
            res["cases"].append(r)
            print(json.dumps(r), flush=True)
    ok = [r["reached_rate_hz"] for r in res["cases"] if "error" not in r and r["lost"] == 0 and r["joy_written"] == r["joy_sent"]]
    res["max_lossless_msgs_per_s"] = max(ok) if ok else 0.0
    res["load_average_end"] = os.getloadavg()
    pathlib.Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(a.out).write_text(json.dumps(res, indent=2) + "\n")
    return res


if __name__ == "__main__":
    main()
