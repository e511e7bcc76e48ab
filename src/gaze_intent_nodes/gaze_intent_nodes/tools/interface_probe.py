"""Check the interface contract across processes: one process publishes one
message of every gaze_intent_msgs type (filled with non-default values), another
subscribes and compares what arrives with what it expects.

    python -m gaze_intent_nodes.tools.interface_probe talk   # publishes until stopped
    python -m gaze_intent_nodes.tools.interface_probe listen # exits 0 when all arrived
    python -m gaze_intent_nodes.tools.interface_probe        # both, as two processes

Useful to check a ROS 2 installation / DDS setup before running the graph.
"""
import argparse
import glob
import os
import subprocess
import sys
import time


def message_types():
    from gaze_intent_nodes.bag.schema import msg_dir
    import gaze_intent_msgs.msg as m

    names = sorted(os.path.splitext(os.path.basename(p))[0]
                   for p in glob.glob(os.path.join(msg_dir(), "*.msg")))
    return [(n, getattr(m, n)) for n in names]


def topic_of(name):
    return "/probe/" + name


def talk(duration_s):
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from gaze_intent_nodes.qos import STREAM
    from gaze_intent_nodes.tools.msgfill import filled

    rclpy.init()
    node = rclpy.create_node("interface_probe_talker")
    pubs = [(node.create_publisher(cls, topic_of(n), STREAM), filled(cls(), 1))
            for n, cls in message_types()]
    end = time.monotonic() + duration_s
    try:
        while time.monotonic() < end:
            for pub, msg in pubs:
                pub.publish(msg)
            rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def listen(timeout_s):
    import rclpy
    from gaze_intent_nodes.qos import STREAM
    from gaze_intent_nodes.tools.msgfill import filled

    rclpy.init()
    node = rclpy.create_node("interface_probe_listener")
    expected = {n: filled(cls(), 1) for n, cls in message_types()}
    got = {}

    def make_cb(name):
        def cb(msg):
            got.setdefault(name, msg == expected[name])
        return cb

    subs = [node.create_subscription(cls, topic_of(n), make_cb(n), STREAM)
            for n, cls in message_types()]
    end = time.monotonic() + timeout_s
    try:
        while time.monotonic() < end and len(got) < len(expected):
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        del subs
        node.destroy_node()
        rclpy.try_shutdown()
    for name in expected:
        state = "missing" if name not in got else ("ok" if got[name] else "MISMATCH")
        print("  %-18s %s" % (name, state))
    ok = len(got) == len(expected) and all(got.values())
    print("interface probe: %d/%d message types passed between two processes"
          % (sum(got.values()), len(expected)))
    return 0 if ok else 1


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("role", nargs="?", choices=["talk", "listen", "both"], default="both")
    ap.add_argument("--timeout", type=float, default=20.0)
    a = ap.parse_args(argv)
    if a.role == "talk":
        return talk(a.timeout)
    if a.role == "listen":
        return listen(a.timeout)
    talker = subprocess.Popen([sys.executable, "-m", __spec__.name, "talk", "--timeout",
                               str(a.timeout + 5)])
    try:
        return listen(a.timeout)
    finally:
        talker.terminate()
        talker.wait(timeout=10)


if __name__ == "__main__":
    sys.exit(main())
