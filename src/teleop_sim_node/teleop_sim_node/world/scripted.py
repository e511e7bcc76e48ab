"""A scripted, deterministic pick-and-place driver for tests and benchmarks (ROS-free).

Not an operator model (that is teleop_sim_node/operator/): it moves the command
along straight waypoints at a constant speed, with no gaze and no noise:
above the cylinder, down to the grasp height, close, lift, over the disk, down,
open, up, back to rest. `offset` shifts the grasp point (world frame) to script a
misaligned close. Like an impatient person it moves on after `patience_s` at a
waypoint it cannot reach (e.g. a finger resting on the cylinder top) and closes
anyway.

Grasp height: the pads are 0.10 m long and the palm's underside is 0.095 m
above the TCP (assets/gripper.urdf), so a TCP 0.08 m below the cylinder top
grips its upper 8 cm with 1.5 cm of clearance under the palm. At the hover height
(TCP 0.36 m) a held 0.20 m cylinder clears the others by 4 cm.
"""
import numpy as np

UPRIGHT = np.array([0.0, 0.0, 0.0, 1.0])


class ScriptedPickPlace:
    def __init__(self, rest_position, speed=0.5, hover_z=0.36, tolerance=0.01, patience_s=2.0):
        self.rest = np.asarray(rest_position, float)
        self.speed = speed
        self.hover_z = hover_z
        self.tol = tolerance
        self.patience_s = patience_s
        self._started = None
        self.waypoints = []        # (position, grasp, dwell_s)
        self._cmd = self.rest.copy()
        self._grasp = False
        self._t_prev = None
        self._arrived = None

    def plan(self, cylinder_center, cylinder_height, place_xy, offset=(0.0, 0.0, 0.0)):
        c = np.asarray(cylinder_center, float) + np.asarray(offset, float)
        grasp_z = c[2] + cylinder_height / 2.0 - 0.08
        px, py = place_xy
        # cylinder base just above the table
        place_z = cylinder_height / 2.0 + (grasp_z - c[2]) + 0.003
        hz = self.hover_z
        self.waypoints = [
            (np.array([c[0], c[1], hz]), False, 0.0),
            (np.array([c[0], c[1], grasp_z]), False, 0.2),
            (np.array([c[0], c[1], grasp_z]), True, 0.5),
            (np.array([c[0], c[1], hz]), True, 0.0),
            (np.array([px, py, hz]), True, 0.0),
            (np.array([px, py, place_z]), True, 0.3),
            (np.array([px, py, place_z]), False, 0.6),
            (np.array([px, py, hz]), False, 0.0),
            (self.rest.copy(), False, 0.0),
        ]
        self._arrived = self._started = None

    @property
    def done(self):
        return not self.waypoints

    def command(self, t, tcp_position):
        """(position, orientation, grasp) to command at time t."""
        dt = 0.0 if self._t_prev is None else max(0.0, t - self._t_prev)
        self._t_prev = t
        if self.waypoints:
            goal, grasp, dwell = self.waypoints[0]
            self._grasp = grasp
            delta = goal - self._cmd
            d = np.linalg.norm(delta)
            step = self.speed * dt
            self._cmd = goal.copy() if d <= step else self._cmd + delta * (step / d)
            if self._started is None:
                self._started = t
            there = d <= step and np.linalg.norm(np.asarray(tcp_position) - goal) < self.tol
            if self._arrived is None and (there or t - self._started > self.patience_s):
                self._arrived = t
            if self._arrived is not None and t - self._arrived >= dwell:
                self.waypoints.pop(0)
                self._arrived = self._started = None
        return self._cmd.copy(), UPRIGHT.copy(), self._grasp
