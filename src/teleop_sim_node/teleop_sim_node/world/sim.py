"""The PyBullet gripper world: table, cylinders, place disks, a floating gripper (ROS-free).

One `GripperWorld` owns one headless `BulletClient(DIRECT)` (as panda-gym does),
so several worlds live in one process. Time advances only in fixed physics steps:
each `stepSimulation` call is `time_step` seconds split into `substeps` solver
sub-steps (PyBullet's `numSubSteps`); `world.time` is the step count times
`time_step`, never the wall clock. Given a seed and the same command sequence a
rollout is bit-identical.

The gripper (assets/gripper.urdf, root link = TCP frame of docs/CONVENTIONS.md,
wrist 0.16 m above the TCP as in the paper §3.2) has no arm: a fixed constraint
pulls it toward the commanded TCP pose with a bounded force
(`changeConstraint(maxForce=...)`), so it lags fast commands and can bump and
topple cylinders like a real one. The constraint target moves toward the command
at most `max_speed` / `max_angular_speed` per second, so a jump in the command
never turns into a tunnelling impulse.

Grasps are physical. The fingers are position-controlled prismatic joints with a
force limit; when both pads touch one cylinder and the grasp is antipodal (the
line between the two contacts lies inside both friction cones, Nguyen 1988),
a fixed constraint is added with the *current* relative pose, which stands in
for the pad compliance Bullet lacks (pure friction grasps creep over seconds of
transport). It is removed when the grasp command is released. A close that is
not antipodal holds nothing; a finger landing on the cylinder pushes or topples
it. Objects are only ever repositioned by `reset_objects` between trials.

Numbers not from the paper: masses, friction and force limits are chosen for a
light plastic cylinder (0.25 kg) and a small parallel gripper (40 N per finger,
120 N drive); the 0.14 m maximal opening fits the 0.10 m cylinders with margin.
"""
import math
import os
from dataclasses import dataclass, field

import numpy as np
import pybullet as p
from pybullet_utils import bullet_client

from gaze_intent_core.geometry import quat_angle, quat_to_matrix, slerp

ASSET_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "assets")
GRIPPER_URDF = os.path.join(ASSET_DIR, "gripper.urdf")

# Gripper geometry in the TCP frame, as in gripper.urdf: (name, centre, size).
# The fingers' y depends on the opening: their inner faces are at +-opening/2.
PALM = ("palm", (0.0, 0.0, 0.11), (0.05, 0.18, 0.03))
WRIST = ("wrist", (0.0, 0.0, 0.1425), (0.04, 0.04, 0.035))
FINGER_SIZE = (0.025, 0.015, 0.10)
FINGER_Z = 0.045
MAX_HALF_OPENING = 0.07
WRIST_TO_TCP = 0.16


# The finger offset in the gripper's geometry (the /world/scene mesh and so the AoI analysis)
# is on a 0.1 mm grid. The finger joints jitter by 1e-7..1e-5 m from step to step under
# the position controller (their solver's residual), which changed the mesh in ~78 % of
# the 100 Hz scene messages and forced the AoI analysis to re-rasterise the gripper each
# time; 0.05 mm at most is < 0.01 deg seen from the viewer, far below the analysis'
# 1/16 px (0.0625 deg) raster precision and its 2 deg gaze sigma (docs/GRIPPER_GEOMETRY.md).
FINGER_GRID_M = 1e-4


def finger_half_opening(opening):
    """The finger offset of the gripper's geometry for a finger opening [m]: half of it,
    clamped to the joint range, rounded to FINGER_GRID_M."""
    h = min(max(opening / 2.0, 0.0), MAX_HALF_OPENING)
    return round(h * (1.0 / FINGER_GRID_M)) / (1.0 / FINGER_GRID_M)


def gripper_boxes(opening):
    """The gripper as boxes (name, centre, size) in the TCP frame for a finger opening [m]
    (its fingers at finger_half_opening)."""
    h = finger_half_opening(opening)
    t = FINGER_SIZE[1] / 2.0
    return [PALM, WRIST,
            ("finger_left", (0.0, h + t, FINGER_Z), FINGER_SIZE),
            ("finger_right", (0.0, -h - t, FINGER_Z), FINGER_SIZE)]


# A unit box's corners and its 12 outward (counter-clockwise seen from outside) triangles.
_BOX_CORNERS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
_BOX_TRIANGLES = np.array([
    [0, 1, 3], [0, 3, 2],   # -x
    [4, 6, 7], [4, 7, 5],   # +x
    [0, 4, 5], [0, 5, 1],   # -y
    [2, 3, 7], [2, 7, 6],   # +y
    [0, 2, 6], [0, 6, 4],   # -z
    [1, 5, 7], [1, 7, 3],   # +z
])


def gripper_mesh(opening):
    """Triangle mesh of the gripper in the TCP frame: vertices (N, 3), triangles (M, 3), M = 48."""
    verts, tris = [], []
    for k, (_, centre, size) in enumerate(gripper_boxes(opening)):
        verts.append(_BOX_CORNERS * np.asarray(size) + np.asarray(centre))
        tris.append(_BOX_TRIANGLES + 8 * k)
    return np.vstack(verts), np.vstack(tris)


@dataclass(frozen=True)
class GripperParams:
    max_force: float = 120.0          # N, the drive constraint's force limit
    max_speed: float = 1.5            # m/s, how fast the drive target follows the command
    max_angular_speed: float = 2 * math.pi   # rad/s
    finger_force: float = 40.0        # N per finger
    finger_speed: float = 0.25        # m/s per finger
    finger_friction: float = 1.0
    attach_on_antipodal: bool = True  # False: friction-only grasps
    attach_max_force: float = 60.0    # N, the grasp constraint can break loose under a crash


@dataclass(frozen=True)
class CommandCheck:
    """What set_command did with a command: accepted (possibly clamped) or rejected."""

    accepted: bool
    clamped: bool = False
    problems: tuple = ()              # one text per bad field, naming it

    @property
    def message(self):
        return "; ".join(self.problems)


@dataclass
class WorldState:
    """A snapshot of the world for the protocol and the message builders (numpy only)."""

    time: float
    scene: object                     # scene.Scene
    tcp_position: np.ndarray
    tcp_orientation: np.ndarray
    finger_opening: float             # distance between the pads [m]
    grasp_command: bool
    cylinder_positions: np.ndarray    # (n, 3) centres
    cylinder_orientations: np.ndarray  # (n, 4)
    colors: np.ndarray                # (n, 4) this trial's cylinder colours
    place_visible: int                # index of the disk shown, -1 none
    disk_color: np.ndarray            # (4,)
    held: int                         # index of the cylinder held, -1 none
    cylinder_tilts: np.ndarray = field(default=None)  # (n,) axis tilt from vertical [rad]

    def __post_init__(self):
        if self.cylinder_tilts is None:
            q = self.cylinder_orientations
            # R[2, 2] of each unit quaternion
            cos_tilt = 1.0 - 2.0 * (q[:, 0] ** 2 + q[:, 1] ** 2)
            self.cylinder_tilts = np.arccos(np.clip(np.abs(cos_tilt), 0.0, 1.0))


class GripperWorld:
    """A PyBullet pick-and-place world for one scene.

    Drive it with set_command(position, orientation, grasp) and step(dt); read it
    with state(). Between trials the protocol calls reset_objects, set_colors and
    show_place_target; load_scene switches to another scene file.
    """

    def __init__(self, scene, time_step=0.01, substeps=3, gripper=None, seed=0):
        if not (time_step > 0 and substeps >= 1):
            raise ValueError("time_step must be > 0 and substeps >= 1, got %r, %r"
                             % (time_step, substeps))
        self.time_step = float(time_step)
        self.substeps = int(substeps)
        self.params = gripper or GripperParams()
        self.rng = np.random.default_rng(seed)
        self._bc = _Client(bullet_client.BulletClient(connection_mode=p.DIRECT))
        self._steps = 0
        self._debt = 0.0
        self.load_scene(scene)

    # ----------------------------------------------------------------- setup
    def load_scene(self, scene):
        """(Re)build the simulation for `scene`; the gripper starts open at the rest pose."""
        bc = self._bc
        bc.resetSimulation()
        bc.setPhysicsEngineParameter(fixedTimeStep=self.time_step, numSubSteps=self.substeps,
                                     deterministicOverlappingPairs=1)
        bc.setGravity(0, 0, -9.81)
        self.scene = scene
        sx, sy, sz = scene.table_size
        table_col = bc.createCollisionShape(p.GEOM_BOX, halfExtents=[sx / 2, sy / 2, sz / 2])
        table_vis = bc.createVisualShape(p.GEOM_BOX, halfExtents=[sx / 2, sy / 2, sz / 2],
                                         rgbaColor=[0.75, 0.68, 0.55, 1])
        self.table = bc.createMultiBody(0, table_col, table_vis, [0, 0, -sz / 2])
        bc.changeDynamics(self.table, -1, lateralFriction=0.6)

        r, h = scene.cylinder_radius, scene.cylinder_height
        col = bc.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=h)
        self.cylinders = []
        for i in range(scene.n_pick):
            vis = bc.createVisualShape(p.GEOM_CYLINDER, radius=r, length=h,
                                       rgbaColor=list(scene.colors[i]))
            body = bc.createMultiBody(scene.cylinder_mass, col, vis,
                                      scene.cylinder_center(i).tolist())
            # Sleeping resting cylinders halves the cost of a step; any contact wakes them.
            bc.changeDynamics(body, -1, lateralFriction=scene.cylinder_friction,
                              spinningFriction=0.001, rollingFriction=0.0001,
                              activationState=p.ACTIVATION_STATE_ENABLE_SLEEPING)
            self.cylinders.append(body)

        # Place disks are what the screen shows, not obstacles: visual-only bodies.
        self.disks = []
        for j in range(scene.n_place):
            vis = bc.createVisualShape(p.GEOM_CYLINDER, radius=scene.disk_radius,
                                       length=scene.disk_thickness,
                                       rgbaColor=[1, 1, 1, 0])
            self.disks.append(bc.createMultiBody(0, -1, vis, scene.place_center(j).tolist()))

        self.gripper = bc.loadURDF(GRIPPER_URDF, scene.rest_position.tolist(),
                                   scene.rest_orientation.tolist(),
                                   flags=p.URDF_USE_INERTIA_FROM_FILE)
        self.fingers = (0, 1)
        for link in (-1,) + self.fingers:
            bc.changeDynamics(self.gripper, link, lateralFriction=self.params.finger_friction,
                              linearDamping=0.0, angularDamping=0.0)
        # PyBullet keeps a base at its centre of mass; remember where the TCP is in that frame.
        info = bc.getDynamicsInfo(self.gripper, -1)
        self._com_in_tcp = np.array(info[3])
        self._drive = bc.createConstraint(self.gripper, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0],
                                          parentFramePosition=(-self._com_in_tcp).tolist(),
                                          childFramePosition=scene.rest_position.tolist(),
                                          childFrameOrientation=scene.rest_orientation.tolist())
        self._attach = None
        self._attached = -1
        self.colors = np.array(scene.colors[:scene.n_pick], dtype=float)
        self.place_visible = -1
        self.disk_color = np.array([1.0, 1.0, 1.0, 1.0])
        self.reset_gripper()

    def close(self):
        if self._bc is not None:
            self._bc.disconnect()
            self._bc = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown: pybullet may already be gone
            pass

    # ----------------------------------------------------- between-trial resets
    def reset_gripper(self, position=None, orientation=None):
        """Put the gripper (open, at rest unless given) and its drive target there. Resets only."""
        pos = np.asarray(self.scene.rest_position if position is None else position, float)
        orn = np.asarray(self.scene.rest_orientation if orientation is None else orientation,
                         float)
        self._release()
        com = pos + quat_to_matrix(orn) @ self._com_in_tcp
        self._bc.resetBasePositionAndOrientation(self.gripper, com.tolist(), orn.tolist())
        self._bc.resetBaseVelocity(self.gripper, [0, 0, 0], [0, 0, 0])
        for j in self.fingers:
            self._bc.resetJointState(self.gripper, j, MAX_HALF_OPENING)
        self._cmd_pos, self._cmd_orn, self._cmd_grasp = pos.copy(), orn.copy(), False
        self._target_pos, self._target_orn = pos.copy(), orn.copy()
        self._apply_drive()

    def reset_objects(self):
        """Stand every cylinder back at its scene position (between trials only)."""
        self._release()
        for i, body in enumerate(self.cylinders):
            self._bc.resetBasePositionAndOrientation(body, self.scene.cylinder_center(i).tolist(),
                                                     [0, 0, 0, 1])
            self._bc.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0])

    def set_colors(self, colors):
        self.colors = np.array(colors, dtype=float).reshape(len(self.cylinders), 4)
        for body, c in zip(self.cylinders, self.colors):
            self._bc.changeVisualShape(body, -1, rgbaColor=c.tolist())

    def show_place_target(self, index, color=None):
        """Show disk `index` (in `color`) and hide the others; -1 hides all."""
        if not -1 <= index < len(self.disks):
            raise IndexError("place target %d out of range [0, %d)" % (index, len(self.disks)))
        self.place_visible = index
        if color is not None:
            self.disk_color = np.array(color, dtype=float)
        for j, body in enumerate(self.disks):
            rgba = self.disk_color.tolist() if j == index else [1, 1, 1, 0]
            self._bc.changeVisualShape(body, -1, rgbaColor=rgba)

    # -------------------------------------------------------------- commands
    def set_command(self, position, orientation, grasp):
        """Set the commanded TCP pose (world frame) and grasp; returns a CommandCheck.

        A non-finite value or a quaternion whose norm is off by more than 1 %
        rejects the command (the previous one stays); a position outside the
        scene's workspace is clamped to it. Small quaternion errors are normalised.
        """
        pos = np.asarray(position, dtype=float).reshape(3)
        orn = np.asarray(orientation, dtype=float).reshape(4)
        problems = []
        for name, vec, axes in (("pose.position", pos, "xyz"), ("pose.orientation", orn, "xyzw")):
            for a, v in zip(axes, vec):
                if not math.isfinite(v):
                    problems.append("%s.%s is %r" % (name, a, float(v)))
        if problems:
            return CommandCheck(False, False, tuple(problems))
        norm = float(np.linalg.norm(orn))
        if abs(norm - 1.0) > 0.01:
            return CommandCheck(False, False,
                                ("pose.orientation is not a unit quaternion (norm %.4f)" % norm,))
        clamped = np.clip(pos, self.scene.workspace_min, self.scene.workspace_max)
        for a, v, c in zip("xyz", pos, clamped):
            if v != c:
                problems.append("pose.position.%s %.3f clamped to the workspace bound %.3f"
                                % (a, v, c))
        self._cmd_pos, self._cmd_orn, self._cmd_grasp = clamped, orn / norm, bool(grasp)
        return CommandCheck(True, bool(problems), tuple(problems))

    # ---------------------------------------------------------------- stepping
    @property
    def time(self):
        return self._steps * self.time_step

    @property
    def steps(self):
        return self._steps

    def step(self, dt=None):
        """Advance by `dt` seconds (default one time_step) in whole physics steps; returns the
        count.

        A remainder smaller than one step is carried to the next call, so sim time
        never drifts from the sum of the dts asked for.
        """
        self._debt += self.time_step if dt is None else float(dt)
        n = int(math.floor(self._debt / self.time_step + 1e-9))
        self._debt -= n * self.time_step
        for _ in range(n):
            self._control()
            self._bc.stepSimulation()
            self._steps += 1
        return n

    def _control(self):
        dt = self.time_step
        delta = self._cmd_pos - self._target_pos
        dist = float(np.linalg.norm(delta))
        max_step = self.params.max_speed * dt
        if dist <= max_step:
            self._target_pos = self._cmd_pos.copy()
        else:
            self._target_pos = self._target_pos + delta * (max_step / dist)
        ang = quat_angle(self._target_orn, self._cmd_orn)
        max_rot = self.params.max_angular_speed * dt
        self._target_orn = self._cmd_orn.copy() if ang <= max_rot else slerp(self._target_orn,
                                                                             self._cmd_orn,
                                                                             max_rot / ang)
        self._apply_drive()
        half = 0.0 if self._cmd_grasp else MAX_HALF_OPENING
        for j in self.fingers:
            self._bc.setJointMotorControl2(self.gripper, j, p.POSITION_CONTROL,
                                           targetPosition=half,
                                           force=self.params.finger_force,
                                           maxVelocity=self.params.finger_speed)
        if not self._cmd_grasp:
            self._release()
        elif self._attach is None and self.params.attach_on_antipodal:
            i = self._antipodal_contact()
            if i >= 0:
                self._attach_to(i)

    def _apply_drive(self):
        self._bc.changeConstraint(self._drive, jointChildPivot=self._target_pos.tolist(),
                                  jointChildFrameOrientation=self._target_orn.tolist(),
                                  maxForce=self.params.max_force)

    # ------------------------------------------------------------------ grasp
    def _antipodal_contact(self):
        """Index of a cylinder both pads touch in an antipodal (force-closure) grasp, else -1."""
        bc = self._bc
        half_cone = math.atan(min(self.params.finger_friction, self.scene.cylinder_friction))
        for i, body in enumerate(self.cylinders):
            left = bc.getContactPoints(self.gripper, body, self.fingers[0], -1)
            if not left:
                continue
            right = bc.getContactPoints(self.gripper, body, self.fingers[1], -1)
            if not right:
                continue
            pl, nl = _pad_contact(left)
            pr, nr = _pad_contact(right)
            line = pr - pl
            d = np.linalg.norm(line)
            if d < 1e-6:
                continue
            line /= d
            if _angle(line, nl) <= half_cone and _angle(-line, nr) <= half_cone:
                return i
        return -1

    def _attach_to(self, i):
        bc = self._bc
        gp, go = bc.getBasePositionAndOrientation(self.gripper)
        cp, co = bc.getBasePositionAndOrientation(self.cylinders[i])
        inv_p, inv_o = bc.invertTransform(gp, go)
        rel_p, rel_o = bc.multiplyTransforms(inv_p, inv_o, cp, co)
        self._attach = bc.createConstraint(self.gripper, -1, self.cylinders[i], -1, p.JOINT_FIXED,
                                           [0, 0, 0],
                                           parentFramePosition=rel_p, childFramePosition=[0, 0, 0],
                                           parentFrameOrientation=rel_o,
                                           childFrameOrientation=[0, 0, 0, 1])
        bc.changeConstraint(self._attach, maxForce=self.params.attach_max_force)
        self._attached = i

    def _release(self):
        if self._attach is not None:
            self._bc.removeConstraint(self._attach)
            self._attach = None
            self._attached = -1

    def held(self):
        """Index of the cylinder the gripper holds (attached, or antipodal contact), else -1."""
        if self._attached >= 0:
            return self._attached
        return self._antipodal_contact() if self._cmd_grasp else -1

    # ------------------------------------------------------------------ reading
    def tcp_pose(self):
        com, orn = self._bc.getBasePositionAndOrientation(self.gripper)
        pos, _ = self._bc.multiplyTransforms(com, orn, (-self._com_in_tcp).tolist(), [0, 0, 0, 1])
        return np.array(pos), np.array(orn)

    def finger_opening(self):
        return float(sum(self._bc.getJointState(self.gripper, j)[0] for j in self.fingers))

    def cylinder_poses(self):
        poses = [self._bc.getBasePositionAndOrientation(b) for b in self.cylinders]
        return np.array([q[0] for q in poses]), np.array([q[1] for q in poses])

    def state(self):
        pos, orn = self.tcp_pose()
        cpos, corn = self.cylinder_poses()
        return WorldState(time=self.time, scene=self.scene, tcp_position=pos, tcp_orientation=orn,
                          finger_opening=self.finger_opening(), grasp_command=self._cmd_grasp,
                          cylinder_positions=cpos, cylinder_orientations=corn,
                          colors=self.colors.copy(),
                          place_visible=self.place_visible, disk_color=self.disk_color.copy(),
                          held=self.held())

    def render(self, width=320, height=180):
        """The operator's view from the scene's viewer pose (TinyRenderer): uint8 (height, width,
        3)."""
        s = self.scene
        R = quat_to_matrix(s.viewer_orientation)
        eye = s.viewer_position
        vfov = 2.0 * math.atan(math.tan(s.viewer_hfov / 2.0) * height / width)
        view = self._bc.computeViewMatrix(eye.tolist(), (eye + R[:, 0]).tolist(), R[:, 2].tolist())
        proj = self._bc.computeProjectionMatrixFOV(math.degrees(vfov), width / height, 0.05, 5.0)
        img = self._bc.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER)[2]
        return np.asarray(img, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]


class _Client:
    """A BulletClient whose functions are bound once: BulletClient.__getattr__ makes a new
    functools.partial (after an inspect.isbuiltin) on every access, a few us on each of the
    ~15 PyBullet calls per step. The same calls, the same physics."""

    def __init__(self, bc):
        self._inner = bc

    def __getattr__(self, name):
        a = getattr(self._inner, name)
        if name != "disconnect":
            self.__dict__[name] = a
        return a


def _pad_contact(points):
    """Centre of pressure and mean inward normal of one pad's contact manifold.

    A flat pad touches a cylinder along a line (Bullet reports its ends), so a
    single point would tilt the grasp axis. contactNormalOnB points from the
    cylinder (B) to the pad (A); the pad pushes along its negative.
    """
    w = np.array([max(c[9], 1e-9) for c in points])
    pos = np.average([c[6] for c in points], axis=0, weights=w)
    n = -np.average([c[7] for c in points], axis=0, weights=w)
    return pos, n / max(np.linalg.norm(n), 1e-12)


def _angle(a, b):
    return math.acos(max(-1.0, min(1.0, float(np.dot(a, b)))))
