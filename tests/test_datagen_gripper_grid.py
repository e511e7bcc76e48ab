"""The gripper's geometry on the 0.1 mm finger grid (world.sim.finger_half_opening,
docs/GRIPPER_GEOMETRY.md): the finger joints' step-to-step jitter no longer changes
the /world/scene mesh, the geometry stays within half a grid step of the joints, and
the live node's converter and the generator's builder still give the same mesh."""
import numpy as np
import pytest

from teleop_sim_node.world.sim import FINGER_GRID_M, MAX_HALF_OPENING, finger_half_opening, gripper_boxes, \
    gripper_mesh


def test_finger_offset_is_on_the_grid_and_within_half_a_step():
    rng = np.random.default_rng(5)
    for opening in np.concatenate([rng.uniform(-0.01, 0.15, 2000), [0.0, 0.14, 0.1, 0.0999999, 0.1400007]]):
        h = finger_half_opening(float(opening))
        exact = min(max(opening / 2.0, 0.0), MAX_HALF_OPENING)
        assert abs(h - exact) <= FINGER_GRID_M / 2 + 1e-15
        assert h == round(h / FINGER_GRID_M) / (1.0 / FINGER_GRID_M)       # a grid value, as a double
        assert 0.0 <= h <= MAX_HALF_OPENING
    assert finger_half_opening(0.14) == MAX_HALF_OPENING == 0.07
    assert gripper_boxes(0.10)[2][1][1] == 0.05 + 0.0075


def test_joint_jitter_leaves_the_mesh_unchanged():
    v0, t0 = gripper_mesh(0.14)
    for d in (-3e-5, -1e-6, 1e-7, 4e-6, 6e-4):
        v, t = gripper_mesh(0.14 + d)
        assert np.array_equal(t, t0) and np.array_equal(v, v0)        # clamped at the maximal opening
    v0, _ = gripper_mesh(0.0996)
    for d in (-2e-5, 1e-6, 3e-5):
        assert np.array_equal(gripper_mesh(0.0996 + d)[0], v0)
    assert not np.array_equal(gripper_mesh(0.0998)[0], v0)          # a real finger motion shows


def test_session_mesh_changes_only_with_finger_motion_and_builder_equals_scene_to_msg():
    pytest.importorskip("rclpy")
    from teleop_sim_node.world.messages import SceneMsgBuilder, scene_to_msg
    from teleop_sim_node.world.scene import load_scene
    from teleop_sim_node.world.sim import GripperWorld

    world = GripperWorld(load_scene("lined_up"), seed=3)
    build = SceneMsgBuilder()
    changes, last = 0, None
    try:
        for k in range(300):
            if k == 60:                    # close on nothing, then open again
                world.set_command(np.array([0.1, 0.25, 0.3]), np.array([0.0, 0.0, 0.0, 1.0]), True)
            if k == 180:
                world.set_command(np.array([0.1, 0.25, 0.3]), np.array([0.0, 0.0, 0.0, 1.0]), False)
            world.step()
            st = world.state()
            a, b = build(st, 0, 1), scene_to_msg(st, 0, 1)
            assert a == b
            verts = bytes(a.objects[-1].mesh_vertices)
            changes += last is not None and verts != last
            last = verts
    finally:
        world.close()
    # the fingers travel 0.14 m at 0.25 m/s per finger twice (~60 steps of motion), and sit
    # still (jittering) for the rest
    assert 10 <= changes <= 120, changes
