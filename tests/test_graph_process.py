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


def run_graph(bag, *extra):
    out = subprocess.run([os.path.join(REPO, "scripts", "graph.sh"), "--trials", "1", "--rest", "1.0",
                          "--scenes", "lined_up", "--bag", bag, *extra], capture_output=True, text=True, timeout=400)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.strip().splitlines()[-1] == bag
    return bag


@pytest.fixture(scope="module")
def live_bag(tmp_path_factory):
    return run_graph(str(tmp_path_factory.mktemp("live") / "graph"))


def stamp_s(st):
    return st.sec + 1e-9 * st.nanosec


def read_session(bag, topics):
    """{topic: [stamps]} of `topics`, the trial events [(event, stamp)] and every node's last
    /diagnostics status {node: {key: value}}."""
    from rosbags.rosbag2 import Reader
    from gaze_intent_nodes.bag.schema import typestore

    stamps = {t: [] for t in topics}
    events, diagnostics = [], {}
    with Reader(bag) as r:
        for c, t, raw in r.messages():
            if c.topic in stamps:
                m = typestore().deserialize_cdr(raw, c.msgtype)
                stamps[c.topic].append(stamp_s(m.clock if c.topic == "/clock" else m.header.stamp))
            elif c.topic == "/world/trial":
                ev = typestore().deserialize_cdr(raw, c.msgtype)
                events.append((ev.event, stamp_s(ev.header.stamp)))
            elif c.topic == "/diagnostics":
                for st in typestore().deserialize_cdr(raw, c.msgtype).status:
                    diagnostics[st.name] = {kv.key: kv.value for kv in st.values}
    return stamps, events, diagnostics


def incomplete(bag, rates):
    """What is missing in a one-trial session bag: per topic of `rates` ({topic: Hz on the sim clock})
    a count off its rate by more than 1 % or a gap of more than 3 periods in its stamps, and every loss
    a node counted (/diagnostics)."""
    stamps, events, diagnostics = read_session(bag, rates)
    kinds = [e for e, _ in events]
    assert kinds[:1] == [0] and 2 in kinds and 6 in kinds, "no REST ... TRIAL_START ... TRIAL_END in %s" % kinds
    # the session: from the first REST (after the world's pre-roll, in which the graph connects) to the
    # clock's end less the shutdown
    c0 = stamps["/clock"][0]
    t0, t1 = events[0][1], stamps["/clock"][-1] - 1.0
    assert t1 - t0 > 8.0, (t0, t1)
    problems = []
    for topic, rate in rates.items():
        s = [x for x in stamps[topic] if t0 <= x <= t1]
        expected = rate * (t1 - t0)
        gaps = [b - a for a, b in zip(s, s[1:])]
        if abs(len(s) - expected) > 0.01 * expected:
            # where the messages are missing: a late start or an early end shows in the first / last stamp
            problems.append("%s: %d msgs, expected %.0f (%.1f Hz; stamps %.2f..%.2f s, the session %.2f..%.2f s "
                            "of the clock)" % (topic, len(s), expected, len(s) / (t1 - t0), stamps[topic][0] - c0,
                                               stamps[topic][-1] - c0, t0 - c0, t1 - c0))
        if gaps and max(gaps) > 3.0 / rate:
            problems.append("%s: gap of %.3f s at %.2f s of the clock"
                            % (topic, max(gaps), s[gaps.index(max(gaps))] - c0))
    # the losses the nodes counted: none in the recording (the recorder's), none of a stream anywhere;
    # a node may miss a /world/scene state under load (it needs only the newest: LATCHED, depth 100)
    from gaze_intent_nodes.bag.schema import TOPIC_BY_NAME
    for node, values in sorted(diagnostics.items()):
        for k, v in values.items():
            topic = k.split(" ")[0]
            kind = TOPIC_BY_NAME[topic].qos if topic in TOPIC_BY_NAME else "stream"
            if " lost" in k and v != "0" and (node == "/bag_recorder" or kind == "stream"):
                problems.append("%s: %s %s" % (node, k, v))
    return problems, diagnostics


def test_graph_one_trial_bag_has_every_topic_at_rate(live_bag):
    problems, _ = incomplete(live_bag, RATES)
    assert not problems, "; ".join(problems)




def test_graph_next_to_cpu_hogs_loses_no_sample(tmp_path, cpu_hogs):
    """Every topic of the contract complete in the bag with the machine's cores busy elsewhere: counts
    at the rate over the sim time, no gap in the stamps, no loss counted by any node."""
    bag = run_graph(str(tmp_path / "loaded"), "--estimator")
    rates = dict(RATES, **{"/intent/estimate": 100.0, "/arbitration/state": 90.0})
    problems, diagnostics = incomplete(bag, rates)
    assert not problems, "; ".join(problems)
    # every node reported, and the recorder counted every topic it recorded
    assert {"/bag_recorder", "/gripper_world", "/eye_tracker", "/synthetic_operator", "/vr_teleop",
            "/arbitration", "/intent_estimator"} <= set(diagnostics), sorted(diagnostics)


def test_generated_bag_has_the_live_schema(live_bag, tmp_path):
    """The fast generator writes the same topics, types, definitions and QoS as a live recording."""
    from rosbags.rosbag2 import Reader
    from teleop_sim_node.world.protocol import Schedule
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.datagen.generate import profile_path
    from gaze_intent_experiments.datagen.loop import SessionLoop, SessionSpec

    gen = str(tmp_path / "generated")
    with BagWriter(gen) as w:
        SessionLoop(SessionSpec("lined_up", profile_path("op1"), Schedule.cycled(1, ["lined_up"], 5).trials, 5, 1.0),
                    writer=w).run()

    def schema(bag):
        with Reader(bag) as r:
            # depth and deadlines are not carried by DDS discovery; reliability and durability are
            return {c.topic: (c.msgtype, c.msgdef.data, c.digest,
                              tuple((q.reliability, q.durability) for q in c.ext.offered_qos_profiles))
                    for c in r.connections if c.msgcount > 0}

    live, generated = schema(live_bag), schema(gen)
    live.pop("/diagnostics")      # the live graph's own (nodes.diagnostics), not the generator's
    assert set(generated) == set(live), (sorted(set(live) ^ set(generated)))
    for topic in live:
        assert generated[topic][:3] == live[topic][:3], topic
        assert generated[topic][3] == live[topic][3], "offered QoS differ on " + topic
