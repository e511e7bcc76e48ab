"""`make run`'s summary (tools/run_main): per trial success, times and the mean arbitration alpha read from
/arbitration/state of the bag; run on a bag of the in-process loop with arbitration in blend mode."""
import io
import os

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_alpha_stats_over_a_trial_window():
    from gaze_intent_experiments.run_main import alpha_stats

    t = np.arange(0.0, 10.0, 0.1)
    a = np.where((t >= 2.0) & (t < 4.0), 0.5, 0.0)
    mean, share = alpha_stats(t, a, 0.0, 9.95)
    assert mean == pytest.approx(0.1) and share == pytest.approx(0.2)
    assert alpha_stats(t, a, 20.0, 30.0) == (None, None)


@pytest.fixture(scope="module")
def blend_bag(tmp_path_factory):
    from teleop_sim_node.world.protocol import Schedule
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.datagen.generate import profile_path
    from gaze_intent_experiments.datagen.loop import SessionLoop, SessionSpec, node_params
    from gaze_intent_nodes.estimation import EstimatorCore

    ip = node_params("intent_estimator")
    est = EstimatorCore.from_file(os.path.join(REPO, "models", "semantic.npz"), "semantic",
                                  window_s=float(ip["window_s"]), kappa=ip.get("kappa"))
    bag = str(tmp_path_factory.mktemp("run_main") / "blend")
    with BagWriter(bag) as w:
        loop = SessionLoop(SessionSpec("lined_up", profile_path("op1"), Schedule.cycled(1, ["lined_up"], 3).trials, 3,
                                       1.0, arbitration_mode="blend"), writer=w, estimator=est)
        loop.run()
    return bag


def test_summary_prints_success_times_and_mean_alpha(blend_bag):
    from gaze_intent_core.arbitration.core import ArbitrationParams
    from gaze_intent_experiments.run_main import alpha_stats, read_alpha, summarize
    from gaze_intent_nodes.tools.session_summary import read_session, trials

    out = io.StringIO()
    rows = summarize(blend_bag, out=out)
    text = out.getvalue()
    assert len(rows) == 1
    header = [ln for ln in text.splitlines() if ln.startswith("trial")][0].split()
    assert header[:10] == ["trial", "scene", "pick", "place", "success", "attempts", "grasp_s", "place_s", "alpha",
                           "assisted"]
    line = [ln for ln in text.splitlines() if ln.startswith("1 ")][0].split()
    t, a = read_alpha(blend_bag)
    p = ArbitrationParams()
    assert len(t) > 100 and 0.0 <= a.min() and a.max() <= max(p.alpha_max, p.place_alpha_max, p.pick_alpha_max) + 1e-9
    tr = trials(read_session(blend_bag)[0])[0]
    mean, share = alpha_stats(t, a, tr["t_start"], tr["t_end"])
    assert line[4] == ("yes" if tr["success"] else "no")
    assert float(line[6]) == pytest.approx(tr["t_grasp"] - tr["t_start"], abs=0.006)
    assert float(line[8]) == pytest.approx(mean, abs=6e-4) and mean > 0      # blend assisted in this trial
    assert line[9] == "%.0f" % (100 * share)
    assert "/arbitration/state" in text and "intent  pick:" in text
