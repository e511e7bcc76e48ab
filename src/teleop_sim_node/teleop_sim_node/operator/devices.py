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
and `TrackingNoise` adds jitter. An OpenVR source would implement the same
interface (poll the runtime for the controller's pose and trigger axis) and be
chosen by the node's `source` parameter; nothing else changes.
"""
import bisect
from dataclasses import dataclass
from typing import Optional

import numpy as np

from gaze_intent_nodes.geometry import quat_multiply, quat_normalize, slerp

from .motion import rotvec_to_quat

TRIGGER_CLICK = 0.5   # trigger travel at which buttons[0] reads pressed (same as the operator model)


@dataclass(frozen=True)
class ControllerSample:
    t: float                  # time the pose describes (device time)
    position: np.ndarray      # world frame (already mapped onto the gripper's TCP, §3.2)
    quat: np.ndarray
    trigger: float            # travel in [0, 1]
    pressed: bool


class ControllerSource:
    """Where controller samples come from. Implementations: SimControllerSource (the operator model)."""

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
        """The hand as it was at t - latency (interpolated), stamped with that time; None before any."""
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
        return ControllerSample(tq, a.position + w * (b.position - a.position), slerp(a.quat, b.quat, w),
                                trig, a.pressed if w < 0.5 else b.pressed)


class TrackingNoise:
    """White tracking jitter on position (m rms per axis) and orientation (rad rms per axis)."""

    def __init__(self, rng, position_sd_m=0.0003, orientation_sd_rad=0.0005):
        self.rng = rng
        self.position_sd_m = float(position_sd_m)
        self.orientation_sd_rad = float(orientation_sd_rad)

    def __call__(self, s: ControllerSample):
        p = s.position + self.rng.normal(0.0, self.position_sd_m, 3)
        q = quat_normalize(quat_multiply(s.quat, rotvec_to_quat(self.rng.normal(0.0, self.orientation_sd_rad, 3))))
        return ControllerSample(s.t, p, q, float(np.clip(s.trigger, 0.0, 1.0)), bool(s.pressed))


SOURCES = {"sim": SimControllerSource}
