"""Bags -> what the fused estimator needs beside the AoI stream: the hand and the candidates.

For every trial of `dataset.read_bag` this adds

- the hand position at each AoI sample of its stream: the latest
  `/teleop/controller/pose` (the operator's controller, world frame) with header
  stamp at or before the AoI stamp, NaN before the first one. The controller,
  not the gripper, is the operator's hand: the gripper also follows the
  arbitration's help, and a hand model read from it would confirm its own
  assistance in a closed loop;
- the candidates of the trial: from the first `/world/scene` message of that
  trial id (its rest period's scene, before the cue), each pickable and
  place target with its (x, y) position, colour (r, g, b) and size (radius,
  height) as `learned.fusion.Candidates`, in the order of the intent names
  (pick_0..pick_{n-1}, place_0..place_{m-1}). The live estimator takes the
  candidates by the same rule (`learned.fusion_estimator`), so a picked
  cylinder that moves with the gripper keeps its pick position.

Only the scene messages from the previous trial's end until the next trial id
appears are deserialized (the others are skipped by log time), so a bag
costs about as much as `dataset.read_bag`.
"""
import numpy as np

from gaze_intent_core.learned.fusion import Candidates, candidates_from_scene
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.bag.schema import CONTROLLER_POSE, WORLD_SCENE

from .dataset import read_bag


def _hand_and_scenes(path, search_from):
    """(hand stamps (N,), hand xyz (N, 3), {trial_id: its first SceneState}) of one bag; the scene
    of
    trial id k is looked for from log time search_from[k] (seconds) on."""
    from rosbags.rosbag2 import Reader

    from gaze_intent_nodes.bag.schema import deserialize

    want = {tid: int(round(t * 1e9)) for tid, t in search_from.items()}
    scenes, t_hand, p_hand = {}, [], []
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic in (CONTROLLER_POSE, WORLD_SCENE)]
        for conn, t_ns, raw in reader.messages(connections=conns):
            if conn.topic == CONTROLLER_POSE:
                m = deserialize(raw, conn.msgtype)
                t_hand.append(stamp_to_sec(m.header.stamp))
                p = m.pose.position
                p_hand.append((p.x, p.y, p.z))
                continue
            # a scene: read only while a trial's first scene is still being looked for
            pending = [tid for tid, ns in want.items() if tid not in scenes and t_ns >= ns]
            if not pending:
                continue
            m = deserialize(raw, conn.msgtype)
            if int(m.trial_id) in pending:
                scenes[int(m.trial_id)] = m
    return np.asarray(t_hand, float), np.asarray(p_hand, float).reshape(-1, 3), scenes


def hand_at(aoi_t, hand_t, hand_xyz):
    """The latest hand position with stamp <= each AoI stamp; NaN before the first one."""
    hand_t = np.asarray(hand_t, float)
    out = np.full((len(aoi_t), 3), np.nan)
    if not len(hand_t):
        return out
    order = np.argsort(hand_t, kind="stable")
    k = np.searchsorted(hand_t[order], np.asarray(aoi_t, float), side="right") - 1
    ok = k >= 0
    out[ok] = np.asarray(hand_xyz, float)[order][k[ok]]
    return out


class FusionTrial:
    """A `dataset.Trial` with the hand at every sample of its stream and its candidates."""

    def __init__(self, trial, hand, candidates):
        self.trial = trial
        # (len(trial.stream), 3) world frame, NaN before the first pose
        self.hand = hand
        self.candidates = candidates      # learned.fusion.Candidates

    def __getattr__(self, name):
        if name == "trial":          # not set yet (unpickling in a worker's result): no recursion
            raise AttributeError(name)
        return getattr(self.trial, name)


def read_fusion_bag(path):
    """One bag -> [FusionTrial] (trials without a scene message of their own are left out)."""
    bag = read_bag(path)
    # the next trial id appears after the previous trial's end (its settle time); the first from 0
    search, prev = {}, 0.0
    for t in sorted(bag.trials, key=lambda t: t.t_start):
        search[t.trial_id] = min(prev, t.t_start)
        prev = t.t_end if np.isfinite(t.t_end) else t.t_start
    hand_t, hand_p, scenes = _hand_and_scenes(path, search)
    hands = {id(s): hand_at(s.t, hand_t, hand_p) for s in bag.streams}
    out = []
    for t in bag.trials:
        if t.trial_id not in scenes:
            continue
        cands = candidates_from_scene(scenes[t.trial_id], t.stream.layout.intent_names())
        out.append(FusionTrial(t, hands[id(t.stream)], cands))
    return out


def load_fusion_trials(paths, jobs=1):
    """Every FusionTrial of the bags `paths` (read in `jobs` processes)."""
    if int(jobs) > 1 and len(paths) > 1:
        import multiprocessing as mp

        with mp.get_context("fork").Pool(min(int(jobs), len(paths))) as pool:
            parts = pool.map(read_fusion_bag, paths, chunksize=1)
    else:
        parts = [read_fusion_bag(p) for p in paths]
    return [t for p in parts for t in p]


__all__ = ["Candidates", "FusionTrial", "hand_at", "load_fusion_trials", "read_fusion_bag"]
