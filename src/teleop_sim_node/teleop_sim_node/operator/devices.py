"""The VR controller as a device (ROS-free): sampling rate, tracking noise, latency.

In the paper the HTC Vive controller, tracked by the Lighthouse system, gives
the pose mapped onto the gripper, and its index-finger trigger is the grasp
(§3.2). A device reports what the hand did, some time later and slightly wrong:
- Lighthouse tracking jitter is sub-millimetre when static (about 0.3 mm rms;
  Niehorster et al. 2017 measured Vive jitter well below 1 mm), with a small
  orientation jitter;
- motion-to-report latency of a few to tens of ms (device + driver + transport);
- the controller is sampled at its own rate (90 Hz here, the Vive's display rate).

`ControllerSource` is the interface a controller implements: `sample(t)` returns
the latest `ControllerSample` (or None). `SimControllerSource` plays back the
operator model's hand with latency (a time-ordered buffer, linear interpolation)
and `TrackingNoise` adds jitter. `OpenVRControllerSource` polls a running
OpenVR runtime (SteamVR) for the controller's pose and trigger axis
(`openvr_to_world`, `trigger_from_state`); the node's `source` parameter picks
one; nothing else changes.

OpenVR's standing tracking space is right-handed with +y up, -z forward (where
the user faced at room setup) and +x right, in metres; a pose is a 3x4 row-major
[R | t]. Our world (docs/CONVENTIONS.md) has +x forward (away from the
operator), +y left, +z up, so a tracking-space vector v maps to C v with
C = [[0, 0, -1], [-1, 0, 0], [0, 1, 0]], a position to origin + C t, and an
orientation to C R C^T: the controller held level, pointing forward (its own -z
forward, +y up), is the upright gripper (identity), and turning it about the
vertical turns the gripper the same way.
"""
import bisect
from dataclasses import dataclass
from typing import Optional

import numpy as np

from gaze_intent_core.geometry import quat_multiply, quat_normalize, slerp

from .motion import rotvec_to_quat

# trigger travel at which buttons[0] reads pressed (same as the operator model)
TRIGGER_CLICK = 0.5


@dataclass(frozen=True)
class ControllerSample:
    t: float                  # time the pose describes (device time)
    position: np.ndarray      # world frame (already mapped onto the gripper's TCP, §3.2)
    quat: np.ndarray
    trigger: float            # travel in [0, 1]
    pressed: bool


class ControllerSource:
    """Where controller samples come from. Implementations: SimControllerSource (the operator
    model)."""

    name = "abstract"

    def sample(self, t) -> Optional[ControllerSample]:
        raise NotImplementedError

    def close(self):
        pass


class SimControllerSource(ControllerSource):
    """The simulated hand (/operator/hand) seen through a tracking latency."""

    name = "sim"

    def __init__(self, latency_s=0.02, horizon_s=2.0):
        self.latency_s = float(latency_s)
        self.horizon_s = float(horizon_s)
        self._t = []
        self._s = []

    def push(self, s: ControllerSample):
        """A hand sample; out-of-order samples are inserted in time order."""
        k = bisect.bisect_right(self._t, s.t)
        self._t.insert(k, s.t)
        self._s.insert(k, s)
        cut = bisect.bisect_left(self._t, self._t[-1] - self.horizon_s)
        if cut > 0:
            del self._t[:cut]
            del self._s[:cut]

    def sample(self, t):
        """The hand as it was at t - latency (interpolated), stamped with that time; None before
        any."""
        if not self._t:
            return None
        tq = t - self.latency_s
        k = bisect.bisect_right(self._t, tq)
        if k == 0:
            return None
        if k >= len(self._t):
            s = self._s[-1]
            return ControllerSample(tq, s.position, s.quat, s.trigger, s.pressed)
        a, b = self._s[k - 1], self._s[k]
        w = (tq - a.t) / max(1e-9, b.t - a.t)
        trig = a.trigger + w * (b.trigger - a.trigger)
        return ControllerSample(tq, a.position + w * (b.position - a.position),
                                slerp(a.quat, b.quat, w),
                                trig, a.pressed if w < 0.5 else b.pressed)


class TrackingNoise:
    """White tracking jitter on position (m rms per axis) and orientation (rad rms per axis)."""

    def __init__(self, rng, position_sd_m=0.0003, orientation_sd_rad=0.0005):
        self.rng = rng
        self.position_sd_m = float(position_sd_m)
        self.orientation_sd_rad = float(orientation_sd_rad)

    def __call__(self, s: ControllerSample):
        p = s.position + self.rng.normal(0.0, self.position_sd_m, 3)
        tilt = rotvec_to_quat(self.rng.normal(0.0, self.orientation_sd_rad, 3))
        q = quat_normalize(quat_multiply(s.quat, tilt))
        return ControllerSample(s.t, p, q, float(np.clip(s.trigger, 0.0, 1.0)), bool(s.pressed))


C_OPENVR_TO_WORLD = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
# rAxis[1].x: the trigger (k_EButton_SteamVR_Trigger = 33 = axis 1)
OPENVR_TRIGGER_AXIS = 1
OPENVR_TRIGGER_BUTTON = 33       # its bit in ulButtonPressed


def openvr_to_world(m34, origin=(0.0, 0.0, 0.0)):
    """(position, quat x y z w) in the world frame of an OpenVR 3x4 device-to-tracking matrix;
    `origin` is where the tracking-space origin lies in the world."""
    from gaze_intent_core.geometry import matrix_to_quat

    m = np.asarray(m34, float).reshape(3, 4)
    if not np.all(np.isfinite(m)):
        raise ValueError("OpenVR pose matrix has non-finite entries")
    R = C_OPENVR_TO_WORLD @ m[:, :3] @ C_OPENVR_TO_WORLD.T
    return np.asarray(origin, float) + C_OPENVR_TO_WORLD @ m[:,
                                                             3], quat_normalize(matrix_to_quat(R))


def trigger_from_state(axes, buttons_pressed):
    """Return (travel in [0, 1], pressed) from OpenVR's controller state: rAxis[].x values and
    ulButtonPressed."""
    travel = float(np.clip(axes[OPENVR_TRIGGER_AXIS], 0.0, 1.0))
    pressed = bool((int(buttons_pressed) >> OPENVR_TRIGGER_BUTTON) & 1) or travel >= TRIGGER_CLICK
    return travel, pressed


def _quiet(fn):
    """fn() with file descriptor 2 sent to /dev/null: libopenvr_api prints its own lines
    ("Unable to read VR Path Registry ...") before we can say what is wrong in one."""
    import os
    import sys

    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 2)
            return fn()
    finally:
        os.dup2(saved, 2)
        os.close(saved)


class OpenVRControllerSource(ControllerSource):
    """The right-hand controller of a running OpenVR runtime, polled at the node's rate.

    Refuses at start-up (OSError, one line) when the openvr module or a runtime
    is missing. The tracking latency is the device's own: `latency_s` is not added."""

    name = "openvr"

    def __init__(self, latency_s=0.0, origin=(-0.6, 0.0, -0.7)):
        try:
            import openvr
        except ImportError as exc:
            raise OSError("source openvr: the openvr package is not installed (%s)"
                          % exc) from None
        if not _quiet(openvr.isRuntimeInstalled):
            raise OSError("source openvr: no OpenVR runtime installed (install and start SteamVR)")
        try:
            self.vr = openvr.init(openvr.VRApplication_Other)
        except openvr.OpenVRError as exc:
            raise OSError("source openvr: the OpenVR runtime did not start (%s; is SteamVR "
                          "running?)"
                          % type(exc).__name__) from None
        self.openvr = openvr
        self.origin = np.asarray(origin, float)

    def sample(self, t):
        ov = self.openvr
        idx = self.vr.getTrackedDeviceIndexForControllerRole(ov.TrackedControllerRole_RightHand)
        if idx == ov.k_unTrackedDeviceIndexInvalid:
            return None
        ok, state, pose = self.vr.getControllerStateWithPose(ov.TrackingUniverseStanding, idx)
        if not ok or not pose.bPoseIsValid:
            return None
        m = [[pose.mDeviceToAbsoluteTracking[i][j] for j in range(4)] for i in range(3)]
        position, quat = openvr_to_world(m, self.origin)
        travel, pressed = trigger_from_state([a.x for a in state.rAxis], state.ulButtonPressed)
        return ControllerSample(t, position, quat, travel, pressed)

    def close(self):
        self.openvr.shutdown()


SOURCES = {"sim": SimControllerSource, "openvr": OpenVRControllerSource}
