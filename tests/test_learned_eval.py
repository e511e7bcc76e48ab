"""evaluate_heatmap's wiring (issue 17): per-sample metrics and the readout through the GHMMs'
ScoredSet on a synthetic extraction, with a stand-in model that predicts the label (or a wrong one)."""
import numpy as np
import pytest

pytest.importorskip("torch")

from gaze_intent_core.learned.heatmap import gaussian_labels  # noqa: E402
from gaze_intent_core.learned.inputs import FEATURES, HISTORY  # noqa: E402
from gaze_intent_experiments.intent.evaluate_heatmap import score_trials, summarize  # noqa: E402
from gaze_intent_experiments.intent.heatmap_data import BagFeatures, TrialGoals  # noqa: E402

PICK = [[0.3, 0.25, 0.05], [0.0, 0.25, 0.05], [-0.3, 0.25, 0.05]]
PLACE = [[0.3, -0.25, 0.06], [0.0, -0.25, 0.06], [-0.3, -0.25, 0.06]]


def _bag():
    """Two trials of 100 rows each: pick phase 40 rows (trigger released), place 40 (pressed)."""
    X = np.zeros((200, len(FEATURES)), dtype=np.float32)
    trials = []
    for k, (i0, pick, place, op) in enumerate(((0, 1, 2, "op3"), (100, 0, 1, "op1"))):
        X[i0 + 40:i0 + 80, FEATURES.index("grasp")] = 1.0
        trials.append(TrialGoals("b/%d" % k, op, "lined_up", "lined_up", True, True, pick, place,
                                 [("pick", "pick_%d" % pick, i0, i0 + 40), ("place", "place_%d" % place, i0 + 40, i0 + 80)],
                                 PICK, PLACE))
    return BagFeatures("b", "mixed", np.arange(200) * 0.01, X, trials)


class Oracle:
    """Predicts a blob at the goal of the row's phase (known from the row index), or at `wrong`."""
    history = HISTORY

    def __init__(self, bf, wrong=None):
        self.goal = np.zeros((len(bf.X), 2))
        for g in bf.trials:
            for action, _label, i0, i1 in g.phases:
                self.goal[i0:i1] = g.goal(action)
        self.wrong = wrong
        bf.X[:, 0] = np.arange(len(bf.X))       # the row index rides in the window's last row

    def predict(self, windows):
        rows = windows[:, -1, 0].astype(int)
        goals = self.goal[rows] if self.wrong is None else np.tile(self.wrong, (len(rows), 1))
        return gaussian_labels(goals)


def test_perfect_model_scores_zero_error_and_full_accuracy():
    bf = _bag()
    s = score_trials(Oracle(bf), [bf], bf.trials, {"op1"})
    assert len(s["err"]) == 160 and s["err"].max() < 0.75 and s["kl"].max() < 1e-5
    b = summarize(s)
    assert b["unseen"]["distance_cells"]["n"] == 80 and b["seen"]["distance_cells"]["n"] == 80
    r = b["readout"]
    assert r["accuracy"] == 1.0 and r["predictability"] == 1.0 and r["sequences"] == 4
    assert r["by_operator"]["unseen"]["sequences"] == 2
    assert b["unseen"]["pick"]["over_time"]["distance_cells"][0] < 0.75


def test_a_map_at_the_wrong_object_is_counted_wrong():
    bf = _bag()
    s = score_trials(Oracle(bf, wrong=(-0.3, 0.25)), [bf], bf.trials, {"op1"})   # always at pick_2
    b = summarize(s)
    assert b["unseen"]["distance_cells"]["mean"] > 3.0
    r = b["readout"]
    # pick phases: pick_2 predicted (trial 0 wants pick_1, trial 1 pick_0): delivered, wrong;
    # place phases: the pick candidates do not count while grasping, so no prediction
    assert r["accuracy"] == 0.0 and r["predictability"] == pytest.approx(0.5)
    conf = np.array(r["confusion"])
    assert conf[r["labels"].index("pick_1"), r["labels"].index("pick_2")] == 40
