"""Replaying a recorded live session into a new intent_estimator process
reproduces the estimates recorded live, sample for sample (uses the committed
default model, config/intent_estimator.yaml). The session's grasp press and
release are where live and replay could part: the grasp state is read
features.GRASP_LAG_S before each AoI stamp so that the order in which the Joy
and AoI streams arrive does not matter."""
import os
import subprocess

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pytestmark = [pytest.mark.process, pytest.mark.slow]


def trigger_changes(bag):
    from rosbags.rosbag2 import Reader
    from gaze_intent_nodes.bag.schema import typestore

    out, last = [], None
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic == "/teleop/controller/joy"]
        for c, t, raw in r.messages(connections=conns):
            m = typestore().deserialize_cdr(raw, c.msgtype)
            pressed = bool(m.buttons[0])
            if last is not None and pressed != last:
                out.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)
            last = pressed
    return np.array(out)


def estimates(bag):
    from rosbags.rosbag2 import Reader
    from gaze_intent_nodes.bag.schema import typestore

    out = {}
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic == "/intent/estimate"]
        for c, t, raw in r.messages(connections=conns):
            m = typestore().deserialize_cdr(raw, c.msgtype)
            out[(m.header.stamp.sec, m.header.stamp.nanosec)] = (int(m.winner), np.array(m.log_likelihoods))
    return out


def test_replay_reproduces_live_estimates(tmp_path):
    live, replay = str(tmp_path / "live"), str(tmp_path / "replay")
    # two trials, and the world held to a 0.1 s lag of its controllers: under heavy load the default
    # 0.5 s let trials end without a grasp (toppled cylinders at a load average of 14-19), and the
    # press and release are what this test is about; the pace does not matter here
    out = subprocess.run([os.path.join(REPO, "scripts", "graph.sh"), "--trials", "2", "--rest", "1.0",
                          "--max-lag", "0.1",
                          "--scenes", "lined_up", "--estimator", "--bag", live],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    out = subprocess.run([os.path.join(REPO, "scripts", "replay.sh"), live, replay],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    a, b = estimates(live), estimates(replay)
    assert len(a) > 500, "only %d live estimates" % len(a)
    common = sorted(set(a) & set(b))
    assert len(common) >= 0.99 * len(a), "replay produced %d of %d estimates" % (len(common), len(a))
    changes = trigger_changes(live)
    assert len(changes) >= 2, "the session has no grasp press and release"
    differ = [s for s in common if a[s][0] != b[s][0]
              or not np.allclose(a[s][1], b[s][1], rtol=1e-9, atol=0, equal_nan=True)]
    assert not differ, "%d of %d estimates differ, first at %s: %s vs %s" % (
        len(differ), len(common), differ[0], a[differ[0]], b[differ[0]])
