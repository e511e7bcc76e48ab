"""The fused estimator live (learned.fusion_estimator) against the offline path (intent.fusion_eval):
the same posterior for the same inputs, refusal of bad input and of bad files."""
import os
from types import SimpleNamespace as NS

import numpy as np
import pytest

from gaze_intent_experiments.intent.dataset import AoiStream, grasp_at
from gaze_intent_core.intent.estimator import INPUT_BAD_SHAPE, INPUT_OK
from gaze_intent_core.intent.features import GRASP_LAG_S, AoiLayout
from gaze_intent_experiments.intent.fusion_data import hand_at
from gaze_intent_core.intent.models import load_model
from gaze_intent_core.intent.scoring import score_stream
from gaze_intent_core.learned.fusion import (FusionModel, aoi_columns, aoi_features, candidates_from_scene,
                                              gaze_features, hand_features, log_posterior, stack_features)
from gaze_intent_core.learned.fusion_estimator import FusedCore, load_fused
from gaze_intent_core.learned.prior import OperatorPrior
from gaze_intent_nodes.fusion_estimator import FusedEstimator

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NAIVE = os.path.join(ROOT, "models", "naive.npz")
NAMES = ["a0", "a1", "a2", "b0", "b1", "b2", "R"]
KINDS = [0, 0, 0, 1, 1, 1, 2]
INDICES = [0, 1, 2, 0, 1, 2, 0]
XY = [(0.3, 0.25), (0.0, 0.25), (-0.3, 0.25), (0.3, -0.25), (0.0, -0.25), (-0.3, -0.25)]
COLOURS = [(0.85, 0.15, 0.15), (0.15, 0.65, 0.2), (0.15, 0.3, 0.9)] * 2


def _scene(trial_id):
    objs = [NS(kind=k, index=i, pose=NS(position=NS(x=x, y=y, z=0.1)), dimensions=[0.05, 0.05, 0.2],
               color=NS(r=c[0], g=c[1], b=c[2], a=1.0))
            for k, i, (x, y), c in zip(KINDS[:6], INDICES[:6], XY, COLOURS)]
    return NS(trial_id=trial_id, objects=objs)


def _inputs(n=500, seed=4):
    """AoI stamps, likelihoods, validity; Joy (90 Hz, pressed from sample 250); hand poses (90 Hz)
    moving toward cylinder 1, then toward place disk 2."""
    rng = np.random.default_rng(seed)
    t = 20.0 + 0.01 * np.arange(n)
    L = rng.dirichlet(np.ones(7), n) * 0.9
    L[:, 1] += 0.1 * (np.arange(n) < 250)
    valid = rng.random(n) > 0.1
    tj = 20.0 + np.arange(int(n * 0.9)) / 90.0
    pressed = tj >= 20.0 + 2.5 - GRASP_LAG_S
    a = np.clip((tj - 20.0) / 2.5, 0, 1)[:, None]
    b = np.clip((tj - 22.5) / 2.5, 0, 1)[:, None]
    start, mid, end = np.array([-0.4, 0, 0.3]), np.array([0.0, 0.25, 0.1]), np.array([-0.3, -0.25, 0.1])
    hand = np.where(tj[:, None] < 22.5, start + a * (mid - start), mid + b * (end - mid))
    return t, L, valid, tj, pressed, hand


def _fusion():
    return FusionModel(np.array([3.0, 0.7, 6.0, 2.0, 4.0, 0.4, 0.6]), 0.4, 0.5, "naive.npz", 0.9, 0.3,
                       distance_cap_m=0.3)


def _live(core, t, L, valid, tj, pressed, hand, scene_at=0):
    out, j = [], 0
    for k in range(len(t)):
        if k == scene_at:
            core.on_scene(_scene(7))
        while j < len(tj) and tj[j] <= t[k] + 0.03:      # as a live graph delivers them, a bit early
            core.on_joy(tj[j], bool(pressed[j]))
            core.on_hand(tj[j], hand[j])
            j += 1
        out.append(core.step(t[k], NAMES, KINDS, INDICES, L[k], bool(valid[k])))
    return out


def test_live_posterior_equals_the_offline_one():
    model = load_model(NAIVE, expect_kind="naive")
    fusion = _fusion()
    prior = OperatorPrior.fit(np.array([[0.15, 0.65, 0.2, 0.05, 0.2, 0.0, 0.25]] * 5), n_components=1)
    t, L, valid, tj, pressed, hand = _inputs()
    live = _live(FusedCore(fusion, model, prior), t, L, valid, tj, pressed, hand)
    # offline: the rules of intent.fusion_data / fusion_eval on the same stream
    layout = AoiLayout.from_fields(NAMES, KINDS, INDICES)
    stream = AoiStream(layout, t, L, valid, grasp_at(t - GRASP_LAG_S, tj, pressed))
    intents, ll, n = score_stream(model, stream, 0.9, 100.0)
    h_now = hand_at(t, tj, hand)
    k = np.searchsorted(t, t - fusion.horizon_s, side="right") - 1
    h_then = np.where((k >= 0)[:, None], h_now[np.clip(k, 0, None)], np.nan)
    cands = candidates_from_scene(_scene(7), intents)
    cols = aoi_columns(layout, intents)
    aoi = aoi_features(L, valid, cols, 30)
    memory = np.stack([aoi_features(L, valid, cols, 100), aoi_features(L, valid, cols, 200)], axis=2)
    X = stack_features(gaze_features(ll, n), aoi, hand_features(h_now, h_then, stream.grasp, cands, 0.3),
                       memory)
    log_want = log_posterior(X, fusion.weights, np.log(prior.probabilities(cands.features())))
    want = np.exp(log_want)
    # log posteriors: the probabilities of a saturated posterior hide differences
    np.testing.assert_allclose([e.log_likelihoods for e in live], log_want, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose([e.probabilities for e in live], want, atol=1e-12)
    assert all(e.model_kind == "fused" and e.input_status == INPUT_OK for e in live)
    win = np.array([e.winner for e in live])
    np.testing.assert_array_equal(win, np.where(want.max(axis=1) > 0.5, want.argmax(axis=1), -1))
    # the hand decides: cylinder 1 while reaching, a place disk while transporting, disk 2 near it
    assert np.mean(win[150:240] == 1) > 0.9 and np.all(win[320:] >= 3) and np.mean(win[460:] == 5) > 0.9


def test_without_scene_or_hand_the_posterior_is_the_gaze_alone():
    model = load_model(NAIVE, expect_kind="naive")
    t, L, valid, tj, pressed, hand = _inputs(n=120)
    core = FusedCore(_fusion(), model)
    out = _live(core, t, L, valid, tj, pressed, hand, scene_at=-1)
    layout = AoiLayout.from_fields(NAMES, KINDS, INDICES)
    _, ll, n = score_stream(model, AoiStream(layout, t, L, valid, grasp_at(t - GRASP_LAG_S, tj, pressed)), 0.9,
                            100.0)
    cols = aoi_columns(layout, layout.intent_names())
    memory = np.stack([aoi_features(L, valid, cols, 100), aoi_features(L, valid, cols, 200)], axis=2)
    X = stack_features(gaze_features(ll, n), aoi_features(L, valid, cols, 30), np.zeros((len(t), 6, 3)), memory)
    np.testing.assert_allclose([e.probabilities for e in out], np.exp(log_posterior(X, _fusion().weights, 0.0)),
                               atol=1e-9)


def test_a_bad_sample_is_refused_not_answered_with_the_last_posterior():
    est = FusedEstimator(FusedCore(_fusion(), load_model(NAIVE, expect_kind="naive")))
    hdr = lambda t: NS(stamp=NS(sec=int(t), nanosec=int(round((t % 1) * 1e9))))  # noqa: E731
    ok = NS(header=hdr(1.0), names=NAMES, kinds=KINDS, indices=INDICES, likelihoods=[0.1] * 7, valid=True)
    assert est.estimate(ok).input_status == INPUT_OK
    bad = NS(header=hdr(1.01), names=NAMES, kinds=KINDS, indices=INDICES, likelihoods=[0.1] * 5, valid=True)
    e = est.estimate(bad)
    assert e.input_status == INPUT_BAD_SHAPE and e.winner == -1 and not np.any(e.probabilities)
    assert "5 likelihoods for 7 AoIs" in est.last_error and est.last_fault == "/gaze/aoi: bad_shape"
    assert not est.on_input("/teleop/controller/joy", NS(header=hdr(1.0), buttons=[]))
    assert est.last_fault == "/teleop/controller/joy: no_trigger"
    pose = NS(header=hdr(1.0), pose=NS(position=NS(x=float("nan"), y=0.0, z=0.0)))
    assert not est.on_input("/teleop/controller/pose", pose) and "not finite" in est.last_error


def test_load_refuses_a_missing_gaze_model_and_a_bad_prior(tmp_path):
    path = str(tmp_path / "fused.npz")
    _fusion().save(path)
    with pytest.raises(FileNotFoundError, match="naive.npz"):
        load_fused(path)
    fp = str(tmp_path / "fp.npz")
    FusionModel(np.ones(7), 0.4, 0.5, NAIVE, 0.9).save(fp)      # an absolute GHMM path
    core = load_fused(fp)
    assert core.kappa == 0.5 and core.window_s == 0.9
    (tmp_path / "prior.npz").write_bytes(b"junk")
    with pytest.raises(ValueError, match=r"prior file .*prior.npz: file"):
        load_fused(fp, str(tmp_path / "prior.npz"))
