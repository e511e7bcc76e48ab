"""Intent estimation (paper §4): features, extraction, training, metrics, fixation
baseline, node start-up refusals, and live/offline agreement."""
import json

import numpy as np
import pytest

from gaze_intent_core import hmm
from gaze_intent_core.intent import features as F
from gaze_intent_experiments.intent import synthetic as S
from gaze_intent_experiments.intent.dataset import grasp_at, load_trials, read_bag
from gaze_intent_core.intent.features import GRASP_LAG_S
from gaze_intent_core.intent.decision import NONE, decide
from gaze_intent_core.intent.fixation import fixation_predictions
from gaze_intent_core.intent.metrics import Tally, accuracy_predictability


def layout_of(n, m, order=None):
    names = ["a%d" % i for i in range(n)] + ["b%d" % j for j in range(m)] + ["R"]
    kinds = [0] * n + [1] * m + [2]
    idx = list(range(n)) + list(range(m)) + [0]
    order = order or list(range(len(names)))
    return F.AoiLayout.from_fields([names[k] for k in order], [kinds[k] for k in order], [idx[k] for k in order]), order


# -- features --------------------------------------------------------------------

def test_semantic_arrangement_n3_and_naive_order_by_message_fields():
    order = [6, 3, 0, 4, 1, 5, 2]           # R b0 a0 b1 a1 b2 a2 in the message
    lay, order = layout_of(3, 3, order)
    canon = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7])   # a0 a1 a2 b0 b1 b2 R
    row = canon[order]
    X = F.naive_features(row, [1.0], lay)
    assert np.allclose(X[0], list(canon) + [1.0])
    sem = F.semantic_features(row, [1.0], lay)
    assert list(sem) == ["pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"]
    assert np.allclose(sem["pick_1"][0], [0.2, 0.1 + 0.3, 0.4 + 0.5 + 0.6, 0.7, 1.0])   # eq. 2
    assert np.allclose(sem["place_2"][0], [0.6, 0.4 + 0.5, 0.1 + 0.2 + 0.3, 0.7, 1.0])  # eq. 3
    nogs = F.semantic_features(row, [1.0], lay, grasp_state=False)
    assert nogs["pick_1"].shape == (1, 4) and np.allclose(nogs["pick_1"][0], sem["pick_1"][0, :4])
    assert F.naive_features(row, [0.0], lay, grasp_state=False).shape == (1, 7)


def test_semantic_n5_m4_and_naive_refuses():
    lay, _ = layout_of(5, 4, None)
    L = np.arange(10, dtype=float)[None, :] / 10   # a0..a4 = 0..0.4, b0..b3 = 0.5..0.8, R = 0.9
    sem = F.FeatureBuilder("semantic").build(L, [0.0], lay)
    assert len(sem) == 9 and "pick_4" in sem and "place_3" in sem
    assert np.allclose(sem["pick_4"][0], [0.4, 0.0 + 0.1 + 0.2 + 0.3, 0.5 + 0.6 + 0.7 + 0.8, 0.9, 0.0])
    assert np.allclose(sem["place_0"][0], [0.5, 0.6 + 0.7 + 0.8, 1.0, 0.9, 0.0])
    with pytest.raises(ValueError, match="naive model needs 3"):
        F.FeatureBuilder("naive").build(L, [0.0], lay)


def test_layout_refuses_duplicates_and_gaps():
    with pytest.raises(ValueError, match="two AoIs"):
        F.AoiLayout.from_fields(["a", "b", "c", "R"], [0, 0, 1, 2], [0, 0, 0, 0])
    with pytest.raises(ValueError, match="not 0.."):
        F.AoiLayout.from_fields(["a", "b", "R"], [0, 1, 2], [1, 0, 0])


def test_window_length_is_rounded_product():
    assert F.window_length(0.9, 100.0) == 90 and F.window_length(1.3, 100.0) == 130
    assert [F.window_length(w, 100.0) for w in (0.3, 0.7, 1.1, 2.0)] == [30, 70, 110, 200]
    assert F.window_length(0.125, 100.0) == 13 and F.window_length(0.9, 120.0) == 108   # halves up
    for bad in ((0.0, 100.0), (0.9, 0.0), (0.001, 100.0), (float("nan"), 100.0)):
        with pytest.raises(ValueError):
            F.window_length(*bad)


def test_window_bounds_last_w_valid_samples():
    valid = np.array([1, 1, 0, 0, 1, 1, 1, 0, 1, 1], bool)
    s, e = F.window_bounds(valid, 3)             # the last 3 valid samples, invalid ones not counted
    # sample 6: valid samples 0, 1, 4, 5, 6 so far -> the last three (valid idx 2..4 = samples 4, 5, 6)
    assert (s[6], e[6]) == (2, 5)
    assert (s[3], e[3]) == (0, 2)                # sample 3 is invalid: the window of sample 1 (only 2 so far)
    assert (s[7], e[7]) == (s[6], e[6])          # an invalid sample repeats the last valid sample's window
    assert list(e - s) == [1, 2, 2, 2, 3, 3, 3, 3, 3, 3]
    s0, e0 = F.window_bounds(np.zeros(4, bool), 3)
    assert list(e0 - s0) == [0, 0, 0, 0]         # nothing valid yet: empty windows


# -- scoring: the window rule through hmm.score_windows and the live estimator ----------

def _toy_model(kind):
    from gaze_intent_core.intent.models import IntentModel

    rng = np.random.default_rng(7)
    names = ["pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"] if kind == "naive" else ["pick", "place"]
    dim = len(F.feature_names(kind))
    hmms = {}
    for k, name in enumerate(names):
        X = np.clip(rng.normal(0.2 + 0.1 * k, 0.2, (300, dim)), 0, 1)
        hmms[name] = hmm.GaussianHMM(3, n_iter=10, random_state=k).fit(X, [100, 200])
    return IntentModel(kind, True, hmms, {}, model_id="toy")


def _toy_stream(n=400, seed=3):
    from gaze_intent_experiments.intent.dataset import AoiStream

    rng = np.random.default_rng(seed)
    lay, _ = layout_of(3, 3)
    t = 10.0 + np.cumsum(rng.uniform(0.005, 0.015, n))      # irregular stamps: they do not matter
    t[200:] += 3.0                                           # a 3 s gap: the window still holds W samples
    valid = rng.random(n) > 0.15
    valid[:5] = False                                        # nothing valid at first: no prediction
    valid[5] = True
    valid[120:170] = False                                   # a long loss of tracking
    L = np.where(valid[:, None], rng.dirichlet(np.ones(7), n), 0.0)
    grasp = (np.arange(n) > 250).astype(float)
    return AoiStream(lay, t, L, valid, grasp)


@pytest.mark.parametrize("kind", ["semantic", "naive"])
def test_stream_scores_are_the_score_of_the_last_w_valid_samples(kind):
    """Offline scores (hmm.score_windows) == GaussianHMM.score of the rule's window, for several Δt."""
    from gaze_intent_core.intent.scoring import StreamScores

    model, st = _toy_model(kind), _toy_stream()
    ks = np.arange(len(st))
    vi = np.flatnonzero(st.valid)
    feats = model.builder.build(st.likelihoods[vi], st.grasp[vi], st.layout)
    sc = StreamScores(model, st, ks, 0.5, 100.0)
    for window_s in (0.2, 0.5):
        w = F.window_length(window_s, 100.0)
        LL, n = sc.logliks(window_s)
        for k in ks:
            e = int(st.valid[:k + 1].sum())
            assert n[k] == min(e, w)
            if e == 0:
                assert np.all(LL[k] == -np.inf)
                continue
            for j, name in enumerate(sc.intents):
                ref = model.hmm_for(name).score(feats[name][max(e - w, 0):e])
                assert LL[k, j] == pytest.approx(ref, rel=1e-9, abs=1e-9)
    # a part of the stream gives the same numbers as the whole (the tables are cut exactly)
    part = np.arange(300, 400)
    LLp, n_p = StreamScores(model, st, part, 0.5, 100.0).logliks(0.5)
    LLa, n_a = sc.logliks(0.5)
    assert np.array_equal(n_p, n_a[part]) and np.allclose(LLp, LLa[part], rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match="longer than the tables"):
        sc.logliks(0.6)


def _run_core(model, st, window_s, kappa):
    """Every sample of a stream through IntentEstimator (live) and StreamScores (offline)."""
    from gaze_intent_core.intent.estimator import IntentEstimator
    from gaze_intent_core.intent.scoring import StreamScores

    est = IntentEstimator(model, window_s=window_s, kappa=kappa, rate_hz=100.0)
    # the stream's grasp state as joy states at its changes (the estimator reads the trigger
    # GRASP_LAG_S before each AoI stamp, as extraction does when it builds st.grasp)
    est.on_joy(st.t[0] - 1.0 - GRASP_LAG_S, bool(st.grasp[0]))
    for k in np.flatnonzero(np.diff(st.grasp)) + 1:
        est.on_joy(float(st.t[k]) - GRASP_LAG_S, bool(st.grasp[k]))
    lay = st.layout
    kinds = [0 if c in lay.pick else 1 if c in lay.place else 2 for c in range(lay.width)]
    idx = [lay.pick.index(c) if c in lay.pick else lay.place.index(c) if c in lay.place else 0
           for c in range(lay.width)]
    live = [est.step(float(st.t[k]), lay.names, kinds, idx, st.likelihoods[k], bool(st.valid[k]))
            for k in range(len(st))]
    pred, LL, n = StreamScores(model, st, np.arange(len(st)), window_s, 100.0).predictions(window_s, kappa)
    return est, live, pred, LL, n


def _assert_same(live, pred, LL, n):
    assert [e.window_samples for e in live] == list(n)
    got = np.array([e.log_likelihoods for e in live])
    fin = np.isfinite(LL)
    assert np.array_equal(fin, np.isfinite(got))
    err = np.abs(got[fin] - LL[fin]) / np.maximum(1.0, np.abs(LL[fin]))
    assert err.max() < 1e-9, (err.max(), np.argwhere(np.abs(got - LL) > 1e-6)[:5])
    assert [e.winner for e in live] == list(pred)
    return got


@pytest.mark.parametrize("kind", ["semantic", "naive"])
def test_live_estimator_core_equals_offline_sample_for_sample(kind):
    """IntentEstimator (hmm.SlidingWindowScorer) == StreamScores (hmm.score_windows), no ROS."""
    model, st = _toy_model(kind), _toy_stream()
    est, live, pred, LL, n = _run_core(model, st, 0.4, -1e9)
    assert est.window == 40
    assert max(n) == 40 and n[180] == 40                     # full windows across the loss and the gap
    fin = np.isfinite(LL)
    assert not fin[:5].any() and fin[5:].all()               # no prediction before the first valid sample
    got = _assert_same(live, pred, LL, n)
    assert np.array_equal(got[130], got[119])                # samples in the loss repeat the last window


@pytest.mark.parametrize("kind", ["semantic", "naive"])
def test_live_estimator_core_equals_offline_with_trained_models(trained, kind):
    """The same with trained GHMMs on a synthetic session: their densities span hundreds of
    orders of magnitude between states (the node/offline agreement test's data, without ROS)."""
    from gaze_intent_experiments.intent.dataset import streams_from_messages
    from gaze_intent_core.intent.models import load_model

    msgs = S.to_messages(S.session(S.SessionSpec(trials=2, participant="op3", seed=11, blink_prob=0.02)))
    st = streams_from_messages(msgs["aoi"][:700], msgs["joy"])[0]
    _, live, pred, LL, n = _run_core(load_model(str(trained / (kind + ".npz"))), st, 0.9, 0.0)
    _assert_same(live, pred, LL, n)


# -- extraction ------------------------------------------------------------------

def test_samples_without_a_layout_are_not_a_stream():
    """Before the eye tracker has a scene it publishes invalid samples with no AoI names
    (STATUS_NO_SCENE): extraction leaves them out instead of failing on the empty layout."""
    from gaze_intent_msgs.msg import AoiLikelihoods
    from gaze_intent_experiments.intent.dataset import streams_from_messages

    msgs = S.to_messages(S.session(S.SessionSpec(trials=1, participant="op3", seed=2)))
    first = msgs["aoi"][0]
    early = AoiLikelihoods(valid=False, status=AoiLikelihoods.STATUS_NO_SCENE)
    early.header.stamp.sec, early.header.stamp.nanosec = first.header.stamp.sec - 1, first.header.stamp.nanosec
    with_early = streams_from_messages([early] + msgs["aoi"], msgs["joy"])
    plain = streams_from_messages(msgs["aoi"], msgs["joy"])
    assert len(with_early) == len(plain) == 1
    assert np.array_equal(with_early[0].t, plain[0].t)


def test_extraction_labels_grasp_alignment_invalid(tmp_path):
    spec = S.SessionSpec(trials=4, participant="op7", column_order=(6, 3, 0, 4, 1, 5, 2), blink_prob=0.01, seed=3)
    data = S.session(spec)
    S.write_bag(tmp_path / "bag", spec, data)
    bag = read_bag(str(tmp_path / "bag"))
    assert bag.participant == "op7" and len(bag.trials) == 4 and len(bag.streams) == 1
    st = bag.streams[0]
    assert st.layout.pick == (2, 4, 6) and st.layout.effector == 0
    assert len(st) == len(data["aoi"]) and st.valid.sum() == sum(f["valid"] for _, f in data["aoi"]) < len(st)
    assert np.all(st.likelihoods[~st.valid] == 0)
    for tr, (i, j) in zip(bag.trials, data["truth"]):
        assert [p.label for p in tr.phases] == ["pick_%d" % i, "place_%d" % j] and tr.clean
        pick, place = tr.phases
        # phases are cut GRASP_LAG_S after the grasp event (features.GRASP_LAG_S)
        t_cut = tr.t_grasp + GRASP_LAG_S
        assert st.t[pick.i0] >= tr.t_start and st.t[pick.i1 - 1] < t_cut <= st.t[place.i0]
        # grasp state by stamp: released during the pick, pressed during the place phase (after the
        # first joy sample following the grasp: joy is 90 Hz on its own clock)
        assert st.grasp[pick.i0:pick.i1].max() == 0.0
        assert st.grasp[place.i0 + 2:place.i1 - 2].min() == 1.0
    assert st.t[0] < bag.trials[0].t_start - 0.5          # the continuous stream reaches before the trial


def test_grasp_at_latest_at_or_before():
    g = grasp_at([0.0, 1.0, 1.5, 2.0, 3.0], [2.0, 1.0, 0.5], [0.0, 1.0, 0.0])
    assert list(g) == [0.0, 1.0, 1.0, 0.0, 0.0]     # at 0.0 no joy yet; at 2.0 the joy stamped 2.0 counts


# -- metrics, decision, fixation ---------------------------------------------------

def test_metrics_definitions_on_hand_made_predictions():
    acc, pred = accuracy_predictability("pick_0", [None, None, "pick_1", "pick_0", "pick_0", None, "pick_0", None])
    assert acc == pytest.approx(3 / 4) and pred == pytest.approx(4 / 8)
    acc, pred = accuracy_predictability("place_1", [None, None])
    assert np.isnan(acc) and pred == 0.0
    t = Tally(["pick_0", "pick_1"])
    t.add("pick_0", ["pick_0", "pick_1", None, None])
    t.add("pick_1", ["pick_1", "pick_1"])
    s = t.summary()
    assert s["accuracy"] == pytest.approx(3 / 4) and s["predictability"] == pytest.approx(4 / 6)   # pooled
    assert s["confusion"] == [[1, 1], [0, 2]] and s["no_prediction"] == [2, 0]
    assert s["per_intention"]["pick_0"]["accuracy"] == 0.5 and s["per_intention"]["pick_1"]["predictability"] == 1.0


def test_decide_kappa_and_confidence():
    w, p, c = decide([-5.0, 3.0, 1.0], 10, 0.0)
    assert w == 1 and p.sum() == pytest.approx(1.0) and 0.33 < c < 0.9       # softmax of ll / N, not 0/1
    assert decide([-5.0, -1.0], 10, 0.0)[0] == NONE
    assert decide([-np.inf, -np.inf], 0, 0.0)[0] == NONE


def test_fixation_baseline_on_hand_made_stream():
    lay, _ = layout_of(3, 3)
    t = np.arange(0, 2.0, 0.1)
    L = np.zeros((len(t), 7))
    L[:8, 0] = 0.9          # a0 for 0.0 .. 0.7
    L[8:12, 6] = 0.9        # R for 0.8 .. 1.1
    L[12:, 4] = 0.9         # b1 from 1.2
    valid = np.ones(len(t), bool)
    valid[15] = False       # a blink inside the b1 fixation is skipped, not a break
    p = fixation_predictions(t, L, valid, lay, 0.5)
    assert p[:5] == [None] * 5 and p[5:8] == ["pick_0"] * 3      # onset 0.0 <= t - 0.5 from t = 0.5
    assert p[8:12] == [None] * 4                                   # the gripper is no intention
    assert p[12:17] == [None] * 5 and p[17:] == ["place_1"] * 3   # onset 1.2, predicted from 1.7


# -- training and evaluation on synthetic bags -------------------------------------

def _bags(root, label_noise=0.0, share=0.9, trials=10):
    for k, op in enumerate(["op1", "op2", "op3"]):
        S.write_bag(root / ("%s_lu" % op), S.SessionSpec(trials=trials, participant=op, seed=k, target_share=share,
                                                          label_noise=label_noise))
    S.write_bag(root / "op3_tri", S.SessionSpec(trials=5, participant="op3", seed=9, target_share=share,
                                                configuration="triangle", label_noise=label_noise))
    return str(root)


CFG = dict(training_operators=["op1", "op2"], train_configuration="lined_up",
           split=dict(train_trials=6, test_trials={"lined_up": {"op1": 2, "op2": 2, "op3": 10},
                                                   "triangle": {"op3": 5}}),
           n_states={"naive": 5, "semantic": 4}, restarts=1, n_iter=30, tol=0.1, min_covar=1e-3, seed=1,
           window_s=0.9, kappa=0.0)


def _train_eval(tmp_path, label_noise):
    from gaze_intent_experiments.intent.evaluate import run
    from gaze_intent_core.intent.models import save_model
    from gaze_intent_experiments.intent.train import train_model, training_trials

    bags = _bags(tmp_path / "bags", label_noise)
    train = training_trials(load_trials(bags), CFG)
    for name in ("semantic", "naive"):
        save_model(str(tmp_path / "models" / (name + ".npz")), train_model(name, train, CFG, log=lambda *a: None))
    return run(bags, str(tmp_path / "models"), str(tmp_path / "report"), CFG, sweep=(0.5, 1.3), log=lambda *a: None)


def test_training_on_separable_data_scores_high(tmp_path):
    m = _train_eval(tmp_path, 0.0)
    assert m["semantic"]["lined_up"]["accuracy"] > 0.8
    assert m["naive"]["lined_up"]["accuracy"] > 0.6
    assert m["semantic"]["triangle"]["predictability"] > 0.5
    saved = json.loads((tmp_path / "report" / "metrics.json").read_text())
    for name in ("semantic", "naive", "fixation_0.5", "fixation_2.0"):
        for c in ("lined_up", "triangle"):
            b = saved[name][c]
            assert 0 <= b["predictability"] <= 1 and len(b["confusion"]) == len(b["labels"])
    assert set(saved["window_sweep"]["semantic"]["lined_up"]) == {"0.5", "0.9", "1.3"}
    assert (tmp_path / "report" / "report.md").read_text().count("![") >= 4


def test_training_on_shuffled_labels_is_near_chance(tmp_path):
    m = _train_eval(tmp_path, 1.0)
    # the grasp state still tells pick from place: chance is 1/3 (§4.4)
    assert m["semantic"]["lined_up"]["accuracy"] < 0.55


# -- the node: refusals and live/offline agreement ----------------------------------

@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    from gaze_intent_core.intent.models import save_model
    from gaze_intent_experiments.intent.train import train_model, training_trials

    root = tmp_path_factory.mktemp("node")
    spec = S.SessionSpec(trials=14, participant="op1", seed=5, blink_prob=0.01)
    S.write_bag(root / "bags" / "b", spec)
    train = training_trials(load_trials(str(root / "bags")), dict(CFG, split=dict(train_trials=14)))
    for name in ("semantic", "naive"):
        save_model(str(root / (name + ".npz")), train_model(name, train, CFG, log=lambda *a: None))
    return root


def _node(ros, **params):
    from rclpy.parameter import Parameter

    from gaze_intent_nodes.nodes.intent_estimator import IntentEstimatorNode

    return IntentEstimatorNode(context=ros.context,
                               parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


def _feeder(ros, node, name):
    """A helper node wired to the estimator: (estimates received, AoI publisher, Joy publisher)."""
    from gaze_intent_msgs.msg import AoiLikelihoods, IntentEstimate
    from sensor_msgs.msg import Joy

    from gaze_intent_nodes.qos import STREAM

    helper = ros.node(name)
    got = []
    helper.create_subscription(IntentEstimate, "/intent/estimate", got.append, STREAM)
    pub_aoi = helper.create_publisher(AoiLikelihoods, "/gaze/aoi", STREAM)
    pub_joy = helper.create_publisher(Joy, "/teleop/controller/joy", STREAM)
    assert ros.spin_until(lambda: pub_aoi.get_subscription_count() and pub_joy.get_subscription_count()
                          and node.pub.get_subscription_count(), 10.0)
    return got, pub_aoi, pub_joy


def test_node_refuses_bad_model_file_and_feature_mismatch(ros, trained, tmp_path):
    bad = tmp_path / "garbage.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable"):
        _node(ros, model_kind="semantic", model_file=str(bad))
    with pytest.raises(ValueError, match="naive model"):
        _node(ros, model_kind="semantic", model_file=str(trained / "naive.npz"))
    # a semantic bank whose HMMs were trained on 4 features but whose metadata claims the 5-D arrangement
    from gaze_intent_core.intent.models import load_model

    m = load_model(str(trained / "semantic.npz"))
    cut = {}
    for name, h in m.hmms.items():
        c = hmm.GaussianHMM(h.n_components, min_covar=h.min_covar)
        c.startprob_, c.transmat_, c.means_, c._covars_ = h.startprob_, h.transmat_, h.means_[:, :4], h._covars_[:, :4]
        cut[name] = c
    hmm.ModelBank(cut, feature_names=F.feature_names("semantic", False), window_s=0.9,
                  metadata=dict(m.metadata)).save(str(tmp_path / "mismatch.npz"))   # metadata: grasp_state true
    with pytest.raises(ValueError, match="HMMs have 4 features, the semantic arrangement has 5"):
        _node(ros, model_kind="semantic", model_file=str(tmp_path / "mismatch.npz"))
    # the right number of features under other names (columns swapped)
    names = F.feature_names("semantic")
    hmm.ModelBank(m.hmms, feature_names=[names[1], names[0]] + names[2:], window_s=0.9,
                  metadata=dict(m.metadata)).save(str(tmp_path / "swapped.npz"))
    with pytest.raises(ValueError, match="feature_names .* do not match"):
        _node(ros, model_kind="semantic", model_file=str(tmp_path / "swapped.npz"))
    # a valid hmm file that is not an intent model
    m.hmms["pick"].save(str(tmp_path / "single.npz"), feature_names=names, window_s=0.9)
    with pytest.raises(ValueError, match="format None"):
        _node(ros, model_kind="semantic", model_file=str(tmp_path / "single.npz"))
    with pytest.raises(FileNotFoundError):
        _node(ros, model_kind="semantic", model_file=str(tmp_path / "absent.npz"))


def test_run_node_exits_2_on_bad_model(trained, tmp_path):
    import subprocess
    import sys

    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"xx")
    r = subprocess.run([sys.executable, "-c", "from gaze_intent_nodes.nodes.intent_estimator import main; "
                        "raise SystemExit(main())", "--ros-args", "-p", "model_file:=%s" % bad],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "not a readable" in r.stderr


@pytest.mark.parametrize("kind", ["semantic", "naive"])
def test_node_agrees_with_offline_scorer(ros, trained, tmp_path, kind):
    """The same AoI/joy messages through the node in-process and through the offline scorer."""
    from gaze_intent_experiments.intent.dataset import streams_from_messages
    from gaze_intent_core.intent.models import load_model
    from gaze_intent_core.intent.scoring import StreamScores

    spec = S.SessionSpec(trials=2, participant="op3", seed=11, blink_prob=0.02)
    msgs = S.to_messages(S.session(spec))
    aoi, joy = msgs["aoi"][:700], msgs["joy"]
    node = ros.add(_node(ros, model_kind=kind, model_file=str(trained / (kind + ".npz")), window_s=0.9))
    got, pub_aoi, pub_joy = _feeder(ros, node, "feeder")
    ji = 0
    key = lambda s: s.sec + s.nanosec * 1e-9   # noqa: E731
    for k, m in enumerate(aoi):
        # joy up to this AoI's stamp first (what a live graph delivers in time)
        while ji < len(joy) and key(joy[ji].header.stamp) <= key(m.header.stamp):
            pub_joy.publish(joy[ji])
            ji += 1
        assert ros.spin_until(lambda: node.core.n_joy == ji, 5.0)
        n_before = len(got)
        pub_aoi.publish(m)
        assert ros.spin_until(lambda: len(got) > n_before, 5.0), "no estimate for sample %d" % k
    model = load_model(str(trained / (kind + ".npz")))
    stream = streams_from_messages(aoi, joy[:ji])[0]
    assert (~stream.valid).sum() > 10 and stream.valid.sum() > 3 * 90   # skipped samples, full windows
    assert node.core.core.window == 90                        # 0.9 s at the default 100 Hz
    sc = StreamScores(model, stream, np.arange(len(stream)), 0.9, 100.0)
    pred, LL, n = sc.predictions(0.9, 0.0)
    assert len(got) == len(aoi)
    assert [g.window_samples for g in got] == list(n)
    live = np.array([g.log_likelihoods for g in got])
    both = np.isfinite(LL)
    assert np.array_equal(both, np.isfinite(live))
    err = np.abs(live[both] - LL[both]) / np.maximum(1.0, np.abs(LL[both]))
    assert err.max() < 1e-9, (err.max(), np.argwhere(np.abs(live - LL) > 1e-6)[:5])
    assert [g.winner for g in got] == list(pred)
    assert list(got[0].intent_names) == sc.intents
    assert sum(g.confident for g in got) > 0.5 * len(got)


def test_node_serves_a_burst_in_order_when_polling(ros, trained):
    """At 1 kHz the node polls its queue in the callback (poll_period_s auto): a burst of AoI
    samples, published without spinning, gives one estimate per sample, in order, equal to the
    offline scorer's; a bad polling period is refused at start-up."""
    from gaze_intent_experiments.intent.dataset import streams_from_messages
    from gaze_intent_core.intent.models import load_model
    from gaze_intent_core.intent.scoring import StreamScores
    from gaze_intent_nodes.params import ParameterError

    with pytest.raises(ParameterError, match="poll_period_s"):
        _node(ros, model_kind="semantic", model_file=str(trained / "semantic.npz"), poll_period_s=0.5)
    spec = S.SessionSpec(trials=1, participant="op3", seed=12, blink_prob=0.02)
    msgs = S.to_messages(S.session(spec))
    aoi, joy = msgs["aoi"][:400], msgs["joy"]
    node = ros.add(_node(ros, model_kind="semantic", model_file=str(trained / "semantic.npz"), rate_hz=1000.0))
    assert node.poll_s == pytest.approx(0.8e-3)
    got, pub_aoi, pub_joy = _feeder(ros, node, "burst")
    for m in joy:
        pub_joy.publish(m)
    assert ros.spin_until(lambda: node.core.n_joy == len(joy), 5.0)
    for m in aoi:
        pub_aoi.publish(m)
    assert ros.spin_until(lambda: len(got) == len(aoi), 20.0), len(got)
    key = lambda s: (s.sec, s.nanosec)   # noqa: E731
    assert [key(g.header.stamp) for g in got] == [key(m.header.stamp) for m in aoi]
    model = load_model(str(trained / "semantic.npz"))
    stream = streams_from_messages(aoi, joy)[0]
    sc = StreamScores(model, stream, np.arange(len(stream)), 0.9, 1000.0)
    pred, LL, n = sc.predictions(0.9, 0.0)
    live = np.array([g.log_likelihoods for g in got])
    both = np.isfinite(LL)
    assert np.array_equal(both, np.isfinite(live)) and both.any()
    assert np.allclose(live[both], LL[both], rtol=1e-9, atol=1e-9)
    assert [g.winner for g in got] == list(pred)
