"""The paper's protocol (issue 15): the phase cut at the events the paper names, the
count-based split with the paper's data sizes, and κ chosen on calibration data only."""
from types import SimpleNamespace

import numpy as np
import pytest

from gaze_intent_nodes.intent.dataset import (EVENT_GRASP, EVENT_RELEASE, EVENT_TRIAL_END, EVENT_TRIAL_START,
                                              AoiStream, read_bag, trials_from_events)
from gaze_intent_nodes.intent.features import GRASP_LAG_S, AoiLayout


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
    from gaze_intent_nodes.datagen.generate import profile_path, session_seed
    from gaze_intent_nodes.datagen.loop import SessionLoop
    from teleop_sim_node.world.protocol import Schedule

    path = tmp_path_factory.mktemp("gen") / "op1_lined_up"
    seed = session_seed(15, "op1", "lined_up")
    with BagWriter(str(path)) as w:
        w.set_metadata("participant", "op1")
        SessionLoop("lined_up", profile_path("op1"), Schedule.cycled(2, ["lined_up"], seed).trials, seed, 1.0,
                    writer=w, participant="op1").run()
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
