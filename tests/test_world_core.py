"""Gripper world core (teleop_sim_node.world): scene files, physics, grasps, trial protocol. No ROS."""
import math
import os
from dataclasses import replace

import numpy as np
import pytest

from teleop_sim_node.world.protocol import (
    EVENT_GRASP, EVENT_GRASP_ATTEMPT, EVENT_TRIAL_END, EVENT_TRIAL_START, FAILURE_NO_GRASP_TIMEOUT,
    FAILURE_TOO_MANY_ATTEMPTS, FAILURE_TOPPLED, Phase, ProtocolBusy, ProtocolConfig, Schedule,
    TrialProtocol, TrialSpec)
from teleop_sim_node.world.scene import ProtocolLimits, SceneError, load_scene
from teleop_sim_node.world.scripted import ScriptedPickPlace
from teleop_sim_node.world.sim import GripperWorld, gripper_mesh
from gaze_intent_core.geometry import inverse_transform_points

SCENE_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "config", "scenes")
DT = 0.01


def run(world, protocol, driver_for, t_max):
    """Step world + protocol; driver_for(state) returns a ScriptedPickPlace once the cue is shown."""
    events, trace, driver = [], [], None
    while world.time < t_max:
        st = world.state()
        if driver is None and protocol.phase == Phase.REACH:
            driver = driver_for(st)
        if driver is not None:
            world.set_command(*driver.command(st.time, st.tcp_position))
        world.step(DT)
        st = world.state()
        trace.append(np.concatenate([st.tcp_position, st.cylinder_positions.ravel()]))
        new = protocol.update(st)
        events += new
        if any(e.event == EVENT_TRIAL_END for e in new):
            break
    return events, np.array(trace)


def pick_place_driver(offset=(0.0, 0.0, 0.0)):
    def make(st):
        # Like a person: the disk's colour names the cylinder, its position the place target.
        i = int(np.argmin(np.linalg.norm(st.colors - st.disk_color, axis=1)))
        d = ScriptedPickPlace(st.scene.rest_position)
        d.plan(st.cylinder_positions[i], st.scene.cylinder_height, st.scene.place_positions[st.place_visible], offset)
        return d
    return make


@pytest.fixture
def lined_up():
    return load_scene("lined_up", SCENE_DIR)


# ------------------------------------------------------------------ scenes
def test_scene_geometry_matches_the_files(lined_up):
    w = GripperWorld(lined_up)
    pos, _ = w.cylinder_poses()
    d = lambda a, b: float(np.linalg.norm(pos[a][:2] - pos[b][:2]))
    assert d(0, 1) == pytest.approx(0.30, abs=1e-3) and d(1, 2) == pytest.approx(0.30, abs=1e-3)
    assert np.all(pos[:, 1] > 0) and pos[0, 0] > pos[1, 0] > pos[2, 0]       # left side, 0 at the rear
    lo, hi = w._bc.getAABB(w.cylinders[0])
    assert hi[2] - lo[2] == pytest.approx(0.20, abs=1e-3) and hi[0] - lo[0] == pytest.approx(0.10, abs=2e-3)
    assert np.all(lined_up.place_positions[:, 1] < 0)
    assert math.degrees(lined_up.viewer_hfov) == pytest.approx(math.degrees(2 * math.atan(0.605 / 1.5)), abs=0.1)
    w.close()

    tri = GripperWorld(load_scene("triangle", SCENE_DIR))
    pos, _ = tri.cylinder_poses()
    assert np.linalg.norm(pos[1][:2] - pos[2][:2]) == pytest.approx(0.21, abs=1e-3)
    for k in (1, 2):
        assert np.linalg.norm(pos[0][:2] - pos[k][:2]) == pytest.approx(0.226, abs=1e-3)
    assert pos[1, 1] < pos[2, 1]        # 1 is the bottom right vertex as the operator sees it
    tri.close()


@pytest.mark.parametrize("name", sorted(f[:-5] for f in os.listdir(SCENE_DIR) if f.endswith(".yaml")))
def test_every_scene_file_builds_and_is_in_view(name):
    sc = load_scene(name, SCENE_DIR)
    w = GripperWorld(sc)
    assert len(w.cylinders) == sc.n_pick and len(w.disks) == sc.n_place
    # Everything the AoI analysis needs lies inside the 1.21 x 0.68 screen's view cone.
    vfov = 2 * math.atan(math.tan(sc.viewer_hfov / 2) * 0.68 / 1.21)
    pts = [sc.cylinder_center(i) + [0, 0, dz] for i in range(sc.n_pick) for dz in (-0.1, 0.1)]
    pts += [sc.place_center(j) for j in range(sc.n_place)] + [sc.rest_position]
    local = inverse_transform_points(np.array(pts), sc.viewer_position, sc.viewer_orientation)
    assert np.all(local[:, 0] > 0)
    assert np.all(np.abs(np.arctan2(local[:, 1], local[:, 0])) < sc.viewer_hfov / 2)
    assert np.all(np.abs(np.arctan2(local[:, 2], local[:, 0])) < vfov / 2)
    w.close()


def write(tmp_path, text, name="bad.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_bad_scene_files_name_file_and_key(tmp_path):
    good = open(os.path.join(SCENE_DIR, "lined_up.yaml")).read()
    cases = {
        "pickables.radius": good.replace("  radius: 0.05 ", "  radyus: 0.05 "),          # missing key
        "pickables.height": good.replace("height: 0.20", "height: tall"),               # wrong type
        "pickables.positions[1]": good.replace("- [0.00, 0.25]", "- [0.00]"),
        "rest_pose.position": good.replace("position: [-0.40, 0.0, 0.30]", "position: [-0.40, 0.0, 3.0]"),
        "viewer.hfov_deg": good.replace("hfov_deg: 44.0", "hfov_deg: -1"),
    }
    for key, text in cases.items():
        assert text != good, key
        path = write(tmp_path, text)
        with pytest.raises(SceneError) as exc:
            load_scene(path)
        assert path in str(exc.value) and "'%s'" % key in str(exc.value)
    with pytest.raises(ValueError, match="nope.yaml: no such file"):
        load_scene("nope", SCENE_DIR)
    with pytest.raises(SceneError, match="YAML"):
        load_scene(write(tmp_path, "pickables: [unclosed"))


# ------------------------------------------------------------------ commands
def test_bad_commands_are_rejected_or_clamped_and_the_world_keeps_stepping(lined_up):
    w = GripperWorld(lined_up)
    w.step(0.2)
    rest = w.tcp_pose()[0]
    check = w.set_command([float("nan"), 0.0, 0.3], [0, 0, 0, 1], True)
    assert not check.accepted and "pose.position.x" in check.message
    check = w.set_command([0.0, 0.0, 0.3], [0, 0, 0, float("inf")], False)
    assert not check.accepted and "pose.orientation.w" in check.message
    check = w.set_command([0.0, 0.0, 0.3], [0, 0, 0, 2.0], False)
    assert not check.accepted and "pose.orientation" in check.message and "unit quaternion" in check.message
    t0 = w.time
    w.step(0.5)
    assert w.time == pytest.approx(t0 + 0.5)
    assert np.allclose(w.tcp_pose()[0], rest, atol=2e-3) and w.finger_opening() > 0.13
    check = w.set_command([0.0, 0.0, 5.0], [0, 0, 0, 1], False)
    assert check.accepted and check.clamped and "pose.position.z" in check.message
    w.step(1.0)
    assert w.tcp_pose()[0][2] == pytest.approx(lined_up.workspace_max[2], abs=5e-3)
    w.close()


# ------------------------------------------------------------------ grasps and the protocol
def test_aligned_grasp_and_place_succeeds_by_contact(lined_up):
    w = GripperWorld(lined_up, seed=3)
    proto = TrialProtocol(w, seed=3)
    spec = proto.start_trial(TrialSpec(pick=0, place=2, seed=11, skip_rest=True))
    assert np.allclose(w.disk_color, w.colors[0])
    events, trace = run(w, proto, pick_place_driver(), 30.0)
    names = [e.name for e in events]
    assert names[0] == "TRIAL_START" and events[0].intention == "pick_0"
    grasp = next(e for e in events if e.event == EVENT_GRASP)
    assert grasp.intention == "place_2" and grasp.grasp_attempts == 1
    end = events[-1]
    assert end.event == EVENT_TRIAL_END and end.success, end.failure_detail
    assert (end.pick_target, end.place_target, end.seed) == (0, 2, spec.seed)
    final = w.state().cylinder_positions
    assert np.linalg.norm(final[0][:2] - lined_up.place_positions[2]) < 0.02
    assert np.linalg.norm(final[0][:2] - lined_up.pick_positions[0]) > 0.6
    # Moved by the gripper, not teleported: no jump between steps faster than the gripper.
    cyl0 = trace[:, 3:6]
    assert np.max(np.linalg.norm(np.diff(cyl0, axis=0), axis=1)) < 1.6 * DT * 1.5
    w.close()


@pytest.mark.parametrize("offset", [(0.0, 0.03, 0.0), (0.0, -0.03, 0.0)])
def test_close_three_cm_off_centre_misses_or_topples(lined_up, offset):
    w = GripperWorld(lined_up)
    proto = TrialProtocol(w, seed=1)
    proto.start_trial(TrialSpec(pick=1, place=0, seed=5, skip_rest=True))
    events, _ = run(w, proto, pick_place_driver(offset), 12.0)
    assert not any(e.event == EVENT_GRASP for e in events)
    missed = any(e.event == EVENT_GRASP_ATTEMPT for e in events)
    toppled = any(e.event == EVENT_TRIAL_END and e.failure_reason == FAILURE_TOPPLED for e in events)
    assert missed or toppled
    w.close()


def test_same_seed_gives_identical_rollouts():
    def rollout():
        w = GripperWorld(load_scene("triangle", SCENE_DIR), seed=7)
        proto = TrialProtocol(w, Schedule.random(1, ["triangle"], seed=7, scene_dir=SCENE_DIR), seed=7)
        proto.update()
        _, trace = run(w, proto, pick_place_driver(), 8.0)   # rest, fixation, reach, part of the grasp
        colors = w.colors.copy()
        w.close()
        return trace, colors, proto.spec
    (a, ca, sa), (b, cb, sb) = rollout(), rollout()
    assert sa == sb and np.array_equal(ca, cb)
    assert a.shape == b.shape and np.array_equal(a, b)


def test_rest_fixation_then_cue_only_at_the_rest_pose(lined_up):
    w = GripperWorld(lined_up)
    proto = TrialProtocol(w, config=ProtocolConfig(rest_s=0.5), seed=2)
    proto.start_trial(TrialSpec(pick=2, place=1, seed=9))
    away = lined_up.rest_position + [0.2, 0.0, 0.0]
    seen = []
    for _ in range(200):                         # 2 s away from the rest pose
        w.set_command(away, [0, 0, 0, 1], False)
        w.step(DT)
        seen += [e.name for e in proto.update()]
    assert seen == ["REST", "FIXATION"] and proto.display == 1 and w.place_visible == -1
    for _ in range(200):
        w.set_command(lined_up.rest_position, [0, 0, 0, 1], False)
        w.step(DT)
        seen += [e.name for e in proto.update()]
    assert seen[-1] == "TRIAL_START" and w.place_visible == 1 and np.allclose(w.disk_color, w.colors[2])
    w.close()


def test_timeouts_attempts_and_bad_requests(lined_up):
    sc = replace(lined_up, limits=replace(ProtocolLimits(), pick_timeout_s=1.0))
    w = GripperWorld(sc)
    proto = TrialProtocol(w, seed=4)
    with pytest.raises(ValueError, match="pick_target 3 out of range"):
        proto.start_trial(TrialSpec(pick=3, skip_rest=True))
    with pytest.raises(SceneError, match="no such file"):
        proto.start_trial(TrialSpec(scene="nope", skip_rest=True))
    assert proto.trial_id == 0 and proto.phase == Phase.IDLE and w.scene is sc
    proto.start_trial(TrialSpec(pick=0, place=0, skip_rest=True))
    with pytest.raises(ProtocolBusy):
        proto.start_trial(TrialSpec())
    events = []
    while w.time < 3.0 and not any(e.event == EVENT_TRIAL_END for e in events):
        w.step(DT)
        events += proto.update()
    assert events[-1].failure_reason == FAILURE_NO_GRASP_TIMEOUT

    w.close()

    # Presses in the air: each one an attempt, the third ends the trial.
    w = GripperWorld(lined_up)
    proto = TrialProtocol(w, seed=4)
    proto.start_trial(TrialSpec(pick=0, place=0, skip_rest=True))
    events = []
    for k in range(300):
        w.set_command(lined_up.rest_position, [0, 0, 0, 1], (k // 25) % 2 == 1)
        w.step(DT)
        events += proto.update()
        if events and events[-1].event == EVENT_TRIAL_END:
            break
    assert [e.event for e in events].count(EVENT_GRASP_ATTEMPT) == 3
    assert events[-1].failure_reason == FAILURE_TOO_MANY_ATTEMPTS and events[-1].grasp_attempts == 3
    w.close()


def test_gripper_sweep_topples_a_cylinder(lined_up):
    w = GripperWorld(lined_up)
    proto = TrialProtocol(w, seed=1)
    proto.start_trial(TrialSpec(pick=0, place=0, skip_rest=True))
    path = [np.array([0.0, 0.05, 0.25]), np.array([0.0, 0.05, 0.15]), np.array([0.0, 0.45, 0.15])]
    events, k = [], 0
    for target in path:
        for _ in range(100):
            w.set_command(target, [0, 0, 0, 1], False)
            w.step(DT)
            events += proto.update()
    end = [e for e in events if e.event == EVENT_TRIAL_END]
    assert end and end[0].failure_reason == FAILURE_TOPPLED and "cylinder 1" in end[0].failure_detail
    w.close()


def test_gripper_mesh_is_in_the_tcp_frame():
    v, t = gripper_mesh(0.10)
    assert t.shape == (48, 3) and v.shape == (32, 3)
    assert v[:, 2].max() == pytest.approx(0.16) and v[:, 2].min() == pytest.approx(-0.005)
    # pads' inner faces at +-opening/2
    inner = np.sort(np.abs(v[(np.abs(v[:, 2] - 0.0) < 0.05), 1]))
    assert inner[0] == pytest.approx(0.05)
