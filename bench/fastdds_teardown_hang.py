"""Reproduces the Fast DDS teardown hang that common.run_node's watchdog guards against (not a
test, not in run_all: it runs for minutes and stalls only now and then).

One process builds and destroys nodes in a loop, each with subscriptions and publishers of a
/hang_probe topic at the QoS given by --qos (the 50 ms deadline and 100 ms automatic-liveliness
lease of /intent/estimate, scaled down by --scale so that their timers fire often); a second
process publishes that topic at an irregular rate, so deadlines are missed all the time. A
destruction that has not returned after --stall-s is a hang: its native stacks (gdb, where
installed) are written beside --out. What it showed here: the main thread in
ResourceEvent::unregister_timer (~DataWriterImpl, ~TimedEvent) waiting for the event thread,
which waits for a send lock in WLP::automatic_liveliness_assertion (eProsima/Fast-DDS#6193).

    python bench/fastdds_teardown_hang.py --qos both --minutes 4 --out bench/results/teardown_hang.json
"""
import argparse
import json
import os
import pathlib
import random
import shutil
import subprocess
import sys
import threading
import time

QOS_CHOICES = ("both", "deadline", "liveliness", "none")
ESTIMATE_PERIOD_S = 0.01       # /intent/estimate's 100 Hz


def qos_profile(kind, scale):
    from rclpy.duration import Duration
    from rclpy.qos import LivelinessPolicy, QoSProfile, ReliabilityPolicy

    from gaze_intent_nodes.qos import ESTIMATE_DEADLINE_S, ESTIMATE_LEASE_S

    kw = {}
    if kind in ("both", "deadline"):
        kw["deadline"] = Duration(seconds=ESTIMATE_DEADLINE_S * scale)
    if kind in ("both", "liveliness"):
        kw.update(liveliness=LivelinessPolicy.AUTOMATIC,
                  liveliness_lease_duration=Duration(seconds=ESTIMATE_LEASE_S * scale))
    return QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, **kw)


def publish_forever(kind, scale):
    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import Float64

    rclpy.init()
    pub = Node("hang_probe_publisher").create_publisher(Float64, "/hang_probe", qos_profile(kind, scale))
    period = ESTIMATE_PERIOD_S * scale
    while True:
        pub.publish(Float64(data=time.time()))
        time.sleep(random.uniform(0.25 * period, 3.0 * period))


def churn(kind, scale, seconds, stall_s, stacks_path):
    """Build/spin/destroy nodes for `seconds`; returns (iterations, stalled)."""
    import rclpy
    from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import Float64

    qos = qos_profile(kind, scale)
    progress = [time.monotonic()]

    def watchdog():
        while True:
            time.sleep(1.0)
            if time.monotonic() - progress[0] > stall_s:
                native = ""
                if shutil.which("gdb"):
                    native = subprocess.run(["gdb", "-p", str(os.getpid()), "-batch", "-ex",
                                             "thread apply all bt"], capture_output=True,
                                            text=True, timeout=120).stdout
                stacks_path.write_text(native)
                print(json.dumps({"iterations": iterations[0], "stalled": True}), flush=True)
                os._exit(0)

    iterations = [0]
    threading.Thread(target=watchdog, daemon=True).start()
    rclpy.init()
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        node = Node("hang_probe_%d" % iterations[0])
        events = SubscriptionEventCallbacks(deadline=lambda _i: None, liveliness=lambda _i: None)
        keep = [node.create_subscription(Float64, "/hang_probe", lambda _m: None, qos,
                                         event_callbacks=events) for _ in range(3)]
        keep += [node.create_publisher(Float64, "/hang_probe_out", qos,
                                       event_callbacks=PublisherEventCallbacks(deadline=lambda _i: None))
                 for _ in range(2)]
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        t_spin = time.monotonic() + 0.03
        while time.monotonic() < t_spin:
            executor.spin_once(timeout_sec=0.005)
        executor.shutdown(timeout_sec=0)
        node.destroy_node()
        del keep
        iterations[0] += 1
        progress[0] = time.monotonic()
    print(json.dumps({"iterations": iterations[0], "stalled": False}), flush=True)
    os._exit(0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--qos", choices=QOS_CHOICES, default="both")
    ap.add_argument("--scale", type=float, default=0.04,
                    help="deadline and lease times this (0.04: a 2 ms deadline, a 4 ms lease)")
    ap.add_argument("--minutes", type=float, default=4.0, help="total, over as many runs as fit")
    ap.add_argument("--run-s", type=float, default=60.0, help="one churning process at most this long")
    ap.add_argument("--stall-s", type=float, default=15.0)
    ap.add_argument("--out", type=pathlib.Path, default=None)
    ap.add_argument("--_role", choices=("publisher", "churn"), default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a._role == "publisher":
        return publish_forever(a.qos, a.scale)
    stacks = (a.out or pathlib.Path("teardown_hang.json")).with_suffix(".stacks.txt")
    if a._role == "churn":
        return churn(a.qos, a.scale, a.run_s, a.stall_s, stacks)
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(101, 200)))
    me = [sys.executable, os.path.abspath(__file__), "--qos", a.qos, "--scale", str(a.scale),
          "--run-s", str(a.run_s), "--stall-s", str(a.stall_s), "--out", str(stacks.with_suffix(".json"))]
    pub = subprocess.Popen(me + ["--_role", "publisher"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs, t_end = [], time.monotonic() + 60 * a.minutes
    try:
        while time.monotonic() < t_end:
            out = subprocess.run(me + ["--_role", "churn"], capture_output=True, text=True).stdout
            lines = [json.loads(x) for x in out.splitlines() if x.startswith("{")]
            runs.append(lines[-1] if lines else {"iterations": 0, "stalled": None})
            print(a.qos, runs[-1], flush=True)
    finally:
        pub.kill()
    result = {"qos": a.qos, "scale": a.scale, "runs": runs,
              "iterations": sum(r["iterations"] for r in runs),
              "stalls": sum(bool(r["stalled"]) for r in runs)}
    print(json.dumps(result))
    if a.out:
        a.out.write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
