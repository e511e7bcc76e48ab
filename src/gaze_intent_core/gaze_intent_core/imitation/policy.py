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

How a keypose is read out of the network (`PolicyConfig.head`; `head_loss` trains it,
`keypose_of` reads it):
- "regress": the position itself, learnt by squared error. Unsure between cylinders it
  lands between them (the mean is the squared error's optimum).
- "mdn": a mixture of `components` axis-aligned 3-D Gaussians over the keypose (weight
  logits, means, log sd), learnt by its negative log-likelihood; read out as the most
  likely component's mean, so an unsure network names one candidate instead of a mean.
  `init_head` starts the means at the k-means centres of the training keyposes: from one
  common start the components stay together and fit one broad Gaussian at the mean, the
  regression's answer.
- "grid": a classification over square cells of `grid_cell` m on the table (x, y from
  `grid_lo`, `grid_n` cells) with an offset per cell (x, y within the cell, and the height),
  learnt by the cross-entropy of the keypose's cell and the squared error of that cell's
  offset; read out in the 3 x 3 cells whose summed probability is the highest: their
  centres + offsets averaged by their probabilities. No candidate list: the cells cover the
  table, and the average never reaches beyond one cell around the best (a keypose on a
  cell corner spreads its probability over four cells; the window collects them).
"""
import math
from dataclasses import dataclass
from typing import Tuple

import cv2
import numpy as np
import torch
from numpy.typing import ArrayLike
from torch import nn
from torch.nn import functional as F

from .config import JsonConfig
from .mdn import SpatialSoftmax, to_normalised, to_pixels

VEL_SCALE = 0.3            # m/s: the velocity targets are learnt in this unit
POS_SCALE = 0.3            # m: the position targets (chunk, keypose) are learnt in this unit
PROPRIO = 4                # TCP x, y, z [m] and the commanded grasp (0 / 1)
ACTIONS = ("velocity", "chunk", "keypose")
HEADS = ("regress", "mdn", "grid")
MIN_SD = 0.005             # POS_SCALE units (1.5 mm): the mixture's sd floor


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
    head: str = "regress"      # one of HEADS (module docstring); mdn and grid: keypose only
    components: int = 1        # mdn: the mixture's components
    grid_lo: tuple = (-0.6, -0.7)   # grid: the corner (x, y) [m] of its first cell
    grid_n: tuple = (24, 28)        # grid: cells along x, y
    grid_cell: float = 0.05         # grid: the cells' side [m]

    def __post_init__(self):
        if self.action not in ACTIONS:
            raise ValueError("action %r is not one of %s" % (self.action, ", ".join(ACTIONS)))
        if self.chunk < 1 or (self.action != "chunk" and self.chunk != 1):
            raise ValueError("chunk %r: >= 1, and 1 unless action is chunk" % (self.chunk,))
        if not (self.step_s > 0 and self.replan_s > 0):
            raise ValueError("step_s and replan_s must be > 0 s, got %r, %r"
                             % (self.step_s, self.replan_s))
        if self.head not in HEADS:
            raise ValueError("head %r is not one of %s" % (self.head, ", ".join(HEADS)))
        if self.head != "regress" and self.action != "keypose":
            raise ValueError("head %r needs action keypose, got %r" % (self.head, self.action))
        if self.components < 1 or (self.head != "mdn" and self.components != 1):
            raise ValueError("components %r: >= 1, and 1 unless head is mdn" % (self.components,))
        if (len(self.grid_lo) != 2 or len(self.grid_n) != 2 or min(self.grid_n) < 1
                or not self.grid_cell > 0):
            raise ValueError("grid: grid_lo (x, y), grid_n (>= 1, >= 1) and grid_cell > 0 m, "
                             "got %r, %r, %r" % (self.grid_lo, self.grid_n, self.grid_cell))

    @property
    def outputs(self) -> int:
        """Values of the network's motion output (its last layer less the grasp logit)."""
        if self.head == "mdn":
            return 7 * self.components
        if self.head == "grid":
            return 4 * self.grid_n[0] * self.grid_n[1]
        return 3 * self.chunk


def crop_boxes(points: ArrayLike, width: int, height: int, crop: int) -> np.ndarray:
    """Top-left corners (N, 2) int of crop x crop windows centred on points (N, 2) px, inside
    the image."""
    p = np.asarray(points, float).reshape(-1, 2).copy()
    bad = ~np.isfinite(p).all(axis=1)
    p[bad] = (0.5 * width, 0.5 * height)
    x0 = np.clip(np.round(p[:, 0] - 0.5 * crop), 0, width - crop).astype(int)
    y0 = np.clip(np.round(p[:, 1] - 0.5 * crop), 0, height - crop).astype(int)
    return np.stack([x0, y0], axis=1)


def crops(img: np.ndarray, points: ArrayLike, crop: int) -> Tuple[np.ndarray, np.ndarray]:
    """uint8 (len(points), crop, crop, 3) windows of one image (H, W, 3) and their centres (px)."""
    h, w = img.shape[:2]
    if crop > min(h, w):
        raise ValueError("crop %d px does not fit a %dx%d image" % (crop, w, h))
    boxes = crop_boxes(points, w, h, crop)
    out = np.stack([img[y:y + crop, x:x + crop] for x, y in boxes])
    return out, boxes + 0.5 * crop


def whole_view(img: np.ndarray, crop: int) -> Tuple[np.ndarray, np.ndarray]:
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
        self.fc2 = nn.Linear(cfg.hidden, cfg.outputs + 1)

    def forward(self, views: torch.Tensor, centres: torch.Tensor,
                proprio: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        """Map views uint8 (B, V, h, w, 3), centres (B, V, 2) normalised, proprio (B, PROPRIO) ->
        (motion (B, cfg.outputs): the action's unit or the head's parameters, grasp logit (B,))."""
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


def policy_inputs(cfg: PolicyConfig, img: np.ndarray, gaze_px: ArrayLike,
                  proprio: ArrayLike) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One sample's (views, normalised centres, proprio) as numpy: gaze crops or the whole view."""
    if cfg.views == 1:
        v, c = whole_view(img, cfg.crop)
    else:
        v, c = crops(img, np.asarray(gaze_px, float).reshape(-1, 2)[:cfg.views], cfg.crop)
    h, w = img.shape[:2]
    return v, to_normalised(c, w, h), np.asarray(proprio, float)


@torch.no_grad()
def gaze_points(mdn: nn.Module, imgs: np.ndarray) -> np.ndarray:
    """The MDN components' means (B, K, 2) in pixels, without gradients (the policy never
    trains the MDN)."""
    mu, _, _, _ = mdn(torch.as_tensor(imgs))
    return to_pixels(mu.numpy().astype(float), mdn.cfg.width, mdn.cfg.height)


def _mixture(cfg: PolicyConfig, out: torch.Tensor):
    """The mdn head's (log weights (B, K), means (B, K, 3), sds (B, K, 3)), POS_SCALE units."""
    k = cfg.components
    logw = F.log_softmax(out[:, :k], dim=1)
    mu = out[:, k:4 * k].reshape(-1, k, 3)
    sd = F.softplus(out[:, 4 * k:].reshape(-1, k, 3)) + MIN_SD
    return logw, mu, sd


def _grid(cfg: PolicyConfig, out: torch.Tensor):
    """The grid head's (cell logits (B, N), offsets (B, N, 3)); cell i = ix * grid_n[1] + iy."""
    n = cfg.grid_n[0] * cfg.grid_n[1]
    return out[:, :n], out[:, n:].reshape(-1, n, 3)


def grid_cells(cfg: PolicyConfig, xy: ArrayLike) -> np.ndarray:
    """The grid cell index (N,) of points (N, 2) [m], clipped onto the grid."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    ij = np.floor((xy - np.asarray(cfg.grid_lo)) / cfg.grid_cell).astype(int)
    ij = np.clip(ij, 0, np.asarray(cfg.grid_n) - 1)
    return ij[:, 0] * cfg.grid_n[1] + ij[:, 1]


def grid_centres(cfg: PolicyConfig, cells: ArrayLike) -> np.ndarray:
    """The centres (N, 2) [m] of grid cells (N,)."""
    cells = np.asarray(cells, int).reshape(-1)
    ij = np.stack([cells // cfg.grid_n[1], cells % cfg.grid_n[1]], axis=1)
    return np.asarray(cfg.grid_lo) + (ij + 0.5) * cfg.grid_cell


def init_head(net: GazePolicy, targets: ArrayLike, seed: int = 0) -> None:
    """Start the mdn head's means at the k-means centres of the targets (N, 3, POS_SCALE units;
    k-means++ seeding, 20 Lloyd steps); other heads are left as built."""
    cfg = net.cfg
    if cfg.head != "mdn":
        return
    t = np.asarray(targets, float).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    c = t[[int(rng.integers(len(t)))]]
    while len(c) < cfg.components:
        d2 = np.min(((t[:, None] - c[None]) ** 2).sum(axis=2), axis=1)
        p = d2 / d2.sum() if d2.sum() > 0 else None
        c = np.vstack([c, t[rng.choice(len(t), p=p)]])
    for _ in range(20):
        near = np.argmin(((t[:, None] - c[None]) ** 2).sum(axis=2), axis=1)
        c = np.stack([t[near == j].mean(axis=0) if np.any(near == j) else c[j]
                      for j in range(len(c))])
    k = cfg.components
    with torch.no_grad():
        net.fc2.weight[k:4 * k] *= 0.1
        net.fc2.bias[k:4 * k] = torch.as_tensor(c.reshape(-1), dtype=torch.float32)


def head_loss(cfg: PolicyConfig, out: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The mean loss of the motion output `out` (B, cfg.outputs) against the targets (B, 3 *
    chunk) in the action's unit (a keypose in POS_SCALE units) for the config's head."""
    if cfg.head == "mdn":
        logw, mu, sd = _mixture(cfg, out)
        z = (target[:, None, :] - mu) / sd
        logp = (-0.5 * z ** 2 - torch.log(sd) - 0.5 * math.log(2 * math.pi)).sum(dim=2)
        return -torch.logsumexp(logw + logp, dim=1).mean()
    if cfg.head == "grid":
        logits, offs = _grid(cfg, out)
        xyz = target.detach().numpy() * POS_SCALE
        cells = grid_cells(cfg, xyz[:, :2])
        within = (xyz[:, :2] - grid_centres(cfg, cells)) / cfg.grid_cell
        want = torch.as_tensor(np.concatenate([within, xyz[:, 2:] / POS_SCALE], axis=1),
                               dtype=torch.float32)
        idx = torch.as_tensor(cells)
        got = offs[torch.arange(len(idx)), idx]
        return F.cross_entropy(logits, idx) + F.mse_loss(got, want)
    return F.mse_loss(out, target)


def keypose_of(cfg: PolicyConfig, motion: ArrayLike) -> np.ndarray:
    """The position [m] (3,) one motion output (cfg.outputs,) of a position action points to:
    the chunk's last position, the keypose, the mixture's most likely mean or the grid's best
    3 x 3 cells (module docstring)."""
    out = torch.as_tensor(np.asarray(motion, np.float32).reshape(1, -1))
    if cfg.head == "mdn":
        logw, mu, _ = _mixture(cfg, out)
        return mu[0, int(torch.argmax(logw[0]))].numpy().astype(float) * POS_SCALE
    if cfg.head == "grid":
        logits, offs = _grid(cfg, out)
        p = torch.softmax(logits[0].double(), dim=0).numpy().reshape(cfg.grid_n)
        pad, (nx, ny) = np.pad(p, 1), p.shape
        pooled = sum(pad[i:i + nx, j:j + ny] for i in range(3) for j in range(3))
        ix, iy = np.unravel_index(int(np.argmax(pooled)), p.shape)
        cells = np.array([a * cfg.grid_n[1] + b
                          for a in range(max(0, ix - 1), min(p.shape[0], ix + 2))
                          for b in range(max(0, iy - 1), min(p.shape[1], iy + 2))])
        w = p.reshape(-1)[cells] / p.reshape(-1)[cells].sum()
        off = offs[0, cells].numpy().astype(float)
        xy = w @ (grid_centres(cfg, cells) + off[:, :2] * cfg.grid_cell)
        return np.array([xy[0], xy[1], float(w @ off[:, 2]) * POS_SCALE])
    return out.numpy().reshape(-1, 3)[-1].astype(float) * POS_SCALE
