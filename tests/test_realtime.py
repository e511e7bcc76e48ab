"""Keeping up with real time: device sample clocks (timing.Periodic) and the world's stepping.

The world node follows a scaled wall clock: a timer callback that comes late takes
every step whose time has come. Its wall clock is replaced by a hand-driven one
here (the node's `_wall`), so lateness is exact and nothing depends on the
machine's speed; the process test at the end runs the real graph beside CPU hogs.
"""
import os
import re
import subprocess
import sys
import time

import pytest

from gaze_intent_core.timing import Periodic

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize("rate,gaps", [(100.0, [0.0, 0.01, 0.013, 0.25, 0.0, 0.001, 0.5]),
                                       (90.0, [0.0, 0.05, 0.0111, 1e-4, 2.0, 0.03]),
                                       (100.0, [0.0, 5.0, 0.02])])
def test_take_hands_out_what_due_hands_out(rate, gaps):
    """take() one at a time gives the sample times due() gives in one list, including the skip after a stall."""
    a, b, t = Periodic(rate, 0.0), Periodic(rate, 0.0), 0.0
    for g in gaps:
        t += g
        want = a.due(t)
        got = []
        while (x := b.take(t)) is not None:
            got.append(x)
        assert got == want, (t, got, want)


def _world(ros, rtf=1.0):
    from rclpy.parameter import Parameter
    from teleop_sim_node.nodes.gripper_world import GripperWorldNode
    node = GripperWorldNode(context=ros.context, parameter_overrides=[
        Parameter("real_time_factor", Parameter.Type.DOUBLE, rtf),
        Parameter("rest_duration", Parameter.Type.DOUBLE, 0.5)])
    ros.add(node)
    node.timer.cancel()          # the test calls the tick itself, on its own wall clock
    wall = [1000.0]
    node._wall = lambda: wall[0]
    return node, wall


def test_a_late_tick_catches_up_instead_of_losing_steps(ros):
    from teleop_sim_node.nodes.gripper_world import MAX_STEPS_PER_CALLBACK
    node, wall = _world(ros)
    node._tick()
    assert node.world.time == pytest.approx(0.01)
    wall[0] += 0.25                      # the callback comes 250 ms late (a busy core)
    node._tick()
    assert node.ticks == 1 + MAX_STEPS_PER_CALLBACK      # a burst at most this long (/clock's queue depth)
    for _ in range(10):                  # the next callbacks, on time, take the rest of the backlog
        wall[0] += 0.01
        node._tick()
    assert node.world.time == pytest.approx(0.36), "sim time lost the late callback's steps"
    for _ in range(100):                 # on time again: one step per period, no drift
        wall[0] += 0.01
        node._tick()
    assert node.world.time == pytest.approx(1.36)


def test_a_backlog_is_spread_over_callbacks_when_steps_are_slow(ros):
    """A callback spends at most one timer period on a backlog (the executor serves commands between)."""
    node, wall = _world(ros)
    node._tick()
    wall[0] += 0.1
    costly = node._step

    def step_taking_4ms():
        costly()
        wall[0] += 0.004
    node._step = step_taking_4ms
    node._tick()
    assert node.ticks == 1 + 3          # 3 steps of 4 ms fill the 10 ms period
    for _ in range(60):
        node._tick()
    # each step costs 4 ms of the 10 ms it simulates: the backlog is gone, sim time is at wall time
    assert node.world.time == pytest.approx(wall[0] - 1000.0 + 0.01, abs=0.0101)


def _run(node, wall, seconds, dt=0.01):
    for _ in range(round(seconds / dt)):
        wall[0] += dt
        node._tick()


def test_a_real_time_factor_change_keeps_sim_time_continuous(ros):
    from rclpy.parameter import Parameter
    node, wall = _world(ros)
    node._tick()
    _run(node, wall, 0.5)
    assert node.world.time == pytest.approx(0.51)
    node.set_parameters([Parameter("real_time_factor", Parameter.Type.DOUBLE, 2.0)])
    node.timer.cancel()
    _run(node, wall, 0.25, dt=0.005)
    assert node.world.time == pytest.approx(1.01)


def _command(ros_world, stamp_s):
    from gaze_intent_msgs.msg import GripperCommand
    from gaze_intent_nodes.messages.std import stamp
    cmd = GripperCommand()
    cmd.header.stamp = stamp(stamp_s)
    cmd.header.frame_id = "world"
    p = ros_world.world.state().tcp_position
    cmd.pose.position.x, cmd.pose.position.y, cmd.pose.position.z = (float(v) for v in p)
    cmd.pose.orientation.w = 1.0
    ros_world._on_command(cmd)


def test_the_world_waits_for_a_controller_chain_that_lags_and_not_for_one_that_stopped(ros):
    node, wall = _world(ros)
    node._tick()
    _command(node, 0.01)
    for _ in range(100):                 # 1 s of wall time; the only command is stamped 0.01
        wall[0] += 0.01
        node._tick()
        if wall[0] - node._cmd[1] < 0.9:
            assert node.world.time <= 0.01 + node._max_lag + 0.011, "the world ran ahead of its controllers"
    held = node.world.time
    _command(node, held)                 # the chain caught up: the world runs again, on wall time from here
    _run(node, wall, node._max_lag / 2)
    assert node.world.time == pytest.approx(held + node._max_lag / 2)
    for _ in range(105):                 # then no command for over 1 s: a stopped controller does not stop the world
        wall[0] += 0.01
        node._tick()
    t = node.world.time
    for _ in range(50):
        wall[0] += 0.01
        node._tick()
    assert node.world.time == pytest.approx(t + 0.5)


def _machine_busy_s():
    """CPU seconds the whole machine has spent busy (all cores, /proc/stat; steal counts: the host's other work)."""
    f = [int(x) for x in open("/proc/stat").readline().split()[1:]]
    return (sum(f[:8]) - f[3] - f[4]) / os.sysconf("SC_CLK_TCK")


def _proc_cpu_s(pid):
    f = open("/proc/%d/stat" % pid).read().rsplit(")", 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.process
@pytest.mark.slow
def test_world_keeps_wall_pace_beside_two_cpu_hogs_but_while_it_holds_for_its_controllers(tmp_path):
    """A graph.sh session beside two busy processes (as many as the cores): the world's sim time
    keeps up with the wall clock except for the time it holds on purpose while its controller
    chain lags (max_command_lag_s): sim + held sim time >= 0.99 of the wall time.

    The holds are the controllers' lag, which beside two hogs costs 0.06-0.16 of the pace
    (README, "Real time"; bench/bench_graph_cpu.py measures it): not bounded here. A world that
    fell behind on its own (an rcl timer skipping the periods it missed once gave sim/wall 0.90)
    fails. Judged only when the test had the machine to itself: the CPU that others used
    meanwhile (the machine's busy time less the hogs' and the graph's) must stay under a quarter
    of a core, else the test skips, naming the figures."""
    import resource
    bag = str(tmp_path / "graph")
    t0, busy0, kids0 = time.monotonic(), _machine_busy_s(), resource.getrusage(resource.RUSAGE_CHILDREN)
    hogs = [subprocess.Popen(["bash", "-c", "while :; do :; done"]) for _ in range(2)]
    try:
        out = subprocess.run([os.path.join(REPO, "scripts", "graph.sh"), "--trials", "1", "--rest", "2.0",
                              "--scenes", "lined_up", "--bag", bag], capture_output=True, text=True, timeout=600)
        # read before the hogs are reaped: a reaped hog's CPU joins RUSAGE_CHILDREN, and counted twice
        # it would hide as much foreign load as the hogs used
        kids1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        hog_cpu = sum(_proc_cpu_s(h.pid) for h in hogs)
        busy1, elapsed = _machine_busy_s(), time.monotonic() - t0
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    assert out.returncode == 0, out.stdout + out.stderr
    log = open(bag + ".logs/gripper_world.log").read()
    m = re.search(r"sim ([0-9.]+) s in ([0-9.]+) s wall.*, ([0-9.]+) s of sim time dropped", log)
    assert m, log[-2000:]
    sim, wall, held = float(m.group(1)), float(m.group(2)), float(m.group(3))
    assert sim > 8.0, log[-2000:]
    ours = (kids1.ru_utime + kids1.ru_stime) - (kids0.ru_utime + kids0.ru_stime)   # graph.sh and its nodes
    ours += hog_cpu
    foreign = max(0.0, (busy1 - busy0) - ours) / elapsed
    report = ("sim %.2f s in %.2f s wall (sim/wall %.3f), held %.2f s for the controllers; foreign CPU "
              "%.2f cores" % (sim, wall, sim / wall, held, foreign))
    print(report, file=sys.stderr)
    if foreign > 0.25:
        pytest.skip("the machine was busy with other work, not judged: " + report)
    assert (sim + held) / wall >= 0.99, report
