"""GaussianHMM: agreement with hmmlearn (test-only oracle), invariants, and
the degenerate data of this project (constant and binary features, short
sequences, unvisited states, long sequences)."""

import logging

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gaze_intent_core.hmm import GaussianHMM, NotFittedError, SlidingWindowScorer
from gaze_intent_core.hmm import gaussian_hmm as ghmm

import hmmlearn.hmm as hmmlearn_hmm  # test-only oracle (requirements-test.txt): missing is an error
logging.getLogger("hmmlearn").setLevel(logging.ERROR)

COV_TYPES = ["spherical", "diag", "full", "tied"]


def random_params(rng, cov_type, k, d):
    sp = rng.dirichlet(np.ones(k))
    tm = rng.dirichlet(np.ones(k), size=k)
    means = rng.normal(0.0, 2.0, (k, d))
    if cov_type == "spherical":
        cv = rng.uniform(0.3, 2.0, k)
    elif cov_type == "diag":
        cv = rng.uniform(0.3, 2.0, (k, d))
    elif cov_type == "full":
        a = rng.normal(size=(k, d, d))
        cv = a @ a.transpose(0, 2, 1) + 0.5 * np.eye(d)
    else:
        a = rng.normal(size=(d, d))
        cv = a @ a.T + 0.5 * np.eye(d)
    return sp, tm, means, cv


def with_params(model, params):
    model.startprob_, model.transmat_, model.means_, model.covars_ = params
    return model


def pair(params, cov_type, **kw):
    """Our model and hmmlearn's with the same parameters and settings."""
    k, d = params[2].shape
    theirs_kw = dict(kw)
    if cov_type in ("full", "tied") and np.ndim(kw.get("covars_prior", 1e-2)) == 0:
        # ours reads a scalar prior as c * I, hmmlearn adds it to every entry
        theirs_kw["covars_prior"] = kw.get("covars_prior", 1e-2) * np.eye(d)
    ours = with_params(GaussianHMM(k, cov_type, init_params="", **kw), params)
    theirs = with_params(hmmlearn_hmm.GaussianHMM(k, cov_type, init_params="", **theirs_kw), params)
    return ours, theirs


def data(rng, cov_type, k=3, d=3, lengths=(150, 1, 90, 60)):
    gen = with_params(GaussianHMM(k, cov_type), random_params(rng, cov_type, k, d))
    X, _ = gen.sample(sum(lengths), random_state=rng)
    return X, list(lengths)


# -- agreement with hmmlearn -------------------------------------------------

@pytest.mark.parametrize("cov_type", COV_TYPES)
def test_inference_matches_hmmlearn(cov_type):
    rng = np.random.default_rng(1)
    ours, theirs = pair(random_params(rng, cov_type, 3, 3), cov_type)
    X, lengths = data(rng, cov_type)

    assert ours.score(X, lengths) == pytest.approx(theirs.score(X, lengths), rel=1e-11)
    lp_o, post_o = ours.score_samples(X, lengths)
    lp_t, post_t = theirs.score_samples(X, lengths)
    assert lp_o == pytest.approx(lp_t, rel=1e-11)
    np.testing.assert_allclose(post_o, post_t, atol=1e-10)
    vo, path_o = ours.decode(X, lengths)
    vt, path_t = theirs.decode(X, lengths)
    assert vo == pytest.approx(vt, rel=1e-11)
    np.testing.assert_array_equal(path_o, path_t)
    np.testing.assert_array_equal(ours.predict(X, lengths), path_t)
    np.testing.assert_allclose(ours.covars_, theirs.covars_, rtol=1e-15)


@pytest.mark.parametrize("cov_type", COV_TYPES)
def test_fit_from_same_init_matches_hmmlearn(cov_type):
    rng = np.random.default_rng(2)
    X, lengths = data(rng, cov_type, lengths=(200, 150, 3, 100))
    init = random_params(rng, cov_type, 3, 3)
    ours, theirs = pair(init, cov_type, n_iter=8, tol=-np.inf)
    ours.fit(X, lengths)
    theirs.fit(X, lengths)

    assert ours.monitor_.iter == theirs.monitor_.iter == 8
    np.testing.assert_allclose(ours.monitor_.history, theirs.monitor_.history, rtol=1e-10)
    assert ours.monitor_.history[-1] > ours.monitor_.history[0] + 1.0  # EM did move
    assert ours.score(X, lengths) == pytest.approx(theirs.score(X, lengths), rel=1e-10)
    np.testing.assert_allclose(ours.startprob_, theirs.startprob_, atol=1e-9)
    np.testing.assert_allclose(ours.transmat_, theirs.transmat_, atol=1e-9)
    np.testing.assert_allclose(ours.means_, theirs.means_, atol=1e-8)
    compact = theirs._covars_ if cov_type != "spherical" else theirs._covars_.mean(axis=1)
    np.testing.assert_allclose(ours._covars_, compact, rtol=1e-8)


def test_fit_with_priors_matches_hmmlearn():
    rng = np.random.default_rng(3)
    X, lengths = data(rng, "diag", lengths=(120, 80))
    init = random_params(rng, "diag", 3, 3)
    kw = dict(startprob_prior=2.0, transmat_prior=1.5, means_prior=0.5, means_weight=3.0,
              covars_prior=0.2, covars_weight=4.0, n_iter=5, tol=-np.inf)
    ours, theirs = pair(init, "diag", **kw)
    ours.fit(X, lengths)
    theirs.fit(X, lengths)
    np.testing.assert_allclose(ours.monitor_.history, theirs.monitor_.history, rtol=1e-10)
    np.testing.assert_allclose(ours.means_, theirs.means_, atol=1e-9)
    np.testing.assert_allclose(ours._covars_, theirs._covars_, rtol=1e-9)
    np.testing.assert_allclose(ours.transmat_, theirs.transmat_, atol=1e-10)


def test_convergence_monitor_stops_like_hmmlearn():
    rng = np.random.default_rng(4)
    X, lengths = data(rng, "diag")
    ours, theirs = pair(random_params(rng, "diag", 3, 3), "diag", n_iter=100, tol=1.0)
    ours.fit(X, lengths)
    theirs.fit(X, lengths)
    assert ours.monitor_.converged and ours.monitor_.iter < 100
    assert ours.monitor_.iter == theirs.monitor_.iter
    assert ours.monitor_.history[-1] - ours.monitor_.history[-2] < 1.0


# -- parameters and their checks ---------------------------------------------

@pytest.mark.parametrize("cov_type", COV_TYPES)
def test_covars_forms(cov_type):
    rng = np.random.default_rng(5)
    params = random_params(rng, cov_type, 3, 2)
    m = with_params(GaussianHMM(3, cov_type), params)
    assert m.covars_.shape == (3, 2, 2)          # full form for every type, as hmmlearn
    np.testing.assert_array_equal(m._covars_, params[3])   # compact form
    m2 = GaussianHMM(3, cov_type)
    m2.covars_ = m.covars_                        # the full form is accepted back
    np.testing.assert_allclose(m2._covars_, m._covars_)


@pytest.mark.parametrize("cov_type", COV_TYPES)
def test_in_place_edits_are_seen_as_assignments_are(cov_type):
    """hmmlearn users edit parameter arrays in place; the compiled form must follow."""
    rng = np.random.default_rng(16)
    params = random_params(rng, cov_type, 3, 2)
    X = rng.normal(0.0, 2.0, (40, 2))
    edited = with_params(GaussianHMM(3, cov_type), params)
    edited.score(X)                                    # compiled once before the edits
    edited.means_[1, 0] += 1.5
    edited.transmat_[0] = [0.2, 0.3, 0.5]
    cv_edit = slice(None) if cov_type == "tied" else 0    # tied: one matrix for all states
    edited._covars_[cv_edit] *= 2.0
    fresh = with_params(GaussianHMM(3, cov_type), params)
    means = params[2].copy()
    means[1, 0] += 1.5
    tm = params[1].copy()
    tm[0] = [0.2, 0.3, 0.5]
    cv = params[3].copy()
    cv[cv_edit] *= 2.0
    fresh.means_, fresh.transmat_, fresh._covars_ = means, tm, cv
    assert edited.score(X) == fresh.score(X)
    assert edited.score(X) != with_params(GaussianHMM(3, cov_type), params).score(X)
    np.testing.assert_array_equal(edited.predict_proba(X), fresh.predict_proba(X))


def test_an_in_place_edit_that_breaks_a_parameter_is_refused_at_the_next_use():
    rng = np.random.default_rng(17)
    m = with_params(GaussianHMM(3, "diag"), random_params(rng, "diag", 3, 2))
    X = rng.normal(size=(10, 2))
    m.score(X)
    m.transmat_[1] = 0.0
    with pytest.raises(ValueError, match=r"transmat_ row 1 sums to 0\.0"):
        m.score(X)
    m.transmat_[1] = [0.0, 1.0, 0.0]
    m._covars_[2, 1] = -1.0
    with pytest.raises(ValueError, match=r"covars_\[2, 1\] = -1\.0 is not positive"):
        m.score(X)


def test_a_scorer_keeps_the_parameters_it_was_built_with():
    rng = np.random.default_rng(18)
    m = with_params(GaussianHMM(3, "diag"), random_params(rng, "diag", 3, 2))
    X = rng.normal(size=(30, 2))
    scorer = SlidingWindowScorer([m], 10)
    before = [scorer.update(x)[0] for x in X[:15]]
    m.means_[0] += 3.0
    m.transmat_[0] = [1.0, 0.0, 0.0]
    after = [scorer.update(x)[0] for x in X[15:]]
    ref = SlidingWindowScorer([with_params(GaussianHMM(3, "diag"), random_params(np.random.default_rng(18), "diag", 3, 2))], 10)
    np.testing.assert_array_equal(before + after, [ref.update(x)[0] for x in X])


def test_parameters_are_checked_when_set():
    m = with_params(GaussianHMM(3, "diag"), random_params(np.random.default_rng(6), "diag", 3, 2))
    with pytest.raises(ValueError, match=r"transmat_ row 1 sums to 0\.0"):
        m.transmat_ = [[0.5, 0.5, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    with pytest.raises(ValueError, match=r"startprob_ sums to 0\.9"):
        m.startprob_ = [0.3, 0.3, 0.3]
    with pytest.raises(ValueError, match=r"startprob_ has shape \(2,\), expected \(3,\)"):
        m.startprob_ = [0.5, 0.5]
    with pytest.raises(ValueError, match=r"means_\[1, 0\] is nan"):
        m.means_ = [[0, 0], [np.nan, 0], [0, 0]]
    with pytest.raises(ValueError, match=r"covars_\[2, 1\] = -1\.0 is not positive"):
        m.covars_ = [[1, 1], [1, 1], [1, -1.0]]
    with pytest.raises(ValueError, match="state 0 is not positive definite"):
        GaussianHMM(1, "full").covars_ = [[[1.0, 2.0], [2.0, 1.0]]]
    with pytest.raises(ValueError, match="must be diagonal"):
        m.covars_ = np.ones((3, 2, 2))
    m.means_ = np.zeros((3, 4))
    with pytest.raises(ValueError, match="covars_ are for 2 features but means_ has 4"):
        m.score(np.zeros((2, 4)))


@pytest.mark.parametrize("kwargs, message", [
    (dict(n_components=0), "n_components"),
    (dict(covariance_type="diagonal"), "covariance_type"),
    (dict(min_covar=0.0), "min_covar"),
    (dict(params="stmx"), "params"),
    (dict(n_iter=-1), "n_iter"),
    (dict(algorithm="beam"), "algorithm"),
])
def test_bad_hyperparameters_fail_at_construction(kwargs, message):
    with pytest.raises(ValueError, match=message):
        GaussianHMM(**kwargs)


def test_bad_input_is_a_clear_error():
    m = with_params(GaussianHMM(2, "diag"), random_params(np.random.default_rng(7), "diag", 2, 2))
    with pytest.raises(NotFittedError, match="not fitted"):
        GaussianHMM(2).score(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="X has 3 features, the model has 2"):
        m.score(np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"X\[1, 0\] is nan"):
        m.score([[0, 0], [np.nan, 0]])
    with pytest.raises(ValueError, match="lengths sum to 3 but X has 4"):
        m.score(np.zeros((4, 2)), [1, 2])
    with pytest.raises(ValueError, match="at least one sample"):
        m.score(np.zeros((4, 2)), [4, 0])


def test_score_neither_revalidates_nor_recompiles(monkeypatch):
    m = with_params(GaussianHMM(3, "full"), random_params(np.random.default_rng(8), "full", 3, 2))
    X = np.zeros((10, 2))
    m.score(X)
    compiled = m._compiled()
    calls = []
    for name in ("_check_stochastic", "check_covars", "GaussianTable"):
        orig = getattr(ghmm, name)
        monkeypatch.setattr(ghmm, name, lambda *a, _o=orig, **k: calls.append(1) or _o(*a, **k))
    for _ in range(5):
        m.score(X)
        m.score_samples(X)
        m.decode(X)
    assert calls == [] and m._compiled() is compiled
    m.transmat_ = np.full((3, 3), 1 / 3)   # a new value is checked and recompiled once
    m.score(X)
    assert len(calls) == 2 and m._compiled() is not compiled


# -- invariants (property-based) ----------------------------------------------

model_spec = st.tuples(st.sampled_from(COV_TYPES), st.integers(1, 4), st.integers(1, 3),
                       st.lists(st.integers(1, 25), min_size=1, max_size=4), st.integers(0, 2**32 - 1))


@settings(max_examples=30, deadline=None)
@given(model_spec)
def test_posteriors_normalised_and_viterbi_below_likelihood(spec):
    cov_type, k, d, lengths, seed = spec
    rng = np.random.default_rng(seed)
    m = with_params(GaussianHMM(k, cov_type), random_params(rng, cov_type, k, d))
    X = rng.normal(0, 3, (sum(lengths), d))
    log_prob, post = m.score_samples(X, lengths)
    np.testing.assert_allclose(post.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(post >= 0)
    per_sequence = sum(m.score(x) for x in np.split(X, np.cumsum(lengths)[:-1]))
    assert log_prob == pytest.approx(per_sequence, rel=1e-12, abs=1e-9)
    viterbi, path = m.decode(X, lengths)
    assert viterbi <= log_prob + 1e-9 and path.min() >= 0 and path.max() < k


@settings(max_examples=25, deadline=None)
@given(model_spec, st.integers(1, 3))
def test_fit_keeps_distributions_valid(spec, n_iter):
    cov_type, k, d, lengths, seed = spec
    rng = np.random.default_rng(seed)
    X = rng.normal(0, 1, (sum(lengths), d))
    X[:, 0] = np.round(X[:, 0] > 0)            # a binary feature, as the grasp button
    m = GaussianHMM(k, cov_type, n_iter=n_iter, random_state=seed).fit(X, lengths)
    assert m.startprob_.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(m.transmat_.sum(axis=1), 1.0, atol=1e-12)
    eig = np.linalg.eigvalsh(m.covars_)
    assert eig.min() >= m.min_covar * (1 - 1e-9)
    assert np.isfinite(m.score(X, lengths))


# -- degenerate data ------------------------------------------------------------

def gaze_like(rng, n, lengths=None):
    """AoI-likelihood-like features: three in [0, 1], one constant 0, one 0/1 button."""
    X = np.zeros((n, 5))
    phase = (np.arange(n) // 40) % 3
    X[np.arange(n), phase] = rng.uniform(0.7, 1.0, n)
    X[:, :3] += rng.uniform(0, 0.02, (n, 3))
    X[:, 4] = (phase == 2).astype(float)
    return X


@pytest.mark.parametrize("cov_type", COV_TYPES)
def test_constant_and_binary_features_keep_the_floor_and_em_monotone(cov_type):
    X = gaze_like(np.random.default_rng(9), 600)
    m = GaussianHMM(3, cov_type, n_iter=15, tol=-np.inf, covars_prior=0.0, random_state=0,
                    min_covar=1e-3).fit(X, [200, 200, 200])
    eig = np.linalg.eigvalsh(m.covars_)
    if cov_type == "spherical":   # one variance for all features: the constant column cannot pin it
        assert eig.min() > 1e-3
    else:                         # the constant column pins the floor
        assert eig.min() == pytest.approx(1e-3, rel=1e-9)
    h = np.array(m.monitor_.history)
    # With neutral priors EM maximises the likelihood; the floor is the
    # constrained maximiser, so the likelihood must not drop.
    assert np.all(np.diff(h) >= -1e-9 * np.abs(h[1:]))
    assert np.isfinite(m.score(X))
    assert np.all(m.means_[:, 3] == 0.0)


@pytest.mark.parametrize("cov_type", COV_TYPES)
def test_sequences_of_length_one_and_shorter_than_n_components(cov_type):
    rng = np.random.default_rng(10)
    one = GaussianHMM(4, cov_type, n_iter=3, random_state=0).fit(rng.normal(size=(1, 2)))
    np.testing.assert_allclose(one.transmat_.sum(axis=1), 1.0)
    assert np.isfinite(one.score([[0.0, 0.0]]))
    X = rng.normal(size=(6, 2))
    m = GaussianHMM(5, cov_type, n_iter=5, random_state=0).fit(X, [2, 1, 3])
    np.testing.assert_allclose(m.transmat_.sum(axis=1), 1.0)
    assert np.linalg.eigvalsh(m.covars_).min() >= m.min_covar * (1 - 1e-9)
    assert np.isfinite(m.score(X, [2, 1, 3]))
    assert m.predict(X[:1]).shape == (1,)
    np.testing.assert_allclose(m.predict_proba(X, [2, 1, 3]).sum(axis=1), 1.0)


def test_identical_samples_fewer_than_states():
    m = GaussianHMM(3, "diag", n_iter=3, random_state=0).fit(np.ones((10, 2)))
    assert np.isfinite(m.means_).all() and np.isfinite(m.score(np.ones((3, 2))))


@pytest.mark.parametrize("cov_type", COV_TYPES)
def test_unreachable_state_keeps_its_parameters(cov_type):
    rng = np.random.default_rng(11)
    params = list(random_params(rng, cov_type, 3, 2))
    params[2][2] = 1e4                          # no sample comes near state 2
    m = with_params(GaussianHMM(3, cov_type, init_params="", n_iter=3), params)
    X = rng.normal(0, 1, (200, 2))
    m.fit(X)
    assert m.predict_proba(X)[:, 2].max() == 0.0
    np.testing.assert_array_equal(m.means_[2], params[2][2])
    np.testing.assert_array_equal(m.transmat_[2], params[1][2])
    np.testing.assert_allclose(m.transmat_.sum(axis=1), 1.0)
    if cov_type != "tied":
        np.testing.assert_array_equal(m._covars_[2], params[3][2])
    assert np.isfinite(m.score(X))


def test_state_only_at_the_last_sample_keeps_its_row():
    m = GaussianHMM(2, "diag", init_params="", n_iter=1, params="t")
    m.startprob_, m.transmat_ = [1.0, 0.0], [[0.9, 0.1], [0.3, 0.7]]
    m.means_, m.covars_ = [[0.0], [10.0]], [[1.0], [1.0]]
    m.fit(np.r_[np.zeros(50), [10.0]][:, None])       # state 1 only at the end: no transition out of it
    np.testing.assert_array_equal(m.transmat_[1], [0.3, 0.7])
    assert m.transmat_[0].sum() == pytest.approx(1.0)


@pytest.mark.parametrize("cov_type", COV_TYPES)
def test_chunked_long_sequences_match_hmmlearn(cov_type, monkeypatch):
    """Sequences longer than _CHUNK_ABOVE run chunk-parallel: the same score, posteriors and
    fit as hmmlearn, also with structural zeros in transmat_ (a left-to-right chain)."""
    monkeypatch.setattr(ghmm, "_CHUNK_ABOVE", 40)
    rng = np.random.default_rng(21)
    X, lengths = data(rng, cov_type, lengths=(700, 260, 1, 33, 41))
    sp, tm, means, cv = random_params(rng, cov_type, 3, 3)
    tm = np.triu(tm) + 0.05 * np.eye(3)
    tm /= tm.sum(axis=1, keepdims=True)
    ours, theirs = pair((np.array([0.7, 0.3, 0.0]), tm, means, cv), cov_type)
    assert ours.score(X, lengths) == pytest.approx(theirs.score(X, lengths), rel=1e-11)
    lp_o, post_o = ours.score_samples(X, lengths)
    lp_t, post_t = theirs.score_samples(X, lengths)
    assert lp_o == pytest.approx(lp_t, rel=1e-11)
    np.testing.assert_allclose(post_o, post_t, atol=1e-9)
    ours, theirs = pair(random_params(rng, cov_type, 3, 3), cov_type, n_iter=6, tol=-np.inf)
    ours.fit(X, lengths)
    theirs.fit(X, lengths)
    np.testing.assert_allclose(ours.monitor_.history, theirs.monitor_.history, rtol=1e-10)
    np.testing.assert_allclose(ours.transmat_, theirs.transmat_, atol=1e-8)
    np.testing.assert_allclose(ours.means_, theirs.means_, atol=1e-7)


def test_long_sequence_and_extreme_emissions_do_not_underflow():
    rng = np.random.default_rng(12)
    ours, theirs = pair(random_params(rng, "diag", 5, 3), "diag")
    X, _ = ours.sample(100_000, random_state=1)
    X[500] = 1e5                                # log-density below -1e9 in every state
    lp = ours.score(X)
    assert np.isfinite(lp) and lp < -1e9
    assert lp == pytest.approx(theirs.score(X), rel=1e-10)
    lp2, post = ours.score_samples(X[:20_000])
    assert np.isfinite(post).all()
    np.testing.assert_allclose(post.sum(axis=1), 1.0, atol=1e-12)
    assert lp2 == pytest.approx(theirs.score(X[:20_000]), rel=1e-10)


# -- sampling --------------------------------------------------------------------

def test_sample_follows_the_model():
    m = GaussianHMM(2, "full")
    m.startprob_, m.transmat_ = [0.0, 1.0], [[0.8, 0.2], [0.0, 1.0]]
    m.means_ = [[0.0, 0.0], [5.0, -5.0]]
    m.covars_ = [[[1.0, 0.5], [0.5, 1.0]], [[0.2, 0.0], [0.0, 0.2]]]
    X, z = m.sample(4000, random_state=0)
    assert np.all(z == 1)                         # startprob_ and the absorbing state
    np.testing.assert_allclose(X.mean(axis=0), [5.0, -5.0], atol=0.05)
    np.testing.assert_allclose(np.cov(X.T), [[0.2, 0.0], [0.0, 0.2]], atol=0.03)
    m.startprob_ = [1.0, 0.0]
    X, z = m.sample(20000, random_state=1)
    assert not np.any((z[:-1] == 1) & (z[1:] == 0))   # forbidden transition never drawn
    first_exit = np.argmax(z == 1)
    assert 0 < first_exit < 100
    np.testing.assert_array_equal(m.sample(50, random_state=3)[0], m.sample(50, random_state=3)[0])


def test_aic_bic_count_free_parameters():
    m = with_params(GaussianHMM(3, "diag"), random_params(np.random.default_rng(13), "diag", 3, 2))
    X = np.zeros((10, 2))
    n_free = 2 + 6 + 6 + 6
    assert m.aic(X) == pytest.approx(-2 * m.score(X) + 2 * n_free)
    assert m.bic(X) == pytest.approx(-2 * m.score(X) + n_free * np.log(10))


@pytest.mark.parametrize("cov_type", COV_TYPES)
def test_emission_log_densities_match_the_direct_formula(cov_type):
    # The expanded quadratic (one matmul) against log N computed from the
    # Cholesky factor directly, on near-degenerate variances and samples far
    # from every mean.
    rng = np.random.default_rng(14)
    params = list(random_params(rng, cov_type, 3, 3))
    params[3] = params[3] * 1e-3
    m = with_params(GaussianHMM(3, cov_type), params)
    X = np.vstack([rng.normal(0, 2, (50, 3)), rng.normal(0, 100, (5, 3))])
    got = m._compiled().table.log_prob(X)
    for k, (mu, cov) in enumerate(zip(m.means_, m.covars_)):
        chol = np.linalg.cholesky(cov)
        z = np.linalg.solve(chol, (X - mu).T)
        want = -0.5 * (3 * np.log(2 * np.pi) + 2 * np.log(np.diag(chol)).sum() + (z * z).sum(axis=0))
        np.testing.assert_allclose(got[:, k], want, rtol=1e-10)


# -- behaviours hmmlearn users rely on (also run as hmmlearn's own suite: test_hmmlearn_suite.py)

def test_init_params_overwriting_a_set_parameter_is_logged(caplog):
    X = np.random.default_rng(20).normal(size=(60, 2))
    m = GaussianHMM(2, "diag", n_iter=2, random_state=0)
    m.startprob_ = [0.5, 0.5]
    with caplog.at_level(logging.WARNING):
        m.fit(X)
    assert any("startprob" in r.getMessage() and "will be overwritten" in r.getMessage()
               for r in caplog.records)
    caplog.clear()
    m2 = GaussianHMM(2, "diag", n_iter=2, random_state=0, init_params="tmc")
    m2.startprob_ = [0.5, 0.5]
    with caplog.at_level(logging.WARNING):
        m2.fit(X)
    assert not any("overwritten" in r.getMessage() for r in caplog.records)
    np.testing.assert_array_equal(m2.startprob_ > 0, [True, True])


@pytest.mark.parametrize("n_samples, k, degenerate", [
    (5, 3, True),      # 15 values for 3 states x 3 features, 'stmc': 2 + 6 + 9 + 9 free parameters
    (2, 3, True),      # more states than samples
    (200, 3, False),
])
def test_too_little_data_is_logged_as_degenerate(caplog, n_samples, k, degenerate):
    X = np.random.default_rng(21).normal(size=(n_samples, 3))
    with caplog.at_level(logging.WARNING):
        GaussianHMM(k, "diag", n_iter=1, random_state=0).fit(X)
    assert any("degenerate" in r.getMessage() for r in caplog.records) == degenerate


def test_random_state_none_draws_from_numpy_global_state():
    X = np.random.default_rng(22).normal(size=(80, 2))

    def fitted():
        return GaussianHMM(3, "diag", n_iter=3).fit(X)

    np.random.seed(123)
    a = fitted()
    np.random.seed(123)
    b = fitted()
    np.random.seed(124)
    c = fitted()
    np.testing.assert_array_equal(a.transmat_, b.transmat_)
    assert not np.array_equal(a.transmat_, c.transmat_)
    np.random.seed(5)
    s1 = a.sample(20)[0]
    np.random.seed(5)
    np.testing.assert_array_equal(s1, a.sample(20)[0])


@pytest.mark.parametrize("cov_type", COV_TYPES)
def test_fit_and_inference_complete_when_underflow_raises(cov_type):
    rng = np.random.default_rng(23)
    X = np.concatenate([rng.normal(0, 1, (150, 3)), rng.normal(8, 0.5, (150, 3)), rng.normal(-30, 0.1, (80, 3))])
    X[:, 2] = 0.0                  # a constant column, as the grasp feature within a phase
    m = GaussianHMM(4, cov_type, n_iter=10, random_state=1)
    with np.errstate(under="raise"):
        m.fit(X, [190, 190])
        m.score(X)
        m.decode(X)
        m.decode(X, algorithm="map")
        m.score_windows(X, 30)
        m.score_prefixes(X, 20, starts=[0, 50])
        m.sample(10)
    assert np.isfinite(m.score(X))


def _joint_log_prob(m, X, path):
    """log P(X, path) by its definition."""
    lp = np.log(m.startprob_[path[0]]) + np.log(m.transmat_[path[:-1], path[1:]]).sum()
    from scipy.stats import multivariate_normal
    return lp + sum(multivariate_normal(m.means_[s], m.covars_[s]).logpdf(x) for s, x in zip(path, X))


def test_map_decode_returns_the_joint_log_probability_of_its_path():
    """decode(algorithm='map') returns log P(X, path), as Viterbi does for its path; hmmlearn
    returns sum_t max_i P(z_t = i | X), which is not a log-probability (it grows with the length
    and is positive)."""
    rng = np.random.default_rng(24)
    params = random_params(rng, "full", 3, 2)
    ours, theirs = pair(params, "full")
    X = ours.sample(40, random_state=np.random.default_rng(25))[0]
    lp, path = ours.decode(X, algorithm="map")
    t_lp, t_path = theirs.decode(X, algorithm="map")
    np.testing.assert_array_equal(path, t_path)
    np.testing.assert_allclose(lp, _joint_log_prob(ours, X, path), rtol=1e-10)
    np.testing.assert_allclose(t_lp, ours.predict_proba(X).max(axis=1).sum(), rtol=1e-10)   # hmmlearn's definition
    v_lp, v_path = ours.decode(X, algorithm="viterbi")
    assert lp <= v_lp + 1e-9
    np.testing.assert_allclose(v_lp, _joint_log_prob(ours, X, v_path), rtol=1e-10)


def test_n_features_can_be_set_and_spherical_covars_in_hmmlearn_shapes():
    m = GaussianHMM(2, "spherical")
    m.n_features = 1
    assert m.n_features == 1
    for shape in [(2,), (2, 1), (2, 1, 1), (2, 1, 1, 1)]:
        m.covars_ = np.array([4.0, 3.0]).reshape(shape)
        np.testing.assert_array_equal(m._covars_, [4.0, 3.0])
    m.means_ = [[3.0], [5.0]]
    m.startprob_, m.transmat_ = [0.6, 0.4], [[0.4, 0.6], [0.9, 0.1]]
    assert m.sample(50)[0].shape == (50, 1)
    with pytest.raises(ValueError, match="n_features = 3, but the parameters are for 1 features"):
        m.n_features = 3
    with pytest.raises(ValueError, match="n_features must be a positive integer"):
        m.n_features = 0
