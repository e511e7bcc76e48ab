"""SlidingWindowScorer and score_windows against GaussianHMM.score of every window."""

import sys

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gaze_intent_core.hmm import GaussianHMM, SlidingWindowScorer, score_windows
from gaze_intent_core.hmm import streaming

COV_TYPES = ["spherical", "diag", "full", "tied"]
RTOL = 1e-9   # the bound; observed differences are about 1e-13


def random_model(rng, cov_type, k, d, spread=1.0):
    m = GaussianHMM(k, cov_type)
    m.startprob_ = rng.dirichlet(np.ones(k))
    m.transmat_ = rng.dirichlet(np.ones(k), size=k)
    m.means_ = rng.normal(0.0, spread, (k, d))
    if cov_type == "spherical":
        m.covars_ = rng.uniform(0.05, 1.0, k)
    elif cov_type == "diag":
        m.covars_ = rng.uniform(0.05, 1.0, (k, d))
    elif cov_type == "full":
        a = rng.normal(size=(k, d, d))
        m.covars_ = 0.3 * a @ a.transpose(0, 2, 1) + 0.05 * np.eye(d)
    else:
        a = rng.normal(size=(d, d))
        m.covars_ = 0.3 * a @ a.T + 0.05 * np.eye(d)
    return m


def reference(models, X, window, starts=(0,)):
    """score() of the window ending at each sample, restarted at each start."""
    starts = np.asarray(starts)
    out = np.empty((len(X), len(models)))
    for t in range(len(X)):
        first = max(starts[starts <= t].max(), t - window + 1)
        for c, m in enumerate(models):
            x = X[first:t + 1] if X.ndim == 2 else X[first:t + 1, c]
            out[t, c] = m.score(x)
    return out


def stream(scorer, X):
    return np.array([scorer.update(x) for x in X])


def assert_close(actual, desired):
    np.testing.assert_allclose(actual, desired, rtol=RTOL, atol=RTOL)


def test_bank_of_mixed_models_matches_score_of_every_window():
    rng = np.random.default_rng(0)
    models = [random_model(rng, t, k, 3) for t, k in zip(COV_TYPES, (3, 5, 2, 4))]
    X = rng.normal(0, 1.5, (60, 3))
    scorer = SlidingWindowScorer(models, 9)
    out = stream(scorer, X)
    assert out.shape == (60, 4)
    assert_close(out, reference(models, X, 9))   # includes the first 8, shorter windows
    assert scorer.n_seen == 60


def test_per_channel_observations_like_the_semantic_model():
    # 2 models x 3 candidate arrangements = 6 channels, each its own stream
    rng = np.random.default_rng(1)
    pick, place = random_model(rng, "diag", 4, 5), random_model(rng, "diag", 4, 5)
    models = [pick] * 3 + [place] * 3
    X = rng.random((40, 6, 5))
    scorer = SlidingWindowScorer(models, 12)
    assert_close(stream(scorer, X), reference(models, X, 12))


def test_reset_starts_new_windows():
    rng = np.random.default_rng(2)
    models = [random_model(rng, "full", 3, 2)]
    X = rng.normal(size=(30, 2))
    scorer = SlidingWindowScorer(models, 6)
    stream(scorer, X[:17])
    scorer.reset()
    assert_close(stream(scorer, X[17:]), reference(models, X[17:], 6))


def test_exact_where_the_scaled_recursion_underflows(monkeypatch):
    # One-hot startprob_, forbidden transitions (left-right chain into an
    # absorbing state) and variances of 5e-4: a window that meets the data
    # of an unreachable state is 1000 nats below it per sample, beyond what
    # a scaled probability can hold.
    m = GaussianHMM(3, "diag")
    m.startprob_ = [1.0, 0.0, 0.0]
    m.transmat_ = [[0.9, 0.1, 0.0], [0.0, 0.9, 0.1], [0.0, 0.0, 1.0]]
    m.means_ = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
    m.covars_ = np.full((3, 2), 5e-4)
    X = np.repeat(m.means_[[0, 1, 2, 0, 1]], 8, axis=0)
    careful = []
    orig = SlidingWindowScorer._careful_step
    monkeypatch.setattr(SlidingWindowScorer, "_careful_step",
                        lambda self, *a: careful.append(1) or orig(self, *a))
    out = stream(SlidingWindowScorer([m], 5), X)
    ref = reference([m], X, 5)
    assert careful, "the test must reach the log-domain path"
    assert ref.min() < -1e3
    assert_close(out, ref)


def test_non_finite_sample_raises_and_changes_nothing():
    rng = np.random.default_rng(3)
    models = [random_model(rng, "diag", 3, 2)]
    X = rng.normal(size=(20, 2))
    a, b = SlidingWindowScorer(models, 5), SlidingWindowScorer(models, 5)
    stream(a, X[:10])
    stream(b, X[:10])
    with pytest.raises(ValueError, match="NaN or inf"):
        a.update([np.nan, 0.0])
    assert a.n_seen == 10
    np.testing.assert_array_equal(stream(a, X[10:]), stream(b, X[10:]))


def test_score_windows_matches_streaming_with_reset_per_sequence():
    rng = np.random.default_rng(4)
    models = [random_model(rng, t, 3, 2) for t in COV_TYPES]
    lengths = [25, 3, 14]
    X = rng.normal(size=(sum(lengths), 2))
    batch = score_windows(models, X, 7, lengths)
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    assert_close(batch, reference(models, X, 7, starts))
    scorer = SlidingWindowScorer(models, 7)
    rows = []
    for seq in np.split(X, starts[1:]):
        scorer.reset()
        rows.append(stream(scorer, seq))
    assert_close(np.vstack(rows), batch)
    single = score_windows(models[1], X, 7, lengths)
    assert single.shape == (len(X),)
    np.testing.assert_array_equal(single, models[1].score_windows(X, 7, lengths))
    assert_close(single, batch[:, 1])


def test_score_windows_per_channel():
    rng = np.random.default_rng(5)
    models = [random_model(rng, "diag", 3, 2) for _ in range(2)]
    X = rng.normal(size=(30, 2, 2))
    assert_close(score_windows(models, X, 8), reference(models, X, 8))


def test_work_per_sample_does_not_grow_with_the_window():
    """The same Python lines, hence the same numpy calls, per sample for W = 8 and 800.

    The only extra lines are the rescale branch, taken at most once per W
    samples (or when a column sum gets small), so its count is the same too.
    """
    rng = np.random.default_rng(6)
    models = [random_model(rng, "diag", 5, 8, spread=0.5) for _ in range(6)]

    def lines_per_update(window):
        scorer = SlidingWindowScorer(models, window)
        for x in rng.random((window + 3, 8)):
            scorer.update(x)
        counts = []

        def tracer(frame, event, arg):
            if event == "line":
                counts[-1] += 1
            return tracer

        for x in rng.random((20, 8)):
            counts.append(0)
            sys.settrace(tracer)
            try:
                scorer.update(x)
            finally:
                sys.settrace(None)
        return set(counts)

    small, large = lines_per_update(8), lines_per_update(800)
    assert min(small) == min(large) > 20
    assert large <= small and len(small) <= 2


def test_paper_bank_shapes():
    # naive model: 6 HMMs x 5 states x 8-D diag, 0.9 s at 100 Hz
    rng = np.random.default_rng(7)
    models = [random_model(rng, "diag", 5, 8, spread=0.5) for _ in range(6)]
    X = np.clip(rng.normal(0.2, 0.3, (130, 8)), 0, 1)
    X[:, 7] = rng.random(130) < 0.5               # grasp button
    out = stream(SlidingWindowScorer(models, 90), X)
    for t in (0, 45, 89, 90, 129):
        assert_close(out[t], [m.score(X[max(0, t - 89):t + 1]) for m in models])


def test_bad_arguments():
    rng = np.random.default_rng(8)
    m2, m3 = random_model(rng, "diag", 2, 2), random_model(rng, "diag", 2, 3)
    with pytest.raises(ValueError, match="window"):
        SlidingWindowScorer([m2], 0)
    with pytest.raises(ValueError, match="same n_features"):
        SlidingWindowScorer([m2, m3], 5)
    with pytest.raises(ValueError, match="not fitted"):
        SlidingWindowScorer([GaussianHMM(2)], 5)
    scorer = SlidingWindowScorer({"a": m2, "b": m2}, 5)
    assert scorer.names == ["a", "b"]
    with pytest.raises(ValueError, match=r"shape \(2,\) or \(2, 2\)"):
        scorer.update(np.zeros(3))


bank_spec = st.tuples(
    st.lists(st.tuples(st.sampled_from(COV_TYPES), st.integers(1, 4)), min_size=1, max_size=3),
    st.integers(1, 3), st.integers(1, 12), st.integers(1, 30), st.integers(0, 2**32 - 1))


@settings(max_examples=40, deadline=None)
@given(bank_spec)
def test_streaming_equals_score_property(spec):
    kinds, d, window, n, seed = spec
    rng = np.random.default_rng(seed)
    models = [random_model(rng, t, k, d, spread=2.0) for t, k in kinds]
    X = rng.normal(0, 2.0, (n, d))
    assert_close(stream(SlidingWindowScorer(models, window), X), reference(models, X, window))
    assert_close(score_windows(models, X, window), reference(models, X, window))


@pytest.mark.parametrize("eps, var, path", [(1e-60, 1e-3, "rescale"), (1e-305, 1e-4, "log domain")])
def test_windows_whose_likelihood_drops_by_eps_every_sample(eps, var, path, monkeypatch):
    # Data alternate between two states that switch with probability eps, so
    # each sample shrinks the windows by about eps: 1e-60 walks the columns
    # down to the rescale threshold every few samples, 1e-305 takes them
    # below the log-domain threshold in one step.
    m = GaussianHMM(2, "diag")
    m.startprob_ = [0.5, 0.5]
    m.transmat_ = [[1 - eps, eps], [eps, 1 - eps]]
    m.means_ = [[0.0], [1.0]]
    m.covars_ = [[var], [var]]
    X = (np.arange(60) % 2).astype(float)[:, None]
    calls = {"rescale": 0, "log domain": 0}
    rescale, careful = SlidingWindowScorer._rescale, SlidingWindowScorer._careful_step
    monkeypatch.setattr(SlidingWindowScorer, "_rescale",
                        lambda self: calls.__setitem__("rescale", calls["rescale"] + 1) or rescale(self))
    monkeypatch.setattr(SlidingWindowScorer, "_careful_step",
                        lambda self, *a: calls.__setitem__("log domain", calls["log domain"] + 1) or careful(self, *a))
    out = stream(SlidingWindowScorer([m], 25), X)
    ref = reference([m], X, 25)
    assert calls[path] >= 10
    assert ref.min() < 20 * np.log(eps)
    assert_close(out, ref)


def test_score_prefixes_gives_every_window_length_at_once():
    rng = np.random.default_rng(9)
    m = random_model(rng, "full", 3, 2)
    lengths = [12, 5, 9]
    X = rng.normal(size=(sum(lengths), 2))
    ends = np.repeat(np.cumsum(lengths), lengths)
    table = m.score_prefixes(X, 6, lengths=lengths)
    assert table.shape == (len(X), 6)
    for s in range(len(X)):
        for n in range(1, 7):
            if s + n > ends[s]:
                assert np.isnan(table[s, n - 1])
            else:
                assert table[s, n - 1] == pytest.approx(m.score(X[s:s + n]), rel=RTOL, abs=RTOL)
    some = m.score_prefixes(X, 4, starts=[3, 0, 20], lengths=lengths)
    np.testing.assert_array_equal(some, table[[3, 0, 20], :4])
    # the window ending at t of length W is the prefix of length W starting at t - W + 1
    np.testing.assert_allclose(score_windows(m, X[:12], 4)[3:], table[:9, 3], rtol=RTOL)


def test_trained_gaze_models_do_not_lose_small_states():
    """Regression: with trained semantic gaze models (states 1e-150..1e-360 apart) a
    late rescale let small states underflow, and a dropped state later dominated
    the window (0.4-32 % error). The scorer must equal score() of every window."""
    import json
    import os

    from gaze_intent_core.hmm import ModelBank, SlidingWindowScorer

    here = os.path.join(os.path.dirname(__file__), "data")
    bank = ModelBank.load(os.path.join(here, "hmm_streaming_underflow.npz"))
    models = list(bank.models.values())
    channels = [models[k] for k in bank.metadata["channels"]]
    X = np.load(os.path.join(here, "hmm_streaming_underflow_X.npy"))
    w = 90
    scorer = SlidingWindowScorer(channels, w)
    for end in range(len(X)):
        live = scorer.update(X[end])
        ref = np.array([h.score(X[max(0, end - w + 1):end + 1, j]) for j, h in enumerate(channels)])
        np.testing.assert_allclose(live, ref, rtol=1e-9, atol=0, err_msg="window ending at %d" % end)
