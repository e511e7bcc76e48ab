"""Benchmark (not a test): the imitation_policy node's memory over a session.

Starts the node as its own process on a model pair, feeds it /operator/view at 10 Hz (frames
rendered by PyBullet from the lined-up scene with the gripper moving, JPEG as the world
publishes them) and /world/gripper/pose, and samples the node's resident set (VmRSS) every
`--every` seconds for `--duration` seconds, with the targets it published. The reference in
the same run is the RSS of this feeding process (rclpy + PyBullet + torch, no policy).

Writes bench/results/imitation_node.json and prints a table.
Run: source tools/env.sh && python bench/bench_imitation_node.py [--duration 180]
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

TOP = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def rss_mb(pid):
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def frames(n):
    """The n JPEG views of the lined-up scene with the gripper at n places along a line."""
    from gaze_intent_core.imitation.camera import encode_jpeg
    from teleop_sim_node.world.scene import load_scene
    from teleop_sim_node.world.sim import GripperWorld

    world = GripperWorld(load_scene("lined_up"), 0.01, 3, seed=1)
    out = []
    for k in range(n):
        pos = np.array([-0.4 + 0.7 * k / n, 0.25 * np.sin(k / 5.0), 0.3])
        world.set_command(pos, [0, 0, 0, 1], False)
        for _ in range(5):
            world.step(0.01)
        out.append((pos, encode_jpeg(world.render(160, 120), 90)))
    world.close()
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--models", default=os.path.join(TOP, "models", "imitation"))
    ap.add_argument("--policy", default="gaze_policy_s0.npz")
    ap.add_argument("--duration", type=float, default=180.0)
    ap.add_argument("--every", type=float, default=10.0)
    ap.add_argument("--out", default=os.path.join(TOP, "bench", "results", "imitation_node.json"))
    a = ap.parse_args(argv)
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import CompressedImage

    from gaze_intent_msgs.msg import GripperCommand
    from gaze_intent_nodes.bag.schema import IMITATION_TARGET, OPERATOR_VIEW, WORLD_GRIPPER_POSE
    from gaze_intent_nodes.messages.std import header, pose_stamped

    views = frames(50)
    node_cmd = [sys.executable, "-m", "gaze_intent_nodes.nodes.imitation_policy", "--ros-args",
                "-p", "mdn_file:=%s" % os.path.join(a.models, "gaze_mdn.npz"),
                "-p", "policy_file:=%s" % os.path.join(a.models, a.policy)]
    proc = subprocess.Popen(node_cmd)
    rclpy.init()
    feeder = rclpy.create_node("imitation_bench_feeder")
    got = []
    feeder.create_subscription(GripperCommand, IMITATION_TARGET, got.append, 10)
    pub_v = feeder.create_publisher(CompressedImage, OPERATOR_VIEW, 10)
    pub_p = feeder.create_publisher(PoseStamped, WORLD_GRIPPER_POSE, 10)
    samples, t0, k, next_pub, next_rss = [], time.monotonic(), 0, 0.0, 0.0
    try:
        while time.monotonic() - t0 < a.duration and proc.poll() is None:
            now = time.monotonic() - t0
            if now >= next_pub:
                pos, jpeg = views[k % len(views)]
                t = 0.1 * k
                pub_p.publish(pose_stamped(t, "world", pos, [0, 0, 0, 1]))
                pub_v.publish(CompressedImage(header=header(t, "viewer_optical"), format="jpeg",
                                              data=list(jpeg)))
                k += 1
                next_pub += 0.1
            if now >= next_rss:
                samples.append({"t_s": round(now, 1), "node_rss_mb": round(rss_mb(proc.pid), 1),
                                "feeder_rss_mb (reference)": round(rss_mb(os.getpid()), 1),
                                "targets": len(got), "views": k})
                next_rss += a.every
            rclpy.spin_once(feeder, timeout_sec=0.01)
    finally:
        proc.terminate()
        proc.wait(timeout=30)
        feeder.destroy_node()
        rclpy.shutdown()
    node = [s["node_rss_mb"] for s in samples[1:]]     # the first sample is the start-up
    res = {"samples": samples, "load_avg": os.getloadavg(), "policy": a.policy,
           "node_rss_mb_max": max(node) if node else None,
           "node_rss_growth_mb": round(node[-1] - node[0], 1) if len(node) > 1 else None}
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w") as f:
        json.dump(res, f, indent=1)
    print("| t [s] | node RSS [MB] | feeder RSS [MB] (reference) | views | targets |")
    print("|---|---|---|---|---|")
    for s in samples:
        print("| %.0f | %.1f | %.1f | %d | %d |" % (
            s["t_s"], s["node_rss_mb"], s["feeder_rss_mb (reference)"], s["views"], s["targets"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
