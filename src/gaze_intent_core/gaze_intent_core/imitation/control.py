"""From a policy's output to the gripper's command between two policy steps (ROS-free).

`Follower(cfg, ...)` takes each policy output with `plan(t, tcp, motion, grasp_logit)` and
gives the commanded TCP position and grasp at every physics step with `command(t, dt)`;
`target` is where the policy's latest output points (runtime.target_of, the assistance
target the node publishes). What the output means is the policy's `action` (imitation.policy):

- "velocity": the command moves at the predicted velocity until the next output.
- "chunk": the command runs through the chunk's positions (position k at t + k step_s),
  linearly between them, and holds the last; the grasp is the predicted one.
- "keypose": the command goes to the predicted keypose at `speed`, first up to
  `hover_z` and across when it is more than `xy_tol` away horizontally (a held cylinder
  clears the others, an open hand passes over them), then straight to it; the grasp
  switches to the predicted one once the TCP is within `arrive_tol` of the keypose, and the
  command then holds still for `dwell_s` (the fingers close or open before the hand moves
  on). Once the command is over the keypose and going down, the keypose is kept until the
  grasp switches (a new output then only moves it by up to `xy_tol`): replanning at every
  view would otherwise chase a keypose that jumps between candidates as the hand's own
  image moves in front of them. The learnt part is where to go and what to do there; the
  way there is this fixed primitive.

Commands are clamped to the workspace box.
"""
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .policy import POS_SCALE, VEL_SCALE, PolicyConfig
from .runtime import target_of


class Follower:
    """The command between policy steps for one policy config."""

    def __init__(self, cfg: PolicyConfig, start: ArrayLike, workspace_min: ArrayLike,
                 workspace_max: ArrayLike, speed: float = 0.3, hover_z: float = 0.36,
                 xy_tol: float = 0.02, arrive_tol: float = 0.015, dwell_s: float = 0.5):
        self.cfg = cfg
        self.lo, self.hi = np.asarray(workspace_min, float), np.asarray(workspace_max, float)
        self.speed, self.hover_z, self.xy_tol, self.arrive_tol = speed, hover_z, xy_tol, arrive_tol
        self.dwell_s = dwell_s
        self.reset(start)

    def reset(self, start: ArrayLike, grasp: bool = False) -> None:
        """Start over at the commanded position `start` (a new trial)."""
        self.cmd = np.clip(np.asarray(start, float), self.lo, self.hi)
        self.grasp = bool(grasp)
        self.target: Optional[np.ndarray] = None
        self.target_grasp = self.grasp
        self._vel = np.zeros(3)
        self._path: Tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros((0, 3)))
        self._tcp = self.cmd.copy()
        self._latched = False          # keypose: over it and going down
        self._dwell = 0.0              # keypose: time left to hold still after a grasp switch

    def plan(self, t: float, tcp: ArrayLike, motion: ArrayLike, grasp_logit: float) -> None:
        """A new policy output at time t (motion: the network's first output, 3 * chunk values,
        in the action's unit; the grasp logit)."""
        tcp = np.asarray(tcp, float)
        self._tcp = tcp
        a = self.cfg.action
        target, g = target_of(self.cfg, tcp, motion, grasp_logit)
        target = np.clip(target, self.lo, self.hi)
        if a == "keypose" and self._latched:
            if float(np.linalg.norm((target - self.target)[:2])) <= self.xy_tol:
                self.target = target
            return
        self.target = target
        m = np.asarray(motion, float)
        if a == "velocity":
            self._vel = m[:3] * VEL_SCALE
            self.grasp = g
        elif a == "chunk":
            pts = m.reshape(-1, 3) * POS_SCALE
            times = t + self.cfg.step_s * np.arange(1, len(pts) + 1)
            self._path = (np.concatenate([[t], times]), np.vstack([self.cmd, pts]))
            self.grasp = g
        else:
            self.target_grasp = g

    def command(self, t: float, dt: float,
                tcp: Optional[ArrayLike] = None) -> Tuple[np.ndarray, bool]:
        """Position and grasp commanded at time t, dt after the previous call; tcp is the TCP
        now, for the keypose's arrival (None: the TCP of the last plan)."""
        a = self.cfg.action
        if a == "velocity":
            self.cmd = self.cmd + self._vel * dt
        elif a == "chunk":
            ts, ps = self._path
            if len(ts):
                self.cmd = np.array([np.interp(t, ts, ps[:, k]) for k in range(3)])
        elif self.target is not None:
            self._keypose_step(dt, self._tcp if tcp is None else np.asarray(tcp, float))
        self.cmd = np.clip(self.cmd, self.lo, self.hi)
        return self.cmd.copy(), self.grasp

    def _keypose_step(self, dt, tcp):
        goal = self.target
        if self._dwell > 0.0:
            self._dwell -= dt
            return
        if float(np.linalg.norm(tcp - goal)) < self.arrive_tol and self.grasp != self.target_grasp:
            self.grasp = self.target_grasp
            self._latched, self._dwell = False, self.dwell_s
            return
        far = float(np.linalg.norm((goal - self.cmd)[:2])) > self.xy_tol
        self._latched = not far and self.cmd[2] < self.hover_z - 0.01
        if far and self.cmd[2] < self.hover_z - 0.01:
            way = np.array([self.cmd[0], self.cmd[1], self.hover_z])      # up first
        elif far:
            way = np.array([goal[0], goal[1], self.hover_z])              # across at the hover
        else:
            way = goal                                                    # down onto it
        step = way - self.cmd
        n = float(np.linalg.norm(step))
        lim = self.speed * dt
        self.cmd = way.copy() if n <= lim else self.cmd + step * (lim / n)
