"""The LSTM heat-map estimator's cost per estimate beside the semantic GHMM's, and its memory.

    python bench/bench_learned.py [--bag /work/data/paper/op3_lined_up] [--models models] \
        [--seconds 60] [--session-s 600] [--out bench/results/learned.json]

CPU per estimate: the messages of the first --seconds of a recorded bag (real
gaze, controller, gripper, Joy and scene messages, deserialised by rosbags)
go in log order into both message-level estimators (the node's code path:
`LstmEstimator` and `EstimatorCore`, learned.api), and each one's `estimate`
per AoI sample is timed with the thread's CPU clock; torch on one thread as
in the node. Goal: <= 1 ms per estimate at 100 Hz. Two designs of the LSTM
window's forward pass side by side on the same windows: the node's
(`learned.heatmap_numpy`, numpy from the torch weights) as "lstm", and the
torch module on one thread as "lstm_torch_forward" (the forward pass only:
the estimator's bookkeeping around it is in "lstm"). numpy's BLAS runs on one
thread, as scripts/ros2run.sh sets it for the nodes.

Memory: the process's RSS after importing rclpy, the node module and torch and
loading the model, then while the LSTM estimator serves a --session-s session
(the bag's messages replayed with shifted stamps until that much stream time
has passed), sampled every 10 s of stream time. Goal: <= 500 MB, flat.
"""
import argparse
import json
import os
import pathlib
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")   # as scripts/ros2run.sh, before numpy loads

import numpy as np  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]


def rss_mb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def read_messages(bag, seconds, topics):
    from rosbags.rosbag2 import Reader

    from gaze_intent_nodes.bag.schema import deserialize

    out = []
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic in topics]
        t0 = None
        for c, t_ns, raw in r.messages(connections=conns):
            t0 = t_ns if t0 is None else t0
            if (t_ns - t0) * 1e-9 > seconds:
                break
            out.append((c.topic, deserialize(raw, c.msgtype)))
    return out


def shifted(msg, dt):
    """A copy-free stamp shift: set the header stamp dt seconds later (rosbags messages are dataclasses)."""
    s = msg.header.stamp
    ns = s.sec * 1_000_000_000 + s.nanosec + int(round(dt * 1e9))
    s.sec, s.nanosec = divmod(ns, 1_000_000_000)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bag", default="/work/data/paper/op3_lined_up")
    ap.add_argument("--models", default=str(ROOT / "models"))
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--session-s", type=float, default=600.0)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "learned.json"))
    a = ap.parse_args(argv)
    rss0 = rss_mb()
    import rclpy  # noqa: F401  (the node's imports, for its RSS)
    import torch

    import gaze_intent_nodes.nodes.intent_estimator  # noqa: F401
    from gaze_intent_core.learned.heatmap_estimator import LstmEstimator
    from gaze_intent_nodes.estimation import EstimatorCore

    torch.set_num_threads(1)
    lstm = LstmEstimator.from_params(dict(model_file=os.path.join(a.models, "heatmap_M3.npz"), kappa=float("nan"),
                                          rate_hz=100.0))
    ghmm = EstimatorCore.from_file(os.path.join(a.models, "semantic.npz"), "semantic", window_s=0.9)
    rss_loaded = rss_mb()
    topics = set(lstm.inputs) | set(ghmm.inputs) | {"/gaze/aoi"}
    msgs = read_messages(a.bag, a.seconds, topics)
    cpu = {"lstm": [], "semantic": [], "lstm_torch_forward": []}
    winners = {"lstm": 0, "semantic": 0}
    model = lstm.model

    def torch_forward(window):
        x = torch.from_numpy(np.ascontiguousarray(window[:, model.columns], dtype=np.float32))[None]
        with torch.inference_mode():
            return torch.softmax(model.net(x).reshape(-1), dim=0).numpy()

    for topic, m in msgs:
        if topic != "/gaze/aoi":
            lstm.on_input(topic, m)
            if topic in ghmm.inputs:
                ghmm.on_input(topic, m)
            continue
        for name, est in (("lstm", lstm), ("semantic", ghmm)):
            c0 = time.thread_time_ns()
            e = est.estimate(m)
            cpu[name].append((time.thread_time_ns() - c0) * 1e-6)
            winners[name] += e.winner >= 0
        w = lstm.state.window()
        c0 = time.thread_time_ns()
        torch_forward(w)
        cpu["lstm_torch_forward"].append((time.thread_time_ns() - c0) * 1e-6)
    res = {"bag": a.bag, "seconds": a.seconds, "estimates": len(cpu["lstm"]), "torch_threads": torch.get_num_threads(),
           "load_average": os.getloadavg(), "cpu_ms_per_estimate": {}, "share_with_prediction": {}}
    for name, xs in cpu.items():
        x = np.asarray(xs)
        res["cpu_ms_per_estimate"][name] = {"mean": float(x.mean()), "p50": float(np.median(x)),
                                            "p99": float(np.quantile(x, 0.99)), "max": float(x.max())}
        if name in winners:
            res["share_with_prediction"][name] = winners[name] / max(len(xs), 1)
    r = res["cpu_ms_per_estimate"]
    res["lstm_over_ghmm_mean"] = r["lstm"]["mean"] / r["semantic"]["mean"]
    print("lstm forward pass in torch (the other design): mean %.3f p50 %.3f p99 %.3f ms"
          % (r["lstm_torch_forward"]["mean"], r["lstm_torch_forward"]["p50"], r["lstm_torch_forward"]["p99"]))
    print("CPU per estimate (ms): lstm mean %.3f p50 %.3f p99 %.3f | semantic GHMM mean %.3f p50 %.3f p99 %.3f "
          "(%d estimates, load %.1f)" % (r["lstm"]["mean"], r["lstm"]["p50"], r["lstm"]["p99"], r["semantic"]["mean"],
                                         r["semantic"]["p50"], r["semantic"]["p99"], len(cpu["lstm"]),
                                         os.getloadavg()[0]), flush=True)
    # memory over a session: replay the bag's messages with shifted stamps
    span = a.seconds
    rss = [(0.0, rss_mb())]
    t_stream, k = 0.0, 0
    wall0 = time.monotonic()
    while t_stream < a.session_s:
        k += 1
        for topic, m in msgs:
            shifted(m, span)
        for topic, m in msgs:
            if topic == "/gaze/aoi":
                lstm.estimate(m)
            elif topic != "/world/scene":
                lstm.on_input(topic, m)
        t_stream = k * span
        if int(t_stream) % 10 == 0 or t_stream >= a.session_s:
            rss.append((t_stream, rss_mb()))
    res["rss_mb"] = {"start": rss0, "after_imports_and_models": rss_loaded, "session": rss,
                     "session_s": t_stream, "session_wall_s": time.monotonic() - wall0,
                     "max": max(v for _, v in rss),
                     "growth_first_to_last": rss[-1][1] - rss[1][1] if len(rss) > 1 else 0}
    print("RSS (MB): %.0f at start, %.0f with rclpy + torch + models, %.0f..%.0f over a %.0f s session (growth %.1f)"
          % (rss0, rss_loaded, min(v for _, v in rss), res["rss_mb"]["max"], t_stream,
             res["rss_mb"]["growth_first_to_last"]), flush=True)
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w") as f:
        json.dump(res, f, indent=1)
    print("wrote %s" % a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
