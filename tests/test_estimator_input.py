"""Bad input to the intent estimator (issue 14, "An estimate that lies"): a Joy stamped in the future, AoI
samples with the wrong number of likelihoods, absurd likelihoods. Each is refused with the reason in the
estimate (input_status), never turns into a stale estimate sent as new or into NaN, and the estimator
recovers by itself. The core without ROS first, then the node over rclpy."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from gaze_intent_core import hmm
from gaze_intent_core.intent import estimator as E
from gaze_intent_core.intent import features as F
from gaze_intent_core.intent.features import GRASP_LAG_S

NAMES = ["a0", "a1", "a2", "b0", "b1", "b2", "R"]
KINDS = [0, 0, 0, 1, 1, 1, 2]
INDICES = [0, 1, 2, 0, 1, 2, 0]


def _model():
    from gaze_intent_core.intent.models import IntentModel

    rng = np.random.default_rng(7)
    dim = len(F.feature_names("semantic"))
    hmms = {}
    for k, name in enumerate(["pick", "place"]):
        X = np.clip(rng.normal(0.2 + 0.3 * k, 0.2, (300, dim)), 0, 1)
        X[:, -1] = k            # the grasp feature separates the two: a wrong grasp state shows in every score
        hmms[name] = hmm.GaussianHMM(2, n_iter=10, random_state=k).fit(X, [100, 200])
    return IntentModel("semantic", True, hmms, {}, model_id="toy")


MODEL = _model()


def _stream(n=400, seed=3):
    """(stamps, likelihoods, valid, joy states [(stamp, pressed)]): the trigger pressed from sample 150 on."""
    rng = np.random.default_rng(seed)
    t = 10.0 + 0.01 * np.arange(n)
    L = rng.dirichlet(np.ones(7), n)
    valid = rng.random(n) > 0.1
    joy = [(10.0 + k / 90.0, 10.0 + k / 90.0 >= t[150] - GRASP_LAG_S) for k in range(int(n * 0.9) + 1)]
    return t, L, valid, joy


def _feed(est, t, L, valid, joy, extra_joy=(), extra_at=-1, now=None):
    """Every sample (with the Joy states stamped up to 30 ms after it first, as a live graph delivers them);
    `extra_joy` goes in before sample `extra_at`. Returns the estimates."""
    out, j = [], 0
    for k in range(len(t)):
        if k == extra_at:
            for tj, p in extra_joy:
                est.on_joy(tj, p)
        while j < len(joy) and joy[j][0] <= t[k] + 0.03:
            est.on_joy(*joy[j])
            j += 1
        out.append(est.step(t[k], NAMES, KINDS, INDICES, L[k], bool(valid[k]), now=now))
    return out


def _estimator():
    return E.IntentEstimator(MODEL, window_s=0.9, kappa=0.0, rate_hz=100.0)


# -- the core ---------------------------------------------------------------------

def test_a_joy_stamped_in_the_future_does_not_poison_the_grasp_state():
    """The issue's probe: after one Joy message stamped far ahead, 150 of 150 estimates were wrong (the history
    was trimmed against the newest stamp). Without a clock it is kept but harms nothing: the history is trimmed
    against the stream's time, and the next 150 estimates equal those of an estimator that never saw it."""
    t, L, valid, joy = _stream()
    clean = _feed(_estimator(), t, L, valid, joy)
    poisoned = _feed(_estimator(), t, L, valid, joy, extra_joy=[(t[200] + 1000.0, False)], extra_at=200)
    wrong = sum(not np.array_equal(a.log_likelihoods, b.log_likelihoods) for a, b in zip(clean[200:350],
                                                                                         poisoned[200:350]))
    assert wrong == 0, "%d of 150 estimates after the future-stamped Joy differ" % wrong


def test_a_stamp_ahead_of_the_clock_is_refused():
    est = _estimator()
    with pytest.raises(E.InputError, match="ahead of the node's clock") as exc:
        est.on_joy(1100.0, True, now=100.0)
    assert exc.value.status == E.INPUT_BAD_STAMP and est.n_joy == 0
    est.on_joy(100.5, True, now=100.0)          # within STAMP_AHEAD_S: a clock that lags the messages a little
    assert est.n_joy == 1
    r = est.step(1100.0, NAMES, KINDS, INDICES, [0.5] * 7, True, now=100.0)
    assert r.input_status == E.INPUT_BAD_STAMP and r.window_samples == 0 and "ahead" in r.error
    assert est.window_samples == 0                                  # nothing entered the window
    assert est.step(100.0, NAMES, KINDS, INDICES, [0.5] * 7, True, now=100.0).window_samples == 1
    # late stamps are not refused: an old estimate is one the arbitration treats as stale by its stamp
    assert est.step(20.0, NAMES, KINDS, INDICES, [0.5] * 7, True, now=100.0).input_status == E.INPUT_OK


def _assert_refused(r, status):
    assert r.input_status == status
    assert r.winner == -1 and r.confidence == 0.0 and r.window_samples == 0
    assert np.all(r.log_likelihoods == -np.inf) and np.all(r.probabilities == 0.0)


def test_a_sample_with_the_wrong_number_of_likelihoods_is_refused_not_republished():
    """The issue's probe: a sample with 6 likelihoods for 7 AoIs was skipped silently and the last estimate went
    out again under the new stamp. It is refused and says so; the window is untouched."""
    t, L, valid, _ = _stream(200)
    valid[:] = True
    ref = _estimator()
    est = _estimator()
    for k in range(150):
        a = est.step(t[k], NAMES, KINDS, INDICES, L[k], True)
        ref.step(t[k], NAMES, KINDS, INDICES, L[k], True)
    assert a.winner != -1
    for bad in (L[150][:6], np.append(L[150], 0.1), []):
        r = est.step(t[150], NAMES, KINDS, INDICES, bad, True)
        _assert_refused(r, E.INPUT_BAD_SHAPE)
        assert "%d likelihoods for 7 AoIs" % len(bad) in r.error
        # an invalid sample is checked too: its likelihoods must still be one per AoI
        _assert_refused(est.step(t[150], NAMES, KINDS, INDICES, bad, False), E.INPUT_BAD_SHAPE)
    _assert_refused(est.step(t[150], NAMES[:6], KINDS, INDICES, L[150], True), E.INPUT_BAD_LAYOUT)
    for k in range(150, 200):                    # the window went on as if the refused samples never came
        a, b = est.step(t[k], NAMES, KINDS, INDICES, L[k], True), ref.step(t[k], NAMES, KINDS, INDICES, L[k], True)
        assert np.array_equal(a.log_likelihoods, b.log_likelihoods) and a.input_status == E.INPUT_OK


@pytest.mark.parametrize("value", [1e200, -0.1, 1.5, math.inf, -math.inf, math.nan, 1e-320 - 1.0])
def test_absurd_likelihoods_are_refused_and_the_next_estimates_are_the_clean_ones(value):
    """The issue's probe: finite but absurd likelihoods (1e200) made the next 90 estimates NaN (probabilities
    summing to 0); negative values were accepted. The message documents [0, 1]: anything else is refused,
    and the estimates after it are those of a stream without that sample."""
    t, L, valid, joy = _stream(300)
    bad_L = L.copy()
    bad_L[100, 2] = value
    skipped = valid.copy()
    skipped[100] = False                     # the reference: sample 100 never entered the window
    clean = _feed(_estimator(), t, L, skipped, joy)
    got = _feed(_estimator(), t, bad_L, valid, joy)
    if valid[100]:
        _assert_refused(got[100], E.INPUT_OUT_OF_RANGE)
        assert "likelihood 2 is" in got[100].error
    else:
        assert got[100].input_status == E.INPUT_OK           # an invalid sample's values are never read
    for a, b in zip(clean[101:], got[101:]):
        assert np.array_equal(a.log_likelihoods, b.log_likelihoods)
        assert not np.isnan(b.probabilities).any() and not np.isnan(b.log_likelihoods).any()
    # the bounds themselves are in range
    est = _estimator()
    for row in ([0.0] * 7, [1.0] * 7):
        assert est.step(1.0, NAMES, KINDS, INDICES, row, True).input_status == E.INPUT_OK


def _assert_sane(r):
    assert not np.isnan(r.log_likelihoods).any() and not np.isnan(r.probabilities).any()
    assert np.all(r.probabilities >= 0)
    s = r.probabilities.sum()
    assert s == 0.0 or abs(s - 1.0) < 1e-9
    assert r.winner == -1 or 0 <= r.winner < len(r.intent_names)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=9),
                          st.booleans()), min_size=1, max_size=30))
def test_no_input_the_message_can_carry_gives_nan_or_breaks_the_estimator(samples):
    """Any float64 arrays of any length: every estimate is scored or refused, never NaN, and good samples after
    them are scored as by an estimator that never saw the bad ones."""
    est, ref = _estimator(), _estimator()
    good = np.full(7, 0.3)
    for k, (lik, valid) in enumerate(samples):
        r = est.step(1.0 + 0.01 * k, NAMES, KINDS, INDICES, lik, valid)
        _assert_sane(r)
        ok = len(lik) == 7 and (not valid or all(0.0 <= x <= 1.0 for x in lik))
        assert (r.input_status == E.INPUT_OK) == ok
        if ok:
            ref.step(1.0 + 0.01 * k, NAMES, KINDS, INDICES, lik, valid)
    a, b = est.step(2.0, NAMES, KINDS, INDICES, good, True), ref.step(2.0, NAMES, KINDS, INDICES, good, True)
    _assert_sane(a)
    assert np.array_equal(a.log_likelihoods, b.log_likelihoods)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")     # the absurd model's overflows, on purpose
def test_a_model_that_cannot_score_a_sample_restarts_the_window_instead_of_sending_nan():
    """In-range input a model's densities cannot represent (every state's log-density -inf, here a model whose
    means are absurd) turned the window NaN for W samples; the scorer is restarted and the estimate refused."""
    from gaze_intent_core.intent.models import IntentModel

    hmms = {}
    for name, h in MODEL.hmms.items():
        c = hmm.GaussianHMM(h.n_components, min_covar=h.min_covar)
        c.startprob_, c.transmat_, c._covars_ = h.startprob_, h.transmat_, h._covars_
        c.means_ = h.means_ + 1e200
        hmms[name] = c
    est = E.IntentEstimator(IntentModel("semantic", True, hmms, {}, model_id="absurd"), window_s=0.9)
    for k in range(5):
        r = est.step(1.0 + 0.01 * k, NAMES, KINDS, INDICES, [0.5] * 7, True)
        _assert_sane(r)
        _assert_refused(r, E.INPUT_OUT_OF_RANGE)
        assert "window restarted" in r.error


# -- the node -----------------------------------------------------------------------

def _aoi_msg(t, lik, valid=True):
    from gaze_intent_msgs.msg import AoiLikelihoods

    m = AoiLikelihoods(names=NAMES, object_names=NAMES, kinds=KINDS, indices=INDICES, likelihoods=list(lik),
                       visible_fraction=[1.0] * 7, valid=valid, sigma_deg=2.0)
    m.header.stamp.sec, m.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9))
    return m


def _joy_msg(t, pressed):
    from sensor_msgs.msg import Joy

    m = Joy(buttons=[int(pressed)])
    m.header.stamp.sec, m.header.stamp.nanosec = int(t), int(round((t - int(t)) * 1e9))
    return m


@pytest.fixture
def node_env(ros, tmp_path):
    """The estimator node on sim time (a test /clock at 100 s) with the toy model, and a helper's publishers."""
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Joy
    from gaze_intent_msgs.msg import AoiLikelihoods, IntentEstimate
    from gaze_intent_core.intent.models import save_model
    from gaze_intent_nodes.nodes.intent_estimator import IntentEstimatorNode
    from gaze_intent_nodes.qos import CLOCK, STREAM

    save_model(str(tmp_path / "toy.npz"), MODEL)
    node = ros.add(IntentEstimatorNode(context=ros.context, parameter_overrides=[
        Parameter("model_kind", value="semantic"), Parameter("model_file", value=str(tmp_path / "toy.npz")),
        Parameter("use_sim_time", value=True)]))
    helper = ros.node("input_helper")
    got = []
    helper.create_subscription(IntentEstimate, "/intent/estimate", got.append, STREAM)
    pubs = {"aoi": helper.create_publisher(AoiLikelihoods, "/gaze/aoi", STREAM),
            "joy": helper.create_publisher(Joy, "/teleop/controller/joy", STREAM),
            "clock": helper.create_publisher(Clock, "/clock", CLOCK)}
    clock = Clock()
    clock.clock.sec = 100
    assert ros.spin_until(lambda: pubs["aoi"].get_subscription_count() and pubs["joy"].get_subscription_count()
                          and node.pub.get_subscription_count() and pubs["clock"].get_subscription_count(), 10.0)
    pubs["clock"].publish(clock)
    assert ros.spin_until(lambda: node.get_clock().now().nanoseconds == 100 * 10 ** 9, 10.0)
    return node, pubs, got


def test_node_refuses_a_joy_stamped_ahead_of_its_sim_clock_and_counts_it(ros, node_env):
    node, pubs, got = node_env
    pubs["joy"].publish(_joy_msg(1100.0, True))       # the probe: 1000 s in the future
    pubs["joy"].publish(_joy_msg(100.0, False))
    assert ros.spin_until(lambda: node.diag.counts.get("/teleop/controller/joy: bad_stamp") == 1
                          and node.core.n_joy == 1, 10.0), (node.diag.counts, node.core.n_joy)


def test_node_sends_a_refused_sample_as_an_estimate_that_says_so(ros, node_env):
    """The issue's probe: an AoI sample with 6 likelihoods for 7 AoIs gave the last estimate again under its
    stamp. Now the estimate for it carries input_status INPUT_BAD_SHAPE and no scores; 1e200 gives
    INPUT_OUT_OF_RANGE; a stamp 1000 s ahead of the sim clock INPUT_BAD_STAMP; good samples are scored."""
    from gaze_intent_msgs.msg import IntentEstimate

    node, pubs, got = node_env
    rng = np.random.default_rng(1)
    probes = [(100.0 + 0.01 * k, rng.dirichlet(np.ones(7)), IntentEstimate.INPUT_OK) for k in range(20)]
    probes += [(100.2, [0.1] * 6, IntentEstimate.INPUT_BAD_SHAPE),
               (100.21, [1e200] + [0.1] * 6, IntentEstimate.INPUT_OUT_OF_RANGE),
               (1100.0, [0.1] * 7, IntentEstimate.INPUT_BAD_STAMP),
               (100.22, [0.1] * 7, IntentEstimate.INPUT_OK)]
    for k, (t, lik, _) in enumerate(probes):
        pubs["aoi"].publish(_aoi_msg(t, lik))
        assert ros.spin_until(lambda: len(got) == k + 1, 10.0), "no estimate for probe %d" % k
    assert [m.input_status for m in got] == [s for _, _, s in probes]
    for m in got[20:23]:
        assert m.winner == IntentEstimate.NONE and not m.confident and m.window_samples == 0
        assert all(x == -math.inf for x in m.log_likelihoods) and all(p == 0.0 for p in m.probabilities)
    assert got[19].window_samples == 20 and got[23].window_samples == 21      # the window went on
    assert node.diag.counts == {"/gaze/aoi: bad_shape": 1, "/gaze/aoi: out_of_range": 1, "/gaze/aoi: bad_stamp": 1}
