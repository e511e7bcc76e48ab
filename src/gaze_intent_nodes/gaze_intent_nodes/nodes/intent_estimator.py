"""Node `intent_estimator`: GHMM intention estimates from gaze (paper §4).

Subscribes /gaze/aoi (AoiLikelihoods), /teleop/controller/joy (Joy,
buttons[0] = trigger = grasp state) and /world/scene (SceneState, latched);
publishes /intent/estimate (IntentEstimate) for every AoI sample, stamped with
that sample's stamp. It never subscribes /world/trial (ground truth).

Parameters (config/intent_estimator.yaml): model_kind (naive | semantic),
model_file, window_s, kappa. A missing or bad model file, a model of the other
kind, or a scene the model cannot score (naive with n, m != 3) is refused with
a clear error (run_node: exit code 2). The core is
gaze_intent_nodes.intent.estimator; `estimate_to_msg` builds the message so the
fast generator publishes exactly what this node publishes.
"""
from rclpy.node import Node
from sensor_msgs.msg import Joy

from gaze_intent_msgs.msg import AoiLikelihoods, IntentEstimate, SceneState
from gaze_intent_nodes.intent.dataset import stamp_seconds
from gaze_intent_nodes.intent.estimator import IntentEstimator
from gaze_intent_nodes.intent.features import KIND_PICKABLE, KIND_PLACE_TARGET, MODEL_KINDS
from gaze_intent_nodes.intent.models import load_model
from gaze_intent_nodes.nodes.common import run_node
from gaze_intent_nodes.nodes.params import Param, declare_validated, non_negative, one_of, positive
from gaze_intent_nodes.qos import LATCHED, STREAM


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


class IntentEstimatorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("intent_estimator", **kwargs)
        p = declare_validated(self, [
            Param("model_kind", "semantic", "naive | semantic", one_of(*MODEL_KINDS), read_only=True),
            Param("model_file", "models/semantic.npz", "model file written by intent.train",
                  lambda v: None if v else "must name a model file", read_only=True),
            Param("window_s", 0.9, "window Δt in seconds (§4.2)", positive, read_only=True),
            Param("kappa", 0.0, "log-likelihood threshold κ (§4.1)", read_only=True),
        ])
        _ = non_negative  # κ may be negative: log-likelihoods of densities have no sign
        model = load_model(p["model_file"], expect_kind=p["model_kind"])   # raises ValueError on a bad file
        self.core = IntentEstimator(model, window_s=p["window_s"], kappa=p["kappa"])
        self.pub = self.create_publisher(IntentEstimate, "/intent/estimate", STREAM)
        self.create_subscription(AoiLikelihoods, "/gaze/aoi", self.on_aoi, STREAM)
        self.create_subscription(Joy, "/teleop/controller/joy", self.on_joy, STREAM)
        self.create_subscription(SceneState, "/world/scene", self.on_scene, LATCHED)
        self._scene_shape = None
        self.get_logger().info("model %s (%s, %d HMMs), window %.2f s, kappa %g"
                               % (model.model_id, model.name, len(model.hmms), p["window_s"], p["kappa"]))

    def on_joy(self, msg):
        if len(msg.buttons) < 1:
            self.get_logger().warn("/teleop/controller/joy: no buttons[0] (trigger); ignored",
                                   throttle_duration_sec=2.0)
            return
        self.core.on_joy(stamp_seconds(msg.header.stamp), bool(msg.buttons[0]))

    def on_scene(self, msg):
        # the scene tells early whether the model can serve it (the AoI layout decides per sample)
        shape = (sum(o.kind == KIND_PICKABLE for o in msg.objects), sum(o.kind == KIND_PLACE_TARGET for o in msg.objects))
        if shape != self._scene_shape:
            self._scene_shape = shape
            if self.core.model.kind == "naive" and shape != (3, 3):
                self.get_logger().error("scene %s has %d pickables and %d place targets: the naive model "
                                        "serves 3 and 3 only (use model_kind semantic)" % (msg.scene_name, *shape))

    def on_aoi(self, msg):
        try:
            est = self.core.step(stamp_seconds(msg.header.stamp), msg.names, msg.kinds, msg.indices,
                                 msg.likelihoods, msg.valid)
        except ValueError as exc:
            self.get_logger().warn("/gaze/aoi: %s; no estimate" % exc, throttle_duration_sec=2.0)
            return
        self.pub.publish(estimate_to_msg(est, msg.header))


def main(args=None):
    return run_node(IntentEstimatorNode, args)
