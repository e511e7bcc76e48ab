"""The operator's response to assistance (operator/response.py) and the unassisted operator kept as is.

- Off: the unassisted operator's outputs are those of the calibrated model before the
  response model existed, to the bit (digests recorded from commit 74350d9 with
  `python tests/test_operator_response.py`), whatever the response section says; a
  generated off-mode session likewise (slow).
- A scripted wrong pull (the toy world moves the gripper away from where the hand put
  it, sideways, away from the target) is pushed back exactly `reaction_time_s` after
  it is first seen, against the pull; an agreeing pull raises trust and is not resisted.
"""
import hashlib
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_operator_model import ToyWorld, profile, run  # noqa: E402

from teleop_sim_node.operator.model import OperatorModel  # noqa: E402

# Recorded at 74350d9 (before the response model) by this file's __main__.
TOY_DIGESTS = {
    "op1": "934c89cb3332b332738767e9dd69bc3344102f15829a7e46f60b9515cf084d84",
    "op2": "00b50a4ee4dcd2dca420bd3f231bfed530b5f200538bb366b5d00badde201251",
    "op3": "263627b37bbfb0a35e89a299e0024ed0f1ef7cd00b69cadb3cca03686db2b049",
    "op4": "6462f512652921b0c0ac35ffc013c3623b995f721527cc8a4a13633adfe4dd7e",
}
SESSION_DIGESTS = {
    ("op1", "lined_up"): "6677b7860652bf1746a3e452844c823c5e770ed24a083dc8cebedfe2d2312aaf",
    ("op4", "triangle"): "c8bb5a1c90252e4cd414b42f86d77cd0bb9d6719449f5b3221fde2b11ddc6ed4",
}


def toy_digest(prof, seed=3, **model_kw):
    """sha256 of every eye and hand output of one toy-world trial (pick 0, place 2)."""
    w = ToyWorld(pick=0, place=2)
    m = OperatorModel(prof, np.random.default_rng(seed), **model_kw)
    log = []
    run(w, m, 30.0, log=log)
    h = hashlib.sha256()
    for t, e, hand, d in log:
        if e is None:
            continue
        h.update(np.float64(t).tobytes() + e.direction.tobytes() + e.point_of_regard.tobytes())
        h.update(bytes([e.movement, e.eyes_open]) + e.fixated.encode())
        h.update(hand.position.tobytes() + hand.quat.tobytes() + np.float64(hand.trigger).tobytes())
    return h.hexdigest()


def session_digest(operator, scene, mode="off", seed=7):
    """sha256 of every message (topic, stamp, CDR) of a one-trial generated session."""
    from gaze_intent_experiments.datagen.generate import profile_path, session_seed
    from gaze_intent_experiments.datagen.loop import SessionLoop, SessionSpec
    from teleop_sim_node.world.protocol import Schedule

    h = hashlib.sha256()

    class Hashing(SessionLoop):
        def _out(self, topic, t, msg):
            h.update(topic.encode() + np.int64(int(round(t * 1e9))).tobytes() + bytes(self._serialize(msg)))

    s = session_seed(seed, operator, scene)
    loop = Hashing(SessionSpec(scene, profile_path(operator), Schedule.cycled(1, [scene], s).trials, s, 1.0,
                               arbitration_mode=mode, participant=operator))
    loop.run(max_sim_s=40.0)
    return h.hexdigest()


# ---------------------------------------------------------------- off: unchanged
@pytest.mark.parametrize("op", ["op1", "op2", "op3", "op4"])
def test_unassisted_operator_is_the_calibrated_one_to_the_bit(op):
    assert toy_digest(profile(op)) == TOY_DIGESTS[op]


def test_response_section_does_not_touch_the_unassisted_operator():
    from teleop_sim_node.operator.profile import with_overrides
    p = profile("op2")
    extreme = with_overrides(p, response={"reaction_time_s": 0.03, "agree_angle_deg": 5.0,
                                          "resist_deviation_m": 0.005, "trust_gain_per_s": 10.0,
                                          "trust_recovery_s": 0.0})
    assert toy_digest(extreme) == toy_digest(p) == TOY_DIGESTS["op2"]


@pytest.mark.slow
@pytest.mark.parametrize("operator, scene", sorted(SESSION_DIGESTS))
def test_off_mode_session_is_unchanged_message_by_message(operator, scene):
    assert session_digest(operator, scene) == SESSION_DIGESTS[(operator, scene)]


# ---------------------------------------------------------------- assisted: the response
class PullingWorld(ToyWorld):
    """The toy world with an assistance that shows the gripper `offset` away from the hand
    (in the world frame) from the first slow moment of `phase` on, for `hold_s` seconds."""

    def __init__(self, model, offset, phase="align", hold_s=10.0, **kw):
        super().__init__(**kw)
        self.model, self.offset_pull = model, np.asarray(offset, float)
        self.phase, self.hold_s = phase, hold_s
        self.pull_t = None

    def apply(self, t, hand):
        super().apply(t, hand)
        task = self.model.task
        if self.pull_t is None and task is not None and task.phase == self.phase and not self.model.hand.moving(t):
            self.pull_t = t
        if self.pull_t is not None and t < self.pull_t + self.hold_s:
            self.tcp = hand.position + self.offset_pull


def pulled(op, offset, seed=3, phase="align", hold_s=10.0, **prof_response):
    from teleop_sim_node.operator.profile import with_overrides
    p = profile(op)
    if prof_response:
        p = with_overrides(p, response=prof_response)
    m = OperatorModel(p, np.random.default_rng(seed), assisted=True)
    w = PullingWorld(m, offset, phase=phase, hold_s=hold_s, pick=1, place=0)
    log = []
    run(w, m, 12.0, log=log, until_done=False)
    return w, m, log


@pytest.mark.parametrize("rt", [0.05, 0.2])
def test_wrong_pull_is_pushed_back_after_the_reaction_time(rt):
    # pick_1 is the middle cylinder at (0, 0.25), seen from (-1.1, 0): at the pre-grasp point in
    # front of it the hand's way to its axis is about +x; a 4 cm pull in -y is 100 deg off it
    w, m, log = pulled("op1", [0.0, -0.04, 0.0], hold_s=0.5, reaction_time_s=rt, trust_recovery_s=30.0)
    assert w.pull_t is not None
    r = m.response.state.reactions[0]
    # first seen on the first tick after the percept that showed it (ticks of 5 ms, calls of 10 ms)
    assert w.pull_t < r.t_seen <= w.pull_t + 0.01 + m.tick_s + 1e-9
    assert r.t_react == pytest.approx(r.t_seen + rt, abs=1e-9)
    # the hand keeps its plan until the reaction, then moves against the pull (+y)
    x = {round(t, 3): hand.position[1] for t, e, hand, d in log}
    before = [x[round(t, 3)] for t, e, hand, d in log if r.t_seen <= t <= r.t_react - 0.01]
    assert max(before) - min(before) < 0.005
    after = [x[round(t, 3)] for t, e, hand, d in log if r.t_react + 0.3 <= t <= r.t_react + 0.4]
    assert min(after) - x[min(x, key=lambda k: abs(k - r.t_react))] > 0.02
    assert m.task.resists >= 1 and m.response.state.trust == 0.0
    # pushed-back pulls are not taken for a blocked gripper (the bump rule is off for them)
    assert m.task.bumps == 0


def test_small_or_agreeing_pull_is_followed_not_resisted():
    # toward the target's axis (+x from the pre-grasp point in front of the cylinder): the operator's way
    w, m, log = pulled("op1", [0.03, 0.0, 0.0], phase="align", hold_s=1.5)
    st = m.response.state
    assert st.reactions == [] and st.agree_s > 0.2 and st.trust > 0.2
    assert m.task.bumps == 0
    # 1 cm sideways: not more than the operator notices, nothing happens
    w, m, log = pulled("op1", [0.0, -0.01, 0.0])
    assert m.response.state.reactions == [] and m.response.state.agree_s == 0.0


def scripted(gripper_at, hand_at, target, t_end=1.5, dt=0.005, percept_s=0.02, **prof_response):
    """Feed a Response, tick by tick, a hand and a gripper seen (new percept every percept_s)."""
    from teleop_sim_node.operator.profile import with_overrides
    from teleop_sim_node.operator.response import Response
    p = profile("op1")
    if prof_response:
        p = with_overrides(p, response=prof_response)
    r = Response(p.response, p.hand.bump_detect_m)
    pushes, seen = [], None
    for i in range(int(round(t_end / dt)) + 1):
        t = i * dt
        if seen is None or i % int(round(percept_s / dt)) == 0:
            seen = np.asarray(gripper_at(t), float)
        push = r.step(t, dt, np.asarray(hand_at(t), float), seen, 0.05, np.asarray(target, float),
                      "transport")
        if push is not None:
            pushes.append((t, push))
    return r, pushes


def test_slow_but_right_pull_is_followed_not_resisted():
    # the hand has stopped over the disk at (0.2, 0); the autopilot carries the load slower, 10 cm
    # behind the hand, toward the same disk (0.3, 0): going my way, though its offset from the hand
    # points away from the target (the rule of the offset pushed back here)
    def gripper(t):
        return [0.1 + 0.06 * t, 0.0, 0.1]

    r, pushes = scripted(gripper, lambda t: [0.2, 0.0, 0.1], [0.3, 0.0, 0.0], t_end=1.5)
    assert pushes == [] and r.state.reactions == []
    assert r.state.agree_s > 1.0 and r.state.trust > 0.5
    # standing still at the disk, still behind the hand: it is where the operator wants the load
    r, pushes = scripted(lambda t: [0.3, 0.0, 0.1], lambda t: [0.36, 0.0, 0.1], [0.3, 0.0, 0.0])
    assert pushes == [] and r.state.agree_s > 1.0


@pytest.mark.parametrize("rt", [0.05, 0.2])
def test_scripted_wrong_pull_is_pushed_back_after_the_reaction_time(rt):
    # the hand holds still; the gripper is carried sideways (+y) at 0.1 m/s, 90 deg off the way to
    # the target (+x): pushed back once it is past resist_deviation_m, after the reaction time
    def gripper(t):
        return [0.0, 0.1 * t, 0.1]

    r, pushes = scripted(gripper, lambda t: [0.0, 0.0, 0.1], [0.3, 0.0, 0.0], t_end=1.0,
                         reaction_time_s=rt, resist_deviation_m=0.025, trust_recovery_s=30.0)
    # (the scripted gripper goes on; the model judges again only after its push: pushing_until)
    assert r.state.reactions and pushes
    seen_t = r.state.reactions[0].t_seen
    # first judged wrong on the first percept past 2.5 cm (0.26 s at 0.1 m/s, percepts every 20 ms)
    assert 0.25 < seen_t <= 0.26 + 1e-9
    t_push, push = pushes[0]
    assert t_push == pytest.approx(seen_t + rt, abs=1e-9)
    assert push[1] < -0.025 and abs(push[0]) < 1e-9       # against the pull, as seen then
    assert r.state.trust == 0.0


def test_trust_leaves_the_error_to_the_robot():
    m = OperatorModel(profile("op1"), np.random.default_rng(1), assisted=True)
    m.response.state.trust = 0.75
    assert np.allclose(m._let_go(np.array([0.04, -0.02, 0.01])), [0.01, -0.005, 0.01])
    assert OperatorModel(profile("op1"), np.random.default_rng(1))._let_go is not None


def test_response_parameters_are_validated(tmp_path):
    import yaml
    from test_operator_model import OPS
    from teleop_sim_node.operator.profile import ProfileError, load_profile
    d = yaml.safe_load(open(os.path.join(OPS, "op1.yaml")))
    d["response"]["reaction_time_s"] = 2.0
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(ProfileError, match="response.reaction_time_s must be in"):
        load_profile(str(path))


if __name__ == "__main__":
    for op in sorted(TOY_DIGESTS):
        print("    %r: %r," % (op, toy_digest(profile(op))))
    for key in sorted(SESSION_DIGESTS):
        print("    %r: %r," % (key, session_digest(*key)))
