"""The two ways to run the graph agree where it matters: the default model,
trained on generated bags, scores about the same on a session recorded from the
live graph (every node a process over DDS) as on a generated session of the
same operator, scene and schedule (ARCHITECTURE.md, "Two ways to run")."""
import json
import os
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
pytestmark = [pytest.mark.process, pytest.mark.slow]
# op3: an operator the default models were not trained on. 12 trials, not 6: the
# live run is another random realisation of the same schedule (DDS timing), and
# with 6 trials one run here gave naive 0.770 live vs 0.915 generated (0.146,
# at the bound below) while 12 trials gave 0.875 vs 0.870 (semantic 0.920 vs 0.909).
TRIALS, SEED, OPERATOR = 12, 11, "op3"


def test_model_trained_on_generated_bags_scores_alike_on_a_live_bag(tmp_path):
    from teleop_sim_node.world.protocol import Schedule
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.datagen.generate import profile_path
    from gaze_intent_experiments.datagen.loop import SessionLoop, SessionSpec
    from gaze_intent_experiments.intent.evaluate import load_config, run

    live_dir, gen_dir = tmp_path / "live", tmp_path / "generated"
    live_dir.mkdir()
    out = subprocess.run([os.path.join(REPO, "scripts", "graph.sh"), "--trials", str(TRIALS), "--rest", "1.0",
                          "--scenes", "lined_up", "--seed", str(SEED), "--profile", profile_path(OPERATOR),
                          "--bag", str(live_dir / "session")], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    # the world node's schedule for the same seed (Schedule.cycled), run by the in-process loop
    with BagWriter(str(gen_dir / "session")) as w:
        w.set_metadata("participant", OPERATOR)
        SessionLoop(SessionSpec("lined_up", profile_path(OPERATOR), Schedule.cycled(TRIALS, ["lined_up"], SEED).trials,
                                SEED, 1.0), writer=w).run()

    scores = {}
    for name, d in (("live", live_dir), ("generated", gen_dir)):
        report = tmp_path / ("report_" + name)
        run(str(d), os.path.join(REPO, "models"), str(report), load_config(None), sweep=(0.9,), log=lambda *a: None)
        m = json.loads((report / "metrics.json").read_text())
        scores[name] = {k: m[k]["lined_up"]["accuracy"] for k in ("naive", "semantic")}
    for kind in ("naive", "semantic"):
        live, gen = scores["live"][kind], scores["generated"][kind]
        assert live > 0.5, "%s on the live bag: accuracy %.2f" % (kind, live)
        # a handful of trials each, so "a few points" is a loose bound: 15 points
        assert abs(live - gen) <= 0.15, "%s: live %.3f vs generated %.3f" % (kind, live, gen)
