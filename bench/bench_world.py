"""Benchmark of the gripper world (not a test): how much faster than real time it runs.

1. Physics alone: stepSimulation calls per second on one core, resting scene and
   during scripted pick-and-place trials, for a few sub-step counts.
2. The core loop a data generator runs: set_command, step, state, protocol.update
   (scripted pick-and-place trials), and the cost of scene_to_msg.
3. The node: gripper_world in one SingleThreadedExecutor with real_time_factor
   huge (runs flat out) and 1.0, with a subscriber on /world/scene, /world/gripper/pose
   and /clock, so serialisation and delivery are included.

Writes bench/results/world.json and prints a markdown table.
Run: source tools/env.sh && python bench/bench_world.py
"""
import json
import os
import platform
import sys
import time

import numpy as np

TOP = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [os.path.join(TOP, "src", p) for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")]

from teleop_sim_node.world.messages import scene_to_msg  # noqa: E402
from teleop_sim_node.world.protocol import EVENT_TRIAL_END, Phase, ProtocolConfig, Schedule, TrialProtocol  # noqa: E402
from teleop_sim_node.world.scene import load_scene  # noqa: E402
from teleop_sim_node.world.scripted import ScriptedPickPlace  # noqa: E402
from teleop_sim_node.world.sim import GripperWorld  # noqa: E402

DT = 0.01


def scripted_session(world, n_trials, seed=1):
    """Run n scripted trials; return (sim seconds, wall seconds, successes, physics wall seconds)."""
    proto = TrialProtocol(world, Schedule.random(n_trials, ["lined_up", "triangle"], seed=seed),
                          ProtocolConfig(rest_s=1.0), seed=seed)
    driver, ok, t_phys = None, 0, 0.0
    t0, s0 = time.perf_counter(), world.time
    while not proto.finished:
        st = world.state()
        if driver is None and proto.phase == Phase.REACH:
            i = int(np.argmin(np.linalg.norm(st.colors - st.disk_color, axis=1)))
            driver = ScriptedPickPlace(st.scene.rest_position)
            driver.plan(st.cylinder_positions[i], st.scene.cylinder_height, st.scene.place_positions[st.place_visible])
        if driver is not None:
            world.set_command(*driver.command(st.time, st.tcp_position))
        else:
            world.set_command(st.scene.rest_position, [0, 0, 0, 1], False)
        tp = time.perf_counter()
        world.step(DT)
        t_phys += time.perf_counter() - tp
        for ev in proto.update():
            if ev.event == EVENT_TRIAL_END:
                ok += ev.success
                driver = None
    return world.time - s0, time.perf_counter() - t0, ok, t_phys


def bench_core():
    rows = []
    scene = load_scene("lined_up")
    for substeps in (2, 3, 4):
        w = GripperWorld(scene, time_step=DT, substeps=substeps)
        w.step(3.0)                          # let the cylinders settle (and sleep)
        n = 2000
        t0 = time.perf_counter()
        for _ in range(n):
            w._bc.stepSimulation()
        rest_sps = n / (time.perf_counter() - t0)
        sim_s, wall_s, ok, phys_s = scripted_session(w, 6)
        rows.append({"substeps": substeps, "time_step_s": DT,
                     "physics_steps_per_s_resting": rest_sps, "rtf_physics_resting": rest_sps * DT,
                     "rtf_physics_during_trials": sim_s / phys_s,
                     "rtf_core_loop_during_trials": sim_s / wall_s,
                     "trials": 6, "successes": ok, "sim_s": sim_s})
        w.close()
    w = GripperWorld(scene)
    st = w.state()
    n = 500
    t0 = time.perf_counter()
    for _ in range(n):
        scene_to_msg(st, 0, 0)
    msg_us = (time.perf_counter() - t0) / n * 1e6
    w.close()
    return rows, msg_us


def bench_node(rtf, wall_s):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from geometry_msgs.msg import PoseStamped
    from rosgraph_msgs.msg import Clock

    from gaze_intent_msgs.msg import SceneState
    from gaze_intent_nodes import qos
    from teleop_sim_node.nodes.gripper_world import GripperWorldNode

    ctx = Context()
    rclpy.init(context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    world = GripperWorldNode(context=ctx, parameter_overrides=[
        Parameter("real_time_factor", Parameter.Type.DOUBLE, float(rtf))])
    sub = rclpy.create_node("bench_sub", context=ctx)
    counts = {"scene": 0, "pose": 0, "clock": 0}

    def inc(k):
        def f(_):
            counts[k] += 1
        return f
    sub.create_subscription(SceneState, "/world/scene", inc("scene"), qos.LATCHED)
    sub.create_subscription(PoseStamped, "/world/gripper/pose", inc("pose"), qos.STREAM)
    sub.create_subscription(Clock, "/clock", inc("clock"), qos.CLOCK)
    ex.add_node(world)
    ex.add_node(sub)
    try:
        for _ in range(50):
            ex.spin_once(timeout_sec=0.01)
        s0, c0 = world.world.time, dict(counts)
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < wall_s:
            ex.spin_once(timeout_sec=0.01)
        wall = time.perf_counter() - t0
        sim = world.world.time - s0
        got = {k: counts[k] - c0[k] for k in counts}
    finally:
        ex.remove_node(world)
        ex.remove_node(sub)
        world.destroy_node()
        sub.destroy_node()
        ex.shutdown()
        rclpy.try_shutdown(context=ctx)
    return {"requested_rtf": rtf, "reached_rtf": sim / wall, "wall_s": wall, "sim_s": sim,
            "scene_msgs_per_sim_s": got["scene"] / sim, "pose_msgs_per_sim_s": got["pose"] / sim}


def main():
    core, msg_us = bench_core()
    nodes = [bench_node(1e6, 5.0), bench_node(1.0, 3.0)]
    out = {"host": platform.node(), "python": platform.python_version(), "cpu_count": os.cpu_count(),
           "core": core, "scene_to_msg_us": msg_us, "node": nodes}
    os.makedirs(os.path.join(TOP, "bench", "results"), exist_ok=True)
    with open(os.path.join(TOP, "bench", "results", "world.json"), "w") as f:
        json.dump(out, f, indent=2)
    print("| substeps (dt 10 ms) | physics RTF, resting | physics RTF, in trials | core loop RTF, in trials | trials ok |")
    print("|---|---|---|---|---|")
    for r in core:
        print("| %d | %.0f | %.0f | %.0f | %d/%d |" % (r["substeps"], r["rtf_physics_resting"], r["rtf_physics_during_trials"],
                                                      r["rtf_core_loop_during_trials"], r["successes"], r["trials"]))
    print()
    print("scene_to_msg: %.0f us per message" % msg_us)
    print()
    print("| node: requested RTF | reached RTF | /world/scene msgs per sim s | /world/gripper/pose msgs per sim s |")
    print("|---|---|---|---|")
    for r in nodes:
        req = "flat out" if r["requested_rtf"] > 1e3 else "%.1f" % r["requested_rtf"]
        print("| %s | %.2f | %.0f | %.0f |" % (req, r["reached_rtf"], r["scene_msgs_per_sim_s"], r["pose_msgs_per_sim_s"]))


if __name__ == "__main__":
    main()
