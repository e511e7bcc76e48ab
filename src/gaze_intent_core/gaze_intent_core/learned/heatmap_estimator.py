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
(`heatmap.candidate_mass`); while the grasp state is pressed only the place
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

import numpy as np

from ..intent.decision import NONE
from ..intent.estimator import (INPUT_BAD_LAYOUT, INPUT_BAD_STAMP, INPUT_OK, INPUT_OUT_OF_RANGE,
                                INPUT_STATUS_NAMES, Estimate, InputError, check_stamp)
from ..intent.features import AoiLayout
from .heatmap import HeatmapModel, candidate_mass
from .inputs import FEATURES, InputState, SceneSnapshot, gaze_on_table

GRASP_COLUMN = FEATURES.index("grasp")
DEFAULT_THRESHOLD = 0.5     # more than half of the heat map's mass on one candidate


def readout(heatmap, grasping, pick, place, threshold):
    """(masses over pick_0.. then place_0.., winner or NONE) of one heat map.

    `pick` / `place`: [[x, y, radius]] per index; the action's other candidates get 0.
    """
    cands = list(pick) + list(place)
    if not cands:
        return np.zeros(0), NONE
    c = np.asarray(cands, dtype=float)
    mass = candidate_mass(heatmap, c[:, :2], c[:, 2])
    n = len(pick)
    if grasping:
        mass[:n] = 0.0
    else:
        mass[n:] = 0.0
    k = int(np.argmax(mass))
    return mass, (k if mass[k] > threshold else NONE)


def _finite_position(msg):
    p = msg.pose.position
    v = (p.x, p.y, p.z)
    return v if all(math.isfinite(x) for x in v) else None


class LstmEstimator:
    """Messages in, `Estimate` per AoI sample out (see the module docstring)."""

    kind = "lstm"
    inputs = ("/gaze/sample", "/teleop/controller/pose", "/teleop/controller/joy", "/world/gripper/pose",
              "/world/scene")
    extra_params = []

    def __init__(self, model: HeatmapModel, threshold=DEFAULT_THRESHOLD, rate_hz=100.0):
        self.model = model
        self.model_id = model.model_id
        self.threshold = float(threshold)
        self.rate_hz = float(rate_hz)
        self.state = InputState(model.history)
        self.scene = None
        self.last_error = ""
        self.last_fault = ""
        self._layout_key = None
        self._intents = []

    @classmethod
    def from_params(cls, p):
        """From the node's parameters: model_file (a heat-map model), kappa (the mass threshold; not
        given / NaN: DEFAULT_THRESHOLD), rate_hz. torch runs on one thread."""
        import torch

        torch.set_num_threads(1)
        model = HeatmapModel.load(p["model_file"])
        k = p.get("kappa", float("nan"))
        threshold = DEFAULT_THRESHOLD if k is None or k != k else float(k)
        if not 0.0 <= threshold < 1.0:
            raise ValueError("kappa %r: the lstm estimator's threshold is a heat-map mass in [0, 1)" % (k,))
        return cls(model, threshold, p.get("rate_hz", 100.0))

    def describe(self):
        m = self.model
        return ("lstm heat map %s (%s inputs %s, trained on %s), %d steps of %.0f ms, mass threshold %g"
                % (self.model_id, m.inputs, ",".join(m.meta.get("features", [])),
                   "+".join(m.meta.get("trained_on", [])) or "?", m.history, 1e3 / self.rate_hz, self.threshold))

    def _drop(self, topic, reason, text):
        self.last_error = "%s: %s; ignored" % (topic, text)
        self.last_fault = "%s: %s" % (topic, reason)
        return False

    def on_input(self, topic, msg, now=None):
        if topic == "/world/scene":
            self.scene = SceneSnapshot(msg)
            return True
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        try:
            check_stamp(t, now, topic)
        except InputError as exc:
            return self._drop(topic, INPUT_STATUS_NAMES[exc.status], str(exc))
        if topic == "/gaze/sample":
            point = None
            if msg.valid and self.scene is not None:
                d = msg.direction
                point = gaze_on_table((d.x, d.y, d.z), self.scene.viewer_position, self.scene.viewer_quat)
            self.state.on_gaze(t, point)
        elif topic == "/teleop/controller/joy":
            if len(msg.buttons) < 1:
                return self._drop(topic, "no_trigger", "no buttons[0] (trigger)")
            self.state.on_joy(t, bool(msg.buttons[0]))
        elif topic in ("/teleop/controller/pose", "/world/gripper/pose"):
            pos = _finite_position(msg)
            if pos is None:
                return self._drop(topic, "out_of_range", "a position that is not finite")
            (self.state.on_hand if topic == "/teleop/controller/pose" else self.state.on_gripper)(t, pos)
        else:
            return self._drop(topic, "unknown_topic", "not an input of the lstm estimator")
        return True

    def _refused(self, t, status, text):
        self.last_error = "/gaze/aoi: %s; refused (estimate says input_status %d, no scores)" % (text, status)
        self.last_fault = "/gaze/aoi: " + INPUT_STATUS_NAMES[status]
        k = len(self._intents)
        return Estimate(t, list(self._intents), np.full(k, -np.inf), np.zeros(k), NONE, 0.0, 0, self.threshold,
                        self.model.history / self.rate_hz, self.kind, self.model_id, input_status=status,
                        error=text)

    def estimate(self, msg, now=None):
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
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
            self._layout_key, self._intents, self._n_pick = key, layout.intent_names(), len(layout.pick)
            self.state.history.clear()     # a new scene: a new stream, as the GHMM's window restarts
        sc = self.scene
        n_place = len(self._intents) - self._n_pick
        if sc is None or len(sc.pick) < self._n_pick or len(sc.place) < n_place:
            return self._refused(t, INPUT_BAD_LAYOUT, "the AoI layout has %d pickables and %d place targets, the "
                                 "last /world/scene %s" % (self._n_pick, n_place, "none yet" if sc is None else
                                                           "%d and %d" % (len(sc.pick), len(sc.place))))
        row = self.state.row(t)
        hm = self.model.predict(self.state.window()[None])[0]
        mass, winner = readout(hm, row[GRASP_COLUMN] >= 0.5, sc.pick[:self._n_pick], sc.place[:n_place],
                               self.threshold)
        if not np.all(np.isfinite(mass)):
            self.state.history.clear()
            return self._refused(t, INPUT_OUT_OF_RANGE, "the heat map became non-finite; inputs restarted")
        with np.errstate(divide="ignore"):
            ll = np.log(mass)
        self.last_error = self.last_fault = ""
        return Estimate(t, list(self._intents), ll, mass, winner, float(mass.max()) if len(mass) else 0.0,
                        len(self.state.history), self.threshold, self.model.history / self.rate_hz, self.kind,
                        self.model_id, input_status=INPUT_OK)
