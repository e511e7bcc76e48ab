"""The learnt policy at run time (ROS-free): one view in, the policy's output and its target out.

`PolicyDriver(mdn, policy).act(rgb, tcp, grasp)` runs the MDN on the view, crops (or
downscales) it for the policy and gives the policy's raw output; `target_of` reads that
output as an assistance target: where the policy sends the TCP and the grasp it wants
there (keypose: the keypose; chunk: the chunk's last position; velocity: one step of the
velocity from the TCP). The closed-loop evaluation and the node `imitation_policy` both
drive the policy through these.
"""
from typing import Tuple

import numpy as np
import torch
from numpy.typing import ArrayLike

from . import modelfile
from .mdn import GazeMDN
from .policy import (VEL_SCALE, GazePolicy, PolicyConfig, gaze_points, keypose_of,
                     policy_inputs)


class PolicyDriver:
    """The MDN + a policy: (RGB view, TCP position, grasp) -> (motion, grasp logit, gaze px)."""

    def __init__(self, mdn: GazeMDN, policy: GazePolicy):
        self.mdn, self.policy = mdn, policy

    @classmethod
    def load(cls, mdn_file: str, policy_file: str) -> "PolicyDriver":
        """From model files; a modelfile.ModelFileError names the file and the field, and so
        does a policy made for another image size than the MDN's."""
        mdn, _ = modelfile.load(mdn_file, kind="mdn")
        net, _ = modelfile.load(policy_file)
        if net.kind not in ("gaze_policy", "image_policy"):
            raise modelfile.ModelFileError(policy_file, "kind: %r is not a policy" % net.kind)
        if (net.cfg.width, net.cfg.height) != (mdn.cfg.width, mdn.cfg.height):
            raise modelfile.ModelFileError(
                policy_file, "config: image %dx%d, the MDN %s takes %dx%d"
                % (net.cfg.width, net.cfg.height, mdn_file, mdn.cfg.width, mdn.cfg.height))
        return cls(mdn, net)

    def act(self, rgb: np.ndarray, tcp: ArrayLike,
            grasp: bool) -> Tuple[np.ndarray, float, np.ndarray]:
        """The policy's output for one view (uint8 (H, W, 3)) and the gripper's state."""
        gaze = gaze_points(self.mdn, rgb[None])[0]
        v, c, p = policy_inputs(self.policy.cfg, rgb, gaze,
                                np.concatenate([np.asarray(tcp, float), [1.0 if grasp else 0.0]]))
        with torch.no_grad():
            m, g = self.policy(torch.as_tensor(v[None]), torch.as_tensor(c[None]),
                               torch.as_tensor(p[None]))
        return m.numpy()[0].astype(float), float(g[0]), gaze


def target_of(cfg: PolicyConfig, tcp: ArrayLike, motion: ArrayLike,
              grasp_logit: float) -> Tuple[np.ndarray, bool]:
    """(position, grasp) the policy's output points to (module docstring)."""
    if cfg.action == "velocity":
        pos = np.asarray(tcp, float) + np.asarray(motion, float)[:3] * VEL_SCALE * cfg.step_s
    else:
        pos = keypose_of(cfg, motion)
    return pos, float(grasp_logit) > 0.0
