"""End-to-end latency of the intent estimator over DDS, product node against the hmmlearn reference.

Three processes per case, on one ROS_DOMAIN_ID with localhost-only discovery:

1. ``publish``: replays /gaze/aoi (AoiLikelihoods, the lined-up scene's 7 AoIs)
   and /teleop/controller/joy (Joy at 100 Hz, buttons[0] = grasp) at the device
   rate (100 Hz or 1 kHz), each message stamped with the wall clock
   (``time.time_ns()``) just before ``publish``; a warm-up (at least one
   window, not counted) then ``--duration`` seconds. The AoI stream is
   synthetic and seeded: a fixation target that moves every 0.3 s, the others
   small, 2 % blinks (valid = false); the estimator publishes for those too.
2. the estimator under test: the product node (``scripts/intent_estimator.sh``)
   or ``bench/reference_estimator.py`` (hmmlearn ``score()`` on every window of
   every model at every sample, as in the paper), both with ``-p
   use_sim_time:=false -p rate_hz:=<rate>``, so the window is 0.9 s = W = 90
   samples at 100 Hz and W = 900 at 1 kHz, the same model file, one BLAS thread.
3. ``listen``: subscribes /intent/estimate (raw, reads only the header stamp)
   and records ``time.time_ns()`` at arrival.

The learned estimators (``--kinds lstm,fused``) read more than the AoI stream:
for them the replay also publishes the latched /world/scene (the lined-up
layout of the AoIs, viewer 1.1 m behind the table) once, and per sample before
the AoI sample /gaze/sample (the ray to the fixated object, invalid on blinks),
/teleop/controller/pose and /world/gripper/pose (a hand moving towards the
fixated object), all stamped with the wall clock. Model files: lstm
``heatmap_M3.npz`` (the thesis' gaze + hand model), else ``<kind>.npz``.
With ``--rss-every S`` the estimator process's RSS is sampled every S seconds
(memory over a session, `rss_mb` in the result).

Latency = arrival - stamp of the AoI sample that the estimate answers (the
node copies that stamp). Lost = measured AoI samples with no estimate by the
end (the replay's end + ``--drain`` seconds); late = estimates later than 50 ms
(the /intent/estimate QoS deadline, after which arbitration falls back to
teleoperation). The publisher's own lateness against its schedule is reported
too (it shares the machine).

    python bench/bench_e2e.py run --models DIR [--rates 100,1000] [--duration 60] [--kinds semantic]
        [--impls ours,reference] [--rss-every 0] [--out bench/results/e2e.json]
"""
import argparse
import json
import os
import pathlib
import random
import signal
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / p) for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")]

LATE_S = 0.05          # ESTIMATE_DEADLINE_S of nodes/intent_estimator.py
GOAL_P99_MS = {100: 5.0, 1000: 10.0}
NAMES = ["a0", "a1", "a2", "b0", "b1", "b2", "R"]
KINDS = [0, 0, 0, 1, 1, 1, 2]
INDICES = [0, 1, 2, 0, 1, 2, 0]
OBJECTS = ["cylinder_0", "cylinder_1", "cylinder_2", "place_0", "place_1", "place_2", "gripper"]


def aoi_stream(n, rate, seed=0):
    """(likelihoods (n, 7), valid (n,)): gaze-like, one fixated AoI per 0.3 s."""
    rng = np.random.default_rng(seed)
    per = max(1, int(round(0.3 * rate)))
    target = np.repeat(rng.integers(0, len(NAMES), n // per + 1), per)[:n]
    L = rng.exponential(0.02, (n, len(NAMES)))
    L[np.arange(n), target] = rng.uniform(0.4, 1.0, n)
    valid = rng.random(n) >= 0.02
    return L, valid


EYE = (-1.1, 0.0, 0.75)
PICK = [(0.3, 0.25), (0.0, 0.25), (-0.3, 0.25)]
PLACE = [(0.3, -0.25), (0.0, -0.25), (-0.3, -0.25)]
GRIPPER = (-0.2, 0.0, 0.3)
# what each estimator reads besides /gaze/aoi (learned.api INPUT_TOPICS; the GHMMs: Joy only)
LEARNED_INPUTS = {"lstm": ("scene", "gaze", "hand", "gripper"), "fused": ("scene", "hand")}


def model_file_of(models, kind):
    """The model file the bench runs `kind` with (scripts/intent_estimator.sh's ESTIMATOR default)."""
    return os.path.join(models, "heatmap_M3.npz" if kind == "lstm" else kind + ".npz")


def bench_scene():
    """(SceneState of the lined-up layout matching NAMES/KINDS/INDICES, viewer rotation (3, 3))."""
    from gaze_intent_msgs.msg import SceneObject, SceneState

    from gaze_intent_core.geometry import look_at_matrix, matrix_to_quat

    R = look_at_matrix(np.array(EYE), (0.05, 0.0, 0.0))
    s = SceneState(scene_name="lined_up", configuration="lined_up", trial_id=1, display=2)
    s.viewer_pose.position.x, s.viewer_pose.position.y, s.viewer_pose.position.z = EYE
    o = s.viewer_pose.orientation
    o.x, o.y, o.z, o.w = matrix_to_quat(R)
    objs = []
    for kind, pos, r, prefix in ((0, PICK, 0.05, "cylinder_"), (1, PLACE, 0.06, "place_")):
        for i, (x, y) in enumerate(pos):
            ob = SceneObject(name="%s%d" % (prefix, i), kind=kind, index=i, dimensions=[r, r, 0.2])
            ob.pose.position.x, ob.pose.position.y = x, y
            ob.color.r, ob.color.a = 1.0, 1.0
            objs.append(ob)
    g = SceneObject(name="gripper", kind=2, index=0)
    g.pose.position.x, g.pose.position.y, g.pose.position.z = GRIPPER
    s.objects = objs + [g]
    return s, R


def target_points():
    """(7, 3): the world point of each AoI of NAMES (the objects' centres, the gripper)."""
    return np.array([(x, y, 0.1) for x, y in PICK] + [(x, y, 0.0) for x, y in PLACE] + [GRIPPER])


def wait_for(pred, timeout, step=0.05):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(step)
    return False


# -- process 1: the replay ------------------------------------------------------------

def cmd_publish(a):
    import rclpy
    from sensor_msgs.msg import Joy

    from gaze_intent_msgs.msg import AoiLikelihoods
    from gaze_intent_nodes.qos import STREAM

    from geometry_msgs.msg import PoseStamped

    from gaze_intent_msgs.msg import GazeSample, SceneState
    from gaze_intent_nodes.bag.schema import (CONTROLLER_JOY, CONTROLLER_POSE, GAZE_AOI, GAZE_SAMPLE,
                                              WORLD_GRIPPER_POSE, WORLD_SCENE)
    from gaze_intent_nodes.qos import LATCHED

    rclpy.init()
    node = rclpy.create_node("bench_replay")
    pub_aoi = node.create_publisher(AoiLikelihoods, GAZE_AOI, STREAM)
    pub_joy = node.create_publisher(Joy, CONTROLLER_JOY, STREAM)
    inputs = set(a.inputs.split(",")) if a.inputs else set()
    pubs = {}
    if "scene" in inputs:
        pubs["scene"] = node.create_publisher(SceneState, WORLD_SCENE, LATCHED)
    if "gaze" in inputs:
        pubs["gaze"] = node.create_publisher(GazeSample, GAZE_SAMPLE, STREAM)
    if "hand" in inputs:
        pubs["hand"] = node.create_publisher(PoseStamped, CONTROLLER_POSE, STREAM)
    if "gripper" in inputs:
        pubs["gripper"] = node.create_publisher(PoseStamped, WORLD_GRIPPER_POSE, STREAM)
    rate = float(a.rate)
    n_warm = int(round(a.warmup * rate))
    n = n_warm + int(round(a.duration * rate))
    L, valid = aoi_stream(n, rate, a.seed)
    fixated = L.argmax(axis=1)
    joy_every = max(1, int(round(rate / 100.0)))
    ok = wait_for(lambda: pub_aoi.get_subscription_count() >= 1 and (a.transport_only or pub_joy.get_subscription_count() >= 1)
                  and all(p.get_subscription_count() >= 1 for p in pubs.values()) and os.path.exists(a.ready), 120.0)
    if not ok:
        print("publish: estimator/listener not matched within 120 s", file=sys.stderr)
        pathlib.Path(a.done).write_text("0")
        return 3
    time.sleep(0.5)                      # let the reliable readers' discovery settle
    msg = AoiLikelihoods(names=NAMES, object_names=OBJECTS, kinds=KINDS, indices=INDICES,
                         visible_fraction=[1.0] * len(NAMES), sigma_deg=1.0)
    msg.header.frame_id = "viewer"
    joy = Joy(axes=[0.0], buttons=[0])
    scene, R = bench_scene()
    if "scene" in pubs:
        scene.header.stamp.sec, scene.header.stamp.nanosec = divmod(time.time_ns(), 1_000_000_000)
        pubs["scene"].publish(scene)
    points = target_points()
    eye = np.array(EYE)
    gaze = GazeSample(confidence=1.0)
    gaze.header.frame_id = "viewer"
    hand, grip = PoseStamped(), PoseStamped()
    hand.header.frame_id = grip.header.frame_id = "world"
    hand_at = np.array(GRIPPER, dtype=float)
    stamps = np.zeros(n, dtype=np.int64)
    lag = np.zeros(n)
    start = time.monotonic() + 0.1
    for i in range(n):
        due = start + i / rate
        d = due - time.monotonic()
        if d > 0:
            time.sleep(d)
        lag[i] = time.monotonic() - due
        if i % joy_every == 0:
            pressed = int((i / rate) % 6.0 > 3.0)
            joy.axes[0] = float(pressed)
            joy.buttons[0] = pressed
            ns = time.time_ns()
            joy.header.stamp.sec, joy.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            pub_joy.publish(joy)
        ok = bool(valid[i])
        if pubs:
            # the hand moves 1 % of the way to the fixated object per sample (a reach of ~0.5 s)
            goal = points[fixated[i]]
            hand_at += 0.01 * (goal + (0.0, 0.0, 0.1) - hand_at)
            ns = time.time_ns()
            sec_ns = divmod(ns, 1_000_000_000)
            if "gaze" in pubs:
                d = R.T @ ((goal - eye) / np.linalg.norm(goal - eye))
                gaze.valid, gaze.status = ok, 0 if ok else 1
                gaze.direction.x, gaze.direction.y, gaze.direction.z = d.tolist()
                gaze.header.stamp.sec, gaze.header.stamp.nanosec = sec_ns
                pubs["gaze"].publish(gaze)
            for key, m in (("hand", hand), ("gripper", grip)):
                if key in pubs:
                    m.header.stamp.sec, m.header.stamp.nanosec = sec_ns
                    m.pose.position.x, m.pose.position.y, m.pose.position.z = hand_at.tolist()
                    pubs[key].publish(m)
        msg.valid = ok
        msg.status = 0 if ok else 1
        msg.likelihoods = L[i].tolist() if ok else [0.0] * len(NAMES)
        ns = time.time_ns()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        pub_aoi.publish(msg)
        stamps[i] = ns
    end_ns = time.time_ns()
    np.savez(a.out, stamps=stamps, lag=lag, n_warm=n_warm, end_ns=end_ns)
    pathlib.Path(a.done).write_text(str(end_ns))
    time.sleep(0.5)                      # reliable: let the last samples be acknowledged
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


# -- process 3: the listener -----------------------------------------------------------

def cmd_listen(a):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from gaze_intent_msgs.msg import AoiLikelihoods, IntentEstimate
    from gaze_intent_nodes.common import serve_queued
    from gaze_intent_nodes.nodes.intent_estimator import auto_poll_period
    from gaze_intent_nodes.qos import STREAM

    rclpy.init()
    node = rclpy.create_node("bench_listener")
    topic, mtype = (("/gaze/aoi", AoiLikelihoods) if a.transport_only else ("/intent/estimate", IntentEstimate))
    cap = int(a.expect) + 1000
    got_stamp = np.zeros(cap, dtype=np.int64)
    got_arr = np.zeros(cap, dtype=np.int64)
    k = [0, time.monotonic()]
    unpack = struct.Struct("<iI").unpack_from

    def record(raw):
        now = time.time_ns()
        i = k[0]
        if i < cap:
            sec, nsec = unpack(raw, 4)          # after the 4-byte CDR encapsulation header: header.stamp
            got_stamp[i] = sec * 1_000_000_000 + nsec
            got_arr[i] = now
            k[0] = i + 1
        k[1] = time.monotonic()

    # a wake-up takes what is queued (arrival = when this process takes it); at 1 kHz it polls like
    # the estimator (intent_estimator.auto_poll_period), so the listener's own executor overhead does
    # not compete with the estimator for the two cores
    poll_s = auto_poll_period(-1.0, a.rate)

    def cb(raw):
        serve_queued(raw, sub, record, limit=1000, poll_s=poll_s, ok=node.context.ok)

    sub = node.create_subscription(mtype, topic, cb, STREAM, raw=True)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    t0 = time.monotonic()
    ready = False
    done_at = None
    try:
        while True:
            ex.spin_once(timeout_sec=0.05)
            now = time.monotonic()
            if not ready and node.count_publishers(topic) >= (1 if a.transport_only else 1):
                pathlib.Path(a.ready).write_text("1")
                ready = True
            if k[0] >= int(a.expect):
                break
            if done_at is None and os.path.exists(a.done):
                done_at = now
            if done_at is not None and (now - done_at > a.drain or now - k[1] > min(a.drain, 1.0)):
                break
            if now - t0 > a.timeout:
                print("listen: timeout", file=sys.stderr)
                break
    finally:
        n = min(k[0], cap)
        np.savez(a.out, stamps=got_stamp[:n], arrivals=got_arr[:n])
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# -- the orchestrator --------------------------------------------------------------------

def proc_cpu_s(pid):
    try:
        f = pathlib.Path("/proc/%d/stat" % pid).read_text().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def stop(p, sig=signal.SIGINT, timeout=10.0):
    if p.poll() is None:
        p.send_signal(sig)
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def proc_rss_mb(pid):
    try:
        for line in pathlib.Path("/proc/%d/status" % pid).read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def run_case(impl, kind, rate, model_file, duration, warmup, drain, tmp, env, seed=0, rss_every=0.0):
    """One (estimator, model kind, rate) case -> result dict."""
    tag = "%s_%s_%d" % (impl, kind, rate)
    files = {k: os.path.join(tmp, "%s.%s" % (tag, k)) for k in ("ready", "done", "pub.npz", "sub.npz", "est.log")}
    ros = ["--ros-args", "-p", "model_kind:=%s" % kind, "-p", "model_file:=%s" % model_file,
           "-p", "use_sim_time:=false", "-p", "rate_hz:=%.1f" % rate, "-p", "window_s:=0.9"]
    if impl == "ours":
        est_cmd = [str(ROOT / "scripts" / "intent_estimator.sh")] + ros
    else:
        est_cmd = [sys.executable, str(ROOT / "bench" / "reference_estimator.py"), "--ros-args",
                   "--params-file", str(ROOT / "config" / "intent_estimator.yaml")] + ros[1:]
    est_env = dict(env, OPENBLAS_NUM_THREADS="1")
    n_total = int(round(warmup * rate)) + int(round(duration * rate))
    log = open(files["est.log"], "w")
    est = subprocess.Popen(est_cmd, env=est_env, stdout=log, stderr=subprocess.STDOUT)
    me = [sys.executable, __file__]
    lis = subprocess.Popen(me + ["listen", "--expect", str(n_total), "--rate", str(rate), "--ready", files["ready"], "--done", files["done"],
                                 "--drain", str(drain), "--timeout", str(warmup + duration + drain + 120),
                                 "--out", files["sub.npz"]], env=env)
    pub = subprocess.Popen(me + ["publish", "--rate", str(rate), "--duration", str(duration), "--warmup", str(warmup),
                                 "--seed", str(seed), "--ready", files["ready"], "--done", files["done"],
                                 "--inputs", ",".join(LEARNED_INPUTS.get(kind, ())),
                                 "--out", files["pub.npz"]], env=env)
    cpu0 = None
    rss = []
    try:
        if wait_for(lambda: os.path.exists(files["ready"]) or est.poll() is not None, 120.0) and est.poll() is None:
            cpu0 = proc_cpu_s(est.pid)
        if est.poll() is not None:
            raise RuntimeError("estimator exited with %s" % est.returncode)
        t_rss = time.monotonic()
        deadline = t_rss + warmup + duration + 120
        while pub.poll() is None:
            if time.monotonic() > deadline:
                raise subprocess.TimeoutExpired(pub.args, warmup + duration + 120)
            if rss_every > 0 and time.monotonic() >= t_rss + rss_every * len(rss):
                rss.append((round(time.monotonic() - t_rss, 1), proc_rss_mb(est.pid)))
            time.sleep(0.2)
        cpu1 = proc_cpu_s(est.pid)
        lis.wait(timeout=drain + 60)
    except (subprocess.TimeoutExpired, RuntimeError):
        cpu1 = float("nan")
    finally:
        for p in (pub, lis):
            stop(p, signal.SIGTERM, 5.0)
        stop(est)
        log.close()
    if not (os.path.exists(files["pub.npz"]) and os.path.exists(files["sub.npz"])):
        tail = pathlib.Path(files["est.log"]).read_text()[-2000:]
        print(tail, file=sys.stderr)
        return {"impl": impl, "kind": kind, "rate_hz": rate, "error": "harness failed; estimator log: " + tail}
    P, S = np.load(files["pub.npz"]), np.load(files["sub.npz"])
    n_warm = int(P["n_warm"])
    measured = P["stamps"][n_warm:]
    lat_by_stamp = dict(zip(S["stamps"].tolist(), (S["arrivals"] - S["stamps"]).tolist()))
    lat = np.array([lat_by_stamp[s] for s in measured.tolist() if s in lat_by_stamp], dtype=float) / 1e6
    n_meas = len(measured)
    lost = n_meas - len(lat)
    late = int((lat > LATE_S * 1e3).sum())
    goal = GOAL_P99_MS[rate] if rate in GOAL_P99_MS else float("nan")
    q = (lambda p: float(np.percentile(lat, p))) if len(lat) else (lambda p: float("nan"))
    lag_ms = P["lag"][n_warm:] * 1e3
    return {"impl": impl, "kind": kind, "rate_hz": rate, "window_samples": int(round(0.9 * rate)),
            "duration_s": duration, "samples": n_meas, "received": int(len(lat)), "lost": int(lost),
            "late_over_50ms": late, "over_goal": int((lat > goal).sum()), "goal_p99_ms": goal,
            "latency_ms": {"p50": q(50), "p90": q(90), "p99": q(99), "p999": q(99.9),
                           "max": float(lat.max()) if len(lat) else float("nan"),
                           "mean": float(lat.mean()) if len(lat) else float("nan")},
            "estimator_cpu_ms_per_sample": (cpu1 - cpu0) * 1e3 / len(P["stamps"]) if cpu0 is not None else None,
            "publisher_lag_ms": {"p50": float(np.percentile(lag_ms, 50)), "p99": float(np.percentile(lag_ms, 99)),
                                 "max": float(lag_ms.max())},
            "histogram_ms": np.histogram(lat, bins=[0, 0.5, 1, 2, 3, 5, 10, 20, 50, 100, 1e3, 1e9])[0].tolist()
            if len(lat) else [],
            "model_file": model_file,
            "rss_mb": {"samples": rss, "max": max(v for _, v in rss), "first": rss[0][1], "last": rss[-1][1]}
            if rss else None}


def cmd_run(a):
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(random.randint(150, 200)))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    rates = [int(r) for r in a.rates.split(",")]
    kinds = a.kinds.split(",")
    impls = a.impls.split(",")
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_e2e_") as tmp:
        for kind in kinds:
            model_file = model_file_of(a.models, kind)
            for rate in rates:
                for impl in impls:                  # ours and the reference back to back: same conditions
                    if impl == "reference" and kind in LEARNED_INPUTS:
                        continue                    # the hmmlearn reference scores GHMMs only
                    load0 = os.getloadavg()
                    t0 = time.monotonic()
                    r = run_case(impl, kind, rate, model_file, a.duration, max(a.warmup, 1.5), a.drain, tmp, env,
                                 rss_every=a.rss_every)
                    r["load_average"] = [load0, os.getloadavg()]
                    r["wall_s"] = time.monotonic() - t0
                    results.append(r)
                    print(format_row(r), flush=True)
    out = {"ros_domain_id": int(env["ROS_DOMAIN_ID"]), "late_threshold_ms": LATE_S * 1e3, "cases": results}
    if a.out:
        pathlib.Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        pathlib.Path(a.out).write_text(json.dumps(out, indent=2) + "\n")
    return 0


def format_row(r):
    if "error" in r:
        return "| %s | %s | %d Hz | error: %s |" % (r["impl"], r["kind"], r["rate_hz"], r["error"][:200])
    lm = r["latency_ms"]
    return ("| %s | %s | %d Hz (W %d) | %d | %.2f | %.2f | %.2f | %d | %d | %s |"
            % (r["impl"], r["kind"], r["rate_hz"], r["window_samples"], r["samples"], lm["p50"], lm["p99"],
               lm["max"], r["lost"], r["late_over_50ms"],
               "%.2f" % r["estimator_cpu_ms_per_sample"] if r["estimator_cpu_ms_per_sample"] is not None else "-"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("publish")
    p.add_argument("--rate", type=float, required=True)
    p.add_argument("--duration", type=float, required=True)
    p.add_argument("--warmup", type=float, default=2.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--transport-only", action="store_true", help="do not wait for a Joy subscriber")
    p.add_argument("--inputs", default="", help="also publish these of scene,gaze,hand,gripper")
    for k in ("ready", "done", "out"):
        p.add_argument("--" + k, required=True)
    p = sub.add_parser("listen")
    p.add_argument("--expect", type=int, required=True)
    p.add_argument("--rate", type=float, default=100.0, help="the stream's rate (polling from 300 Hz up)")
    p.add_argument("--drain", type=float, default=5.0)
    p.add_argument("--timeout", type=float, default=600.0)
    p.add_argument("--transport-only", action="store_true", help="listen to /gaze/aoi itself (no estimator)")
    for k in ("ready", "done", "out"):
        p.add_argument("--" + k, required=True)
    p = sub.add_parser("run")
    p.add_argument("--models", required=True, help="directory with naive.npz / semantic.npz")
    p.add_argument("--rates", default="100,1000")
    p.add_argument("--kinds", default="semantic")
    p.add_argument("--impls", default="ours,reference",
                   help="ours = the product node; reference = bench/reference_estimator.py")
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--warmup", type=float, default=2.0)
    p.add_argument("--drain", type=float, default=5.0)
    p.add_argument("--rss-every", type=float, default=0.0, help="sample the estimator's RSS every S s (0: off)")
    p.add_argument("--out", default=str(ROOT / "bench" / "results" / "e2e.json"))
    a = ap.parse_args(argv)
    return {"publish": cmd_publish, "listen": cmd_listen, "run": cmd_run}[a.cmd](a)


if __name__ == "__main__":
    sys.exit(main())
