"""intent_estimator with model_kind fused, in-process (issue 17): scripted scene, AoI, controller pose
and Joy in, the fused estimator's estimates out; bad model and prior files refused at start-up."""
import json
import os

import numpy as np
import pytest

from test_learned_node import _node, _reference, _run, _script

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NAIVE = os.path.join(REPO, "models", "naive.npz")


@pytest.fixture
def fused_file(tmp_path):
    from gaze_intent_core.learned.fusion import FusionModel

    p = str(tmp_path / "fused.npz")
    FusionModel(np.array([0.5, 0.5, 8.0, 4.0, 6.0, 0.3, 0.3]), 0.2, 0.4, NAIVE, 0.9, 0.3,
                distance_cap_m=0.3).save(p)
    return p


def test_fused_node_gives_the_estimators_estimates(ros, fused_file):
    from gaze_intent_nodes.fusion_estimator import FusedEstimator

    node = ros.add(_node(ros, model_kind="fused", model_file=fused_file))
    scene, script = _script(n=60, target=1)
    got = _run(ros, node, scene, script)
    want = _reference(FusedEstimator, dict(model_file=fused_file, window_s=0.9, rate_hz=100.0),
                      scene, script)
    assert len(got) == len(want) == 60
    assert all(g.model_kind == "fused" and g.input_status == 0 for g in got)
    assert list(got[0].intent_names) == ["pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"]
    assert np.allclose([list(g.probabilities) for g in got], [w.probabilities for w in want], atol=1e-12)
    assert [g.winner for g in got] == [w.winner for w in want]
    assert got[0].kappa == 0.4                     # not given: the model file's
    # the controller approaches cylinder 1 with the trigger released: pick_1 as it gets there
    assert [g.winner for g in got[-10:]] == [1] * 10


def test_fused_node_refuses_bad_model_and_prior_files_at_start_up(ros, fused_file, tmp_path):
    meta = json.loads(str(np.load(fused_file)["metadata"]))
    bad = str(tmp_path / "bad.npz")
    np.savez(bad, weights=np.ones(7), metadata=np.array(json.dumps(dict(meta, horizon_s=0))))
    with pytest.raises(ValueError, match=r"fusion model file .*bad.npz: horizon_s:"):
        _node(ros, model_kind="fused", model_file=bad)
    with pytest.raises(ValueError, match=r"fusion model file .*naive.npz: (weights|metadata)"):
        _node(ros, model_kind="fused", model_file=NAIVE)
    (tmp_path / "prior.npz").write_bytes(b"junk")
    with pytest.raises(ValueError, match=r"prior file .*prior.npz: file"):
        _node(ros, model_kind="fused", model_file=fused_file, prior_file=str(tmp_path / "prior.npz"))


def test_fused_node_takes_the_prior_file_override(ros, fused_file, tmp_path):
    from gaze_intent_core.learned.prior import OperatorPrior
    from gaze_intent_nodes.params import ParameterError

    prior = str(tmp_path / "prior_op3.npz")
    OperatorPrior.fit(np.array([[0.15, 0.65, 0.2, 0.05, 0.2, 0.0, 0.25]] * 5), n_components=1,
                      operator="op3").save(prior)
    node = ros.add(_node(ros, model_kind="fused", model_file=fused_file, prior_file=prior))
    assert node.get_parameter("prior_file").value == prior
    assert node.core.core.prior.operator == "op3" and node.core.core.prior.n_trials == 5
    assert "prior operator op3 (5 trials)" in node.core.describe()
    # a value of the wrong type, a misspelt name, and the estimator's parameter given to a kind
    # that has none: one line each naming the parameter
    with pytest.raises(ParameterError, match=r"^node intent_estimator: parameter 'prior_file' must be "
                                             r"a string, got 5 \(an integer\)"):
        _node(ros, model_kind="fused", model_file=fused_file, prior_file=5)
    with pytest.raises(ParameterError, match=r"parameter 'prior_fil' is not a parameter of this node "
                                             r"\(did you mean 'prior_file'\?\)"):
        _node(ros, model_kind="fused", model_file=fused_file, prior_fil=prior)
    with pytest.raises(ParameterError, match=r"parameter 'prior_file' is not a parameter of this node"):
        _node(ros, model_kind="semantic", model_file=NAIVE, prior_file=prior)
