"""scripts/graph.sh end to end: every node a separate process over Fast DDS, one
short trial, a bag with every topic at its rate and without gaps."""
import os
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pytestmark = [pytest.mark.process, pytest.mark.slow]

# topic: nominal rate on the sim clock (config/*.yaml)
RATES = {"/clock": 100.0, "/world/scene": 100.0, "/world/gripper/pose": 100.0, "/operator/eye": 100.0,
         "/operator/hand": 100.0, "/teleop/controller/pose": 90.0, "/teleop/controller/joy": 90.0,
         "/arbitration/command": 90.0, "/gaze/sample": 100.0, "/gaze/aoi": 100.0}


@pytest.fixture(scope="module")
def live_bag(tmp_path_factory):
    bag = str(tmp_path_factory.mktemp("live") / "graph")
    out = subprocess.run([os.path.join(REPO, "scripts", "graph.sh"), "--trials", "1", "--rest", "1.0",
                          "--scenes", "lined_up", "--bag", bag], capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.strip().splitlines()[-1] == bag
    return bag


def test_graph_one_trial_bag_has_every_topic_at_rate(live_bag):
    from rosbags.rosbag2 import Reader
    from gaze_intent_nodes.bag.schema import typestore

    bag = live_bag
    stamps = {t: [] for t in RATES}
    events = []
    with Reader(bag) as r:
        for c, t, raw in r.messages():
            if c.topic in stamps:
                m = typestore().deserialize_cdr(raw, c.msgtype)
                st = m.clock if c.topic == "/clock" else m.header.stamp
                stamps[c.topic].append(st.sec + 1e-9 * st.nanosec)
            elif c.topic == "/world/trial":
                ev = typestore().deserialize_cdr(raw, c.msgtype)
                events.append((ev.event, ev.header.stamp.sec + 1e-9 * ev.header.stamp.nanosec))
    kinds = [e for e, _ in events]
    assert kinds[:1] == [0] and 2 in kinds and 6 in kinds, "no REST ... TRIAL_START ... TRIAL_END in %s" % kinds
    # the session: from the first REST (after the world's pre-roll, in which the graph connects) to the
    # clock's end less the shutdown
    c0 = stamps["/clock"][0]
    t0, t1 = events[0][1], stamps["/clock"][-1] - 1.0
    assert t1 - t0 > 8.0, (t0, t1)
    problems = []
    for topic, rate in RATES.items():
        s = [x for x in stamps[topic] if t0 <= x <= t1]
        expected = rate * (t1 - t0)
        gaps = [b - a for a, b in zip(s, s[1:])]
        if abs(len(s) - expected) > 0.01 * expected:
            # where the messages are missing: a late start or an early end shows in the first / last stamp
            problems.append("%s: %d msgs, expected %.0f (%.1f Hz; stamps %.2f..%.2f s, the session %.2f..%.2f s "
                            "of the clock)" % (topic, len(s), expected, len(s) / (t1 - t0), stamps[topic][0] - c0,
                                               stamps[topic][-1] - c0, t0 - c0, t1 - c0))
        if gaps and max(gaps) > 3.0 / rate:
            problems.append("%s: gap of %.3f s" % (topic, max(gaps)))
    assert not problems, "; ".join(problems)


def test_generated_bag_has_the_live_schema(live_bag, tmp_path):
    """The fast generator writes the same topics, types, definitions and QoS as a live recording."""
    from rosbags.rosbag2 import Reader
    from teleop_sim_node.world.protocol import Schedule
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_nodes.datagen.generate import profile_path
    from gaze_intent_nodes.datagen.loop import SessionLoop

    gen = str(tmp_path / "generated")
    with BagWriter(gen) as w:
        SessionLoop("lined_up", profile_path("op1"), Schedule.cycled(1, ["lined_up"], 5).trials, 5, 1.0,
                    writer=w).run()

    def schema(bag):
        with Reader(bag) as r:
            # depth and deadlines are not carried by DDS discovery; reliability and durability are
            return {c.topic: (c.msgtype, c.msgdef.data, c.digest,
                              tuple((q.reliability, q.durability) for q in c.ext.offered_qos_profiles))
                    for c in r.connections if c.msgcount > 0}

    live, generated = schema(live_bag), schema(gen)
    assert set(generated) == set(live), (sorted(set(live) ^ set(generated)))
    for topic in live:
        assert generated[topic][:3] == live[topic][:3], topic
        assert generated[topic][3] == live[topic][3], "offered QoS differ on " + topic
