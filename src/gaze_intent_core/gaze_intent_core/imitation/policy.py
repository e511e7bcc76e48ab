"""The gaze-cropped behaviour-cloning policy of seed 000 and its whole-image baseline (torch).

Inputs: the operator's view (uint8 RGB (B, H, W, 3)), the gaze points the MDN predicts
(its components' means, pixels), and the gripper's proprioception (TCP position and the
commanded grasp). Output: the TCP velocity command (m/s) and the grasp logit.

- `crop_boxes` / `crops`: windows of `crop` x `crop` pixels centred on the gaze points and
  shifted to lie inside the image at its borders (always full image content); a gaze
  point that is not finite crops the image centre. The seed crops 40 x 40 of 256 x 256;
  here round(40 / 256 * width) of the view's width.
- `GazePolicy` (kind "gaze_policy"): every crop through one shared conv trunk with a
  spatial softmax, its keypoints with the crop's centre (normalised), then two FC
  layers with the proprioception. `views` = 2 crops.
- The baseline (kind "image_policy") is the same network with one view: the whole image
  downscaled (area) to `crop` pixels high.

The MDN's predictions are inputs computed without gradients (`gaze_points`): the policy's
loss never reaches the MDN, as in the seed.

What the policy outputs (`PolicyConfig.action`; imitation.control turns it into commands):
- "velocity": the TCP velocity command over the next `step_s` (VEL_SCALE units), the seed's.
- "chunk": the commanded TCP position at `chunk` times `step_s` apart (world frame,
  POS_SCALE units): an action chunk, followed open loop for `replan_s`.
- "keypose": the commanded TCP position at the next change of the grasp (the press in the
  pick phase, the release in the place phase; world frame, POS_SCALE units) and the grasp
  logit there; the way to it is imitation.control's.

Positions are absolute, not relative to the TCP: a network that has learnt little then
points at the demonstrations' mean pose instead of running away with the TCP.
"""
from dataclasses import dataclass

import cv2
import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from .config import JsonConfig
from .mdn import SpatialSoftmax, to_normalised, to_pixels

VEL_SCALE = 0.3            # m/s: the velocity targets are learnt in this unit
POS_SCALE = 0.3            # m: the position targets (chunk, keypose) are learnt in this unit
PROPRIO = 4                # TCP x, y, z [m] and the commanded grasp (0 / 1)
ACTIONS = ("velocity", "chunk", "keypose")


@dataclass(frozen=True)
class PolicyConfig(JsonConfig):
    """What builds a policy network and says what its output means; saved in its model file."""

    width: int = 160
    height: int = 120
    crop: int = 25
    views: int = 2             # 2: gaze crops; 1: the whole image downscaled (the baseline)
    channels: tuple = (16, 16, 16)
    hidden: int = 64
    action: str = "velocity"   # one of ACTIONS
    chunk: int = 1             # positions per output (chunk); 1 for velocity and keypose
    step_s: float = 0.1        # time between the chunk's positions / of a velocity step [s]
    replan_s: float = 0.1      # the policy runs every replan_s [s] (its control period)

    def __post_init__(self):
        if self.action not in ACTIONS:
            raise ValueError("action %r is not one of %s" % (self.action, ", ".join(ACTIONS)))
        if self.chunk < 1 or (self.action != "chunk" and self.chunk != 1):
            raise ValueError("chunk %r: >= 1, and 1 unless action is chunk" % (self.chunk,))
        if not (self.step_s > 0 and self.replan_s > 0):
            raise ValueError("step_s and replan_s must be > 0 s, got %r, %r"
                             % (self.step_s, self.replan_s))


def crop_boxes(points, width, height, crop):
    """Top-left corners (N, 2) int of crop x crop windows centred on points (N, 2) px, inside
    the image."""
    p = np.asarray(points, float).reshape(-1, 2).copy()
    bad = ~np.isfinite(p).all(axis=1)
    p[bad] = (0.5 * width, 0.5 * height)
    x0 = np.clip(np.round(p[:, 0] - 0.5 * crop), 0, width - crop).astype(int)
    y0 = np.clip(np.round(p[:, 1] - 0.5 * crop), 0, height - crop).astype(int)
    return np.stack([x0, y0], axis=1)


def crops(img, points, crop):
    """uint8 (len(points), crop, crop, 3) windows of one image (H, W, 3) and their centres (px)."""
    h, w = img.shape[:2]
    if crop > min(h, w):
        raise ValueError("crop %d px does not fit a %dx%d image" % (crop, w, h))
    boxes = crop_boxes(points, w, h, crop)
    out = np.stack([img[y:y + crop, x:x + crop] for x, y in boxes])
    return out, boxes + 0.5 * crop


def whole_view(img, crop):
    """The whole image downscaled (area) to crop px high, and its centre."""
    h, w = img.shape[:2]
    small = cv2.resize(img, (max(1, round(w * crop / h)), crop), interpolation=cv2.INTER_AREA)
    return small[None], np.array([[0.5 * w, 0.5 * h]])


class GazePolicy(nn.Module):
    kind = "gaze_policy"

    def __init__(self, cfg: PolicyConfig = PolicyConfig()):
        super().__init__()
        self.cfg = cfg
        chans = (3,) + tuple(cfg.channels)
        layers = []
        for i in range(len(cfg.channels)):
            layers += [nn.Conv2d(chans[i], chans[i + 1], 3, stride=2 if i == 1 else 1, padding=1)]
            if i < len(cfg.channels) - 1:
                layers += [nn.ReLU()]
        self.convs = nn.Sequential(*layers)
        self.softmax = SpatialSoftmax()
        n_in = cfg.views * (2 * chans[-1] + 2) + PROPRIO
        self.fc1 = nn.Linear(n_in, cfg.hidden)
        self.fc2 = nn.Linear(cfg.hidden, 3 * cfg.chunk + 1)

    def forward(self, views, centres, proprio):
        """Map views uint8 (B, V, h, w, 3), centres (B, V, 2) normalised, proprio (B, PROPRIO) ->
        (motion (B, 3 * chunk) in the action's unit, grasp logit (B,))."""
        b, v = views.shape[:2]
        x = views.reshape(b * v, *views.shape[2:]).permute(0, 3, 1, 2)
        x = x.to(torch.float32) / 255.0 - 0.5
        k = self.softmax(self.convs(x)).reshape(b, -1)
        h = F.relu(self.fc1(torch.cat([k, centres.reshape(b, -1).to(torch.float32),
                                       proprio.to(torch.float32)], dim=1)))
        o = self.fc2(h)
        return o[:, :-1], o[:, -1]


class ImagePolicy(GazePolicy):
    """The baseline: the same network on the whole, downscaled image (cfg.views = 1)."""

    kind = "image_policy"


POLICY_KINDS = {"gaze_policy": (GazePolicy, PolicyConfig),
                "image_policy": (ImagePolicy, PolicyConfig)}


def policy_inputs(cfg, img, gaze_px, proprio):
    """One sample's (views, normalised centres, proprio) as numpy: gaze crops or the whole view."""
    if cfg.views == 1:
        v, c = whole_view(img, cfg.crop)
    else:
        v, c = crops(img, np.asarray(gaze_px, float).reshape(-1, 2)[:cfg.views], cfg.crop)
    h, w = img.shape[:2]
    return v, to_normalised(c, w, h), np.asarray(proprio, float)


@torch.no_grad()
def gaze_points(mdn, imgs):
    """The MDN components' means (B, K, 2) in pixels, without gradients (the policy never
    trains the MDN)."""
    mu, _, _, _ = mdn(torch.as_tensor(imgs))
    return to_pixels(mu.numpy().astype(float), mdn.cfg.width, mdn.cfg.height)
