"""The fused gaze + hand estimator's core (learned.fusion) and the operator prior (learned.prior)."""
import json
import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from gaze_intent_core.learned import prior_synthetic
from gaze_intent_core.learned.fusion import (AOI_EPS, GAZE_FLOOR, Candidates, FusionModel, aoi_features,
                                              candidates_from_scene, fit_weights, gaze_features, hand_features,
                                              log_posterior, stack_features)
from gaze_intent_core.learned.prior import Gmm, OperatorPrior, fit_gmm


def two_goals():
    return Candidates(names=["pick_0", "place_0"], xy=np.array([[0.3, 0.25], [0.0, -0.25]]),
                      color=np.array([[1.0, 0, 0], [0, 0, 1.0]]), size=np.array([[0.05, 0.2], [0.06, 0.002]]),
                      action=np.array([0, 1]))


def test_posterior_is_the_hand_computed_product():
    c = two_goals()
    ll = np.array([[-30.0, -40.0]])          # window log-likelihoods of 10 samples
    now, then = np.array([[0.1, 0.25, 0.3]]), np.array([[-0.1, 0.25, 0.3]])
    aoi = np.log(AOI_EPS + np.array([[0.6, 0.1]]))
    memory = np.log(AOI_EPS + np.array([[[0.3, 0.2], [0.4, 0.1]]]))   # (T, K, 1 s / 2 s)
    w = np.array([2.0, 0.5, 5.0, 1.5, 3.0, 0.8, 1.2])
    prior = np.array([0.7, 0.3])
    # by hand: gaze -3 / -4 per sample; progress toward pick_0: 0.4 - 0.2 = 0.2 m, toward place_0:
    # |(-0.1, 0.5)| - |(0.1, 0.5)| = 0; distance now 0.2 / |(0.1, 0.5)|, at most the cap; place_0
    # disagrees with the released trigger
    for cap in (None, 0.3):
        X = stack_features(gaze_features(ll, [10]), aoi, hand_features(now, then, [0.0], c, cap),
                           memory)
        got = np.exp(log_posterior(X, w, np.log(prior)))[0]
        d_place = min(math.hypot(0.1, 0.5), cap or np.inf)
        m0 = 0.8 * math.log(0.31) + 1.2 * math.log(0.21)
        m1 = 0.8 * math.log(0.41) + 1.2 * math.log(0.11)
        f0 = 0.7 * math.exp(2.0 * 0.0 + 0.5 * math.log(0.61) + 5.0 * 0.2 - 1.5 * 0.2 + m0)
        f1 = 0.3 * math.exp(2.0 * -1.0 + 0.5 * math.log(0.11) + 5.0 * 0.0 - 1.5 * d_place - 3.0
                            + m1)
        np.testing.assert_allclose(got, [f0 / (f0 + f1), f1 / (f0 + f1)], rtol=1e-12)


def test_gaze_features_without_a_window_are_uniform():
    z = gaze_features(np.array([[-np.inf, -np.inf], [-5.0, -np.inf], [-2.0, -4.0], [0.0, -1000.0]]),
                      [0, 5, 2, 10])
    np.testing.assert_allclose(z, [[0, 0], [0, 0], [0, -1], [0, -GAZE_FLOOR]])


def test_aoi_features_average_the_last_valid_samples():
    L = np.array([[0.2, 0.0, 9], [0.4, 0.2, 9], [0.9, 0.9, 9], [0.6, 0.4, 9], [0.0, 0.0, 9]])
    valid = np.array([True, True, False, True, True])
    got = aoi_features(L, valid, [1, 0], 2)       # columns in goal order, 2 valid samples
    want = np.array([[0.0, 0.2], [0.1, 0.3], [0.1, 0.3], [0.3, 0.5], [0.2, 0.3]])
    np.testing.assert_allclose(got, np.log(AOI_EPS + want))
    np.testing.assert_allclose(aoi_features(L, np.zeros(5, bool), [0], 2), np.log(AOI_EPS))


def test_hand_features_unknown_hand_counts_nothing():
    f = hand_features(np.full((1, 3), np.nan), np.full((1, 3), np.nan), [1.0], two_goals())
    np.testing.assert_allclose(f[0], [[0, 0, 1], [0, 0, 0]])


def test_fit_weights_recovers_the_generating_weights():
    rng = np.random.default_rng(0)
    w_true = np.array([1.5, 4.0, 2.0, 3.0])
    X = rng.normal(size=(6000, 4, 4))
    p = np.exp(log_posterior(X, w_true, np.zeros(4)))
    y = np.array([rng.choice(4, p=q) for q in p])
    w, _ = fit_weights(X, y, np.zeros((len(y), 4)), l2=0.0)
    np.testing.assert_allclose(w, w_true, atol=0.25)


def test_candidates_from_scene_in_intent_order():
    def obj(kind, index, x, y):
        return NS(kind=kind, index=index, pose=NS(position=NS(x=x, y=y, z=0.1)), dimensions=[0.05, 0.05, 0.2],
                  color=NS(r=0.1, g=0.2, b=0.3, a=1.0))
    scene = NS(trial_id=4, objects=[obj(1, 0, 0.3, -0.25), obj(0, 1, 0.0, 0.25), obj(0, 0, 0.3, 0.25),
                                    obj(2, 0, 0, 0)])
    c = candidates_from_scene(scene, ["pick_0", "pick_1", "place_0"])
    np.testing.assert_allclose(c.xy, [[0.3, 0.25], [0.0, 0.25], [0.3, -0.25]])
    assert c.action.tolist() == [0, 0, 1]
    # the place disk's colour is the cue (the target disk only): never a feature
    np.testing.assert_allclose(c.color, [[0.1, 0.2, 0.3], [0.1, 0.2, 0.3], [0, 0, 0]])
    with pytest.raises(ValueError, match="place_1"):
        candidates_from_scene(scene, ["pick_0", "place_0", "place_1"])


def test_em_recovers_a_known_mixture():
    rng = np.random.default_rng(1)
    mu = np.array([[0.0, 0.0], [5.0, 5.0], [-5.0, 4.0]])
    X = np.concatenate([rng.normal(m, 0.5, size=(n, 2)) for m, n in zip(mu, (300, 200, 100))])
    gmm, ll = fit_gmm(X, 3, seed=0, reg=1e-6)
    order = np.argsort(gmm.means[:, 0])
    np.testing.assert_allclose(gmm.means[order], mu[np.argsort(mu[:, 0])], atol=0.15)
    np.testing.assert_allclose(np.sort(gmm.weights), [1 / 6, 1 / 3, 1 / 2], atol=0.03)
    np.testing.assert_allclose(gmm.covs[order][:, 0, 0], 0.25, atol=0.06)
    assert ll > fit_gmm(X, 1, seed=0)[1]


def test_learned_prior_beats_uniform_on_a_known_preference():
    rng = np.random.default_rng(7)
    prior = prior_synthetic.learn(50, 6, rng, seed=7)
    acc = prior_synthetic.map_accuracy(prior, (8, 20), 300, 0.06, rng)
    for k, (learned, uniform) in acc.items():
        assert learned > uniform + 0.05, (k, learned, uniform)
    # and the prior itself ranks a preferred object (large blue) above a non-preferred one (small red)
    F = np.array([[0.15, 0.30, 0.90, 0.05, 0.2, 0, 0], [0.85, 0.15, 0.15, 0.03, 0.2, 0, 0]])
    p = prior.probabilities(F)
    assert p[0] > 3 * p[1]


def test_prior_without_data_is_uniform():
    np.testing.assert_allclose(OperatorPrior.fit([]).probabilities(np.zeros((4, 7))), 0.25)


def test_prior_file_round_trip_and_refusal(tmp_path):
    rng = np.random.default_rng(2)
    pr = OperatorPrior.fit(rng.normal(size=(30, 7)) * 0.1 + 0.5, n_components=2, operator="op3",
                           offered_features=rng.normal(size=(90, 7)) * 0.2 + 0.5)
    assert pr.base is not None
    path = str(tmp_path / "prior_op3.npz")
    pr.save(path)
    back = OperatorPrior.load(path)
    F = rng.normal(size=(5, 7)) * 0.1 + 0.5
    np.testing.assert_allclose(back.probabilities(F), pr.probabilities(F), rtol=1e-12)
    assert back.operator == "op3" and back.n_trials == 30
    bad = str(tmp_path / "bad.npz")
    np.savez(bad, metadata=np.array(json.dumps(dict(format="gaze_intent_nodes.prior", format_version=1,
                                                    features=["r", "g", "b", "radius", "height", "x", "y"],
                                                    floor=0.05, fitted=True))),
             weights=pr.gmm.weights, means=pr.gmm.means[:, :3], covs=pr.gmm.covs)
    with pytest.raises(ValueError, match=r"prior file .*bad.npz: means: shape"):
        OperatorPrior.load(bad)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"junk.npz: file"):
        OperatorPrior.load(str(tmp_path / "junk.npz"))


def test_fusion_file_round_trip_and_refusal(tmp_path):
    m = FusionModel(np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]), 0.7, 0.6, "naive.npz", 0.9, 0.3,
                    {"fit": "x"}, distance_cap_m=0.25)
    path = str(tmp_path / "fused.npz")
    m.save(path)
    back = FusionModel.load(path)
    np.testing.assert_array_equal(back.weights, m.weights)
    assert (back.horizon_s, back.kappa, back.gaze_model, back.window_s, back.aoi_window_s,
            back.distance_cap_m) == (0.7, 0.6, "naive.npz", 0.9, 0.3, 0.25)
    assert back.gaze_model_path(path) == str(tmp_path / "naive.npz")
    meta = json.loads(str(np.load(path)["metadata"]))
    for fld, value in (("kappa", 1.5), ("horizon_s", -1), ("aoi_window_s", None), ("features", ["gaze"]),
                       ("format", "other"), ("distance_cap_m", 0), ("format_version", 1)):
        bad = dict(meta, **{fld: value})
        p = str(tmp_path / ("bad_%s.npz" % fld))
        np.savez(p, weights=m.weights, metadata=np.array(json.dumps(bad)))
        with pytest.raises(ValueError, match=r"fusion model file .*bad_%s.npz: %s:" % (fld, fld)):
            FusionModel.load(p)
    p = str(tmp_path / "bad_weights.npz")
    np.savez(p, weights=np.array([1.0, np.nan, 0, 0, 0, 0, 0]), metadata=np.array(json.dumps(meta)))
    with pytest.raises(ValueError, match="weights"):
        FusionModel.load(p)
    p = str(tmp_path / "pickled.npz")
    np.savez(p, weights=np.array([{"a": 1}], dtype=object), metadata=np.array(json.dumps(meta)))
    with pytest.raises(ValueError, match="pickled.npz: weights"):
        FusionModel.load(p)


def test_gmm_density_matches_scipy():
    from scipy.stats import multivariate_normal
    g = Gmm(np.array([0.3, 0.7]), np.array([[0.0, 0.0], [1.0, 2.0]]),
            np.array([[[1.0, 0.2], [0.2, 0.5]], [[0.3, 0.0], [0.0, 2.0]]]))
    x = np.array([[0.5, 0.5], [1.0, -1.0]])
    want = np.log(0.3 * multivariate_normal(g.means[0], g.covs[0]).pdf(x)
                  + 0.7 * multivariate_normal(g.means[1], g.covs[1]).pdf(x))
    np.testing.assert_allclose(g.log_density(x), want, rtol=1e-10)
