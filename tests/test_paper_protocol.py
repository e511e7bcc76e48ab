"""The paper's protocol (issue 15): the phase cut at the events the paper names, the
count-based split with the paper's data sizes, and κ chosen on calibration data only."""
from types import SimpleNamespace

import numpy as np
import pytest

from gaze_intent_experiments.intent.dataset import (EVENT_GRASP, EVENT_RELEASE, EVENT_TRIAL_END, EVENT_TRIAL_START,
                                              AoiStream, read_bag, trials_from_events)
from gaze_intent_core.intent.features import GRASP_LAG_S, AoiLayout


# -- the phase cut (§3.2): pick ends at the grasp (+ the grasp feature's lag), place at the release --

def _ev(t, event, trial_id=1, success=True, failure_reason=0, attempts=1):
    sec = int(np.floor(t))
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=int(round((t - sec) * 1e9)))),
                           event=event, trial_id=trial_id, configuration="lined_up", scene_name="lined_up",
                           pick_target=1, place_target=2, success=success, grasp_attempts=attempts,
                           failure_reason=failure_reason, failure_detail="")


def _stream(t0=0.0, t1=10.0):
    t = np.round(np.arange(t0, t1, 0.01), 6)
    layout = AoiLayout.from_fields(("a0", "a1", "a2", "b0", "b1", "b2", "R"), (0, 0, 0, 1, 1, 1, 2),
                                   (0, 1, 2, 0, 1, 2, 0))
    n = len(t)
    return AoiStream(layout, t, np.zeros((n, 7)), np.ones(n, bool), np.zeros(n))


def test_phase_cut_on_synthetic_events():
    s = _stream()
    ev = [_ev(1.0, EVENT_TRIAL_START), _ev(3.0, EVENT_GRASP), _ev(6.0, EVENT_RELEASE), _ev(6.5, EVENT_TRIAL_END)]
    (tr,) = trials_from_events(ev, [s])
    pick, place = tr.phases
    assert (pick.label, place.label) == ("pick_1", "place_2") and tr.clean
    assert tr.t_release == pytest.approx(6.0)
    assert s.t[pick.i0] == pytest.approx(1.0) and s.t[pick.i1 - 1] < 3.0 + GRASP_LAG_S <= s.t[pick.i1]
    assert pick.i1 == place.i0
    # the release sample is the place phase's last: the 0.5 s settle after it belongs to no action
    assert s.t[place.i1 - 1] == pytest.approx(6.0) and s.t[place.i1] > 6.0


def test_phase_cut_without_a_release_runs_to_the_trial_end():
    s = _stream()
    # the cylinder dropped in transport: the trigger is still pressed when the trial ends
    ev = [_ev(1.0, EVENT_TRIAL_START), _ev(3.0, EVENT_GRASP), _ev(5.0, EVENT_TRIAL_END, success=False, failure_reason=2)]
    (tr,) = trials_from_events(ev, [s])
    assert np.isnan(tr.t_release) and not tr.clean
    assert [p.label for p in tr.phases] == ["pick_1", "place_2"]
    assert s.t[tr.phases[1].i1 - 1] == pytest.approx(5.0)
    # never grasped: one failed pick phase up to the end
    ev = [_ev(1.0, EVENT_TRIAL_START), _ev(4.0, EVENT_TRIAL_END, success=False, failure_reason=4, attempts=0)]
    (tr,) = trials_from_events(ev, [s])
    assert [p.label for p in tr.phases] == ["pick_1"] and s.t[tr.phases[0].i1 - 1] == pytest.approx(4.0)


@pytest.fixture(scope="module")
def generated_bag(tmp_path_factory):
    """Two lined-up trials of op1 from the in-process generator (the `make dataset` path)."""
    from gaze_intent_nodes.bag.writer import BagWriter
    from gaze_intent_experiments.datagen.generate import profile_path, session_seed
    from gaze_intent_experiments.datagen.loop import SessionLoop, SessionSpec
    from teleop_sim_node.world.protocol import Schedule

    path = tmp_path_factory.mktemp("gen") / "op1_lined_up"
    seed = session_seed(15, "op1", "lined_up")
    with BagWriter(str(path)) as w:
        w.set_metadata("participant", "op1")
        SessionLoop(SessionSpec("lined_up", profile_path("op1"), Schedule.cycled(2, ["lined_up"], seed).trials, seed,
                                1.0, participant="op1"), writer=w).run()
    return read_bag(str(path))


@pytest.mark.slow
def test_phase_cut_on_a_generated_bag(generated_bag):
    trials = [t for t in generated_bag.trials if len(t.phases) == 2]
    assert trials and any(not np.isnan(t.t_release) for t in trials)
    for tr in trials:
        s = tr.stream
        pick, place = tr.phases
        assert s.t[pick.i1 - 1] <= tr.t_grasp + GRASP_LAG_S       # no pick sample after grasp + lag
        assert place.i0 == pick.i1 and s.t[place.i0] >= tr.t_grasp - 0.1   # the cut: where the feature turns pressed
        if not np.isnan(tr.t_release):
            assert s.t[place.i1 - 1] <= tr.t_release                 # no place sample after the release
            assert tr.t_release < tr.t_end
            # and the cut is at the release, not earlier: the next sample is after it
            assert place.i1 == len(s.t) or s.t[place.i1] > tr.t_release
        # what the models see: released trigger in the pick phase, pressed in the place phase
        assert s.grasp[pick.i0:pick.i1].max() == 0.0
        assert s.grasp[place.i0:place.i1].min() == 1.0


# -- the split: the paper's sizes, count-based, no hash --------------------------------

def _fake_trials(pattern):
    """Trial records (metadata only) from {bag: [[trial_id, clean, pick, place], ...]}."""
    from gaze_intent_experiments.intent.dataset import Phase, Trial

    out = []
    for bag, rows in sorted(pattern.items()):
        op, config = bag.split("_", 1)
        for k, (tid, clean, i, j) in enumerate(rows):
            tr = Trial(trial_id=tid, bag="/bags/" + bag, participant=op, configuration=config, scene_name=config,
                       pick_target=i, place_target=j, success=bool(clean), grasp_attempts=1,
                       failure_reason=0 if clean else 1, failure_detail="", t_start=10.0 * k,
                       t_grasp=10.0 * k + 4, t_end=10.0 * k + 8)
            tr.phases = [Phase("pick_%d" % i, "pick", 0, 1, 0, 1)] + \
                ([Phase("place_%d" % j, "place", 1, 2, 1, 2)] if clean else [])
            out.append(tr)
    return out


def test_split_counts_and_roles_on_a_made_up_pattern():
    from gaze_intent_experiments.intent.dataset import split_trials

    rng = np.random.default_rng(0)
    pattern = {"%s_%s" % (op, c): [[k + 1, bool(rng.random() < 0.8), k % 3, (k // 3) % 3] for k in range(n)]
               for op, c, n in (("op1", "lined_up", 70), ("op2", "lined_up", 70), ("op3", "lined_up", 40),
                                ("op1", "triangle", 30), ("op3", "triangle", 30))}
    trials = _fake_trials(pattern)
    sp = split_trials(trials, ["op1", "op2"], "lined_up", 40,
                      {"lined_up": {"op1": 5, "op2": 5, "op3": 20}, "triangle": {"op1": 10, "op3": 15}})
    assert not sp.shortfall
    assert len(sp.train) == 80 and {t.participant for t in sp.train} == {"op1", "op2"}
    assert len(sp.test["lined_up"]) == 30 and len(sp.test["triangle"]) == 25
    # the first clean trials in recording order train, the next test, every other clean one calibrates
    op1 = [t for t in trials if t.clean and t.participant == "op1" and t.configuration == "lined_up"]
    assert [t.key for t in sp.train if t.participant == "op1"] == [t.key for t in op1[:40]]
    assert [t.key for t in sp.test["lined_up"] if t.participant == "op1"] == [t.key for t in op1[40:45]]
    assert {t.key for t in sp.calibration["lined_up"] if t.participant == "op1"} == {t.key for t in op1[45:]}
    assert "op3" not in {t.participant for c in sp.calibration.values() for t in c}
    roles = [t.key for t in sp.train] + [t.key for c in sp.test.values() for t in c] + \
        [t.key for c in sp.calibration.values() for t in c]
    assert len(roles) == len(set(roles))                                     # disjoint
    # no training operator's clean trial is thrown away; only clean trials take part
    assert {t.key for t in trials if t.clean and t.participant in ("op1", "op2")} <= set(roles)
    assert all(t.clean for t in trials if t.key in set(roles))
    # the order the bags are read in does not matter
    sp2 = split_trials(trials[::-1], ["op1", "op2"], "lined_up", 40,
                       {"lined_up": {"op1": 5, "op2": 5, "op3": 20}, "triangle": {"op1": 10, "op3": 15}})
    assert [t.key for t in sp2.train] == [t.key for t in sp.train]
    # asking for more than there is: a smaller set, said so
    sp3 = split_trials(trials, ["op1", "op2"], "lined_up", 60, {"lined_up": {"op3": 50}})
    assert any("train" in s for s in sp3.shortfall) and any("op3: test" in s for s in sp3.shortfall)


def test_split_gives_the_papers_counts_on_the_committed_spec():
    """The committed spec's clean pattern (tests/data/paper_clean_pattern.json: per bag of
    `make dataset`, each trial's id, clean flag and targets; written by the report step of
    issue 15 from the generated dataset) split with config/training.yaml gives the paper's
    160 / 128 / 156 sequences."""
    import json
    import os

    import yaml

    from gaze_intent_experiments.intent import paper
    from gaze_intent_experiments.intent.dataset import split_counts
    from gaze_intent_experiments.intent.train import load_config, split_of

    root = os.path.join(os.path.dirname(__file__), "..")
    with open(os.path.join(root, "tests", "data", "paper_clean_pattern.json")) as f:
        pattern = json.load(f)
    with open(os.path.join(root, "config", "datasets", "paper.yaml")) as f:
        spec = yaml.safe_load(f)
    # the pattern is the committed spec's: one bag per (operator, scene), as many trials as it asks for
    want = {"%s_%s" % (op, sc): (n[op] if isinstance(n, dict) else n)
            for sc, n in spec["scenes"].items() for op in spec["operators"]}
    assert {b: len(r) for b, r in pattern["bags"].items()} == want
    cfg = load_config(os.path.join(root, "config", "training.yaml"))
    counts = split_counts(split_of(_fake_trials(pattern["bags"]), cfg))
    assert not counts["shortfall"]
    assert counts["train"]["total"] == paper.TRAIN_SEQUENCES == 160
    assert counts["test"]["lined_up"]["total"] == paper.TEST_SEQUENCES["lined_up"] == 128
    assert counts["test"]["triangle"]["total"] == paper.TEST_SEQUENCES["triangle"] == 156
    assert counts["train"]["by_operator"] == {"op1": 40, "op2": 40}
    assert counts["test"]["lined_up"]["by_operator"] == {"op1": 8, "op2": 8, "op3": 24, "op4": 24}
    # every intention has data (paper: 19-31 per naive model, 17-28 / 19-33 per test intention). The
    # split does not balance intentions (nor did the paper's): pick_0, the rear cylinder, fails most
    # often, so it has the fewest clean trials (lined-up test: 10 sequences on the committed spec)
    for k in ("pick_0", "pick_1", "pick_2", "place_0", "place_1", "place_2"):
        assert counts["train"][k] >= 19 and counts["test"]["lined_up"][k] >= 10 and counts["test"]["triangle"][k] >= 14
    for c in ("lined_up", "triangle"):
        assert counts["calibration"][c]["trials"] >= 10 and set(counts["calibration"][c]["by_operator"]) == {"op1", "op2"}


# -- κ: chosen on the calibration set only -----------------------------------------------

def test_kappa_is_chosen_on_calibration_trials_only(tmp_path):
    from gaze_intent_experiments.intent import synthetic as S
    from gaze_intent_experiments.intent.dataset import load_trials
    from gaze_intent_experiments.intent.evaluate import evaluate_model_config, sequence_counts, split_sets
    from gaze_intent_experiments.intent.train import calibrate_model, split_of, train_model

    for k, op in enumerate(("op1", "op2", "op3")):
        S.write_bag(tmp_path / ("%s_lu" % op), S.SessionSpec(trials=8 if op != "op3" else 3, participant=op, seed=k))
    cfg = dict(training_operators=["op1", "op2"], train_configuration="lined_up",
               split=dict(train_trials=4, test_trials={"lined_up": {"op1": 1, "op2": 1, "op3": 3}}),
               n_states={"naive": 5, "semantic": 4}, restarts=1, n_iter=10, tol=0.1, min_covar=1e-3, seed=1,
               window_s=0.9, kappa=0.0)

    def run(trials):
        sp = split_of(trials, cfg)
        model = train_model("semantic", sp.train, cfg, log=lambda *a: None)
        meta_k = calibrate_model(model, sp.calibration, cfg, 100.0, log=lambda *a: None)["lined_up"]["kappa"]
        test, cal, _ = split_sets(trials, {"semantic": model}, cfg)
        r = evaluate_model_config("semantic", "lined_up", model, test["lined_up"], cal["lined_up"], 0.9, [0.9], 0.0,
                                  {"op1", "op2"}, 100.0, train_counts=sequence_counts(sp.train))
        return model, meta_k, r["block"], sp

    trials = load_trials(str(tmp_path))
    model, k1, b1, sp = run(trials)
    kc = b1["kappa_calibrated"]
    assert kc["kappa"] == pytest.approx(k1) and model.metadata["kappa"] == pytest.approx(k1)
    assert kc["calibration"]["predictability"] == pytest.approx(0.705, abs=0.01)   # the paper's, semantic lined-up
    assert kc["calibration"]["trials"] == len(sp.calibration["lined_up"]) == 6
    assert b1["counts"]["test"]["total"] == 10 and b1["counts"]["train"]["total"] == 16
    assert [p["kappa"] for p in b1["kappa_curve"]] == sorted(p["kappa"] for p in b1["kappa_curve"])

    # scramble the gaze of every test trial (only inside its phases): κ stays, the test numbers move
    test_keys = {t.key for ts in sp.test.values() for t in ts}
    rng = np.random.default_rng(1)
    for t in trials:
        if t.key in test_keys:
            for p in t.phases:
                L = t.stream.likelihoods[p.i0:p.i1]
                t.stream.likelihoods[p.i0:p.i1] = L[:, rng.permutation(L.shape[1])]
    _, k2, b2, _ = run(trials)
    assert k2 == k1 and b2["kappa_calibrated"]["kappa"] == k1
    assert b2["kappa_calibrated"]["accuracy_at_paper_predictability"] != kc["accuracy_at_paper_predictability"]
    # the same on a calibration trial does move κ: the test above can fail
    cal = sp.calibration["lined_up"][0]
    for p in cal.phases:
        cal.stream.likelihoods[p.i0:p.i1] *= 0.5
    _, k3, _, _ = run(trials)
    assert k3 != k1


def test_kappa_for_predictability_and_curve():
    from gaze_intent_core.intent.kappa import curve, kappa_for_predictability, rates

    top = np.array([5.0, 4.0, 3.0, 2.0, 1.0, -np.inf, 0.5, 6.0, 7.0, 8.0])
    correct = np.array([1, 1, 0, 1, 0, 0, 1, 1, 1, 0], bool)
    k = kappa_for_predictability(top, 0.7)
    assert rates(top, correct, k)[1] == pytest.approx(0.7) and 1.0 < k < 2.0
    assert rates(top, correct, kappa_for_predictability(top, 0.0))[1] == 0.0
    c = curve(top, correct, extra=[k])
    assert c[0]["predictability"] >= c[-1]["predictability"] and any(p["kappa"] == k for p in c)


def test_estimator_uses_the_models_kappa_unless_given():
    from gaze_intent_core.intent.models import IntentModel
    from gaze_intent_nodes.estimation import EstimatorCore

    class _H:   # never scored here
        pass

    hmms = {"pick": _H(), "place": _H()}
    m = IntentModel("semantic", True, hmms, {"kappa": 123.5})
    assert EstimatorCore(m).core.kappa == 123.5                       # not given: the file's calibrated κ
    assert EstimatorCore(m, kappa=float("nan")).core.kappa == 123.5   # the node's default (NaN)
    assert EstimatorCore(m, kappa=0.0).core.kappa == 0.0              # given: that one
    assert EstimatorCore(IntentModel("semantic", True, hmms, {})).core.kappa == 0.0
