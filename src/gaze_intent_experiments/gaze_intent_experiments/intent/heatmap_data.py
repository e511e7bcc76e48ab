"""Bags -> the LSTM heat map's per-step inputs and labelled phases (offline, no ROS middleware).

A bag is streamed once in log order (`rosbags`, the project typestore): each
message goes into one `gaze_intent_core.learned.inputs.InputState` as the node would get it, and
every
gaze sample gives one feature row once every message logged at or before its
stamp is in (the node takes every queued input before it scores a sample).
Nothing but the rows (T x 9 float32) and a few numbers per trial is kept, so a
bag of any length costs some MB.

Trials and their phases are cut by `intent.dataset` (`trials_from_events`,
`phases_of`: the paper's events, the grasp cut at the grasp feature's lag) on a
stream of the gaze samples' stamps and the rows' grasp column, which is the
dataset's grasp rule (the latest trigger state at or before t - GRASP_LAG_S).
Per trial the goal positions come from the first /world/scene of that trial
that shows the cue: the pick target's cylinder axis and the place target's disk,
and every candidate's position and radius (the readout, `heatmap.candidate_mass`).

The extraction of a bag is cached (`cache_dir`/<bag>.npz, arrays only, with a
JSON member): it depends on the bag and on this module's FEATURES only.
"""
import json
import os
from dataclasses import dataclass, field

import numpy as np

from gaze_intent_core.learned.inputs import FEATURES, InputState, SceneSnapshot, gaze_points
from gaze_intent_core.learned.npz_file import write_npz
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.bag.schema import (CONTROLLER_JOY, CONTROLLER_POSE, GAZE_SAMPLE,
                                          WORLD_GRIPPER_POSE, WORLD_SCENE, WORLD_TRIAL)

from .dataset import AoiStream, bag_metadata, trials_from_events

DISPLAY_CUE = 2              # SceneState.DISPLAY_CUE
SCENE_EVERY = 10             # read one /world/scene in this many (100 Hz; the cue lasts seconds)
CACHE_VERSION = 1


@dataclass
class TrialGoals:
    key: str
    participant: str
    configuration: str
    scene_name: str
    clean: bool
    success: bool
    pick_target: int
    place_target: int
    phases: list                 # [(action, label, i0, i1)] over the bag's rows
    pick: list                   # [[x, y, radius]] per pickable index (at the cue)
    place: list                  # [[x, y, radius]] per place target index

    def goal(self, action):
        """(x, y) of the phase's goal: the pick target's axis or the place target's disk."""
        c = self.pick[self.pick_target] if action == "pick" else self.place[self.place_target]
        return float(c[0]), float(c[1])


@dataclass
class BagFeatures:
    bag: str
    participant: str
    t: np.ndarray                # (T,) stamps of the gaze samples
    X: np.ndarray                # (T, len(FEATURES)) float32
    trials: list = field(default_factory=list)   # [TrialGoals]


def _stream_bag(path):
    """(t, X, events, cue scenes {trial_id: SceneSnapshot}) of one bag, streamed."""
    from rosbags.rosbag2 import Reader

    from gaze_intent_nodes.bag.schema import deserialize

    state = InputState()
    ts, rows, events, cues = [], [], [], {}
    scene, n_scene, pending = None, 0, None
    topics = (GAZE_SAMPLE, CONTROLLER_POSE, WORLD_GRIPPER_POSE, CONTROLLER_JOY, WORLD_TRIAL,
              WORLD_SCENE)
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, t_ns, raw in reader.messages(connections=conns):
            if pending is not None and t_ns * 1e-9 > pending + 1e-9:
                ts.append(pending)
                rows.append(state.row(pending))
                pending = None
            topic = conn.topic
            if topic == WORLD_SCENE:
                n_scene += 1
                if scene is not None and n_scene % SCENE_EVERY:
                    continue
                scene = SceneSnapshot(deserialize(raw, conn.msgtype))
                if scene.display == DISPLAY_CUE and scene.trial_id not in cues:
                    cues[scene.trial_id] = scene
                continue
            msg = deserialize(raw, conn.msgtype)
            if topic == WORLD_TRIAL:
                events.append(msg)
                continue
            t = stamp_to_sec(msg.header.stamp)
            if topic == GAZE_SAMPLE:
                point = None
                if msg.valid and scene is not None:
                    d = msg.direction
                    point = gaze_points((d.x, d.y, d.z), scene.viewer_position,
                                        scene.viewer_quat)
                state.on_gaze(t, point)
                pending = t
            elif topic == CONTROLLER_POSE:
                p = msg.pose.position
                state.on_hand(t, (p.x, p.y, p.z))
            elif topic == WORLD_GRIPPER_POSE:
                p = msg.pose.position
                state.on_gripper(t, (p.x, p.y, p.z))
            elif topic == CONTROLLER_JOY and len(msg.buttons) >= 1:
                state.on_joy(t, bool(msg.buttons[0]))
    if pending is not None:
        ts.append(pending)
        rows.append(state.row(pending))
    X = np.stack(rows) if rows else np.zeros((0, len(FEATURES)), dtype=np.float32)
    return np.asarray(ts, dtype=float), X, events, cues


def extract_bag(path):
    """One bag folder -> BagFeatures (rows for every gaze sample, trials with phases and goals)."""
    participant = str(bag_metadata(path).get("participant", ""))
    t, X, events, cues = _stream_bag(path)
    stream = AoiStream(None, t, np.zeros((len(t), 0)), X[:, 2] > 0.5,
                       X[:, FEATURES.index("grasp")].astype(float), path, participant)
    out = []
    for tr in trials_from_events(events, [stream], path, participant):
        cue = cues.get(tr.trial_id)
        if cue is None or not tr.phases:
            continue      # no cue seen (the bag ended first): no goal to label
        phases = [(p.action, p.label, int(p.i0), int(p.i1)) for p in tr.phases]
        out.append(TrialGoals(tr.key, participant, tr.configuration, tr.scene_name, bool(tr.clean),
                              bool(tr.success), tr.pick_target, tr.place_target, phases, cue.pick,
                              cue.place))
    return BagFeatures(path, participant, t, X, out)


def bag_signature(bag):
    """The bag's files' names, sizes and modification times: a cached extraction of another bag
    (or a regenerated one under the same name) does not match."""
    out = []
    for name in sorted(os.listdir(bag)):
        st = os.stat(os.path.join(bag, name))
        out.append([name, st.st_size, st.st_mtime_ns])
    return out


def _cache_path(cache_dir, bag):
    return os.path.join(cache_dir, os.path.basename(os.path.normpath(bag)) + ".npz")


def save_features(path, bf):
    meta = dict(version=CACHE_VERSION, features=list(FEATURES), bag=bf.bag,
                participant=bf.participant,
                source=bag_signature(bf.bag) if os.path.isdir(bf.bag) else None,
                trials=[vars(g) for g in bf.trials])
    write_npz(path, {"t": bf.t, "X": bf.X,
                     "meta": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)})


def load_features(path, bag=None):
    """A cached extraction, or None when it is missing, of another FEATURES / version, or (`bag`
    given) of other bag files."""
    if not os.path.exists(path):
        return None
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(bytes(z["meta"]).decode())
        if meta.get("version") != CACHE_VERSION or meta.get("features") != list(FEATURES):
            return None
        if bag is not None and meta.get("source") != bag_signature(bag):
            return None
        trials = [TrialGoals(**d) for d in meta["trials"]]
        return BagFeatures(meta["bag"], meta["participant"], z["t"], z["X"], trials)


def bag_features(bag, cache_dir=None):
    """extract_bag, through the cache when `cache_dir` is given."""
    if cache_dir:
        cached = load_features(_cache_path(cache_dir, bag), bag)
        if cached is not None:
            return cached
    bf = extract_bag(bag)
    if cache_dir:
        save_features(_cache_path(cache_dir, bag), bf)
    return bf
