"""Scene files: load and validate a pick-and-place arrangement (ROS-free).

A scene is data, not code: `config/scenes/<name>.yaml` holds the cylinders,
the place positions, the colour palette, the table, the rest pose, the
operator's viewpoint and field of view, the workspace bounds of the gripper
command and the protocol timeouts. A scene with n cylinders and m place
positions is a new file.

Where the numbers of the shipped scenes come from (Fuchs & Belardinelli 2021,
§3.2):
- cylinders 0.20 m high, radius 0.05 m; lined-up 0.30 m apart; triangle with
  1-2 about 0.21 m apart and both 0.226 m from 0;
- success radius 0.10 m around the disk;
- the display is 1.21 m wide at 1.5 m, i.e. a horizontal field of view of
  2 atan(0.605 / 1.5) = 44.0 deg.
Frames follow docs/CONVENTIONS.md (world origin at the centre of the table
top, +x away from the operator, +y left, z up; cylinders at y > 0).

Every error is a `SceneError` (a ValueError) naming the file and the key.
"""
import math
import os
from dataclasses import dataclass, field
from typing import Tuple

import numpy as np

from gaze_intent_core.geometry import look_at_matrix, matrix_to_quat
from gaze_intent_core.yaml_file import YamlFileError, read_yaml


class SceneError(ValueError):
    """A scene file is missing, unreadable or has a bad value: names file and key."""

    def __init__(self, path, key, problem):
        self.path, self.key, self.problem = path, key, problem
        where = "scene file %s" % path
        super().__init__("%s: key '%s': %s" % (where, key, problem) if key
                         else "%s: %s" % (where, problem))


@dataclass(frozen=True)
class ProtocolLimits:
    """Per-scene parameters of the trial protocol (paper §3.2)."""

    # no successful grasp within this after the cue: FAILURE_NO_GRASP_TIMEOUT
    pick_timeout_s: float = 20.0
    # no release within this after the grasp: FAILURE_PLACE_TIMEOUT
    place_timeout_s: float = 20.0
    rest_tolerance_m: float = 0.04    # TCP this close to the rest pose ends the fixation phase
    success_radius_m: float = 0.10    # paper: released "within 10 cm of the placing disk"
    # more presses than this end the trial (FAILURE_TOO_MANY_ATTEMPTS)
    max_grasp_attempts: int = 3
    upright_tilt_deg: float = 15.0    # axis tilt below this counts as upright
    toppled_tilt_deg: float = 45.0    # axis tilt above this counts as toppled


@dataclass(frozen=True)
class Scene:
    name: str                          # file stem, SceneState.scene_name
    configuration: str                 # "lined_up", "triangle", ...
    path: str
    table_size: Tuple[float, float, float]   # x, y, thickness; the top is the plane z = 0
    cylinder_radius: float
    cylinder_height: float
    cylinder_mass: float
    cylinder_friction: float
    pick_positions: np.ndarray         # (n, 2) x, y of each cylinder axis
    disk_radius: float
    disk_thickness: float
    place_positions: np.ndarray        # (m, 2)
    colors: np.ndarray                 # (k >= n, 4) RGBA palette, permuted per trial
    rest_position: np.ndarray          # (3,) TCP at rest, world frame
    rest_orientation: np.ndarray       # (4,) x y z w
    viewer_position: np.ndarray        # (3,)
    viewer_orientation: np.ndarray     # (4,) the viewer looks along its +x, +z up
    viewer_hfov: float                 # radians
    workspace_min: np.ndarray          # (3,) bounds of a commanded TCP position
    workspace_max: np.ndarray
    limits: ProtocolLimits = field(default_factory=ProtocolLimits)

    @property
    def n_pick(self):
        return len(self.pick_positions)

    @property
    def n_place(self):
        return len(self.place_positions)

    def cylinder_center(self, i):
        x, y = self.pick_positions[i]
        return np.array([x, y, self.cylinder_height / 2.0])

    def place_center(self, j):
        x, y = self.place_positions[j]
        return np.array([x, y, self.disk_thickness / 2.0])


def repo_root():
    """The checkout holding config/: $GAZE_INTENT_ROOT, else found above this file."""
    env = os.environ.get("GAZE_INTENT_ROOT")
    if env and os.path.isdir(os.path.join(env, "config")):
        return env
    d = os.path.dirname(os.path.realpath(__file__))
    while d != os.path.dirname(d):
        if os.path.isdir(os.path.join(d, "config", "scenes")):
            return d
        d = os.path.dirname(d)
    return os.getcwd()


def scene_dir():
    return os.path.join(repo_root(), "config", "scenes")


def resolve_scene_path(name_or_path, directory=None):
    """A stem ("lined_up") is looked up in config/scenes/; anything with a slash or .yaml is a
    path."""
    if os.sep in name_or_path or name_or_path.endswith((".yaml", ".yml")):
        return name_or_path
    return os.path.join(directory or scene_dir(), name_or_path + ".yaml")


class _Reader:
    """Typed access to nested YAML keys with errors that name file and dotted key."""

    def __init__(self, path, data):
        self.path, self.data = path, data

    def err(self, key, problem):
        return SceneError(self.path, key, problem)

    def get(self, key, default=KeyError):
        node = self.data
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                if default is KeyError:
                    raise self.err(key, "missing")
                return default
            node = node[part]
        return node

    def number(self, key, default=KeyError, positive=False):
        v = self.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.err(key, "expected a finite number, got %r" % (v,))
        if positive and v <= 0:
            raise self.err(key, "must be > 0, got %r" % (v,))
        return float(v)

    def integer(self, key, default=KeyError, minimum=0):
        v = self.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise self.err(key, "expected an integer >= %d, got %r" % (minimum, v))
        return v

    def string(self, key, default=KeyError):
        v = self.get(key, default)
        if not isinstance(v, str) or not v:
            raise self.err(key, "expected a non-empty string, got %r" % (v,))
        return v

    def vector(self, key, n, default=KeyError):
        v = self.get(key, default)
        ok = (isinstance(v, (list, tuple)) and len(v) == n
              and all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                      for c in v))
        if not ok:
            raise self.err(key, "expected a list of %d numbers, got %r" % (n, v))
        return np.array(v, dtype=float)

    def vectors(self, key, n, min_count=1):
        v = self.get(key)
        if not isinstance(v, list) or len(v) < min_count:
            raise self.err(key, "expected a list of at least %d entries, got %r" % (min_count, v))
        out = []
        for i, item in enumerate(v):
            sub = _Reader(self.path, {"item": item})
            try:
                out.append(sub.vector("item", n))
            except SceneError as exc:
                raise self.err("%s[%d]" % (key, i), exc.problem) from None
        return np.array(out)


def load_scene(name_or_path, directory=None):
    """Load and validate a scene file; raise SceneError naming the file and key."""
    path = resolve_scene_path(name_or_path, directory)
    try:
        data = read_yaml(path)
    except YamlFileError as exc:
        raise SceneError(path, "", exc.problem) from None
    r = _Reader(path, data)
    stem = os.path.splitext(os.path.basename(path))[0]

    table = r.vector("table.size", 3)
    if np.any(table <= 0):
        raise r.err("table.size", "all sizes must be > 0, got %s" % table.tolist())
    radius = r.number("pickables.radius", positive=True)
    height = r.number("pickables.height", positive=True)
    picks = r.vectors("pickables.positions", 2)
    places = r.vectors("place_targets.positions", 2)
    colors = r.vectors("colors", 4, min_count=len(picks))
    if np.any((colors < 0) | (colors > 1)):
        raise r.err("colors", "RGBA components must be in [0, 1]")
    half = table[:2] / 2.0
    for key, pts, margin in (("pickables.positions", picks, radius),
                             ("place_targets.positions", places, 0.0)):
        for i, p in enumerate(pts):
            if np.any(np.abs(p) + margin > half):
                raise r.err("%s[%d]" % (key, i),
                            "%s is not on the table (half size %s)" % (p.tolist(), half.tolist()))
    for i in range(len(picks)):
        for k in range(i + 1, len(picks)):
            if np.linalg.norm(picks[i] - picks[k]) < 2 * radius:
                raise r.err("pickables.positions[%d]" % k, "overlaps cylinder %d" % i)

    ws_min, ws_max = r.vector("workspace.min", 3), r.vector("workspace.max", 3)
    if np.any(ws_min >= ws_max):
        raise r.err("workspace",
                    "min %s must be below max %s" % (ws_min.tolist(), ws_max.tolist()))
    rest_p = r.vector("rest_pose.position", 3)
    if np.any(rest_p < ws_min) or np.any(rest_p > ws_max):
        raise r.err("rest_pose.position", "%s is outside the workspace" % rest_p.tolist())
    rest_q = r.vector("rest_pose.orientation", 4, default=[0.0, 0.0, 0.0, 1.0])
    if abs(np.linalg.norm(rest_q) - 1.0) > 1e-3:
        raise r.err("rest_pose.orientation",
                    "not a unit quaternion (norm %.4f)" % np.linalg.norm(rest_q))

    eye = r.vector("viewer.position", 3)
    look_at = r.vector("viewer.look_at", 3)
    if np.linalg.norm(look_at - eye) < 1e-6:
        raise r.err("viewer.look_at", "coincides with viewer.position")
    hfov_deg = r.number("viewer.hfov_deg", positive=True)
    if hfov_deg >= 180:
        raise r.err("viewer.hfov_deg", "must be below 180, got %g" % hfov_deg)

    d = ProtocolLimits()
    limits = ProtocolLimits(
        pick_timeout_s=r.number("protocol.pick_timeout_s", d.pick_timeout_s, positive=True),
        place_timeout_s=r.number("protocol.place_timeout_s", d.place_timeout_s, positive=True),
        rest_tolerance_m=r.number("protocol.rest_tolerance_m", d.rest_tolerance_m, positive=True),
        success_radius_m=r.number("protocol.success_radius_m", d.success_radius_m, positive=True),
        max_grasp_attempts=r.integer("protocol.max_grasp_attempts", d.max_grasp_attempts,
                                     minimum=1),
        upright_tilt_deg=r.number("protocol.upright_tilt_deg", d.upright_tilt_deg, positive=True),
        toppled_tilt_deg=r.number("protocol.toppled_tilt_deg", d.toppled_tilt_deg, positive=True),
    )
    return Scene(
        name=stem,
        configuration=r.string("configuration", stem),
        path=path,
        table_size=tuple(table),
        cylinder_radius=radius,
        cylinder_height=height,
        cylinder_mass=r.number("pickables.mass", 0.25, positive=True),
        cylinder_friction=r.number("pickables.friction", 0.8, positive=True),
        pick_positions=picks,
        disk_radius=r.number("place_targets.radius", positive=True),
        disk_thickness=r.number("place_targets.thickness", 0.002, positive=True),
        place_positions=places,
        colors=colors,
        rest_position=rest_p,
        rest_orientation=rest_q / np.linalg.norm(rest_q),
        viewer_position=eye,
        viewer_orientation=matrix_to_quat(look_at_matrix(eye, look_at)),
        viewer_hfov=math.radians(hfov_deg),
        workspace_min=ws_min,
        workspace_max=ws_max,
        limits=limits,
    )
