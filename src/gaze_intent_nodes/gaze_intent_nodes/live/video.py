"""The operator's screen as a picture, drawn with OpenCV from message fields (no ROS, no renderer).

The scene is projected through the viewer camera of the SceneState (viewer_pose
looks along its +x, +y left, +z up; viewer_hfov the horizontal field of view;
docs/CONVENTIONS.md), the AoI analysis's own meshes (aoi.mesh) filled back to
front (painter's algorithm, back faces culled, shaded by a fixed light). On it:
the gaze point (the gaze direction is in the viewer frame, so it projects
directly), a bar per intention's probability (winner outlined),
the assistance weight alpha with the assisted goal, and the trial display.
"""
import math

import cv2
import numpy as np

from gaze_intent_core.aoi.mesh import object_mesh
from gaze_intent_core.geometry import quat_to_matrix
from gaze_intent_nodes.live.convert import _object_desc, gaze_valid, object_pose

BACKGROUND = (235, 235, 235)       # BGR
GAZE_BGR = (30, 30, 230)
DISPLAY_NAMES = {0: "REST", 1: "FIXATION", 2: "CUE", 3: "DONE"}
SIDES = 16
KIND_STATIC = 3                    # SceneObject.KIND_STATIC
# world frame: above, from the operator's side
LIGHT = np.array([-0.5, 0.3, 1.0]) / np.linalg.norm([-0.5, 0.3, 1.0])


class Camera:
    """Pinhole camera of the viewer: world point -> pixel (u right, v down)."""

    def __init__(self, scene, width, height):
        self.w, self.h = width, height
        self.origin = np.array([scene.viewer_pose.position.x, scene.viewer_pose.position.y,
                                scene.viewer_pose.position.z])
        q = scene.viewer_pose.orientation
        self.R = quat_to_matrix((q.x, q.y, q.z, q.w))      # viewer -> world
        hfov = float(scene.viewer_hfov) if scene.viewer_hfov > 0 else math.radians(60.0)
        self.f = 0.5 * width / math.tan(0.5 * hfov)

    def to_viewer(self, pts):
        return (np.asarray(pts, float) - self.origin) @ self.R

    def project_viewer(self, v):
        """Pixels (..., 2) of viewer-frame points/directions (x forward)."""
        x = np.maximum(v[..., 0], 1e-6)
        return np.stack([0.5 * self.w - self.f * v[..., 1] / x,
                         0.5 * self.h - self.f * v[..., 2] / x], axis=-1)


def _bgr(c, shade=1.0):
    return tuple(int(255 * min(1.0, max(0.0, float(v) * shade))) for v in (c.b, c.g, c.r))


def draw_scene(img, scene, gripper_pose, cam):
    """Fill every visible object's triangles: the static scenery, then the rest far to near."""
    polys = []
    for o in scene.objects:
        if not o.visible:
            continue
        desc = _object_desc(o, gripper_pose)
        mesh = object_mesh(desc, SIDES)
        pos, quat = object_pose(o, gripper_pose)
        world = (mesh.vertices @ quat_to_matrix(quat).T + np.asarray(pos))[mesh.triangles]
        n = np.cross(world[:, 1] - world[:, 0], world[:, 2] - world[:, 0])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        v = cam.to_viewer(world)                                       # (K, 3, 3) viewer frame
        centre = v.mean(axis=1)
        facing = -np.einsum("ij,ij->i", n @ cam.R, centre)             # > 0: front face
        keep = (facing > 0) & (v[..., 0] > 0.01).all(axis=1)
        shade = 0.55 + 0.45 * np.clip(n[keep] @ LIGHT, 0.0, 1.0)
        px = cam.project_viewer(v[keep])
        for depth, tri, s in zip(np.linalg.norm(centre[keep], axis=1), px, shade):
            polys.append((int(o.kind) != KIND_STATIC, -depth, tri, _bgr(o.color, s)))
    # scenery (the table) first: its large triangles' centroids say little about what they hide
    polys.sort(key=lambda p: (p[0], p[1]))
    for _, _, tri, color in polys:
        cv2.fillConvexPoly(img, np.round(tri * 16).astype(np.int32), color, lineType=cv2.LINE_AA,
                           shift=4)


def draw_gaze(img, gaze, cam):
    if gaze is None:
        return
    if not gaze_valid(gaze):
        cv2.putText(img, "gaze invalid", (10, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (120, 120, 120),
                    1, cv2.LINE_AA)
        return
    d = np.array([gaze.direction.x, gaze.direction.y, gaze.direction.z])
    if d[0] <= 0:
        return
    u, v = cam.project_viewer(d)
    c = (int(round(u)), int(round(v)))
    cv2.circle(img, c, 9, GAZE_BGR, 2, cv2.LINE_AA)
    cv2.circle(img, c, 2, GAZE_BGR, -1, cv2.LINE_AA)


def draw_bars(img, estimate, state):
    """Intention probabilities as bars at the bottom left; alpha and the assisted goal at the
    bottom right."""
    h, w = img.shape[:2]
    font = cv2.FONT_HERSHEY_SIMPLEX
    if estimate is not None and len(estimate.intent_names):
        names = list(estimate.intent_names)
        bar_w = max(8, min(40, (w // 2 - 20) // max(1, len(names)) - 8))
        x0, base, top = 10, h - 22, h - 112
        for i, (name, p) in enumerate(zip(names, estimate.probabilities)):
            p = float(p) if math.isfinite(p) else 0.0
            x = x0 + i * (bar_w + 8)
            cv2.rectangle(img, (x, top), (x + bar_w, base), (255, 255, 255), -1)
            cv2.rectangle(img, (x, int(base - p * (base - top))), (x + bar_w, base),
                          (200, 120, 40), -1)
            edge = (0, 0, 0) if i == int(estimate.winner) else (160, 160, 160)
            cv2.rectangle(img, (x, top), (x + bar_w, base), edge,
                          2 if i == int(estimate.winner) else 1)
            label = name.replace("pick_", "a").replace("place_", "b")
            cv2.putText(img, label, (x, h - 8), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    if state is not None:
        alpha = float(state.alpha) if math.isfinite(state.alpha) else 0.0
        x1, x0, y = w - 10, w - 160, h - 30
        cv2.rectangle(img, (x0, y - 12), (x1, y), (255, 255, 255), -1)
        cv2.rectangle(img, (x0, y - 12), (int(x0 + alpha * (x1 - x0)), y), (60, 170, 40), -1)
        cv2.rectangle(img, (x0, y - 12), (x1, y), (120, 120, 120), 1)
        cv2.putText(img, "alpha %.2f %s" % (alpha, state.assisted_goal), (x0, h - 8), font, 0.45,
                    (0, 0, 0), 1,
                    cv2.LINE_AA)


def render_frame(scene, gripper_pose=None, gaze=None, estimate=None, state=None, width=640,
                 height=360, t=None):
    """One BGR frame (height, width, 3) of the operator's screen with the overlays."""
    img = np.full((height, width, 3), BACKGROUND, np.uint8)
    if scene is None:
        return img
    cam = Camera(scene, width, height)
    draw_scene(img, scene, gripper_pose, cam)
    draw_gaze(img, gaze, cam)
    draw_bars(img, estimate, state)
    label = "trial %d  %s" % (int(scene.trial_id),
                              DISPLAY_NAMES.get(int(scene.display), str(scene.display)))
    if t is not None:
        label += "  t=%.2f s" % t
    cv2.putText(img, label, (width - 260, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1,
                cv2.LINE_AA)
    return img
