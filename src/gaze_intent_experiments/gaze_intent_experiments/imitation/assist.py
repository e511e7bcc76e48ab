"""Mode `learned` in the in-process session loop (`closed_loop --modes learned`): what node
imitation_policy and the arbitration node do in the live graph, without ROS.

`learned_mode(models, world, params)` gives the arbitrator of mode learned
(gaze_intent_core.arbitration.learned) and a `LearnedTarget` whose `on_view(t, msg)` takes
each /operator/view image the loop renders: the gaze MDN and the policy run on it with the
gripper's TCP and commanded grasp as the world has them then, and the target they point to
(runtime.target_of) becomes the arbitration's, stamped with the image. The model files are
<models>/imitation/gaze_mdn.npz and <models>/imitation/<kind>_s<seed>.npz.
"""
import os
from typing import Any, Tuple

from gaze_intent_core.arbitration.core import ArbitrationParams
from gaze_intent_core.arbitration.learned import LearnedArbitrator
from gaze_intent_core.imitation.camera import decode_jpeg
from gaze_intent_core.imitation.runtime import PolicyDriver, target_of

VIEW_RATE_HZ = 10.0            # the view the loop renders for the policy (the datasets' rate)


class LearnedTarget:
    """The policy on each view, its target into the arbitrator."""

    def __init__(self, driver: PolicyDriver, world: Any, arbitrator: LearnedArbitrator):
        self.driver, self.world, self.arbitrator = driver, world, arbitrator
        self.targets = 0

    def on_view(self, t: float, msg: Any) -> None:
        """One sensor_msgs/CompressedImage of /operator/view at sim time t."""
        st = self.world.state()
        motion, logit, _ = self.driver.act(decode_jpeg(bytes(msg.data)), st.tcp_position,
                                           st.grasp_command)
        pos, grasp = target_of(self.driver.policy.cfg, st.tcp_position, motion, logit)
        if self.arbitrator.set_learned(t, pos, grasp) is None:
            self.targets += 1


def learned_mode(models: str, world: Any, params: ArbitrationParams, kind: str = "gaze_policy",
                 seed: int = 0) -> Tuple[LearnedArbitrator, LearnedTarget]:
    """The arbitrator of mode learned and the policy that feeds it (module docstring); a model
    file that does not load is a ModelFileError naming the file and the field."""
    import torch

    torch.set_num_threads(1)
    folder = os.path.join(models, "imitation")
    driver = PolicyDriver.load(os.path.join(folder, "gaze_mdn.npz"),
                               os.path.join(folder, "%s_s%d.npz" % (kind, seed)))
    arb = LearnedArbitrator(params)
    return arb, LearnedTarget(driver, world, arb)
