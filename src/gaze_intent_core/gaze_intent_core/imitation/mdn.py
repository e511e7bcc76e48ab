"""The gaze MDN of seed 000 and its regression baseline (torch).

Both take the operator's view as uint8 RGB (B, H, W, 3) and share one trunk: the image
average-pooled by `pool`, five conv layers, a spatial softmax (each channel's expected
image position, in normalised coordinates -1..1 over the width and the height), then two
fully connected layers. The MDN's last layer gives a K-component bivariate Gaussian
mixture over the image (per component: mean, log sd per axis, correlation rho =
tanh(.), a weight logit); the regression baseline's gives one point.

Coordinates: the networks work in normalised coordinates n = 2 p / size - 1 of the
pixel coordinates p (u right, v down; imitation.camera). `to_pixels` / `to_normalised`
convert; `mixture_density_map` evaluates the mixture on pixel centres as a saliency map.
"""
import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np
import torch
from numpy.typing import ArrayLike
from torch import nn
from torch.nn import functional as F

from .config import JsonConfig

LOG_2PI = math.log(2.0 * math.pi)


@dataclass(frozen=True)
class NetConfig(JsonConfig):
    """What builds a network; saved in its model file."""

    width: int = 160              # input image size [px]
    height: int = 120
    pool: int = 4                 # average pooling of the input before the convs (a 2-core budget)
    channels: tuple = (16, 16, 16, 16, 16)
    hidden: int = 64
    components: int = 2           # MDN only
    min_log_sigma: float = -5.0   # sd >= exp(-5) of the half-width: a fraction of a pixel


class SpatialSoftmax(nn.Module):
    """(B, C, h, w) -> (B, 2C): per channel the softmax-weighted mean (x, y) in -1..1."""

    def forward(self, f: torch.Tensor) -> torch.Tensor:
        b, c, h, w = f.shape
        p = F.softmax(f.reshape(b, c, h * w), dim=-1).reshape(b, c, h, w)
        xs = torch.linspace(-1.0 + 1.0 / w, 1.0 - 1.0 / w, w, dtype=f.dtype)
        ys = torch.linspace(-1.0 + 1.0 / h, 1.0 - 1.0 / h, h, dtype=f.dtype)
        x = (p.sum(dim=2) * xs).sum(dim=-1)
        y = (p.sum(dim=3) * ys).sum(dim=-1)
        return torch.cat([x, y], dim=1)


class Trunk(nn.Module):
    """Image -> spatial-softmax keypoints (B, 2 * channels[-1])."""

    def __init__(self, cfg: NetConfig):
        super().__init__()
        chans = (3,) + tuple(cfg.channels)
        layers = []
        for i in range(len(cfg.channels)):
            k, s = (5, 2) if i == 0 else (3, 1)
            layers += [nn.Conv2d(chans[i], chans[i + 1], k, stride=s, padding=k // 2)]
            if i < len(cfg.channels) - 1:
                layers += [nn.ReLU()]
        self.pool = int(cfg.pool)
        self.convs = nn.Sequential(*layers)
        self.softmax = SpatialSoftmax()
        self.out_features = 2 * chans[-1]

    def forward(self, img: torch.Tensor) -> torch.Tensor:
        x = img.permute(0, 3, 1, 2).to(torch.float32) / 255.0 - 0.5
        if self.pool > 1:
            x = F.avg_pool2d(x, self.pool)
        return self.softmax(self.convs(x))


class GazeMDN(nn.Module):
    """Image -> mixture (mu (B, K, 2), log_sigma (B, K, 2), rho (B, K), log_weight (B, K)),
    normalised coordinates."""

    kind = "mdn"

    def __init__(self, cfg: NetConfig = NetConfig()):
        super().__init__()
        self.cfg = cfg
        self.trunk = Trunk(cfg)
        self.fc1 = nn.Linear(self.trunk.out_features, cfg.hidden)
        self.fc2 = nn.Linear(cfg.hidden, 6 * cfg.components)

    def forward(self, img: torch.Tensor) -> Tuple[torch.Tensor, ...]:
        k = self.cfg.components
        o = self.fc2(F.relu(self.fc1(self.trunk(img)))).reshape(-1, k, 6)
        mu = o[..., 0:2]
        # - 2: an untrained network starts at sd ~ 0.14 of the half-size
        log_sigma = torch.clamp(o[..., 2:4] - 2.0, min=self.cfg.min_log_sigma)
        rho = 0.95 * torch.tanh(o[..., 4])
        log_w = F.log_softmax(o[..., 5], dim=-1)
        return mu, log_sigma, rho, log_w


class GazeRegressor(nn.Module):
    """The regression-MLP baseline: the same trunk and two FC layers to one point (B, 2)."""

    kind = "regression"

    def __init__(self, cfg: NetConfig = NetConfig()):
        super().__init__()
        self.cfg = cfg
        self.trunk = Trunk(cfg)
        self.fc1 = nn.Linear(self.trunk.out_features, cfg.hidden)
        self.fc2 = nn.Linear(cfg.hidden, 2)

    def forward(self, img: torch.Tensor) -> torch.Tensor:
        return self.fc2(F.relu(self.fc1(self.trunk(img))))


def mixture_log_prob(x: torch.Tensor, mu: torch.Tensor, log_sigma: torch.Tensor,
                     rho: torch.Tensor, log_w: torch.Tensor) -> torch.Tensor:
    """The log density log p(x) (B,) of points x (B, 2) under the bivariate mixtures (torch)."""
    d = (x[:, None, :] - mu) / torch.exp(log_sigma)              # (B, K, 2)
    one_m = 1.0 - rho * rho
    z = d[..., 0] ** 2 + d[..., 1] ** 2 - 2.0 * rho * d[..., 0] * d[..., 1]
    log_n = -LOG_2PI - log_sigma.sum(dim=-1) - 0.5 * torch.log(one_m) - 0.5 * z / one_m
    return torch.logsumexp(log_w + log_n, dim=-1)


def to_normalised(px: ArrayLike, width: float, height: float) -> np.ndarray:
    """Pixel coordinates (..., 2) -> normalised -1..1."""
    return 2.0 * np.asarray(px, float) / np.array([width, height], float) - 1.0


def to_pixels(n: ArrayLike, width: float, height: float) -> np.ndarray:
    """Normalised coordinates (..., 2) -> pixels."""
    return 0.5 * (np.asarray(n, float) + 1.0) * np.array([width, height], float)


def mixture_density_map(mu: ArrayLike, log_sigma: ArrayLike, rho: ArrayLike, log_w: ArrayLike,
                        width: int, height: int,
                        grid: Optional[Tuple[int, int]] = None) -> np.ndarray:
    """The mixture's density on pixel centres of a (height, width) image (numpy, one mixture:
    mu (K, 2), log_sigma (K, 2), rho (K,), log_w (K,) in normalised coordinates); `grid`
    (gh, gw) evaluates on a coarser grid of the same image instead."""
    gh, gw = grid or (height, width)
    u = (np.arange(gw) + 0.5) * width / gw
    v = (np.arange(gh) + 0.5) * height / gh
    pts = to_normalised(np.stack(np.meshgrid(u, v), axis=-1).reshape(-1, 2), width, height)
    per_point = (torch.as_tensor(np.asarray(a, float))[None].expand(len(pts), *np.shape(a))
                 for a in (mu, log_sigma, rho, log_w))
    lp = mixture_log_prob(torch.as_tensor(pts, dtype=torch.float64), *per_point)
    return np.exp(lp.numpy()).reshape(gh, gw)
