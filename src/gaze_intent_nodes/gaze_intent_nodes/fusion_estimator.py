"""intent_estimator's model_kind `fused`: the message-level estimator
(gaze_intent_core.learned.api)
around the ROS-free `learned.fusion_estimator.FusedCore`.

Inputs besides /gaze/aoi: the controller trigger (Joy buttons[0]), the
controller pose (the operator's hand, world frame) and the scene (latched; the
candidates of each trial id). Extra parameter `prior_file`: an operator prior
(`learned.prior`), '' for a uniform prior. A bad fusion model, GHMM or prior
file is refused at start-up naming the file and the field (ValueError: the
node exits with code 2); a malformed input message is dropped and counted, a
refused AoI sample gets an estimate with its input_status and no scores.
"""
import numpy as np

from gaze_intent_core.intent.estimator import INPUT_STATUS_NAMES, InputError
from gaze_intent_core.learned.fusion_estimator import load_fused
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.bag.schema import CONTROLLER_JOY, CONTROLLER_POSE, WORLD_SCENE
from gaze_intent_nodes.estimation import step_aoi
from gaze_intent_nodes.params import Param


class FusedEstimator:
    """The intent_estimator node's estimator for model_kind `fused` (learned.api protocol)."""

    kind = "fused"
    inputs = (CONTROLLER_JOY, CONTROLLER_POSE, WORLD_SCENE)
    extra_params = [Param("prior_file", "", "operator prior file (learned.prior .npz); '' = "
                                            "uniform prior",
                          lambda v: None, read_only=True)]

    def __init__(self, core):
        self.core = core
        self.model_id = core.model_id
        self.last_error = ""
        self.last_fault = ""

    @property
    def scene(self):
        return self.core.scene

    @classmethod
    def from_params(cls, p):
        kappa = p.get("kappa")
        return cls(load_fused(p["model_file"], p.get("prior_file", ""), window_s=p.get("window_s"),
                              rate_hz=p.get("rate_hz", 100.0), kappa=kappa))

    def _drop(self, topic, reason, text):
        self.last_error = "%s: %s; ignored" % (topic, text)
        self.last_fault = "%s: %s" % (topic, reason)
        return False

    def on_input(self, topic, msg, now=None):
        """Buffer one Joy / pose / scene message; False (last_error, last_fault set) if dropped."""
        try:
            if topic == CONTROLLER_JOY:
                if len(msg.buttons) < 1:
                    return self._drop(topic, "no_trigger", "no buttons[0] (trigger)")
                self.core.on_joy(stamp_to_sec(msg.header.stamp), bool(msg.buttons[0]), now)
            elif topic == CONTROLLER_POSE:
                p = msg.pose.position
                xyz = np.array([p.x, p.y, p.z], float)
                if not np.isfinite(xyz).all():
                    return self._drop(topic, "not_finite",
                                      "position %s is not finite" % xyz.tolist())
                self.core.on_hand(stamp_to_sec(msg.header.stamp), xyz)
            elif topic == WORLD_SCENE:
                self.core.on_scene(msg)
            else:
                return self._drop(topic, "unknown_topic", "not an input of the fused estimator")
        except InputError as exc:
            return self._drop(topic, INPUT_STATUS_NAMES[exc.status], str(exc))
        return True

    def estimate(self, msg, now=None):
        """The Estimate of one AoI message (ROS-free)."""
        return step_aoi(self, msg, now)

    def describe(self):
        f = self.core.fusion
        return ("fused model %s: GHMM %s at %.2f s, AoI window %.2f s, hand horizon %.2f s, "
                "distance cap %s m, weights %s, kappa %.3f, prior %s"
                % (self.model_id, f.gaze_model, self.core.window_s, f.aoi_window_s, f.horizon_s,
                   f.distance_cap_m, np.round(f.weights, 3).tolist(), self.core.kappa,
                   "operator %s (%d trials)" % (self.core.prior.operator, self.core.prior.n_trials)
                   if self.core.prior.gmm is not None else "uniform"))
