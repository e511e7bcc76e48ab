"""The intent estimator at message level, shared by the node and the fast in-process loop."""
from gaze_intent_core.intent.estimator import INPUT_OK, INPUT_STATUS_NAMES, InputError, IntentEstimator
from gaze_intent_core.intent.models import load_model
from gaze_intent_nodes.common import stamp_to_sec
from gaze_intent_nodes.messages.intent import estimate_to_msg


class EstimatorCore:
    """The estimator at message level: `on_joy(Joy, now)`, `on_aoi(AoiLikelihoods, out, now) -> IntentEstimate`.

    Used by the node and by the in-process loop. `now` is the node's clock in
    seconds (None: no clock, no stamp check). A malformed Joy message is dropped
    (`on_joy` returns False); a refused AoI sample gives an estimate whose
    input_status says why (see intent.estimator). Either way the reason is in
    `last_error` and `last_fault` (topic: reason) for the node to log and count.
    """

    def __init__(self, model, window_s=0.9, kappa=None, rate_hz=100.0):
        if kappa is None or kappa != kappa:   # not given (None / NaN): the κ the model was calibrated with
            kappa = float(model.metadata.get("kappa", 0.0))
        self.core = IntentEstimator(model, window_s=window_s, kappa=kappa, rate_hz=rate_hz)
        self.last_error = ""
        self.last_fault = ""

    @classmethod
    def from_file(cls, model_file, model_kind=None, window_s=0.9, kappa=None, rate_hz=100.0):
        return cls(load_model(model_file, expect_kind=model_kind), window_s=window_s, kappa=kappa,
                   rate_hz=rate_hz)

    @property
    def model(self):
        return self.core.model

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

    def on_aoi(self, msg, out=None, now=None):
        """The estimate for `msg` (filled into `out` if given); input_status != INPUT_OK: refused."""
        est = self.core.step(stamp_to_sec(msg.header.stamp), msg.names, msg.kinds, msg.indices,
                             msg.likelihoods, msg.valid, now)
        if est.input_status != INPUT_OK:
            self.last_error = "/gaze/aoi: %s; refused (estimate says input_status %d, no scores)" % (
                est.error, est.input_status)
            self.last_fault = "/gaze/aoi: " + INPUT_STATUS_NAMES[est.input_status]
        return estimate_to_msg(est, msg.header, out)
