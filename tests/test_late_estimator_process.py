"""An estimator started by hand mid-session (issue 14): scripts/graph.sh in blend mode without --estimator,
then scripts/intent_estimator.sh once the world runs, every node its own process over Fast DDS. The
arbitration must take the late estimator's stream: assistance comes, and most commands after the join see
a fresh estimate (the issue measured 26-43 % stale states after a late join, <= 0.7 % with the estimator
started by the graph)."""
import os
import signal
import subprocess
import time

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pytestmark = [pytest.mark.process, pytest.mark.slow]

# Stale states a loaded 2-core machine leaves anyway: a stalled estimator process is rightly stale by the
# deadline (5-16 % at load averages of 18-35 beside this test, by the graph or by hand alike)
MAX_STALE_SHARE = 0.35
# Stale by stamp (the newest estimate handled 0.1 s older than the pose) while the estimator publishes: the
# node judged poses against old estimates with newer ones queued. Measured at load averages of 18-35:
# 2.0-25.6 % in five sessions before nodes/arbitration.py took the queued estimates first, 0.8-3.3 % in four
# after (a starved estimator also lags by stamp): the bound catches the worst of the first, not all of them.
MAX_STAMP_STALE_SHARE = 0.10


def _late_session(bag):
    graph = subprocess.Popen([os.path.join(REPO, "scripts", "graph.sh"), "--trials", "2", "--rest", "1.0",
                              "--scenes", "lined_up", "--mode", "blend", "--bag", bag],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    est = None
    try:
        # the world's log appears once graph.sh has seen every node up and starts the world (and /clock)
        deadline = time.monotonic() + 180.0
        while not os.path.exists(bag + ".logs/gripper_world.log"):
            assert graph.poll() is None, "graph.sh ended before the world started: %s" % (graph.communicate(),)
            assert time.monotonic() < deadline, "the world did not start"
            time.sleep(0.2)
        with open(bag + ".late_estimator.log", "w") as log:
            est = subprocess.Popen([os.path.join(REPO, "scripts", "intent_estimator.sh")], stdout=log,
                                   stderr=subprocess.STDOUT)
        out, err = graph.communicate(timeout=400)
        assert graph.returncode == 0, out + err
    finally:
        for p in (graph, est):
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    p.kill()
    return bag


def test_an_estimator_started_late_is_used_and_its_estimates_are_fresh(tmp_path):
    from rosbags.rosbag2 import Reader
    from gaze_intent_nodes.bag.schema import typestore

    bag = _late_session(str(tmp_path / "late"))
    store = typestore()
    states = []
    first_estimate = None
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic in ("/arbitration/state", "/intent/estimate")]
        for c, _, raw in r.messages(connections=conns):
            m = store.deserialize_cdr(raw, c.msgtype)
            s = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            if c.topic == "/intent/estimate":
                first_estimate = s if first_estimate is None else first_estimate
            else:
                states.append((s, m))
    assert first_estimate is not None, "the late estimator's estimates are not in the bag"
    # from the first state that had an estimate (the arbitration's match of the late writer) + 1 s
    heard = next(s for s, m in states if s >= first_estimate and "no estimate received" not in m.reason)
    after = [m for s, m in states if s > heard + 1.0]
    assert len(after) > 900, "the estimator joined too late to judge (%d states after it)" % len(after)
    stale = [m for m in after if m.estimate_stale]
    share = len(stale) / len(after)
    by_stamp = sum("s old" in m.reason for m in stale) / len(after)
    print("late estimator: %d of %d arbitration states stale (%.1f %%; by stamp %.1f %%) from 1 s after it was "
          "heard" % (len(stale), len(after), 100 * share, 100 * by_stamp))
    assert not any("no estimate received" in m.reason for m in after)
    assert any(m.alpha > 0 for m in after), "no assistance with the late estimator"
    assert share < MAX_STALE_SHARE, "%.1f %% of the states stale: %s" % (
        100 * share, sorted({m.reason.split(":")[0] for m in stale})[:5])
    assert by_stamp < MAX_STAMP_STALE_SHARE, "%.1f %% of the states stale by stamp" % (100 * by_stamp)
