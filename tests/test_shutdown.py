"""Ctrl-C and crashes, as separate processes over Fast DDS: SIGINT stops every node kind at once
with exit status 0 and no traceback, and a recorder's bag closed; SIGINT to graph.sh stops the
whole graph at once with a complete bag; a SIGKILLed recorder makes graph.sh fail."""
import os
import shutil
import signal
import subprocess
import time

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pytestmark = pytest.mark.process

# node script -> extra arguments to run it alone (the world is the clock of the others)
NODES = {
    "gripper_world.sh": [],
    "bag_recorder.sh": [],
    "eye_tracker.sh": [],
    "synthetic_operator.sh": [],
    "vr_teleop.sh": [],
    "arbitration.sh": [],
    "intent_estimator.sh": [],
}
# generous for a loaded machine: the target is 2 s (1.9 s measured for graph.sh on a quiet machine), but
# beside CPU hogs at a load average of 45, 13 s were measured
GONE_WITHIN_S = 30.0


def start(script, *args, **kw):
    return subprocess.Popen([os.path.join(REPO, "scripts", script), *args], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True, **kw)


def wait_gone(proc, timeout_s):
    """Seconds until `proc` has exited and no process of its group (its children) is left, or None."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if proc.poll() is not None:     # reaped: a zombie would still count as a member of the group
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                return time.monotonic() - t0
        time.sleep(0.02)
    return None


def stop_hung(proc):
    """A node that did not stop: its threads' Python stacks (run_node's SIGUSR1 faulthandler) and,
    where gdb is installed, their native stacks (a hang inside the DDS shows only there), then
    SIGKILL to its group; returns its output with the stacks, which say where it hangs."""
    native = ""
    try:
        os.kill(proc.pid, signal.SIGUSR1)
        time.sleep(2.0)
        if shutil.which("gdb"):
            native = subprocess.run(["gdb", "-p", str(proc.pid), "-batch", "-ex", "thread apply all bt"],
                                    capture_output=True, text=True, timeout=120).stdout
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        pass
    return proc.communicate(timeout=20)[0] + "\nnative stacks:\n" + native


def read_bag(bag):
    """Every message of the bag through the rosbags reader (it refuses an unclosed bag): {topic: count}."""
    from rosbags.rosbag2 import Reader

    counts = {}
    with Reader(bag) as r:
        for c, _t, _raw in r.messages():
            counts[c.topic] = counts.get(c.topic, 0) + 1
    return counts


def test_scripts_start_with_sigint_deliverable():
    """The signal the tests below send reaches the scripts' traps: a child starts with SIGINT not
    ignored, however the suite itself was started (conftest)."""
    status = subprocess.run(["bash", "-c", "grep SigIgn /proc/self/status"], capture_output=True,
                            text=True).stdout
    ignored = int(status.split()[1], 16)
    assert not ignored & (1 << (signal.SIGINT - 1)), status


def test_graph_sh_started_with_sigint_ignored_says_how_to_stop_it(tmp_path):
    """Started as a background job of a script (SIGINT ignored, which a shell cannot trap),
    graph.sh says so at once, and SIGTERM while it starts its nodes stops every one of them."""
    proc = start("graph.sh", "--trials", "1", "--bag", str(tmp_path / "ignored"),
                 preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        first = proc.stdout.readline()
    finally:
        os.kill(proc.pid, signal.SIGTERM)
        gone = wait_gone(proc, GONE_WITHIN_S)
        left = subprocess.run(["ps", "-o", "pid,args", "-g", str(proc.pid)], capture_output=True,
                              text=True).stdout
        if gone is None:
            os.killpg(proc.pid, signal.SIGKILL)
        out = proc.communicate(timeout=20)[0]
    assert first.startswith("graph.sh: SIGINT is ignored here") and "SIGTERM" in first, first
    assert gone is not None, "still running %.0f s after SIGTERM:\n%s\n%s" % (GONE_WITHIN_S, left, out)


def test_sigint_stops_every_node_kind_cleanly(ros, tmp_path, cpu_hogs):
    """Each node kind running (the world publishing /clock, so every timer fires) beside CPU hogs,
    SIGINT to it: it is gone at once with status 0 and no traceback, and the recorder's bag is
    complete."""
    from diagnostic_msgs.msg import DiagnosticArray
    from gaze_intent_nodes.qos import STATUS

    bag = str(tmp_path / "rec")
    procs = {}
    try:
        for script, args in NODES.items():
            extra = ["-p", "output:=" + bag] if script == "bag_recorder.sh" else []
            procs[script] = start(script, "--ros-args", *args, *extra)
        # up and running: every node publishes its /diagnostics status once a second
        seen = set()
        ros.node("shutdown_probe").create_subscription(
            DiagnosticArray, "/diagnostics", lambda a: seen.update(s.name for s in a.status), STATUS)
        names = {"/" + s[:-3] for s in NODES}
        assert ros.spin_until(lambda: names <= seen, 90.0), "not up: %s" % sorted(names - seen)
        ros.spin_for(2.0)              # every timer has fired a few hundred times
    finally:
        for p in procs.values():
            os.kill(p.pid, signal.SIGINT)
        t_sig = time.monotonic()
        gone = {}
        for s, p in procs.items():      # seconds from the SIGINT until each is gone
            g = wait_gone(p, max(0.0, t_sig + GONE_WITHIN_S - time.monotonic()))
            gone[s] = None if g is None else time.monotonic() - t_sig
        outs = {s: stop_hung(p) if gone[s] is None else p.communicate(timeout=20)[0] for s, p in procs.items()}
    print("stopped after SIGINT within: " + ", ".join("%s %.2f s" % (s[:-3], g) for s, g in gone.items() if g))
    for s, p in procs.items():
        assert gone[s] is not None, "%s still running %.0f s after SIGINT:\n%s" % (s, GONE_WITHIN_S, outs[s][-20000:])
        assert "Traceback" not in outs[s] and "RCLError" not in outs[s], s + ":\n" + outs[s][-3000:]
        assert p.returncode == 0, "%s: exit status %s\n%s" % (s, p.returncode, outs[s][-3000:])
    counts = read_bag(bag)
    assert counts.get("/clock", 0) > 100 and counts.get("/diagnostics", 0) > 0, counts


@pytest.mark.slow
def test_sigint_to_graph_sh_stops_the_whole_graph(tmp_path):
    """SIGINT to graph.sh's own PID mid-session: every process gone at once, exit 130, a complete bag,
    no traceback in any log."""
    bag = str(tmp_path / "interrupted")
    # 6 trials: the rest of the schedule (which the world ran to its end before) is far longer than the bound
    proc = start("graph.sh", "--trials", "6", "--rest", "1.0", "--scenes", "lined_up", "--bag", bag)
    try:
        assert wait_for_protocol(proc, bag), proc.communicate()[0] if proc.poll() is not None else "no protocol"
        time.sleep(2.0)                # in the first trial
        os.kill(proc.pid, signal.SIGINT)
        gone = wait_gone(proc, GONE_WITHIN_S)
    finally:
        if wait_gone(proc, 0.1) is None:
            os.killpg(proc.pid, signal.SIGKILL)
        out = proc.communicate(timeout=20)[0]
    print("graph.sh and every node gone %.2f s after SIGINT" % (gone or -1))
    assert gone is not None, "the graph still runs %.0f s after SIGINT:\n%s" % (GONE_WITHIN_S, out)
    assert proc.returncode == 130, out
    logs = bag + ".logs"
    for name in sorted(os.listdir(logs)):
        text = open(os.path.join(logs, name)).read()
        assert "Traceback" not in text and "RCLError" not in text, name + ":\n" + text[-3000:]
    counts = read_bag(bag)
    assert counts.get("/clock", 0) > 0 and counts.get("/world/trial", 0) > 0, counts


@pytest.mark.slow
def test_sigkilled_recorder_fails_graph_sh(tmp_path):
    """The recorder SIGKILLed mid-session: graph.sh names it, exits 1 and prints no bag path."""
    bag = str(tmp_path / "killed")
    proc = start("graph.sh", "--trials", "1", "--rest", "1.0", "--scenes", "lined_up", "--bag", bag)
    try:
        assert wait_for_protocol(proc, bag), proc.communicate()[0] if proc.poll() is not None else "no protocol"
        recorder = [int(pid) for pid in subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True,
                                                       text=True).stdout.split()
                    if "bag_recorder" in open("/proc/%s/cmdline" % pid).read()]
        assert len(recorder) == 1, recorder
        os.kill(recorder[0], signal.SIGKILL)
        out = proc.communicate(timeout=300)[0]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 1, out
    assert "bag_recorder died before the end of the session (killed by signal KILL" in out, out
    assert "was not closed" in out and "bag.recover" in out, out
    assert out.strip().splitlines()[-1] != bag, out


NODE_NAMES = ("bag_recorder", "eye_tracker", "synthetic_operator", "vr_teleop", "arbitration", "intent_estimator",
              "gripper_world")


def wait_for_protocol(proc, bag, timeout_s=180):
    """Until the world has started its trials (graph.sh's session is under way)."""
    world_log = bag + ".logs/gripper_world.log"
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        if os.path.exists(world_log) and "starting the protocol" in open(world_log).read():
            return True
        time.sleep(0.2)
    return False


def node_pids(graph_pid):
    """{node name: pid} of graph.sh's node processes."""
    out = {}
    for pid in subprocess.run(["pgrep", "-P", str(graph_pid)], capture_output=True, text=True).stdout.split():
        try:
            cmd = open("/proc/%s/cmdline" % pid).read()
        except FileNotFoundError:
            continue
        for name in NODE_NAMES:
            if "/%s\0" % name in cmd:
                out[name] = int(pid)
    return out


@pytest.mark.slow
def test_sigint_to_every_node_of_a_busy_graph(tmp_path, cpu_hogs):
    """Every node of a running graph (estimator included, CPU hogs beside, so that callbacks are
    running or due when the signal comes) gets SIGINT at once, as when each runs in its own
    terminal: each stops with status 0 and no traceback, and the bag is closed."""
    bag = str(tmp_path / "busy")
    proc = start("graph.sh", "--trials", "3", "--rest", "1.0", "--scenes", "lined_up", "--bag", bag, "--estimator")
    try:
        assert wait_for_protocol(proc, bag), proc.communicate()[0] if proc.poll() is not None else "no protocol"
        time.sleep(2.0)
        pids = node_pids(proc.pid)
        assert set(pids) == set(NODE_NAMES), pids
        for pid in pids.values():
            os.kill(pid, signal.SIGINT)
        gone = wait_gone(proc, GONE_WITHIN_S)
    finally:
        if wait_gone(proc, 0.1) is None:
            os.killpg(proc.pid, signal.SIGKILL)
        out = proc.communicate(timeout=20)[0]
    print("every node gone %.2f s after SIGINT" % (gone or -1))
    assert gone is not None, out
    for name in sorted(os.listdir(bag + ".logs")):
        text = open(os.path.join(bag + ".logs", name)).read()
        assert "Traceback" not in text and "RCLError" not in text, name + ":\n" + text[-3000:]
    # graph.sh names a node that ended before the world did, or was stopped, with its status if not 0
    assert "stopped with" not in out and "did not stop" not in out and "gripper_world exited" not in out, out
    died = [line for line in out.splitlines() if "died before the end" in line]
    assert all("(exit status 0," in line for line in died), out
    assert read_bag(bag).get("/clock", 0) > 0


def test_a_teardown_that_hangs_ends_the_process(tmp_path):
    """run_node's watchdog: a node whose teardown never returns (as Fast DDS's can, see
    common.TEARDOWN_S) still ends after the bound, with the run's exit status and one line that
    names the node."""
    import sys

    script = tmp_path / "stuck.py"
    script.write_text(
        "import sys, time\n"
        "from rclpy.node import Node\n"
        "from gaze_intent_nodes import common\n"
        "common.TEARDOWN_S = 1.0\n"
        "class Stuck(Node):\n"
        "    def __init__(self):\n"
        "        super().__init__('stuck_teardown')\n"
        "        common._stop_signal.append(2)      # stop at once: only the teardown is left\n"
        "    def destroy_node(self):\n"
        "        super().destroy_node()\n"
        "        time.sleep(3600)\n"
        "sys.exit(common.run_node(Stuck))\n")
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 0, (proc.returncode, err)
    assert err.strip().splitlines() == [
        "warning: stuck_teardown: the DDS teardown did not finish within 1 s (a Fast DDS timer "
        "deadlock); exiting without it"], err
