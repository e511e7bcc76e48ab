"""The LSTM heat map as a live intent estimator (model_kind lstm), message level, ROS-free.

Inputs (`learned.api`): /gaze/sample (the gaze point on the table, through
the latest /world/scene's viewer pose), /teleop/controller/pose (the hand's
velocity), /teleop/controller/joy (trigger), /world/gripper/pose, and
/world/scene (viewer pose; the candidates' positions and radii). Every
/gaze/aoi sample adds one input row (`inputs.InputState`, the offline
extraction's rows) and gives one estimate from the heat map of the last
HISTORY rows. The AoI message supplies the stamp and the intent names (its
layout: pick_0..pick_{n-1}, place_0..place_{m-1}); its likelihoods are not
used.

Readout (`readout`): each candidate's probability is its heat-map mass
(`heatmap.candidate_masks`); while the grasp state is pressed only the place
candidates count, else only the pick candidates (the heat map says where, the
grasp state which action: the place phase's goal is a disk, and the carried
cylinder moves with the gripper). The winner is the candidate of highest
mass if it exceeds the threshold (IntentEstimate.kappa carries it), else
none. The same function scores the offline evaluation.

Bad input: an AoI sample with a layout the scene does not have (an index with
no object in the last scene, or no scene yet) or a stamp ahead of the clock is
refused (input_status, no scores); an input message with a stamp ahead of the
clock, a Joy with no buttons[0] or a pose that is not finite is dropped. Either
way last_error / last_fault say so for the node's log and /diagnostics.
"""
import math
from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike

from ..intent.decision import NONE
from ..intent.estimator import (INPUT_BAD_LAYOUT, INPUT_BAD_STAMP, INPUT_OK, INPUT_OUT_OF_RANGE,
                                INPUT_STATUS_NAMES, Estimate, InputError, check_stamp)
from ..intent.features import AoiLayout
from ..timing import stamp_to_sec
from .heatmap import HeatmapModel, candidate_masks
from .heatmap_numpy import NumpyHeatmap
from .inputs import FEATURES, InputState, SceneSnapshot, gaze_points

GRASP_COLUMN = FEATURES.index("grasp")
DEFAULT_THRESHOLD = 0.5     # more than half of the heat map's mass on one candidate


def masks_of(pick: Sequence[Sequence[float]], place: Sequence[Sequence[float]]) -> np.ndarray:
    """(K, GRID * GRID) masks of the candidates pick_0.., place_0.. ([[x, y, radius]] per
    index)."""
    c = np.asarray(list(pick) + list(place), dtype=float).reshape(-1, 3)
    return candidate_masks(c[:, :2], c[:, 2])


def readout(heatmaps: ArrayLike, grasping: ArrayLike, n_pick: int, masks: ArrayLike,
            threshold: float) -> Tuple[np.ndarray, Union[int, np.ndarray]]:
    """(masses, winners) of heat maps (B, GRID, GRID) or one (GRID, GRID); `masks` from `masks_of`,
    the
    first `n_pick` rows the pick candidates; `grasping` per map: the place candidates count, else
    the
    pick candidates (the others get 0); the winner is the top candidate if its mass exceeds
    `threshold`, else NONE. The live estimator and the offline evaluation both score with this."""
    one = np.ndim(heatmaps) == 2 or (np.ndim(heatmaps) == 1)
    h = np.asarray(heatmaps, dtype=float).reshape(1 if one else len(heatmaps), -1)
    g = np.asarray(grasping, dtype=bool).reshape(-1)
    mass = h @ np.asarray(masks, dtype=float).T
    mass[g, :n_pick] = 0.0
    mass[~g, n_pick:] = 0.0
    k = mass.argmax(axis=1) if mass.shape[1] else np.zeros(len(mass), dtype=int)
    top = mass[np.arange(len(mass)), k] if mass.shape[1] else np.zeros(len(mass))
    winners = np.where(top > threshold, k, NONE)
    return (mass[0], int(winners[0])) if one else (mass, winners)


def _rounded(cands):
    """Candidates to the millimetre: a mask changes only when one moved."""
    return tuple((round(x, 3), round(y, 3), round(r, 3)) for x, y, r in cands)


def _finite_position(msg):
    p = msg.pose.position
    v = (p.x, p.y, p.z)
    return v if all(math.isfinite(x) for x in v) else None


class LstmEstimator:
    """Messages in, `Estimate` per AoI sample out (see the module docstring)."""

    kind = "lstm"
    inputs = ("/gaze/sample", "/teleop/controller/pose", "/teleop/controller/joy",
              "/world/gripper/pose", "/world/scene")
    extra_params = []

    def __init__(self, model: HeatmapModel, threshold: float = DEFAULT_THRESHOLD,
                 rate_hz: float = 100.0):
        self.model = model
        # the net's weights, for one window at a time
        self.forward = NumpyHeatmap.from_model(model)
        self.model_id = model.model_id
        self.threshold = float(threshold)
        self.rate_hz = float(rate_hz)
        self.state = InputState(model.history)
        self.scene = None
        self.last_error = ""
        self.last_fault = ""
        self._layout_key = None
        self._intents = []
        self._masks = None         # the candidates' masks, made again only when a candidate that
        self._masks_key = None     # counts moved (the carried cylinder moves with the gripper)

    @classmethod
    def from_params(cls, p: dict) -> "LstmEstimator":
        """From the node's parameters: model_file (a heat-map model), kappa (the mass threshold;
        not
        given / NaN: DEFAULT_THRESHOLD), rate_hz. torch runs on one thread."""
        import torch

        torch.set_num_threads(1)
        model = HeatmapModel.load(p["model_file"])
        k = p.get("kappa", float("nan"))
        threshold = DEFAULT_THRESHOLD if k is None or k != k else float(k)
        if not 0.0 <= threshold < 1.0:
            raise ValueError("kappa %r: the lstm estimator's threshold is a heat-map mass in [0, "
                             "1)" % (k,))
        return cls(model, threshold, p.get("rate_hz", 100.0))

    def describe(self) -> str:
        m = self.model
        return ("lstm heat map %s (%s inputs %s, trained on %s), %d steps of %.0f ms, mass "
                "threshold %g"
                % (self.model_id, m.inputs, ",".join(m.meta.get("features", [])),
                   "+".join(m.meta.get("trained_on",
                                       [])) or "?", m.history, 1e3 / self.rate_hz, self.threshold))

    def _drop(self, topic, reason, text):
        self.last_error = "%s: %s; ignored" % (topic, text)
        self.last_fault = "%s: %s" % (topic, reason)
        return False

    def on_input(self, topic: str, msg: Any, now: Optional[float] = None) -> bool:
        if topic == "/world/scene":
            self.scene = SceneSnapshot(msg)
            return True
        t = stamp_to_sec(msg.header.stamp)
        try:
            check_stamp(t, now, topic)
        except InputError as exc:
            return self._drop(topic, INPUT_STATUS_NAMES[exc.status], str(exc))
        if topic == "/gaze/sample":
            point = None
            if msg.valid and self.scene is not None:
                d = msg.direction
                point = gaze_points((d.x, d.y, d.z), self.scene.viewer_position,
                                    self.scene.viewer_quat)
            self.state.on_gaze(t, point)
        elif topic == "/teleop/controller/joy":
            if len(msg.buttons) < 1:
                return self._drop(topic, "no_trigger", "no buttons[0] (trigger)")
            self.state.on_joy(t, bool(msg.buttons[0]))
        elif topic in ("/teleop/controller/pose", "/world/gripper/pose"):
            pos = _finite_position(msg)
            if pos is None:
                return self._drop(topic, "out_of_range", "a position that is not finite")
            if topic == "/teleop/controller/pose":
                self.state.on_hand(t, pos)
            else:
                self.state.on_gripper(t, pos)
        else:
            return self._drop(topic, "unknown_topic", "not an input of the lstm estimator")
        return True

    def _refused(self, t, status, text):
        self.last_error = ("/gaze/aoi: %s; refused (estimate says input_status %d, no scores)"
                           % (text, status))
        self.last_fault = "/gaze/aoi: " + INPUT_STATUS_NAMES[status]
        k = len(self._intents)
        return Estimate(t, list(self._intents), np.full(k, -np.inf), np.zeros(k), NONE, 0.0, 0,
                        self.threshold, self.model.history / self.rate_hz, self.kind,
                        self.model_id, input_status=status, error=text)

    def estimate(self, msg: Any, now: Optional[float] = None) -> Estimate:
        t = stamp_to_sec(msg.header.stamp)
        try:
            check_stamp(t, now, "AoI")
        except InputError as exc:
            return self._refused(t, INPUT_BAD_STAMP, str(exc))
        key = (tuple(msg.names), tuple(msg.kinds), tuple(msg.indices))
        if key != self._layout_key:
            try:
                layout = AoiLayout.from_fields(*key)
            except ValueError as exc:
                return self._refused(t, INPUT_BAD_LAYOUT, str(exc))
            self._layout_key, self._intents = key, layout.intent_names()
            self._n_pick = len(layout.pick)
            # a new scene: a new stream, as the GHMM's window restarts
            self.state.history.clear()
        sc = self.scene
        n_place = len(self._intents) - self._n_pick
        if sc is None or len(sc.pick) < self._n_pick or len(sc.place) < n_place:
            return self._refused(t, INPUT_BAD_LAYOUT, "the AoI layout has %d pickables and %d "
                                                      "place targets, the "
                                 "last /world/scene %s" % (self._n_pick, n_place,
                                                           "none yet" if sc is None else
                                                           "%d and %d" % (len(sc.pick),
                                                                          len(sc.place))))
        row = self.state.row(t)
        grasping = bool(row[GRASP_COLUMN] >= 0.5)
        # while grasping the pick candidates get no mass, so the carried one's motion changes
        # nothing
        key = (self._n_pick, n_place, grasping or _rounded(sc.pick[:self._n_pick]),
               _rounded(sc.place[:n_place]))
        if key != self._masks_key:
            self._masks = masks_of(sc.pick[:self._n_pick], sc.place[:n_place])
            self._masks_key = key
        hm = self.forward(self.state.window())
        mass, winner = readout(hm, grasping, self._n_pick, self._masks, self.threshold)
        if not np.all(np.isfinite(mass)):
            self.state.history.clear()
            return self._refused(t, INPUT_OUT_OF_RANGE, "the heat map became non-finite; inputs "
                                                        "restarted")
        with np.errstate(divide="ignore"):
            ll = np.log(mass)
        self.last_error = self.last_fault = ""
        return Estimate(t, list(self._intents), ll, mass, winner,
                        float(mass.max()) if len(mass) else 0.0,
                        len(self.state.history), self.threshold, self.model.history / self.rate_hz,
                        self.kind, self.model_id, input_status=INPUT_OK)
