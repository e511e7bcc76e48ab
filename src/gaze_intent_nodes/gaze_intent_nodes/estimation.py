"""The GHMM intent estimator at message level, shared by the node and the fast in-process loop; it
implements the node's estimator interface (gaze_intent_core.learned.api)."""
from gaze_intent_core.intent.estimator import (INPUT_OK, INPUT_STATUS_NAMES, InputError,
                                               IntentEstimator)
from gaze_intent_core.intent.features import KIND_PICKABLE, KIND_PLACE_TARGET
from gaze_intent_core.intent.models import load_model
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.messages.intent import estimate_to_msg
from gaze_intent_nodes.bag.schema import CONTROLLER_JOY, WORLD_SCENE


def step_aoi(estimator, msg, now=None):
    """`estimator.core.step` on AoI message `msg` (the GHMM's and the fused estimator's per-sample
    core); a refused sample sets the estimator's last_error / last_fault for the node's log."""
    est = estimator.core.step(stamp_to_sec(msg.header.stamp), msg.names, msg.kinds, msg.indices,
                              msg.likelihoods, msg.valid, now)
    if est.input_status != INPUT_OK:
        estimator.last_error = ("/gaze/aoi: %s; refused (estimate says input_status %d, no scores)"
                                % (est.error, est.input_status))
        estimator.last_fault = "/gaze/aoi: " + INPUT_STATUS_NAMES[est.input_status]
    return est


class EstimatorCore:
    """The estimator at message level: `on_joy(Joy, now)`, `on_aoi(AoiLikelihoods, out, now) ->
    IntentEstimate`.

    Used by the node and by the in-process loop. `now` is the node's clock in
    seconds (None: no clock, no stamp check). A malformed Joy message is dropped
    (`on_joy` returns False); a refused AoI sample gives an estimate whose
    input_status says why (see intent.estimator). Either way the reason is in
    `last_error` and `last_fault` (topic: reason) for the node to log and count.
    """

    inputs = (CONTROLLER_JOY, WORLD_SCENE)
    extra_params = []

    def __init__(self, model, window_s=0.9, kappa=None, rate_hz=100.0):
        # not given (None / NaN): the κ the model was calibrated with
        if kappa is None or kappa != kappa:
            kappa = float(model.metadata.get("kappa", 0.0))
        self.core = IntentEstimator(model, window_s=window_s, kappa=kappa, rate_hz=rate_hz)
        self.last_error = ""
        self.last_fault = ""
        self._scene_shape = None

    @classmethod
    def from_file(cls, model_file, model_kind=None, window_s=0.9, kappa=None, rate_hz=100.0):
        return cls(load_model(model_file, expect_kind=model_kind), window_s=window_s, kappa=kappa,
                   rate_hz=rate_hz)

    @classmethod
    def from_params(cls, p):
        """The learned.api factory: the node's parameters -> the estimator (ValueError on a bad
        file)."""
        return cls.from_file(p["model_file"], p["model_kind"], window_s=p["window_s"],
                             kappa=p["kappa"], rate_hz=p["rate_hz"])

    @property
    def model(self):
        return self.core.model

    @property
    def kind(self):
        return self.core.model.kind

    @property
    def model_id(self):
        return self.core.model.model_id

    def describe(self):
        m = self.core.model
        return ("model %s (%s, %d HMMs), window %.2f s = last %d valid samples at %g Hz, kappa %g"
                % (m.model_id, m.name, len(m.hmms), self.core.window_s, self.core.window,
                   self.core.rate_hz, self.core.kappa))

    def on_input(self, topic, msg, now=None):
        """learned.api: the Joy states; the scene is only checked (on_scene)."""
        if topic == CONTROLLER_JOY:
            return self.on_joy(msg, now)
        if topic == WORLD_SCENE:
            return self.on_scene(msg)
        return True

    def on_scene(self, msg):
        # the scene tells early whether the model can serve it (the AoI layout decides per sample)
        # (said once per new shape: the scene comes at 100 Hz)
        shape = (sum(o.kind == KIND_PICKABLE for o in msg.objects),
                 sum(o.kind == KIND_PLACE_TARGET for o in msg.objects))
        if shape == self._scene_shape:
            return True
        self._scene_shape = shape
        if self.model.kind == "naive" and shape != (3, 3):
            self.last_error = ("scene %s has %d pickables and %d place targets: the naive model "
                               "serves 3 and 3 "
                               "only (use model_kind semantic)" % (msg.scene_name, *shape))
            self.last_fault = "/world/scene: naive_layout"
            return False
        return True

    @property
    def n_joy(self):
        return self.core.n_joy

    def on_joy(self, msg, now=None):
        if len(msg.buttons) < 1:
            self.last_error = "/teleop/controller/joy: no buttons[0] (trigger); ignored"
            self.last_fault = "/teleop/controller/joy: no_trigger"
            return False
        try:
            self.core.on_joy(stamp_to_sec(msg.header.stamp), bool(msg.buttons[0]), now)
        except InputError as exc:
            self.last_error = "/teleop/controller/joy: %s; ignored" % exc
            self.last_fault = "/teleop/controller/joy: " + INPUT_STATUS_NAMES[exc.status]
            return False
        return True

    def estimate(self, msg, now=None):
        """The Estimate for AoI sample `msg`; input_status != INPUT_OK: refused."""
        return step_aoi(self, msg, now)

    def on_aoi(self, msg, out=None, now=None):
        """The estimate for `msg` as an IntentEstimate (filled into `out` if given)."""
        return estimate_to_msg(self.estimate(msg, now), msg.header, out)
