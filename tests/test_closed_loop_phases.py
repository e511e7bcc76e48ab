"""closed_loop_phases: the operator's phases grouped into the task's steps, paired with off's on the
same trials, and the failures grouped by kind."""
import json

from gaze_intent_experiments.closed_loop_phases import failure_kind, main, phase_table, steps_of


def rec(mode, session, success, phases, failure="", resists=0):
    return {"mode": mode, "operator": "op1", "configuration": "triangle", "session": session,
            "success": success, "failure": failure, "operator_phases_s": phases,
            "resists": resists, "bumps": 0}


def test_steps_sum_the_operator_phases():
    s = steps_of(rec("off", 0, True, {"onset": 1.0, "reach": 2.0, "press": 0.5, "lift": 0.25,
                                      "miss": 0.25, "check": 1.0, "approach": 3.0}))
    assert s["reach"] == 3.0 and s["grasp attempts"] == 2.0 and s["pick descent"] == 3.0
    assert s["transport"] == 0.0


def test_phase_table_pairs_only_trials_successful_in_both():
    recs = [rec("off", 0, True, {"approach": 4.0}), rec("blend", 0, True, {"approach": 2.0},
                                                        resists=2),
            rec("off", 1, False, {"approach": 9.0}), rec("blend", 1, True, {"approach": 7.0}),
            rec("off", 2, True, {"approach": 5.0}), rec("blend", 2, False, {"approach": 1.0})]
    rows = phase_table(recs, ["off", "blend"])
    blend = next(r for r in rows if r.startswith("| blend |")).split(" | ")
    off = next(r for r in rows if r.startswith("| off (same trials) |")).split(" | ")
    assert blend[1] == "1" and blend[4] == "2.00" and blend[-2] == "2.00"   # session 0 only
    assert off[4] == "4.00"


def test_failure_kinds():
    assert failure_kind("no grasp within 20.0 s") == "no grasp in time"
    assert failure_kind("cylinder 0 released 0.131 m from disk 0 (limit 0.10 m)") == \
        "released off the disk"
    assert failure_kind("cylinder 0 fell off the table") == "dropped / fell off the table"
    assert failure_kind("something new").startswith("other: ")


def test_command_line_writes_the_report(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "trials.json").write_text(json.dumps(
        [rec("off", 0, True, {"transport": 1.0}),
         rec("autopilot", 0, False, {"transport": 3.0}, failure="cylinder 0 toppled (tilt 46)")]))
    out = tmp_path / "phases.md"
    assert main([str(out), str(run)]) == 0
    text = out.read_text()
    assert "| autopilot | 1 | 0 | toppled before the place 1 |" in text
    assert main([str(out)]) == 2
