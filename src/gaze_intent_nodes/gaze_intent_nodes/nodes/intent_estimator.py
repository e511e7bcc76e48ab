"""Node `intent_estimator`: GHMM intention estimates from gaze (paper §4).

Subscribes /gaze/aoi (AoiLikelihoods), /teleop/controller/joy (Joy,
buttons[0] = trigger = grasp state) and /world/scene (SceneState, latched);
publishes /intent/estimate (IntentEstimate) for every AoI sample, stamped with
that sample's stamp. It never subscribes /world/trial (ground truth).

Parameters (config/intent_estimator.yaml): model_kind (naive | semantic),
model_file, window_s, rate_hz, kappa. The window is the last
W = round(window_s x rate_hz) valid AoI samples (invalid ones are skipped and
not counted; fewer before W have arrived), rate_hz the eye-tracker rate
(config/eye_tracker.yaml, 100 Hz); see gaze_intent_nodes.intent.features.
A missing or bad model file, a model of the other
kind, or a scene the model cannot score (naive with n, m != 3) is refused with
a clear error (run_node: exit code 2). The core is
gaze_intent_nodes.intent.estimator; `EstimatorCore` is its message-level adapter
(Joy / AoiLikelihoods in, IntentEstimate out) shared by this node and the fast
in-process loop (datagen.loop), so both run one code path.

QoS of /intent/estimate (ESTIMATE_QOS): STREAM plus a 50 ms deadline and
automatic liveliness with a 100 ms lease. The estimator publishes at the AoI
rate (100 Hz), so a subscriber that requests the same deadline (arbitration)
is told within 50 ms when the stream stops, and at once when the publisher
goes away, and can fall back to teleoperation. Subscribers that request
nothing (the recorder) stay compatible.
"""
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import LivelinessPolicy, QoSProfile
from sensor_msgs.msg import Joy

from gaze_intent_msgs.msg import AoiLikelihoods, IntentEstimate, SceneState
from gaze_intent_nodes.intent.dataset import stamp_seconds
from gaze_intent_nodes.intent.estimator import IntentEstimator
from gaze_intent_nodes.intent.features import KIND_PICKABLE, KIND_PLACE_TARGET, MODEL_KINDS
from gaze_intent_nodes.intent.models import load_model
from gaze_intent_nodes.nodes.common import run_node
from gaze_intent_nodes.nodes.params import Param, declare_validated, non_negative, one_of, positive
from gaze_intent_nodes.qos import LATCHED, STREAM


ESTIMATE_DEADLINE_S = 0.05
ESTIMATE_LEASE_S = 0.1
ESTIMATE_QOS = QoSProfile(history=STREAM.history, depth=STREAM.depth, reliability=STREAM.reliability,
                          durability=STREAM.durability, deadline=Duration(seconds=ESTIMATE_DEADLINE_S),
                          liveliness=LivelinessPolicy.AUTOMATIC,
                          liveliness_lease_duration=Duration(seconds=ESTIMATE_LEASE_S))


def estimate_to_msg(est, header):
    """Estimate (intent.estimator) -> IntentEstimate with the AoI sample's header."""
    return IntentEstimate(
        header=header,
        intent_names=list(est.intent_names),
        log_likelihoods=[float(v) for v in est.log_likelihoods],
        probabilities=[float(v) for v in est.probabilities],
        winner=int(est.winner), winner_name=est.winner_name, confident=est.winner != IntentEstimate.NONE,
        confidence=float(est.confidence), kappa=float(est.kappa), window_s=float(est.window_s),
        window_samples=int(est.window_samples), model_kind=est.model_kind, model_id=est.model_id)


class EstimatorCore:
    """The estimator at message level: `on_joy(Joy)`, `on_aoi(AoiLikelihoods) -> IntentEstimate | None`.

    Used by the node and by the in-process loop. A malformed message is ignored
    (`on_joy` returns False; `on_aoi` returns None and keeps the reason in
    `last_error`), as the node logs it.
    """

    def __init__(self, model, window_s=0.9, kappa=0.0, rate_hz=100.0):
        self.core = IntentEstimator(model, window_s=window_s, kappa=kappa, rate_hz=rate_hz)
        self.last_error = ""

    @classmethod
    def from_file(cls, model_file, model_kind=None, window_s=0.9, kappa=0.0, rate_hz=100.0):
        return cls(load_model(model_file, expect_kind=model_kind), window_s=window_s, kappa=kappa,
                   rate_hz=rate_hz)

    @property
    def model(self):
        return self.core.model

    @property
    def n_joy(self):
        return self.core.n_joy

    def on_joy(self, msg):
        if len(msg.buttons) < 1:
            self.last_error = "/teleop/controller/joy: no buttons[0] (trigger); ignored"
            return False
        self.core.on_joy(stamp_seconds(msg.header.stamp), bool(msg.buttons[0]))
        return True

    def on_aoi(self, msg):
        try:
            est = self.core.step(stamp_seconds(msg.header.stamp), msg.names, msg.kinds, msg.indices,
                                 msg.likelihoods, msg.valid)
        except ValueError as exc:
            self.last_error = "/gaze/aoi: %s; no estimate" % exc
            return None
        return estimate_to_msg(est, msg.header)


class IntentEstimatorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("intent_estimator", **kwargs)
        p = declare_validated(self, [
            Param("model_kind", "semantic", "naive | semantic", one_of(*MODEL_KINDS), read_only=True),
            Param("model_file", "models/semantic.npz", "model file written by intent.train",
                  lambda v: None if v else "must name a model file", read_only=True),
            Param("window_s", 0.9, "window Δt in seconds (§4.2): W = round(window_s × rate_hz) valid samples",
                  positive, read_only=True),
            Param("rate_hz", 100.0, "eye-tracker AoI rate in Hz (config/eye_tracker.yaml rate_hz)",
                  positive, read_only=True),
            Param("kappa", 0.0, "log-likelihood threshold κ (§4.1)", read_only=True),
        ])
        _ = non_negative  # κ may be negative: log-likelihoods of densities have no sign
        model = load_model(p["model_file"], expect_kind=p["model_kind"])   # raises ValueError on a bad file
        self.core = EstimatorCore(model, window_s=p["window_s"], kappa=p["kappa"], rate_hz=p["rate_hz"])
        self.pub = self.create_publisher(IntentEstimate, "/intent/estimate", ESTIMATE_QOS)
        self.create_subscription(AoiLikelihoods, "/gaze/aoi", self.on_aoi, STREAM)
        self.create_subscription(Joy, "/teleop/controller/joy", self.on_joy, STREAM)
        self.create_subscription(SceneState, "/world/scene", self.on_scene, LATCHED)
        self._scene_shape = None
        self.get_logger().info("model %s (%s, %d HMMs), window %.2f s = last %d valid samples at %g Hz, kappa %g"
                               % (model.model_id, model.name, len(model.hmms), p["window_s"],
                                  self.core.core.window, p["rate_hz"], p["kappa"]))

    def on_joy(self, msg):
        if not self.core.on_joy(msg):
            self.get_logger().warn(self.core.last_error, throttle_duration_sec=2.0)

    def on_scene(self, msg):
        # the scene tells early whether the model can serve it (the AoI layout decides per sample)
        shape = (sum(o.kind == KIND_PICKABLE for o in msg.objects), sum(o.kind == KIND_PLACE_TARGET for o in msg.objects))
        if shape != self._scene_shape:
            self._scene_shape = shape
            if self.core.model.kind == "naive" and shape != (3, 3):
                self.get_logger().error("scene %s has %d pickables and %d place targets: the naive model "
                                        "serves 3 and 3 only (use model_kind semantic)" % (msg.scene_name, *shape))

    def on_aoi(self, msg):
        out = self.core.on_aoi(msg)
        if out is None:
            self.get_logger().warn(self.core.last_error, throttle_duration_sec=2.0)
            return
        self.pub.publish(out)


def main(args=None):
    return run_node(IntentEstimatorNode, args)
