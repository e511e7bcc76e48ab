"""gaze_intent_core.timing.Periodic: a device node starved for a while still takes every sample."""
from gaze_intent_core.timing import Periodic


def test_a_stall_of_over_a_second_is_caught_up_sample_by_sample():
    p = Periodic(100.0, 0.0)
    assert len(p.due(0.0)) == 1
    late = p.due(1.5)                       # the callback 1.5 s late (a loaded machine)
    assert len(late) == 150 and abs(late[0] - 0.01) < 1e-12 and abs(late[-1] - 1.5) < 1e-9


def test_a_jump_beyond_the_queue_skips_ahead():
    p = Periodic(100.0, 0.0)
    p.due(0.0)
    assert p.due(60.0) == [60.0]            # a minute: no burst of 6000 samples
