"""session_summary on bags a recorder did not close: one line saying what is wrong, and a
summary of what is readable (issue 14: it crashed on a killed bag)."""
import glob
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _event(kind, trial, t_ns):
    from gaze_intent_msgs.msg import TrialEvent
    ev = TrialEvent()
    ev.header.stamp.sec, ev.header.stamp.nanosec = t_ns // 10**9, t_ns % 10**9
    ev.event, ev.trial_id, ev.success = kind, trial, True
    return ev


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """A closed bag of 3 trials, and copies of its directory as a SIGKILL leaves it: after the
    flush in the middle of the second trial (no metadata.yaml, no MCAP end), and after nothing
    was flushed."""
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from gaze_intent_nodes.bag.writer import BagWriter

    root = tmp_path_factory.mktemp("summary")
    w = BagWriter(str(root / "full"))
    shutil.copytree(root / "full", root / "unflushed")
    for i in range(3000):
        t = i * 10_000_000
        c = Clock()
        c.clock.sec, c.clock.nanosec = t // 10**9, t % 10**9
        w.write("/clock", t, serialize_message(c))
        if i % 1000 == 0:
            w.write("/world/trial", t, serialize_message(_event(2, i // 1000 + 1, t)))
        if i % 1000 == 600:
            w.write("/world/trial", t, serialize_message(_event(6, i // 1000 + 1, t)))
        if i == 1700:
            w.flush()
            shutil.copytree(root / "full", root / "killed")
    w.close()
    return root


def run_main(bag, capsys):
    from gaze_intent_nodes.tools.session_summary import main
    code = main([str(bag)])
    out, err = capsys.readouterr()
    return code, out, err


def test_complete_bag_is_summarised_with_exit_0(bags, capsys):
    code, out, err = run_main(bags / "full", capsys)
    assert code == 0 and err == ""
    assert out.startswith("session %s: 3 trials" % (bags / "full"))


def test_killed_bag_without_metadata_summarises_its_flushed_chunks(bags, capsys):
    assert not os.path.exists(bags / "killed" / "metadata.yaml")
    code, out, err = run_main(bags / "killed", capsys)
    assert code == 1
    lines = err.splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert "no metadata.yaml" in lines[0] and "gaze_intent_nodes.bag.recover %s" % (bags / "killed") in lines[0]
    assert "session %s: 2 trials" % (bags / "killed") in out and "(incomplete bag)" in out


def test_truncated_mcap_with_metadata_is_summarised_up_to_the_cut(bags, capsys, tmp_path):
    bag = tmp_path / "cut"
    shutil.copytree(bags / "full", bag)
    mcap = glob.glob(str(bag / "*.mcap"))[0]
    data = open(mcap, "rb").read()
    with open(mcap, "wb") as f:
        f.write(data[:len(data) * 2 // 3])
    code, out, err = run_main(bag, capsys)
    assert code == 1 and len(err.splitlines()) == 1
    assert "cannot be read" in err and "bag.recover" in err
    assert "trials" in out


@pytest.mark.parametrize("case", ["unflushed", "random", "no_bag", "missing", "empty_dir"])
def test_unreadable_bag_is_one_line_and_exit_2(bags, capsys, tmp_path, case):
    bag = tmp_path / case
    if case == "unflushed":
        bag = bags / "unflushed"
    elif case == "random":
        bag.mkdir()
        (bag / "random.mcap").write_bytes(os.urandom(5000))
    elif case == "no_bag":
        bag.write_text("a file")
    elif case == "empty_dir":
        bag.mkdir()
    code, out, err = run_main(bag, capsys)
    assert code == 2 and out == ""
    assert len(err.splitlines()) == 1 and err.startswith("error: bag %s: " % bag)


@pytest.mark.process
def test_summary_of_a_sigkilled_recorder(tmp_path):
    """The probe: a real recorder process SIGKILLed mid-session, then session_summary."""
    from gaze_intent_nodes.qos import BY_KIND
    from gaze_intent_nodes.bag.schema import TOPIC_BY_NAME
    from gaze_intent_msgs.msg import TrialEvent
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node

    bag = tmp_path / "killed"
    rec = subprocess.Popen([os.path.join(REPO, "scripts", "bag_recorder.sh"), "--ros-args", "-p", "output:=%s" % bag,
                            "-p", "use_sim_time:=false", "-p", "flush_interval_s:=0.2",
                            "-p", "topics:=['/world/trial']"],
                           cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node("trial_events", context=ctx)
    pub = node.create_publisher(TrialEvent, "/world/trial", BY_KIND[TOPIC_BY_NAME["/world/trial"].qos])
    try:
        deadline = time.monotonic() + 60
        while pub.get_subscription_count() < 1:
            assert time.monotonic() < deadline and rec.poll() is None, "recorder did not subscribe"
            time.sleep(0.05)
        for k in range(4):
            pub.publish(_event(2 if k % 2 == 0 else 6, k // 2 + 1, int((time.time() + k) * 1e9)))
        # the recorder's flush timer puts the chunk on disk: wait until the MCAP file holds a chunk
        mcap = None
        while True:
            files = glob.glob(str(bag / "*.mcap"))
            if files and os.path.getsize(files[0]) > 400:
                mcap = files[0]
                break
            assert time.monotonic() < deadline and rec.poll() is None, "nothing flushed"
            time.sleep(0.05)
        time.sleep(0.5)        # a second flush period: all four events in the flushed chunks
    finally:
        rec.send_signal(signal.SIGKILL)
        rec.wait(timeout=30)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert mcap and not os.path.exists(bag / "metadata.yaml")
    r = subprocess.run([sys.executable, "-m", "gaze_intent_nodes.tools.session_summary", str(bag)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.splitlines()) == 1
    assert "no metadata.yaml" in r.stderr and "bag.recover" in r.stderr
    assert r.stdout.startswith("session %s: 2 trials" % bag)
