"""The scene as the AoI analysis sees it: objects with a role, a shape and a pose.

ROS-free mirror of `gaze_intent_msgs/SceneObject` and `SceneState` (the numeric
KIND_* / SHAPE_* values are the message's). The eye-tracker node fills it from
`/world/scene` (`messages.scene.objects_from_scene_msg`) and the fast data
generator fills it the same way from the world core, so both run the identical
analysis. Poses are world frame (REP-103: metres, quaternions x y z w).

Input is validated here, once per scene, with errors that name the object: the
per-sample path (`analysis.AoiAnalyzer.analyze`) trusts a constructed SceneDesc.
"""
import math
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np

KIND_PICKABLE = 0       # AoIs a_0..a_{n-1}
KIND_PLACE_TARGET = 1   # AoIs b_0..b_{m-1}
KIND_EFFECTOR = 2       # AoI R
KIND_STATIC = 3         # occludes, no AoI
KIND_NAMES = {KIND_PICKABLE: "pickable", KIND_PLACE_TARGET: "place_target",
              KIND_EFFECTOR: "effector", KIND_STATIC: "static"}
AOI_KINDS = (KIND_PICKABLE, KIND_PLACE_TARGET, KIND_EFFECTOR)  # also the AoI order

# dimensions = [radius_x, radius_y, height], axis local z, origin at the centre
SHAPE_CYLINDER = 0
SHAPE_BOX = 1           # dimensions = [size_x, size_y, size_z], origin at the centre
SHAPE_DISK = 2          # a flat cylinder: [radius_x, radius_y, thickness]
SHAPE_MESH = 3          # mesh_vertices (N,3) / mesh_triangles (K,3), CCW seen from outside
SHAPE_NAMES = {SHAPE_CYLINDER: "cylinder", SHAPE_BOX: "box", SHAPE_DISK: "disk",
               SHAPE_MESH: "mesh"}


class AoiInputError(ValueError):
    """The scene or gaze given to the AoI analysis is unusable; the text says which input and
    why."""


@dataclass(frozen=True, eq=False)
class ObjectDesc:
    name: str
    kind: int
    index: int
    shape: int
    dimensions: Tuple[float, float, float]
    position: Tuple[float, float, float]
    quat: Tuple[float, float, float, float]
    visible: bool = True
    mesh_vertices: Optional[np.ndarray] = None   # (N, 3) object frame, SHAPE_MESH only
    mesh_triangles: Optional[np.ndarray] = None  # (K, 3) vertex indices, SHAPE_MESH only

    def geometry_key(self) -> tuple:
        """Everything except the pose: equal keys let the analysis reuse the prepared mesh."""
        mesh = None
        if self.shape == SHAPE_MESH:
            mesh = (np.asarray(self.mesh_vertices, float).tobytes(),
                    np.asarray(self.mesh_triangles, np.int64).tobytes())
        return (self.name, int(self.kind), int(self.index), int(self.shape),
                tuple(float(d) for d in self.dimensions), bool(self.visible), mesh)


def aoi_name(kind: int, index: int) -> str:
    """The paper's AoI names: a_i, b_j, R (§3.3)."""
    if kind == KIND_PICKABLE:
        return "a%d" % index
    if kind == KIND_PLACE_TARGET:
        return "b%d" % index
    return "R" if index == 0 else "R%d" % index


def aoi_layout(objects: Sequence[ObjectDesc]) -> Tuple[tuple, tuple, tuple, tuple, tuple]:
    """`AoI` order of a scene: object positions sorted a_0..a_{n-1}, b_0..b_{m-1}, R, and
    their (names, object_names, kinds, indices) (paper §3.3, eq. 1)."""
    order = sorted((i for i, o in enumerate(objects) if o.kind in AOI_KINDS),
                   key=lambda i: (AOI_KINDS.index(objects[i].kind), objects[i].index))
    return (order, tuple(aoi_name(objects[i].kind, objects[i].index) for i in order),
            tuple(objects[i].name for i in order), tuple(int(objects[i].kind) for i in order),
            tuple(int(objects[i].index) for i in order))


def _check_object(o):
    if (o.kind in KIND_NAMES and o.shape in SHAPE_NAMES and _pose_surely_valid(o)
            and (o.shape == SHAPE_MESH or _dimensions_surely_valid(o.dimensions))):
        return                     # what the checks below accept, in Python floats
    where = "scene object '%s'" % o.name
    if o.kind not in KIND_NAMES:
        raise AoiInputError("%s: unknown kind %r (known: %s)" % (where, o.kind, KIND_NAMES))
    if o.shape not in SHAPE_NAMES:
        raise AoiInputError("%s: unknown shape %r (known: %s)" % (where, o.shape, SHAPE_NAMES))
    pos = np.asarray(o.position, float)
    q = np.asarray(o.quat, float)
    if pos.shape != (3,) or not np.all(np.isfinite(pos)):
        raise AoiInputError("%s: position %s is not a finite 3-vector" % (where, pos.tolist()))
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
        raise AoiInputError("%s: orientation %s is not a finite non-zero quaternion"
                            % (where, q.tolist()))
    if o.shape != SHAPE_MESH:
        d = np.asarray(o.dimensions, float)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.any(d <= 0):
            raise AoiInputError("%s: %s dimensions %s must be three finite values > 0"
                                % (where, SHAPE_NAMES[o.shape], d.tolist()))


class SceneDesc:
    """Viewer pose + objects, with the poses stacked for the per-sample path.

    `viewer_position`/`viewer_quat`: the viewer frame in the world (it looks along +x,
    +z up; docs/CONVENTIONS.md). Raises AoiInputError on unknown kinds/shapes, bad
    dimensions or poses, duplicate names or two objects claiming the same AoI.
    """

    def __init__(self, viewer_position: Sequence[float], viewer_quat: Sequence[float],
                 objects: Sequence[ObjectDesc], previous: Optional["SceneDesc"] = None):
        """`previous`: an earlier SceneDesc (the last /world/scene); objects that are the same
        ObjectDesc, or share its geometry (same name, kind, index, shape, dimensions,
        visibility and mesh arrays), reuse its checks and geometry key."""
        self.viewer_position = np.asarray(viewer_position, float).reshape(3)
        self.viewer_quat = np.asarray(viewer_quat, float).reshape(4)
        if (previous is not None
            and self.viewer_position.tobytes() == previous.viewer_position.tobytes()
                and self.viewer_quat.tobytes() == previous.viewer_quat.tobytes()):
            # checked
            self.viewer_position, self.viewer_quat = previous.viewer_position, previous.viewer_quat
        elif not (np.all(np.isfinite(self.viewer_position))
                  and np.all(np.isfinite(self.viewer_quat))
                  and np.linalg.norm(self.viewer_quat) > 1e-9):
            raise AoiInputError("viewer pose %s %s is not finite"
                                % (self.viewer_position.tolist(), self.viewer_quat.tolist()))
        self.objects = tuple(objects)
        prev = previous._by_name if previous is not None else {}
        gkeys = []
        for o in self.objects:
            p = prev.get(o.name)
            if p is not None and p[0] is o:
                gkey = p[1]
            elif p is not None and _same_geometry(o, p[0]):
                # else _check_object would pass: only the pose is new
                if not _pose_surely_valid(o):
                    _check_object(o)
                gkey = p[1]
            else:
                _check_object(o)
                gkey = o.geometry_key()
            gkeys.append(gkey)
        gkeys = tuple(gkeys)
        same = previous is not None and gkeys == previous.geometry_key
        # names, kinds and indices are in the keys: checked before if same
        if not same:
            _check_names(self.objects)
        self.positions = np.array([o.position for o in self.objects], float).reshape(-1, 3)
        self.quats = np.array([o.quat for o in self.objects], float).reshape(-1, 4)
        # the same tuple object when nothing but poses changed (a cheap test for the analysis)
        self.geometry_key = previous.geometry_key if same else gkeys
        self._by_name = {o.name: (o, g) for o, g in zip(self.objects, gkeys)}
        # the AoI layout depends only on the objects' names, kinds and indices (in the keys)
        self._sig = previous._sig if same else tuple(g[:3] for g in gkeys)
        if previous is not None and (self.geometry_key is previous.geometry_key
                                     or self._sig == previous._sig):
            (self.aoi_order, self.aoi_names, self.aoi_object_names, self.aoi_kinds,
             self.aoi_indices) = (
                previous.aoi_order, previous.aoi_names, previous.aoi_object_names,
                previous.aoi_kinds,
                previous.aoi_indices)
            self._effectors = previous._effectors
        else:
            (self.aoi_order, self.aoi_names, self.aoi_object_names, self.aoi_kinds,
             self.aoi_indices) = aoi_layout(self.objects)
            self._effectors = [i for i, o in enumerate(self.objects) if o.kind == KIND_EFFECTOR]
        # rotations once per scene: the per-sample path only composes them with the viewer's
        if previous is not None and (self.viewer_quat is previous.viewer_quat
                                     or np.array_equal(self.viewer_quat, previous.viewer_quat)):
            self.viewer_rotation = previous.viewer_rotation
        else:
            self.viewer_rotation = quats_to_matrices(self.viewer_quat[None])[0]
        if previous is not None and previous.quats.shape == self.quats.shape:
            changed = (self.quats != previous.quats).any(1)   # row by row: the same values
            self.rotations = previous.rotations.copy()
            idx = np.flatnonzero(changed).tolist()
            if len(idx) > 4:
                self.rotations[changed] = quats_to_matrices(self.quats[changed])
            # the same arithmetic in Python floats
            else:
                for i in idx:
                    x, y, z, w = self.quats[i].tolist()
                    # np.linalg.norm of four, bit for bit
                    n = math.sqrt(x * x + y * y + z * z + w * w)
                    self.rotations[i] = _quat_to_matrix(x / n, y / n, z / n, w / n)
        else:
            self.rotations = quats_to_matrices(self.quats)

    def has_effector(self) -> bool:
        return bool(self._effectors)

    def with_effector_pose(self, position: Sequence[float],
                           quat: Sequence[float]) -> "SceneDesc":
        """A copy whose effector(s) take this pose (the fresher /world/gripper/pose)."""
        px, py, pz = position = _floats(position, 3)
        qx, qy, qz, qw = quat = _floats(quat, 4)
        # as np.linalg.norm of four, bit for bit
        nq = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        if not (math.isfinite(px + py + pz) and math.isfinite(nq) and nq > 1e-9):
            raise AoiInputError("gripper pose %s %s is not finite" % (list(position), list(quat)))
        new = object.__new__(SceneDesc)
        new.__dict__.update(self.__dict__)
        if not self._effectors:
            return new
        new.positions = self.positions.copy()
        new.quats = self.quats.copy()
        new.rotations = self.rotations.copy()
        rot = _quat_to_matrix(qx / nq, qy / nq, qz / nq, qw / nq)
        for i in self._effectors:
            new.positions[i] = position
            new.quats[i] = quat
            new.rotations[i] = rot
        return new


def _check_names(objects):
    """No name used twice, no AoI (kind, index) claimed twice; AoiInputError naming the object."""
    names, aois = set(), set()
    for o in objects:
        if o.name in names:
            raise AoiInputError("scene object name '%s' is used twice" % o.name)
        names.add(o.name)
        if o.kind in AOI_KINDS:
            key = (o.kind, int(o.index))
            if key in aois:
                raise AoiInputError("scene object '%s': a second %s with index %d (AoI %s)"
                                    % (o.name, KIND_NAMES[o.kind], o.index, aoi_name(*key)))
            aois.add(key)


def _floats(v, n):
    if isinstance(v, (tuple, list)) and len(v) == n:
        try:
            return tuple(float(c) for c in v)
        except (TypeError, ValueError):
            pass
    return tuple(float(c) for c in np.asarray(v, float).reshape(n))


def _quat_to_matrix(x, y, z, w):
    """quats_to_matrices of one normalised quaternion, in Python floats (the same arithmetic)."""
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
            (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
            (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))


def _pose_surely_valid(o):
    """True if _check_object surely accepts o's pose (finite, quaternion norm well above 1e-9);
    False means: let _check_object decide (and name the problem)."""
    pos, q = o.position, o.quat
    if type(pos) is not tuple or type(q) is not tuple or len(pos) != 3 or len(q) != 4:
        return False
    try:
        x, y, z = (float(c) for c in pos)
        qx, qy, qz, qw = (float(c) for c in q)
    except (TypeError, ValueError):
        return False
    return (math.isfinite(x + y + z) and math.isfinite(qx + qy + qz + qw)
            and qx * qx + qy * qy + qz * qz + qw * qw > 1e-16)


def _dimensions_surely_valid(d):
    try:
        if len(d) != 3:
            return False
        a, b, c = (float(x) for x in d)
    except (TypeError, ValueError):
        return False
    return math.isfinite(a + b + c) and a > 0 and b > 0 and c > 0


def _same_geometry(o, p):
    """`o` and `p` share everything but the pose (mesh arrays by identity: no byte comparison)."""
    return (o.name == p.name and o.kind == p.kind and o.index == p.index and o.shape == p.shape
            and o.visible == p.visible and tuple(o.dimensions) == tuple(p.dimensions)
            and o.mesh_vertices is p.mesh_vertices and o.mesh_triangles is p.mesh_triangles)


def quats_to_matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (n,3,3) of quaternions (n,4) x y z w (normalised here)."""
    q = np.asarray(q, float).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    r = np.empty((len(q), 3, 3))
    r[:, 0, 0] = 1 - 2 * (y * y + z * z)
    r[:, 0, 1] = 2 * (x * y - z * w)
    r[:, 0, 2] = 2 * (x * z + y * w)
    r[:, 1, 0] = 2 * (x * y + z * w)
    r[:, 1, 1] = 1 - 2 * (x * x + z * z)
    r[:, 1, 2] = 2 * (y * z - x * w)
    r[:, 2, 0] = 2 * (x * z - y * w)
    r[:, 2, 1] = 2 * (y * z + x * w)
    r[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return r
