"""(image, gaze, gripper) samples of bags with /operator/view, for the gaze MDN and the policies.

Each image of /operator/view becomes a `ViewSample`: its JPEG bytes (decoded only when a
batch needs them, so a dataset holds ~3 KB per image), the gaze point on the image (the
valid /gaze/sample nearest in time, within MAX_GAZE_DT_S, projected by the image's
CameraInfo), every valid gaze point within GAZE_WINDOW_S of it (the ground truth of the
saliency metrics), the gripper's TCP position and the commanded one with the grasp at
that time, the command POLICY_HORIZON_S later (the policy's target), and the trial it
belongs to with that trial's outcome (/world/trial); for the position policies also the
commanded positions at FUTURE_STEPS times POLICY_HORIZON_S after the image (an action
chunk's targets) and the keypose: the commanded position and grasp at the next change of the
commanded grasp (the press in the pick phase, the release in the place phase).
"""
import os
from dataclasses import dataclass

import numpy as np

from gaze_intent_core.imitation.camera import ViewCamera, decode_jpeg
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.bag.schema import (ARBITRATION_COMMAND as COMMAND, GAZE_SAMPLE as GAZE,
                                          OPERATOR_VIEW as VIEW, OPERATOR_VIEW_INFO as INFO,
                                          WORLD_GRIPPER_POSE as POSE, WORLD_TRIAL as TRIAL,
                                          deserialize)

from ..intent.dataset import bag_metadata, find_bags
MAX_GAZE_DT_S = 0.03
GAZE_WINDOW_S = 0.1
POLICY_HORIZON_S = 0.1
FUTURE_STEPS = 10
EVENT_TRIAL_START, EVENT_GRASP, EVENT_TRIAL_END = 2, 3, 6


@dataclass
class ViewSample:
    t: float                      # image stamp [s sim]
    jpeg: bytes
    gaze: np.ndarray              # (2,) pixels, NaN without a valid gaze sample near the image
    points: np.ndarray            # (N, 2) pixels of the valid gaze samples within GAZE_WINDOW_S
    tcp: np.ndarray               # (3,) gripper TCP position [m]
    command: np.ndarray           # (3,) commanded TCP position now [m]
    grasp: bool                   # commanded grasp now
    next_command: np.ndarray      # (3,) commanded position POLICY_HORIZON_S later
    next_grasp: bool
    trial_id: int                 # 0: between trials
    phase: str                    # "pick", "place" or "" (rest, fixation, after the outcome)
    future: np.ndarray            # (FUTURE_STEPS, 3) commanded positions k POLICY_HORIZON_S later
    keypose: np.ndarray           # (3,) commanded position at the next grasp change (NaN: none)
    keypose_grasp: bool           # the commanded grasp after that change


@dataclass
class Session:
    bag: str
    participant: str
    scene: str
    camera: ViewCamera
    samples: list
    trials: dict                  # trial_id -> TrialEvent of its end (success, failure_reason)


def read_session(path) -> Session:
    """The view samples and trial outcomes of one bag; ValueError if it has no /operator/view."""
    from rosbags.rosbag2 import Reader

    meta = bag_metadata(path)
    topics = (VIEW, INFO, GAZE, POSE, COMMAND, TRIAL)
    got = {k: [] for k in topics}
    info = None
    with Reader(path) as r:
        conns = [c for c in r.connections if c.topic in topics]
        if not any(c.topic == VIEW for c in conns):
            raise ValueError("%s: no %s in the bag (generate with --view-rate)" % (path, VIEW))
        for c, t_ns, raw in r.messages(connections=conns):
            if c.topic == INFO:
                if info is None:
                    info = deserialize(raw, c.msgtype)
                continue
            msg = raw if c.topic == VIEW else deserialize(raw, c.msgtype)
            got[c.topic].append((t_ns * 1e-9, msg, c.msgtype))
    if info is None:
        raise ValueError("%s: %s without %s" % (path, VIEW, INFO))
    cam = ViewCamera.from_camera_info(info)

    g = [(t, m) for t, m, _ in got[GAZE] if m.valid]
    gt = np.array([t for t, _ in g])
    gpx = cam.project_direction(np.array([[m.direction.x, m.direction.y, m.direction.z]
                                          for _, m in g])
                                ).reshape(-1, 2) if g else np.zeros((0, 2))
    pt = np.array([t for t, _, _ in got[POSE]])
    pp = np.array([_xyz(m.pose.position) for _, m, _ in got[POSE]])
    ct = np.array([t for t, _, _ in got[COMMAND]])
    cp = np.array([_xyz(m.pose.position) for _, m, _ in got[COMMAND]])
    cg = np.array([bool(m.grasp) for _, m, _ in got[COMMAND]])
    trials, phases = {}, []              # phases: (t, trial_id, phase) in order
    for t, ev, _ in got[TRIAL]:
        if ev.event == EVENT_TRIAL_START:
            phases.append((t, int(ev.trial_id), "pick"))
        elif ev.event == EVENT_GRASP:
            phases.append((t, int(ev.trial_id), "place"))
        elif ev.event == EVENT_TRIAL_END:
            phases.append((t, 0, ""))
            trials[int(ev.trial_id)] = ev
    ph_t = np.array([p[0] for p in phases])

    def latest(ts, t):
        i = int(np.searchsorted(ts, t, side="right")) - 1
        return max(i, 0)

    samples = []
    for t_bag, raw, msgtype in got[VIEW]:
        img = deserialize(raw, msgtype)
        t = stamp_to_sec(img.header.stamp)
        if not len(pt) or not len(ct):
            continue
        gaze = np.full(2, np.nan)
        points = np.zeros((0, 2))
        if len(gt):
            j = int(np.argmin(np.abs(gt - t)))
            if abs(gt[j] - t) <= MAX_GAZE_DT_S:
                gaze = gpx[j]
            sel = np.abs(gt - t) <= GAZE_WINDOW_S
            points = gpx[sel]
        i_c, i_n = latest(ct, t), latest(ct, t + POLICY_HORIZON_S)
        k = int(np.searchsorted(ph_t, t, side="right")) - 1
        trial_id, phase = (phases[k][1], phases[k][2]) if k >= 0 else (0, "")
        future = cp[[latest(ct, t + k * POLICY_HORIZON_S) for k in range(1, FUTURE_STEPS + 1)]]
        keypose, keypose_grasp = _keypose(ct, cp, cg, i_c)
        samples.append(ViewSample(t, bytes(img.data), gaze, points, pp[latest(pt, t)], cp[i_c],
                                  bool(cg[i_c]), cp[i_n], bool(cg[i_n]), trial_id, phase, future,
                                  keypose, keypose_grasp))
    name = os.path.basename(os.path.normpath(path))
    return Session(path, str(meta.get("participant", name.split("_")[0])),
                   str(meta.get("scene", "")), cam,
                   samples, trials)


def _xyz(p):
    return [p.x, p.y, p.z]


def _keypose(ct, cp, cg, i):
    """(position, grasp) of the first command after index i whose grasp differs from command
    i's; (NaN, grasp) if the grasp never changes again."""
    change = np.flatnonzero(cg[i + 1:] != cg[i])
    if not len(change):
        return np.full(3, np.nan), bool(cg[i])
    j = i + 1 + int(change[0])
    return cp[j].copy(), bool(cg[j])


def read_sessions(directory, participants=None):
    """Every session with images under `directory` (optionally of some participants only)."""
    out = []
    for bag in find_bags(directory):
        meta = bag_metadata(bag)
        if participants is not None and meta.get("participant") not in participants:
            continue
        out.append(read_session(bag))
    return out


def decode_batch(samples) -> np.ndarray:
    """uint8 (B, H, W, 3) RGB of the samples' JPEGs: decoded per batch, never all at once."""
    return np.stack([decode_jpeg(s.jpeg) for s in samples])
