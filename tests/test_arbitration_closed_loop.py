"""Closed-loop evaluation bookkeeping (arbitration.closed_loop): per-trial scoring from trial events, the gripper
track and the arbitration states; where the operator's time goes; the summary and report tables."""
import os
from types import SimpleNamespace

import numpy as np
import pytest

from gaze_intent_experiments import closed_loop as cl


def ev(t, event, **kw):
    d = dict(trial_id=1, pick_target=1, place_target=2, grasp_attempts=0, success=False, failure_detail="")
    d.update(kw)
    return SimpleNamespace(t=t, event=event, **d)


def one_trial():
    events = [ev(0.0, cl.EV_START), ev(2.0, cl.EV_ATTEMPT), ev(4.0, cl.EV_GRASP, grasp_attempts=2),
              ev(7.0, cl.EV_RELEASE), ev(7.5, cl.EV_END, success=True, grasp_attempts=2)]
    t = np.arange(0.0, 7.6, 0.01)
    track = np.column_stack([t, 0.1 * t, np.zeros_like(t), np.zeros_like(t)])      # 0.1 m/s along x
    arb = []
    for tk in np.arange(0.0, 7.5, 1 / 90):
        if 1.0 <= tk < 1.5:
            arb.append((tk, 0.5, "pick_0", "pick_0 p=0.9"))                             # wrong goal
        elif 1.5 <= tk < 1.6:
            arb.append((tk, 0.0, "", "user moves away from pick_0: assistance withdrawn"))
        elif 5.0 <= tk < 6.0:
            arb.append((tk, 0.4, "place_2", "place_2 p=0.9"))                           # right goal
        else:
            arb.append((tk, 0.0, "", "no assistance"))
    return events, track, arb


def test_score_trials_counts_attempts_times_path_and_wrong_goal_episodes():
    events, track, arb = one_trial()
    (r,) = cl.score_trials(events, track, arb)
    assert r["success"] and r["failed_grasps"] == 1 and r["repeated_attempts"] == 1
    assert r["time_to_grasp_s"] == pytest.approx(4.0) and r["time_to_place_s"] == pytest.approx(7.0)
    assert r["place_phase_s"] == pytest.approx(3.0)
    assert r["path_length_m"] == pytest.approx(0.7, abs=0.002)          # cue -> release at 0.1 m/s
    assert r["assisted_samples"] == pytest.approx(90 * 1.5, abs=2)
    assert r["wrong_samples"] == pytest.approx(45, abs=1)
    (episode,) = r["wrong_episodes"]
    assert episode["goal"] == "pick_0" and episode["truth"] == "pick_1"
    assert episode["ended"] == "withdrawn: user disagreed" and episode["duration_s"] == pytest.approx(0.5, abs=0.02)


def test_operator_phases_and_summary_tables():
    task = SimpleNamespace(log=[(0.0, "onset"), (1.0, "reach"), (2.5, "align"), (3.0, "approach"), (4.0, "press"),
                                (4.4, "lift"), (4.6, "check"), (5.5, "transport"), (7.5, "place"), (8.0, "release"),
                                (8.2, "after")])
    ph = cl.operator_phases(task)
    assert ph["reach"] == pytest.approx(1.5) and ph["transport"] == pytest.approx(2.0) and "after" not in ph
    events, track, arb = one_trial()
    recs = cl.score_trials(events, track, arb)
    for r in recs:
        r.update(operator="op3", configuration="triangle", mode="blend", operator_phases_s=ph, bumps=1)
    s = cl.summarise(recs)
    assert s["trials"] == 1 and s["success_rate"] == 1.0 and s["bumps_per_trial"] == 1.0
    assert s["operator_phases_s"]["place"] == pytest.approx(0.5) and s["operator_phases_s"]["miss"] == 0.0
    assert s["wrong_goal_assist_rate"] == pytest.approx(1 / 3, abs=0.02)
    off = dict(s, failed_grasps_per_trial=2.0, time_to_place_s=10.0, success_rate=0.5)
    md = cl.tables({"off": {"triangle": off}, "blend": {"triangle": s}}, "# header")
    assert "### triangle" in md and "Where the time goes" in md
    assert "blend vs off: failed grasps x 0.50, time to place -30.0 %, success +0.50" in md


def test_paired_delta_over_sessions_successful_in_both_modes():
    recs = []
    for k, (off_t, blend_t) in enumerate([(10.0, 9.0), (12.0, 11.0), (11.0, None), (9.0, 9.5)]):
        recs.append(dict(operator="op3", configuration="triangle", session=k, mode="off", time_to_place_s=off_t))
        recs.append(dict(operator="op3", configuration="triangle", session=k, mode="blend", time_to_place_s=blend_t))
    d = cl.paired_delta(recs, "blend")
    diffs = np.array([-1.0, -1.0, 0.5])                     # session 2 failed in blend: left out
    assert d["n"] == 3 and d["mean_s"] == pytest.approx(diffs.mean(), abs=1e-4)
    assert d["se_s"] == pytest.approx(diffs.std(ddof=1) / np.sqrt(3), abs=1e-4)
    assert d["rel"] == pytest.approx(diffs.mean() / np.mean([10.0, 12.0, 9.0]), abs=1e-4)
    assert cl.paired_delta([r for r in recs if r["session"] == 0], "blend") is None     # one pair: no error bar


def test_design_sessions_share_seeds_across_modes_and_paired_sessions_get_their_own():
    from gaze_intent_experiments.datagen.generate import session_seed

    d = cl.Design(["op3", "op4"], ["lined_up", "triangle"], ["off", "blend"], trials=3, seed=7)
    ss = d.sessions(d.modes)
    assert len(ss) == 2 * 2 * 2 and [s.session.arbitration_mode for s in ss[:2]] == ["off", "blend"]
    assert all(len(s.session.trials) == 3 and s.paired_k is None
               and s.session.seed == session_seed(7, s.session.participant, s.session.scene)
               for s in ss)
    assert ss[0].label() == ["op3", "lined_up", "off"]
    assert ss[0].session.profile_path.endswith("op3.yaml")
    assert d.meta() == {"design": "sessions of trials", "trials_per_session": 3, "sessions": 1, "seed": 7,
                        "operators": ["op3", "op4"]}
    p = cl.Design(["op3"], ["triangle"], ["off", "blend"], trials=3, seed=7, paired=True)
    ps = p.sessions(["blend"])
    assert [s.paired_k for s in ps] == [0, 1, 2] and all(len(s.session.trials) == 1 for s in ps)
    assert [s.session.seed - ps[0].session.seed for s in ps] == [0, 7919, 2 * 7919]
    assert ps[1].label() == ["op3", "triangle", "blend", 1]
    assert p.meta()["trials_per_session"] == 1 and p.meta()["sessions"] == 3
    # the paired session's one trial: the scene's k-th (pick, place) pair, seeded from the session
    (t1,) = ps[1].session.trials
    assert t1.scene == "triangle" and t1.seed == ps[1].session.seed * 7 + 1


def test_assistance_model_path_and_a_missing_model_is_refused_before_anything_runs(tmp_path):
    a = cl.Assistance(str(tmp_path), "semantic")
    assert a.model_path() == str(tmp_path / "semantic.npz")
    d = cl.Design(["op3"], ["triangle"], ["off", "blend"], trials=1)
    with pytest.raises(FileNotFoundError, match="semantic.npz"):
        cl.evaluate(d, a, "x", str(tmp_path / "reports"))
    assert not (tmp_path / "reports").exists()


def _summary(**kw):
    s = dict(trials=48, success_rate=0.9, failed_grasps_per_trial=0.1, time_to_grasp_s=5.0, time_to_place_s=8.0,
             wrong_goal_episodes_per_trial=0.2, wrong_goal_mean_duration_s=0.6, resists_per_trial=0.1,
             wrong_goal_assist_rate=0.05)
    s.update(kw)
    return s


def test_goal_and_headline_table_against_off():
    off = _summary(failed_grasps_per_trial=0.4, time_to_place_s=12.0, success_rate=0.85)
    fast = _summary(time_to_place_paired_vs_off={"n": 40, "mean_s": -4.0, "se_s": 0.4, "rel": -0.33})
    assert cl.goal_met(fast, off) is True
    assert cl.goal_met(dict(fast, success_rate=0.8), off) is False                  # success lower
    assert cl.goal_met(dict(fast, failed_grasps_per_trial=0.25), off) is False      # more than half
    slow = dict(fast, time_to_place_paired_vs_off={"n": 40, "mean_s": -2.0, "se_s": 0.4, "rel": -0.2})
    assert cl.goal_met(slow, off) is False and cl.goal_met(_summary(), off) is None
    rows = cl.headline({"off": {"triangle": off}, "blend": {"triangle": fast}, "expected": {"triangle": slow}})
    assert len(rows) == 2 + 3
    assert "| triangle | blend | 48 | 0.90 | 0.10 (x0.25) |" in rows[3] and "-33.0 ± 3.3 % (n 40)" in rows[3]
    assert rows[3].endswith("| met |") and rows[4].endswith("| not met |") and rows[2].endswith("| - |")
    rows = cl.headline({"off": {"triangle": off, "all": off}, "blend": {"triangle": fast, "all": slow}})
    assert len(rows) == 2 + 4 and rows[-1].startswith("| all | blend |") and rows[-1].endswith("| not met |")


def test_response_and_sweep_arguments_are_validated():
    assert cl.parse_response(["reaction_time_s=0.1", "resist_deviation_m=0.04"]) == {
        "reaction_time_s": 0.1, "resist_deviation_m": 0.04}
    with pytest.raises(ValueError, match="response.reaction_time_s must be in"):
        cl.parse_response(["reaction_time_s=3"])
    with pytest.raises(ValueError, match="unknown key response.patience"):
        cl.parse_response(["patience=1"])
    assert cl.parse_sweep("response.agree_angle_deg=30,60") == ("response", "agree_angle_deg", [30.0, 60.0])
    assert cl.parse_sweep("confidence_threshold=0.4,0.6") == ("arbitration", "confidence_threshold",
                                                              ["0.4", "0.6"])
    for bad in ("confidence_threshold=0.4", "no_such_param=1,2", "response.reaction_time_s=0.1,9"):
        with pytest.raises(ValueError):
            cl.parse_sweep(bad)


def test_sweep_reuses_the_first_off_run_and_draws_the_tradeoff(tmp_path, monkeypatch):
    calls = []

    def fake_evaluate(design, assistance, report, out_root, jobs=2, baseline=None):
        v = float(assistance.overrides["confidence_threshold"])
        calls.append((report, baseline))
        d = str(tmp_path / report)
        off = _summary(failed_grasps_per_trial=0.4)
        blend = _summary(wrong_goal_episodes_per_trial=1.0 - v,
                         time_to_place_paired_vs_off={"n": 10, "mean_s": -v, "se_s": 0.1, "rel": -v / 2})
        return {"off": {"lined_up": off}, "blend": {"lined_up": blend}}, d

    monkeypatch.setattr(cl, "evaluate", fake_evaluate)
    design = cl.Design(["op1"], ["lined_up"], ["off", "blend"], trials=2, paired=True)
    rows = cl.sweep(design, cl.Assistance("models"), "tr", str(tmp_path), "arbitration",
                    "confidence_threshold", ["0.4", "0.8"])
    assert calls == [(os.path.join("tr", "sweep_confidence_threshold", "0.4"), None),
                     (os.path.join("tr", "sweep_confidence_threshold", "0.8"),
                      str(tmp_path / "tr" / "sweep_confidence_threshold" / "0.4"))]
    assert [r["time_saved"] for r in rows] == [0.2, 0.4] and rows[0]["failed_grasps_ratio"] == 0.25
    png = (tmp_path / "tr" / "sweep_confidence_threshold.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 5000
    md = (tmp_path / "tr" / "sweep_confidence_threshold.md").read_text()
    assert "| 0.8 | blend | lined_up | 40.0 ± 5.0 % |" in md


def test_combine_relabels_a_variant_and_keeps_two_batches_apart(tmp_path):
    import json

    from gaze_intent_experiments import closed_loop_combine as cc

    def rec(mode, session, t):
        return {"mode": mode, "operator": "op3", "configuration": "triangle", "session": session,
                "time_to_place_s": t}

    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "trials.json").write_text(json.dumps([rec("off", 0, 10.0), rec("blend", 0, 8.0)]))
    (b / "trials.json").write_text(json.dumps([rec("off", 0, 12.0), rec("blend", 0, 13.0)]))
    recs = cc.load_run("%s:blend=blend+x@100" % b)
    assert [(r["mode"], r["session"]) for r in recs] == [("blend+x", 100)]
    pooled = cc.load_run(str(a)) + cc.load_run("%s@100" % b)
    d = cl.paired_delta(pooled, "blend")
    assert d["n"] == 2 and d["mean_s"] == pytest.approx(-0.5)     # (8 - 10 + 13 - 12) / 2
    with pytest.raises(ValueError, match="MODE=LABEL"):
        cc.load_run("%s:blend" % a)


def test_a_paired_run_takes_the_first_sessions_of_a_larger_paired_baseline(tmp_path):
    import json

    design = cl.Design(["op3"], ["triangle"], ["off", "blend"], 2, seed=7, paired=True)
    big = cl.Design(["op3"], ["triangle"], ["off", "blend"], 4, seed=7, paired=True)
    (tmp_path / "closed_loop.json").write_text(json.dumps(
        {"_meta": dict(big.meta(), configurations=["triangle"])}))
    (tmp_path / "trials.json").write_text(json.dumps(
        [{"mode": m, "configuration": "triangle", "session": k} for k in range(4)
         for m in ("off", "blend")]))
    recs = cl.load_baseline(str(tmp_path), design.meta(), ["triangle"])
    assert sorted(r["session"] for r in recs) == [0, 1] and {r["mode"] for r in recs} == {"off"}
    with pytest.raises(ValueError, match="sessions"):       # a smaller baseline does not do
        cl.load_baseline(str(tmp_path), cl.Design(["op3"], ["triangle"], ["off"], 5, seed=7,
                                                  paired=True).meta(), ["triangle"])
    with pytest.raises(ValueError, match="seed"):
        cl.load_baseline(str(tmp_path), cl.Design(["op3"], ["triangle"], ["off"], 2, seed=8,
                                                  paired=True).meta(), ["triangle"])
    unpaired = cl.Design(["op3"], ["triangle"], ["off"], 2, seed=7)
    with pytest.raises(ValueError, match="design"):
        cl.load_baseline(str(tmp_path), unpaired.meta(), ["triangle"])
