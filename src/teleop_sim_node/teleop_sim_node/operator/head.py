"""The operator's head while the eyes move: the coarse gaze cue of a headset that tracks no eyes.

The head follows the eyes only part of the way (Stahl 1999's rule for gaze
shifts): at the start of each fixation, if the eyes sit more than the eyes'
comfortable range (`HeadParams.eye_only_range_deg`) away from where the head
is heading, the head's target moves toward the gaze by `follow_gain` of the
excess; smaller shifts are made by the eyes alone. The head reaches its target
with a first-order lag (`time_constant_s`), while a slow sway (an
Ornstein-Uhlenbeck process, `sway_sd_deg`, `sway_time_s`) stands for posture
and headset tracking noise. The head starts at the viewer frame's +x (the
screen centre). Angles are azimuth (positive to the left) and elevation
(positive up) in the viewer frame, as in GazeSample.

The model reads only the eye directions the operator model already produced,
so it adds a stream without changing the eyes or the hand, and the same head
can be rebuilt offline from a bag's /operator/eye (`replay_head`).
"""

import math
from dataclasses import dataclass
from typing import Iterable, List, Sequence, Tuple

import numpy as np

from .profile import HeadParams


@dataclass(frozen=True)
class HeadState:
    t: float
    azimuth: float  # rad, viewer frame
    elevation: float  # rad

    @property
    def direction(self) -> Tuple[float, float, float]:
        ce = math.cos(self.elevation)
        return (ce * math.cos(self.azimuth), ce * math.sin(self.azimuth), math.sin(self.elevation))

    @property
    def quat(self) -> Tuple[float, float, float, float]:
        """(x, y, z, w): the rotation taking the viewer's +x to `direction` (yaw, then pitch)."""
        hy, hp = 0.5 * self.azimuth, -0.5 * self.elevation
        cy, sy, cp, sp = math.cos(hy), math.sin(hy), math.cos(hp), math.sin(hp)
        return (-sy * sp, cy * sp, sy * cp, cy * cp)


def direction_to_az_el(d: Sequence[float]) -> Tuple[float, float]:
    x, y, z = (float(c) for c in d)
    return math.atan2(y, x), math.atan2(z, math.hypot(x, y))


class HeadModel:
    """One operator's head, stepped with each eye sample (same times as /operator/eye)."""

    def __init__(self, params: HeadParams, rng: np.random.Generator):
        self.p = params
        self.rng = rng
        self.range = math.radians(params.eye_only_range_deg)
        self.sway_sd = math.radians(params.sway_sd_deg)
        self.head = np.zeros(2)  # where the head points without sway (az, el), rad
        self.target = np.zeros(2)
        self.sway = np.zeros(2)
        self.fixating = False
        self.t = None

    def step(self, t: float, eye_direction: Sequence[float], fixating: bool) -> HeadState:
        """The head at t, given the eye sample at t; `fixating`: the eyes are in a fixation (not a
        saccade or a blink), so the first fixating sample after others is a fixation's start."""
        if fixating and not self.fixating and any(eye_direction):
            offset = np.array(direction_to_az_el(eye_direction)) - self.target
            size = float(np.hypot(*offset))
            if size > self.range:
                self.target = self.target + offset * (
                    self.p.follow_gain * (size - self.range) / size
                )
        self.fixating = bool(fixating)
        dt = 0.0 if self.t is None else max(t - self.t, 0.0)
        self.t = t
        if dt > 0:
            self.head += (self.target - self.head) * (1.0 - math.exp(-dt / self.p.time_constant_s))
            a = math.exp(-dt / self.p.sway_time_s)
            self.sway = self.sway * a + self.sway_sd * math.sqrt(
                1.0 - a * a
            ) * self.rng.standard_normal(2)
        az, el = self.head + self.sway
        return HeadState(t, float(az), float(el))


def head_seed(operator_seed: int) -> int:
    """The head's own random stream from the operator's seed, apart from the eyes' and hand's."""
    return int(np.random.SeedSequence([int(operator_seed), 0x4EAD]).generate_state(1)[0])


def replay_head(
    params: HeadParams, seed: int, eyes: Iterable[Tuple[float, Sequence[float], bool]]
) -> List[HeadState]:
    """The head of a recorded eye stream [(t, direction, fixating)], as the live node steps it."""
    model = HeadModel(params, np.random.default_rng(head_seed(seed)))
    return [model.step(t, d, o) for t, d, o in eyes]
