"""Wait until topics have their subscribers (the launch_testing pattern by hand).

    python -m gaze_intent_nodes.tools.wait_for_graph /gaze/aoi:2 /operator/eye:2 [--timeout 60]

Exits 0 once every TOPIC has at least COUNT subscriptions in the ROS graph, 1 at
the timeout (naming what is missing). scripts/graph.sh uses it so that the world,
which starts the clock, starts only when every node listens: no node misses the
first samples of a session.
"""
import argparse
import sys
import time


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("needs", nargs="+", help="TOPIC:COUNT")
    ap.add_argument("--timeout", type=float, default=60.0)
    a = ap.parse_args(argv)
    needs = {}
    for item in a.needs:
        topic, _, count = item.rpartition(":")
        if not topic or not count.isdigit():
            ap.error("%r is not TOPIC:COUNT" % item)
        needs[topic] = int(count)
    import rclpy

    rclpy.init()
    node = rclpy.create_node("wait_for_graph")
    deadline = time.monotonic() + a.timeout
    try:
        while True:
            missing = {t: (node.count_subscribers(t), n) for t, n in needs.items()
                       if node.count_subscribers(t) < n}
            if not missing:
                return 0
            if time.monotonic() > deadline:
                print("wait_for_graph: after %.0f s still missing: %s" % (a.timeout, ", ".join(
                    "%s %d/%d" % (t, have, n) for t, (have, n) in missing.items())),
                      file=sys.stderr)
                return 1
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
