"""The synthetic operator's core: profiles, the task/gaze phase logic, any scene, determinism.

A kinematic stand-in world (here, not the PyBullet world) keeps these tests fast:
the gripper follows the hand command exactly, a press within 3 cm of a
cylinder's axis holds it, and the display is driven like the trial protocol.
"""
import glob
import math
import os

import numpy as np
import pytest
import yaml

from teleop_sim_node.operator.eyes import MOVEMENT_BLINK, MOVEMENT_SACCADE
from teleop_sim_node.operator.model import OperatorModel
from teleop_sim_node.operator.percept import (DISPLAY_CUE, DISPLAY_DONE, DISPLAY_FIXATION, DISPLAY_REST,
                                              KIND_EFFECTOR, KIND_PICKABLE, KIND_PLACE_TARGET, Percept, SeenObject)
from teleop_sim_node.operator.profile import ProfileError, load_profile, profile_from_dict, profile_to_dict

from gaze_intent_core.geometry import look_at_matrix, matrix_to_quat

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OPS = os.path.join(ROOT, "config", "operators")
COLOURS = [(0.85, 0.15, 0.15, 1), (0.15, 0.65, 0.2, 1), (0.15, 0.3, 0.9, 1), (0.9, 0.8, 0.1, 1), (0.7, 0.2, 0.8, 1)]
UP = np.array([0.0, 0.0, 1.0])


def profile(name="op1"):
    return load_profile(os.path.join(OPS, name + ".yaml"))


class ToyWorld:
    """Kinematic scene: n cylinders on the left, m place positions on the right."""

    def __init__(self, n=3, m=3, spacing=0.3, pick=0, place=1):
        xs = np.linspace(spacing, -spacing, n) if n > 1 else [0.0]
        # more than three cylinders: staggered in y so that neighbours are not touching
        self.cyl = [np.array([x, 0.25 + (0.1 if (i % 2 and n > 3) else 0.0), 0.1]) for i, x in enumerate(xs)]
        self.disks = [np.array([x, -0.25, 0.001]) for x in np.linspace(0.3, -0.3, m)]
        self.pick, self.place = pick, place
        self.viewer = np.array([-1.1, 0.0, 0.75])
        self.vq = matrix_to_quat(look_at_matrix(self.viewer, (0.05, 0.0, 0.0)))
        self.rest = np.array([-0.4, 0.0, 0.3])
        self.tcp = self.rest.copy()
        self.held = None
        self.offset = None
        self.display = DISPLAY_FIXATION
        self.trial = 1
        self.presses = 0
        self.grasp_t = None
        self.release_t = None
        self.t_cue = None

    def percept(self, t):
        objs = []
        for i, c in enumerate(self.cyl):
            col = COLOURS[(i + self.trial) % len(COLOURS)]
            objs.append(SeenObject("cylinder_%d" % i, KIND_PICKABLE, i, c.copy(), np.array([0, 0, 0, 1.0]),
                                   np.array([0.05, 0.05, 0.2]), 0, col, True))
        pick_col = COLOURS[(self.pick + self.trial) % len(COLOURS)]
        for j, d in enumerate(self.disks):
            shown = self.display == DISPLAY_CUE and j == self.place
            objs.append(SeenObject("place_%d" % j, KIND_PLACE_TARGET, j, d.copy(), np.array([0, 0, 0, 1.0]),
                                   np.array([0.06, 0.06, 0.002]), 2, pick_col if shown else (1, 1, 1, 0), shown))
        objs.append(SeenObject("gripper", KIND_EFFECTOR, 0, self.tcp.copy(), np.array([0, 0, 0, 1.0]),
                               np.zeros(3), 3, (0.5, 0.5, 0.5, 1), True))
        return Percept(t, self.display, self.trial, "toy", self.viewer, self.vq, 0.77, self.rest,
                       np.array([0, 0, 0, 1.0]), tuple(objs), self.tcp.copy(), np.array([0, 0, 0, 1.0]))

    def apply(self, t, hand):
        self.tcp = hand.position.copy()
        if hand.trigger_pressed and self.held is None and self.display == DISPLAY_CUE:
            c = self.cyl[self.pick]
            if not getattr(self, "_pressed", False):
                self.presses += 1
                if np.linalg.norm((self.tcp - c)[:2]) < 0.03 and abs(self.tcp[2] - 0.13) < 0.05:
                    self.held, self.offset, self.grasp_t = self.pick, c - self.tcp, t
        if self.held is not None:
            if hand.trigger_pressed:
                self.cyl[self.held] = self.tcp + self.offset
            else:
                c = self.cyl[self.held]
                c[2] = 0.1
                self.held, self.release_t = None, t
                self.display = DISPLAY_DONE
        self._pressed = hand.trigger_pressed


def run(world, model, t_end, rate=100.0, t_cue=0.5, until_done=True, log=None, world_every=1):
    """Fixation until the hand is at rest, then the cue; returns the last time.

    world_every: the toy world steps (and the percept refreshes) on every k-th call only.
    """
    t = 0.0
    dt = 1.0 / rate
    k = 0
    pc = None
    while t < t_end:
        if k % world_every == 0:
            if world.display == DISPLAY_FIXATION and t >= t_cue and np.linalg.norm(world.tcp - world.rest) < 0.04:
                world.display = DISPLAY_CUE
                world.t_cue = t
            pc = world.percept(t)
        eye, hand = model.update(t, pc)
        if k % world_every == 0:
            world.apply(t, hand)
        k += 1
        if log is not None:
            log.append((t, eye, hand, world.display))
        if until_done and world.release_t is not None and t > world.release_t + 0.5:
            break
        t = k * dt
    return t


def landings_after(model, t0, t1=math.inf):
    return [(t, n) for t, n in model.eyes.landings if t0 <= t < t1]


# ---------------------------------------------------------------- profiles
def test_shipped_profiles_load_and_cover_both_styles():
    files = sorted(glob.glob(os.path.join(OPS, "*.yaml")))
    profs = [load_profile(f) for f in files]
    assert len(profs) >= 4
    styles = [p.style for p in profs]
    assert styles.count("target_oriented") >= 2 and styles.count("gripper_follower") >= 2
    assert len({p.name for p in profs}) == len(profs)
    assert len({str(profile_to_dict(p)["hand"]) + str(profile_to_dict(p)["perception"]) for p in profs}) == len(profs)


@pytest.mark.parametrize("edit, key", [
    (lambda d: d["gaze"].pop("fixation_mean_s"), "missing key gaze.fixation_mean_s"),
    (lambda d: d["hand"].__setitem__("speed", 1.0), "unknown key hand.speed"),
    (lambda d: d.__setitem__("colour", "red"), "unknown key colour"),
    (lambda d: d["gaze"].__setitem__("fixation_mean_s", 3.0), "gaze.fixation_mean_s must be in"),
    (lambda d: d["hand"].__setitem__("max_corrections", 2.5), "hand.max_corrections must be an integer"),
    (lambda d: d["perception"].__setitem__("depth_gain", "big"), "perception.depth_gain must be a number"),
    (lambda d: d["perception"].__setitem__("depth_gain", float("nan")), "perception.depth_gain must be in"),
    (lambda d: d.__setitem__("style", "lazy"), "style must be one of"),
    (lambda d: d.pop("hand"), "missing key hand"),
])
def test_profile_errors_name_file_and_key(tmp_path, edit, key):
    d = yaml.safe_load(open(os.path.join(OPS, "op1.yaml")))
    edit(d)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d))
    with pytest.raises(ProfileError) as exc:
        load_profile(str(path))
    assert str(path) in str(exc.value) and key in str(exc.value)


def test_profile_round_trip_and_missing_file():
    p = profile("op2")
    assert profile_from_dict(profile_to_dict(p)) == p
    with pytest.raises(FileNotFoundError):
        load_profile("/nonexistent/op9.yaml")


def test_core_constants_match_the_messages():
    from gaze_intent_msgs.msg import OperatorEye, SceneObject, SceneState
    from teleop_sim_node.operator import eyes, percept
    assert (percept.KIND_PICKABLE, percept.KIND_PLACE_TARGET, percept.KIND_EFFECTOR) == (
        SceneObject.KIND_PICKABLE, SceneObject.KIND_PLACE_TARGET, SceneObject.KIND_EFFECTOR)
    assert (percept.DISPLAY_REST, percept.DISPLAY_FIXATION, percept.DISPLAY_CUE, percept.DISPLAY_DONE) == (
        SceneState.DISPLAY_REST, SceneState.DISPLAY_FIXATION, SceneState.DISPLAY_CUE, SceneState.DISPLAY_DONE)
    assert (eyes.MOVEMENT_FIXATION, eyes.MOVEMENT_SACCADE, eyes.MOVEMENT_BLINK, eyes.MOVEMENT_SMOOTH_PURSUIT) == (
        OperatorEye.MOVEMENT_FIXATION, OperatorEye.MOVEMENT_SACCADE, OperatorEye.MOVEMENT_BLINK,
        OperatorEye.MOVEMENT_SMOOTH_PURSUIT)


# ---------------------------------------------------------------- phase logic
@pytest.mark.parametrize("op", ["op1", "op2"])
def test_planning_glance_then_pick_target_then_hand(op):
    placed = 0
    # The rear position: about 30 % of first presses miss there by design (depth on a screen,
    # paper §3.4), so a single seed may end in three misses; the gaze order holds in every trial.
    for seed in (3, 4):
        w = ToyWorld(pick=0, place=2)
        m = OperatorModel(profile(op), np.random.default_rng(seed))
        run(w, m, 30.0)
        task = m.tasks[0]
        assert task.pick == "cylinder_0" and task.disk == "place_2"     # found by colour, not told
        seq = [n for _, n in landings_after(m, task.t_cue)]
        # dedupe refixations/corrective saccades on the same object
        objs = [n for k, n in enumerate(seq) if k == 0 or n != seq[k - 1]]
        assert objs[0] == "place_2" and objs[1] == "cylinder_0"
        assert task.gaze_on_pick_t is not None
        reach_t = next(t for t, ph in task.log if ph == "reach")
        assert reach_t > task.gaze_on_pick_t                            # gaze leads the hand
        placed += task.outcome == "placed" and w.grasp_t is not None
    assert placed >= 1


def test_monitoring_glances_distractors_and_grasp_check():
    prof = profile("op1")
    n_grip = n_dis = 0
    place_fracs = []
    for seed in range(4):
        w = ToyWorld(pick=1, place=0)
        m = OperatorModel(prof, np.random.default_rng(seed))
        log = []
        run(w, m, 30.0, log=log)
        task = m.tasks[0]
        assert task.outcome == "placed"
        t_grasp = next(t for t, ph in task.log if ph == "press" and t <= w.grasp_t + 0.2) if w.grasp_t else None
        t_end = task.released_t
        reach = [n for t, n in landings_after(m, task.gaze_on_pick_t, t_grasp)]
        n_grip += reach.count("gripper")
        n_dis += sum(n in ("cylinder_0", "cylinder_2") for n in reach)
        # place phase: share of fixated samples on the picked object per third
        samples = [(t, e.fixated) for t, e, h, d in log if t_grasp <= t < t_end and e.eyes_open]
        dur = t_end - t_grasp
        early = [f for t, f in samples if t < t_grasp + 0.3 * dur]
        late = [f for t, f in samples if t > t_grasp + 0.6 * dur]
        place_fracs.append((np.mean([f == "cylinder_1" for f in early]), np.mean([f == "cylinder_1" for f in late]),
                            np.mean([f == "place_0" for f in late])))
    assert n_grip >= 2, "monitoring glances at the gripper during the reach"
    assert n_dis >= 1, "glances at the neighbouring cylinders (position 1 has two close neighbours)"
    early, late, disk_late = np.mean(place_fracs, axis=0)
    assert early > 0.5, "the picked object is checked in the first 30 % of the place phase"
    assert late < 0.3 and disk_late > 0.4, "then the gaze goes to the place target"


def test_gripper_follower_looks_at_the_gripper_more():
    share = {}
    for op in ("op1", "op2"):
        vals = []
        for seed in range(3):
            w = ToyWorld(pick=0, place=1)
            m = OperatorModel(profile(op), np.random.default_rng(seed))
            log = []
            run(w, m, 30.0, log=log)
            task = m.tasks[0]
            t_stop = w.grasp_t if w.grasp_t is not None else task.log[-1][0]
            fx = [e.fixated for t, e, h, d in log if task.gaze_on_pick_t < t < t_stop and e.eyes_open]
            vals.append(np.mean([f == "gripper" for f in fx]))
        share[op] = np.mean(vals)
    assert share["op2"] > share["op1"] + 0.1


def test_returns_to_rest_at_fixation_and_releases_the_trigger():
    w = ToyWorld(pick=2, place=1)
    m = OperatorModel(profile("op3"), np.random.default_rng(5))
    t = run(w, m, 30.0)
    assert m.tasks[0].outcome == "placed"
    w.display = DISPLAY_REST
    for k in range(100):
        t += 0.01
        m.update(t, w.percept(t))
    w.display = DISPLAY_FIXATION
    fix_t = t
    at_rest = None
    for k in range(800):
        t += 0.01
        eye, hand = m.update(t, w.percept(t))
        w.apply(t, hand)
        if np.linalg.norm(hand.position - w.rest) < 0.04 and at_rest is None:
            at_rest = t
    assert at_rest is not None and at_rest - fix_t < 4.0
    assert not hand.trigger_pressed
    assert np.linalg.norm(hand.position - w.rest) < 0.04
    # the eyes go to the fixation cross
    assert eye.fixated == "fixation_cross"


def test_other_scene_five_pickables_four_place_targets():
    w = ToyWorld(n=5, m=4, pick=3, place=2)
    m = OperatorModel(profile("op4"), np.random.default_rng(11))
    run(w, m, 40.0)
    task = m.tasks[0]
    assert task.pick == "cylinder_3" and task.disk == "place_2"
    assert task.outcome == "placed"
    assert np.linalg.norm(w.cyl[3][:2] - w.disks[2][:2]) < 0.1


def test_outputs_are_well_formed():
    w = ToyWorld()
    m = OperatorModel(profile("op1"), np.random.default_rng(2))
    log = []
    run(w, m, 20.0, log=log)
    moves = set()
    for t, e, h, d in log:
        assert abs(np.linalg.norm(e.direction) - 1.0) < 1e-9
        assert abs(np.linalg.norm(h.quat) - 1.0) < 1e-6
        assert 0.0 <= h.trigger <= 1.0 and h.trigger_pressed == (h.trigger >= 0.5)
        assert e.eyes_open == (e.movement != MOVEMENT_BLINK)
        moves.add(e.movement)
    assert MOVEMENT_SACCADE in moves
    # orientation stays near upright (small noise only)
    ang = [2 * math.degrees(math.acos(min(1.0, abs(h.quat[3])))) for _, _, h, _ in log]
    assert max(ang) < 15.0


def test_oculomotor_statistics_at_rest():
    """Free viewing at rest: fixation durations 0.2-0.45 s mean, ~15 blinks/min, 100-250 ms blinks."""
    w = ToyWorld()
    w.display = DISPLAY_REST
    m = OperatorModel(profile("op1"), np.random.default_rng(9))
    dt = 0.01
    blinks, in_blink, blink_len, t = 0, False, [], 0.0
    start = None
    for k in range(int(240 / dt)):
        t = k * dt
        e, _ = m.update(t, w.percept(t))
        if not e.eyes_open and not in_blink:
            blinks, start = blinks + 1, t
        if e.eyes_open and in_blink:
            blink_len.append(t - start)
        in_blink = not e.eyes_open
    assert 40 <= blinks <= 80                       # 15/min over 4 min = 60
    assert 0.1 <= np.mean(blink_len) <= 0.25
    lt = np.array([t for t, _ in m.eyes.landings])
    fix = np.diff(lt)
    assert 0.2 <= np.mean(fix) <= 0.5


# ---------------------------------------------------------------- time and seeds
def _trace(seed, rate, t_end=14.0, world_every=1):
    w = ToyWorld(pick=1, place=2)
    m = OperatorModel(profile("op2"), np.random.default_rng(seed))
    log = []
    run(w, m, t_end, rate=rate, log=log, until_done=False, world_every=world_every)
    return m, log


def test_deterministic_per_seed():
    m1, a = _trace(7, 100.0)
    m2, b = _trace(7, 100.0)
    m3, c = _trace(8, 100.0)
    assert [x[1].direction.tolist() for x in a] == [x[1].direction.tolist() for x in b]
    assert [x[2].position.tolist() for x in a] == [x[2].position.tolist() for x in b]
    assert m1.tasks[0].log == m2.tasks[0].log
    assert [x[2].position.tolist() for x in a] != [x[2].position.tolist() for x in c]


def test_same_behaviour_at_any_call_rate():
    """State advances on internal 5 ms ticks: 50 Hz and 200 Hz calls give the same plan.

    The toy world runs at 50 Hz in both runs, so both see the same percepts.
    """
    m50, a = _trace(4, 50.0)
    m200, b = _trace(4, 200.0, world_every=4)
    pa = [(round(t, 2), ph) for t, ph in m50.tasks[0].log]
    pb = [(round(t, 2), ph) for t, ph in m200.tasks[0].log]
    assert [ph for _, ph in pa] == [ph for _, ph in pb]
    assert max(abs(x[0] - y[0]) for x, y in zip(pa, pb)) <= 0.011
    # outputs at common times agree
    bt = {round(t, 4): (e, h) for t, e, h, _ in b}
    diffs = [np.linalg.norm(h.position - bt[round(t, 4)][1].position) for t, e, h, _ in a if round(t, 4) in bt]
    assert len(diffs) > 100 and np.median(diffs) < 1e-3


# ---------------------------------------------------------------- the final approach (issue 4 calibration)
class NudgedWorld(ToyWorld):
    """The pick target slides 3 cm once the operator is lining up at the pre-grasp point (a bump)."""

    def __init__(self, model, **kw):
        super().__init__(**kw)
        self.model = model
        self.nudged = None

    def percept(self, t):
        task = self.model.task
        if self.nudged is None and task is not None and task.phase == "align":
            self.cyl[self.pick] = self.cyl[self.pick] + np.array([0.03, 0.0, 0.0])
            self.nudged = t
        return super().percept(t)


def test_lines_up_then_approaches_slowly():
    prof = profile("op1")
    speeds = []
    for seed in range(5):
        w = ToyWorld(pick=2, place=1)
        m = OperatorModel(prof, np.random.default_rng(seed))
        log = []
        run(w, m, 30.0, log=log)
        task = m.tasks[0]
        phases = [ph for _, ph in task.log]
        assert phases.index("reach") < phases.index("align") < phases.index("approach") < phases.index("press")
        assert task.outcome == "placed"
        # the final approach, pre-grasp to grasp (~0.13 m), until the hand comes to rest
        t_app = next(t for t, ph in task.log if ph == "approach")
        ts = np.array([t for t, e, h, d in log if t >= t_app])
        pos = np.array([h.position for t, e, h, d in log if t >= t_app])
        k = 5   # 50 ms at 100 Hz
        v = np.linalg.norm(pos[k:] - pos[:-k], axis=1) / (ts[k:] - ts[:-k])
        stop = next(i for i in range(10, len(v)) if v[i] < 0.01)
        dist = np.linalg.norm(pos[stop] - pos[0])
        assert dist > 0.05                                       # it did come from the pre-grasp point
        speeds.append(dist / (ts[stop] - ts[0]))
    # slow: the profile's mean speed (movement durations carry duration_sd_frac of noise)
    assert np.median(speeds) < 1.3 * prof.hand.final_approach_speed_m_s


def test_a_bump_before_the_press_stops_the_hand_and_it_approaches_again():
    prof = profile("op1")
    m = OperatorModel(prof, np.random.default_rng(4))
    w = NudgedWorld(m, pick=1, place=0)
    run(w, m, 40.0)
    task = m.tasks[0]
    assert w.nudged is not None and task.bumps == 1
    after = [ph for t, ph in task.log if t > w.nudged]
    assert after.index("reach") < after.index("press")       # backed off and re-planned before pressing
    t_react = next(t for t, ph in task.log if t > w.nudged and ph == "reach")
    assert t_react - w.nudged >= prof.hand.bump_reaction_s - 0.01
    assert task.outcome == "placed"                          # then grasped the moved cylinder
