"""The gaze-following world of seed 004 (Kim et al., *A robotic model of the
development of gaze following*): spatial bins around a robot head, a
caregiver whose head pose points at what it attends to, salient objects,
habituation, foveation and memory decay (the seed's eqs. 5-7). numpy only.

Geometry (robot-centred, metres; x to the robot's right, y straight ahead):
- N_a = 15 spatial bins: 5 directions over +-120 deg (-120, -60, 0, 60, 120)
  x 3 depths (0.25, 0.5, 0.75 m), as the seed's Sec. III-B. Bin index =
  direction * 3 + depth.
- The caregiver sits in the bin straight ahead at 0.5 m, facing the robot.
  Its head poses are the seed's five, -90, -45, 0, 45 and 90 deg from facing
  the robot; the pose it shows is the one nearest to the direction of what
  it attends to, so the bins of one pose (``line_of_sight``) lie along a
  line of sight from the caregiver. Bins behind the caregiver (straight
  ahead at 0.75 m) are no gaze target.
- The robot head sees +-30 deg around its line of sight (the seed's camera),
  i.e. the one direction it faces, and in it only the front-most object (the
  seed's offline restriction), plus the caregiver's face, which objects on
  the table do not hide. It sees the caregiver's head pose only while the
  caregiver is in view.
- Objects stand at most one per bin, at a uniform angular offset of up to
  +-20 deg from the bin's direction (so the foveation factor, eq. 6, matters);
  their original saliencies are exponential with mean 1 and their number per
  scene geometric on {0, 1, ...} with mean ``mean_objects`` (seed: 1; with 4
  the seed's model fails to learn). The caregiver's saliency is 2.

These choices are ours where the seed gives no number (its simulation setup
is that of its reference [5], which we do not have); each is a parameter of
:class:`WorldConfig`.
"""
from dataclasses import dataclass
from typing import Union

import numpy as np

DIRECTIONS_DEG = (-120.0, -60.0, 0.0, 60.0, 120.0)
DEPTHS_M = (0.25, 0.5, 0.75)
HEAD_POSES_DEG = (-90.0, -45.0, 0.0, 45.0, 90.0)


@dataclass(frozen=True)
class WorldConfig:
    mean_objects: float = 1.0        # geometric on {0, 1, ...} (seed: 1)
    caregiver_saliency: float = 2.0  # seed: 2
    tau_h_s: float = 1.0             # habituation time constant tau_H (eq. 7)
    alpha_h: float = 1.0             # habituation recovery gain alpha_H (eq. 7)
    sigma_f_deg: float = 30.0        # foveation width sigma_F (eq. 6)
    decay: float = 0.5               # memory decay d per gaze shift (eq. 5)
    shift_s: float = 0.5             # duration of one gaze shift (seed: about 0.5 s)
    object_jitter_deg: float = 20.0  # objects' angular offset within their direction
    fov_deg: float = 30.0            # half the robot's horizontal field of view


def habituation_step(phi: np.ndarray, original: np.ndarray, looked_at: Union[int, np.ndarray],
                     dt: float, tau_h: float, alpha_h: float) -> np.ndarray:
    """Perceived saliencies after dt under eq. 7, solved exactly for a constant S.

    d phi / dt = alpha_H / tau_H (Phi - phi) - S / tau_H, with S = Phi while the
    object is looked at and 0 otherwise: phi relaxes exponentially (rate
    alpha_H / tau_H) towards Phi - S / alpha_H.
    """
    target = original - np.where(looked_at, original, 0.0) / alpha_h
    return target + (phi - target) * np.exp(-alpha_h * dt / tau_h)


class BinWorld:
    """The fixed geometry: bins, the caregiver, which bins each head pose points at."""

    def __init__(self, config: WorldConfig = WorldConfig()):
        self.config = config
        d = np.radians(DIRECTIONS_DEG)
        r = np.asarray(DEPTHS_M)
        self.n_dirs, self.n_depths = len(d), len(r)
        self.n_bins = self.n_dirs * self.n_depths
        self.n_poses = len(HEAD_POSES_DEG)
        self.bin_dir = np.repeat(np.arange(self.n_dirs), self.n_depths)
        self.bin_depth = np.tile(np.arange(self.n_depths), self.n_dirs)
        self.bin_angle = d[self.bin_dir]
        self.bin_xy = np.stack([r[self.bin_depth] * np.sin(self.bin_angle),
                                r[self.bin_depth] * np.cos(self.bin_angle)], axis=1)
        self.caregiver_bin = self.bin_index(DIRECTIONS_DEG.index(0.0), DEPTHS_M.index(0.5))
        self.caregiver_dir = int(self.bin_dir[self.caregiver_bin])
        # the caregiver faces the robot (-y); a pose is the angle from that, to the robot's right >
        # 0
        rel = self.bin_xy - self.bin_xy[self.caregiver_bin]
        ahead = -rel[:, 1]
        angle = np.degrees(np.arctan2(rel[:, 0], ahead))
        poses = np.asarray(HEAD_POSES_DEG)
        self.bin_pose = np.abs(angle[:, None] - poses[None, :]).argmin(axis=1)
        self.gaze_target = (ahead > 1e-9)          # in front of the caregiver, not its own bin
        self.gaze_target[self.caregiver_bin] = False
        self.object_bins = np.flatnonzero(np.arange(self.n_bins) != self.caregiver_bin)
        # line_of_sight[h]: the bins the caregiver's head pose h points at
        self.line_of_sight = [np.flatnonzero(self.gaze_target & (self.bin_pose == h))
                              for h in range(self.n_poses)]

    def bin_index(self, direction: int, depth: int) -> int:
        return direction * self.n_depths + depth

    @property
    def n_state(self) -> int:
        return self.n_bins + self.n_poses


@dataclass
class Scene:
    """Objects of one scene, per bin: saliency Phi (0 = none; the caregiver's bin holds the
    caregiver), perceived phi (habituated), and what the robot sees from each direction."""

    original: np.ndarray     # (n_bins,) Phi
    perceived: np.ndarray    # (n_bins,) phi
    present: np.ndarray      # (n_bins,) bool, objects and the caregiver
    attended: int            # the bin the caregiver looks at (-1: at the robot)
    visible: np.ndarray      # (n_dirs, n_bins) bool: bins seen while facing each direction
    # (n_dirs, n_bins): f_j (eq. 6) of each bin's object from each direction, 0 if none
    foveation: np.ndarray


def sample_scene(world: "BinWorld", rng: np.random.Generator) -> "Scene":
    """A scene as the seed draws them: geometric count, uniform bins, exponential saliencies;
    the caregiver attends to one of the objects it can look at (the robot when there is none)."""
    cfg = world.config
    p = 1.0 / (1.0 + cfg.mean_objects)
    n = min(int(rng.geometric(p)) - 1, len(world.object_bins))
    bins = rng.choice(world.object_bins, size=n, replace=False) if n else np.empty(0, dtype=int)
    original = np.zeros(world.n_bins)
    original[bins] = rng.exponential(1.0, size=n)
    original[world.caregiver_bin] = cfg.caregiver_saliency
    present = original > 0
    angle = world.bin_angle + np.radians(rng.uniform(-cfg.object_jitter_deg, cfg.object_jitter_deg,
                                                     world.n_bins))
    angle[world.caregiver_bin] = world.bin_angle[world.caregiver_bin]
    targets = bins[world.gaze_target[bins]]
    attended = int(rng.choice(targets)) if len(targets) else -1
    dir_angles = np.radians(np.asarray(DIRECTIONS_DEG))
    theta = angle[None, :] - dir_angles[:, None]
    foveation = np.exp(-theta ** 2 / np.radians(cfg.sigma_f_deg) ** 2) * present
    return Scene(original, original.copy(), present, attended, _visibility(world, present),
                 foveation)


def _visibility(world, present):
    """Facing a direction the robot sees that direction's bins up to its front-most object
    (the seed's offline restriction), and the caregiver's face whatever stands before it."""
    visible = np.zeros((world.n_dirs, world.n_bins), dtype=bool)
    not_caregiver = np.arange(world.n_bins) != world.caregiver_bin
    for d in range(world.n_dirs):
        same = world.bin_dir == d
        visible[d] = same
        objects = np.flatnonzero(same & present & not_caregiver)
        if len(objects):
            front = world.bin_depth[objects].min()
            visible[d] &= ~((world.bin_depth > front) & not_caregiver)
    return visible


class GazeFollowingEnv:
    """One scene at a time; the robot starts each scene looking at the caregiver.

    The state u = [s (saliency map, eq. 5), h (one-hot head pose, zeros while
    the caregiver is out of view)]; an action is a gaze shift to a bin; its
    reward is the saliency at that bin after the shift (the seed's r_a).
    """

    def __init__(self, world: BinWorld, rng: np.random.Generator, shifts_per_scene: int = 8):
        self.world = world
        self.rng = rng
        self.shifts_per_scene = shifts_per_scene
        self.s = np.zeros(world.n_bins)
        self.new_scene()

    def new_scene(self) -> None:
        w = self.world
        self.scene = sample_scene(w, self.rng)
        self.fixation = w.caregiver_bin
        self.shifts = 0
        self.s[:] = 0.0
        self._see()

    def head_pose(self) -> int:
        """The caregiver's pose index (its line of sight to what it attends to; 2 = at the
        robot)."""
        a = self.scene.attended
        return int(self.world.bin_pose[a]) if a >= 0 else HEAD_POSES_DEG.index(0.0)

    def _see(self):
        """Eq. 5: visible locations get the foveated, habituated saliency there; the rest decay."""
        d = self.world.bin_dir[self.fixation]
        visible = self.scene.visible[d]
        self.s = np.where(visible, self.scene.foveation[d] * self.scene.perceived,
                          self.world.config.decay * self.s)
        self._face_visible = bool(visible[self.world.caregiver_bin])

    def state(self) -> np.ndarray:
        u = np.zeros(self.world.n_state)
        u[:self.world.n_bins] = self.s
        if self._face_visible:
            u[self.world.n_bins + self.head_pose()] = 1.0
        return u

    def step(self, action: int) -> float:
        """Shift gaze to bin `action`; returns the reward. Habituation runs over the shift
        for what the robot now looks at (eq. 7); a scene lasts shifts_per_scene shifts."""
        cfg, sc = self.world.config, self.scene
        self.fixation = a = int(action)
        looked = np.zeros(self.world.n_bins, dtype=bool)
        looked[a] = True
        sc.perceived = habituation_step(sc.perceived, sc.original, looked, cfg.shift_s,
                                        cfg.tau_h_s, cfg.alpha_h)
        self._see()
        self.shifts += 1
        return float(self.s[a])

    def scene_over(self) -> bool:
        return self.shifts >= self.shifts_per_scene
