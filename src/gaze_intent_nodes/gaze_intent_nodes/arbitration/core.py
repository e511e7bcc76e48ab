"""Arbitration core (ROS-free): turns the user's controller command, and later the
intent estimate, into the command the gripper world executes.

Mode `off` is pure teleoperation: the user's pose and trigger pass through
unchanged (this closes the loop operator → devices → world before assistance
exists). Blending modes build on the same `Arbitrator.step` contract: inputs are
pushed as they arrive, `step(t)` returns one command and one state record.
"""
from dataclasses import dataclass, field

import numpy as np

MODES = ("off",)


@dataclass
class UserCommand:
    t: float
    position: np.ndarray          # TCP position, world frame (m)
    orientation: np.ndarray       # quaternion x y z w
    grasp: bool


@dataclass
class ArbitrationResult:
    t: float
    position: np.ndarray
    orientation: np.ndarray
    grasp: bool
    mode: str
    alpha: float = 0.0
    assisted_goal: str = ""
    assisted_goal_index: int = -1
    assist_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    assist_orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    user: UserCommand = None
    estimate_stale: bool = False
    clamped: bool = False
    reason: str = ""


class Arbitrator:
    def __init__(self, mode="off"):
        if mode not in MODES:
            raise ValueError("arbitration mode %r unknown (one of %s)" % (mode, ", ".join(MODES)))
        self.mode = mode
        self._grasp = False

    def set_grasp(self, pressed):
        self._grasp = bool(pressed)

    def step(self, user_t, position, orientation):
        """One command for the user's pose at `user_t` (the latest trigger state applies)."""
        user = UserCommand(user_t, np.asarray(position, float), np.asarray(orientation, float), self._grasp)
        return ArbitrationResult(t=user_t, position=user.position, orientation=user.orientation,
                                 grasp=user.grasp, mode=self.mode, user=user,
                                 reason="mode off: teleoperation, command passed through")
