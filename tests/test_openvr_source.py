"""OpenVR controller source: OpenVR 3x4 device-to-tracking matrices and controller axes in our
world frame (docs/CONVENTIONS.md), and a clear refusal at start-up without a VR runtime.

The matrices are written out by hand for poses whose world meaning is known (no headset
here): OpenVR standing space is +y up, -z forward, +x right, metres, row-major [R | t]."""
import math

import numpy as np
import pytest

from gaze_intent_core.geometry import quat_to_matrix
from teleop_sim_node.operator.devices import SOURCES, OpenVRControllerSource, openvr_to_world, trigger_from_state

ORIGIN = (-0.6, 0.0, -0.7)


def _m34(R, t):
    return np.hstack([np.asarray(R, float), np.asarray(t, float).reshape(3, 1)]).tolist()


def _rot_y(a):     # OpenVR yaw (about its +y = up), positive turns -z (forward) toward -x (left)
    c, s = math.cos(a), math.sin(a)
    return [[c, 0, s], [0, 1, 0], [-s, 0, c]]


def _rot_x(a):     # OpenVR pitch about +x (right): positive tips -z (forward) up toward +y
    c, s = math.cos(a), math.sin(a)
    return [[1, 0, 0], [0, c, -s], [0, s, c]]


def test_level_controller_pointing_forward_is_the_upright_gripper():
    # 1.0 m up, 0.3 m in front of the tracking origin, 0.1 m to the right
    pos, quat = openvr_to_world(_m34(np.eye(3), (0.1, 1.0, -0.3)), ORIGIN)
    assert pos == pytest.approx((-0.6 + 0.3, 0.0 - 0.1, -0.7 + 1.0))      # forward = +x, right = -y, up = +z
    assert abs(quat[3]) == pytest.approx(1.0)


def test_yaw_and_pitch_keep_their_sense():
    # turned 90 deg to the left about the vertical: the gripper turns +90 deg about world +z
    _, quat = openvr_to_world(_m34(_rot_y(math.pi / 2), (0, 1, 0)), ORIGIN)
    R = quat_to_matrix(quat)
    assert R @ [1, 0, 0] == pytest.approx([0, 1, 0], abs=1e-12)          # forward now points left
    assert R @ [0, 0, 1] == pytest.approx([0, 0, 1], abs=1e-12)
    # the controller's forward axis (-z in OpenVR) tipped 30 deg up: in the world its image tips up too
    _, quat = openvr_to_world(_m34(_rot_x(math.radians(30)), (0, 1, 0)), ORIGIN)
    fwd = quat_to_matrix(quat) @ [1, 0, 0]
    assert fwd == pytest.approx([math.cos(math.radians(30)), 0, math.sin(math.radians(30))], abs=1e-12)


def test_a_rotation_is_a_rotation_in_both_frames():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        q *= np.sign(np.linalg.det(q))
        t = rng.normal(size=3)
        pos, quat = openvr_to_world(_m34(q, t), ORIGIN)
        R = quat_to_matrix(quat)
        C = np.array([[0, 0, -1], [-1, 0, 0], [0, 1, 0]], float)
        v = rng.normal(size=3)
        assert R @ (C @ v) == pytest.approx(C @ (q @ v), abs=1e-9)        # same motion, seen in our frame
        assert pos == pytest.approx(np.asarray(ORIGIN) + C @ t)


def test_non_finite_matrix_is_refused():
    with pytest.raises(ValueError, match="non-finite"):
        openvr_to_world(_m34(np.eye(3), (0, float("nan"), 0)))


def test_trigger_from_axes_and_button_bits():
    axes = [0.0, 0.2, 0.0, 0.0, 0.0]
    assert trigger_from_state(axes, 0) == (pytest.approx(0.2), False)
    assert trigger_from_state([0, 0.7, 0, 0, 0], 0) == (pytest.approx(0.7), True)     # past the click point
    assert trigger_from_state(axes, 1 << 33) == (pytest.approx(0.2), True)          # the trigger button bit
    assert trigger_from_state([0, 1.5, 0, 0, 0], 0)[0] == 1.0


def test_without_a_runtime_the_source_refuses_at_start_up():
    assert SOURCES["openvr"] is OpenVRControllerSource
    import openvr
    if openvr.isRuntimeInstalled():
        pytest.skip("an OpenVR runtime is installed here")
    with pytest.raises(OSError, match="no OpenVR runtime installed") as exc:
        OpenVRControllerSource(latency_s=0.02)
    assert "\n" not in str(exc.value)
