"""The heat map's inputs from a generated bag (issue 17): the offline extraction and the live
estimator compute the same rows from the same messages; trials, phases and goals are the bag's."""
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("torch")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    root = tmp_path_factory.mktemp("lstm_bag")
    spec = root / "spec.yaml"
    spec.write_text("name: lstm_test\noperators: [op1]\nscenes:\n  triangle: 2\nseed: 31\nrest_s: 1.0\n")
    r = subprocess.run([sys.executable, "-m", "gaze_intent_experiments.datagen.generate", "--spec", str(spec),
                        "--out", str(root / "bags"), "--jobs", "1"], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return str(root / "bags" / "op1_triangle")


def test_extraction_matches_the_live_estimator_row_by_row(bag, tmp_path):
    from rosbags.rosbag2 import Reader

    from gaze_intent_core.learned.heatmap import HeatmapModel
    from gaze_intent_core.learned.heatmap_estimator import LstmEstimator
    from gaze_intent_experiments.intent.heatmap_data import bag_features, extract_bag
    from gaze_intent_nodes.bag.schema import deserialize

    bf = extract_bag(bag)
    assert len(bf.trials) == 2 and all(len(g.phases) >= 1 for g in bf.trials)
    g = bf.trials[0]
    assert g.configuration == "triangle" and len(g.pick) == 3 and len(g.place) == 3
    assert g.goal("pick") == pytest.approx(tuple(g.pick[g.pick_target][:2]))
    valid = bf.X[:, 2] > 0.5
    assert valid.mean() > 0.8 and np.all(np.abs(bf.X[valid, :2]) <= 3.0)
    assert set(np.unique(bf.X[:, 5])) <= {0.0, 1.0} and bf.X[:, 5].max() == 1.0
    # the cache gives the same back, and a cache of other bag files is not used
    cache = str(tmp_path / "cache")
    again = bag_features(bag, cache)
    assert np.array_equal(again.X, bf.X) and np.array_equal(bag_features(bag, cache).X, bf.X)

    model = str(tmp_path / "m.npz")
    HeatmapModel("both", hidden=8, channels=4).save(model)
    est = LstmEstimator.from_params(dict(model_file=model, kappa=0.0, rate_hz=100.0))
    topics = set(est.inputs) | {"/gaze/aoi"}
    rows, pending = [], []
    with Reader(bag) as r:
        conns = [c for c in r.connections if c.topic in topics]
        for c, t_ns, raw in r.messages(connections=conns):
            # the AoI samples of a stamp are scored once every message logged at that stamp is in
            while pending and t_ns * 1e-9 > pending[0][0] + 1e-9:
                if est.estimate(pending.pop(0)[1]).input_status == 0:
                    rows.append(est.state.history[-1].copy())
            m = deserialize(raw, c.msgtype)
            if c.topic == "/gaze/aoi":
                pending.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m))
            else:
                est.on_input(c.topic, m)
    for _, m in pending:
        if est.estimate(m).input_status == 0:
            rows.append(est.state.history[-1].copy())
    live = np.stack(rows)
    # the live stream starts at the first AoI sample with a layout; the extraction at the first gaze sample
    assert len(live) <= len(bf.X) and len(live) > 0.9 * len(bf.X)
    np.testing.assert_allclose(live, bf.X[len(bf.X) - len(live):], atol=1e-6)
