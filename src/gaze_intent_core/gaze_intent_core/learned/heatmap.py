"""The thesis' LSTM goal heat map (seed 001 §2.3, Fig. 2.5) in torch, ROS-free.

Network: LSTM(100) over the last HISTORY input rows -> dense (linear) ->
reshape to C x 7 x 7 -> two stride-2 transposed convolutions -> 28 x 28
logits over the table top (`inputs.cell_centres`); a softmax over the 784
cells makes it a distribution, so its peak, its KL to the label and each
candidate's mass (`candidate_mass`) are read off one map.

Labels (§2.3): a Gaussian blob at the current goal, normalised over the grid:
the pick target's axis in the pick phase, the place disk in the place phase.
SIGMA_M is one cell and a bit (the cylinder's radius is 5 cm, a cell 3.6 x
4.6 cm), so the blob covers the object and little else.

Losses: "mse" as the thesis, on the maps scaled by the number of cells (a
uniform map is 1 everywhere, so the loss is of order one rather than 1e-6);
"ce", the cross-entropy of the prediction under the label, which is
KL(label || prediction) plus a constant and so trains the thesis' KL metric
directly.

Model files (`save` / `load`): one .npz of float32 arrays (the state dict)
plus a `metadata.json` member as a uint8 array, loaded with
allow_pickle=False; every field is checked and an error names the file and
the field.
"""
import json
import os
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike
import torch
from torch import nn

from .inputs import (FEATURES, GRID, HISTORY, INPUT_SETS, TABLE_HALF_X, TABLE_HALF_Y, cell_centres,
                     cell_size, to_cells)
from .npz_file import check_format, write_npz

FORMAT = "gaze_intent_nodes.heatmap"
FORMAT_VERSION = 1
HIDDEN = 100                 # the thesis' LSTM width
CHANNELS = 16                # channels of the 7 x 7 map the dense layer makes
SIGMA_M = 0.04
LOSSES = ("mse", "ce")
META_KEY = "metadata.json"


class HeatmapNet(nn.Module):
    """(B, T, n_in) input rows -> (B, GRID, GRID) logits."""

    def __init__(self, n_in: int, hidden: int = HIDDEN, channels: int = CHANNELS):
        super().__init__()
        self.channels = int(channels)
        self.lstm = nn.LSTM(int(n_in), int(hidden), batch_first=True)
        self.dense = nn.Linear(int(hidden), self.channels * 7 * 7)
        self.up1 = nn.ConvTranspose2d(self.channels, self.channels // 2, 4, stride=2, padding=1)
        self.up2 = nn.ConvTranspose2d(self.channels // 2, 1, 4, stride=2, padding=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        _, (h, _) = self.lstm(x)
        z = self.dense(h[-1]).view(-1, self.channels, 7, 7)
        return self.up2(torch.relu(self.up1(z)))[:, 0]


def log_heatmap(logits: torch.Tensor) -> torch.Tensor:
    """Logits (B, GRID, GRID) -> log of the distribution over the cells."""
    b = logits.shape[0]
    return torch.log_softmax(logits.reshape(b, -1), dim=1).reshape(b, GRID, GRID)


def gaussian_labels(goals_xy: ArrayLike, sigma_m: float = SIGMA_M) -> np.ndarray:
    """(N, 2) goal positions in metres -> (N, GRID, GRID) float32 blobs, each summing to 1."""
    g = np.asarray(goals_xy, dtype=float).reshape(-1, 1, 1, 2)
    d2 = ((cell_centres()[None] - g) ** 2).sum(-1)
    w = np.exp(-0.5 * d2 / sigma_m ** 2)
    return (w / w.sum(axis=(1, 2), keepdims=True)).astype(np.float32)


def loss_fn(logits: torch.Tensor, target: torch.Tensor, kind: str = "mse") -> torch.Tensor:
    """Mean over the batch of the loss between softmax(logits) and the target distributions."""
    logp = log_heatmap(logits)
    if kind == "mse":
        n = GRID * GRID
        return ((n * (logp.exp() - target)) ** 2).mean()
    if kind == "ce":
        return -(target * logp).sum(dim=(1, 2)).mean()
    raise ValueError("loss %r: expected one of %s" % (kind, ", ".join(LOSSES)))


def peak_error_cells(heatmaps: ArrayLike, goals_xy: ArrayLike) -> np.ndarray:
    """(N,) distance from each map's most probable cell centre to its goal, in cells (rows and
    columns
    counted in their own cell sizes)."""
    h = np.asarray(heatmaps).reshape(len(heatmaps), -1)
    k = h.argmax(axis=1)
    peak = np.stack([k // GRID + 0.5, k % GRID + 0.5], axis=1)
    return np.linalg.norm(peak - to_cells(np.asarray(goals_xy, dtype=float)), axis=1)


def kl_divergence(target: ArrayLike, pred: ArrayLike, eps: float = 1e-12) -> np.ndarray:
    """(N,) KL(target || pred) in nats over the grid (the thesis' order: true, then predicted)."""
    p = np.asarray(target, dtype=float).reshape(len(target), -1)
    q = np.asarray(pred, dtype=float).reshape(len(pred), -1)
    return (p * (np.log(p + eps) - np.log(q + eps))).sum(axis=1)


def candidate_masks(centres_xy: ArrayLike, radii: ArrayLike,
                    margin_m: Optional[float] = None) -> np.ndarray:
    """(K, GRID * GRID) float 0/1: the cells whose centre lies within each candidate's radius plus
    `margin_m` (default half a cell diagonal, so even a small object owns the cell it stands
    in)."""
    if margin_m is None:
        margin_m = 0.5 * float(np.hypot(*cell_size()))
    c = np.asarray(centres_xy, dtype=float).reshape(-1, 2)
    r = np.asarray(radii, dtype=float).reshape(-1) + margin_m
    d2 = ((cell_centres()[None] - c[:, None, None, :]) ** 2).sum(-1)
    return (d2 <= (r ** 2)[:, None, None]).reshape(len(c), -1).astype(float)


def candidate_mass(heatmap: ArrayLike, centres_xy: ArrayLike, radii: ArrayLike,
                   margin_m: Optional[float] = None) -> np.ndarray:
    """Each candidate's heat-map mass (`candidate_masks`)."""
    return candidate_masks(centres_xy, radii,
                           margin_m) @ np.asarray(heatmap, dtype=float).reshape(-1)


class HeatmapModel:
    """A trained net with what it was trained on (`meta`); `predict` maps windows to heat maps."""

    def __init__(self, inputs: str = "both", hidden: int = HIDDEN, channels: int = CHANNELS,
                 history: int = HISTORY, seed: int = 0, meta: Optional[dict] = None):
        if inputs not in INPUT_SETS:
            raise ValueError("inputs %r: expected one of %s" % (inputs, ", ".join(INPUT_SETS)))
        self.inputs = inputs
        self.columns = list(INPUT_SETS[inputs])
        self.hidden, self.channels = int(hidden), int(channels)
        self.history, self.seed = int(history), int(seed)
        torch.manual_seed(self.seed)
        self.net = HeatmapNet(len(self.columns), self.hidden, self.channels)
        self.meta = dict(meta or {})
        self.model_id = str(self.meta.get("name", "heatmap"))

    def select(self, windows: ArrayLike) -> torch.Tensor:
        """(B, T, len(FEATURES)) rows -> the model's input columns as a float32 tensor."""
        x = np.asarray(windows, dtype=np.float32)[..., self.columns]
        return torch.from_numpy(np.ascontiguousarray(x))

    @torch.no_grad()
    def predict(self, windows: ArrayLike, batch: int = 4096) -> np.ndarray:
        """(B, T, len(FEATURES)) -> (B, GRID, GRID) heat maps (each sums to 1), float32."""
        self.net.eval()
        out = [log_heatmap(self.net(self.select(windows[i:i + batch]))).exp().numpy()
               for i in range(0, len(windows), batch)]
        return np.concatenate(out) if out else np.zeros((0, GRID, GRID), dtype=np.float32)

    def metadata(self) -> dict:
        meta = dict(self.meta)
        meta.update(format=FORMAT, format_version=FORMAT_VERSION, inputs=self.inputs,
                    features=[FEATURES[i] for i in self.columns], hidden=self.hidden,
                    channels=self.channels, history=self.history, grid=GRID, seed=self.seed,
                    table_half=[TABLE_HALF_X, TABLE_HALF_Y])
        return meta

    def save(self, path: str) -> None:
        arrays = {k: v.detach().cpu().numpy().astype(np.float32) for k,
                  v in self.net.state_dict().items()}
        arrays[META_KEY] = np.frombuffer(json.dumps(self.metadata(), sort_keys=True).encode(),
                                         dtype=np.uint8)
        write_npz(path, arrays)

    @classmethod
    def load(cls, path: str) -> "HeatmapModel":
        """Read and check a model file; ValueError("model file <path>: <field> ...") on anything
        wrong."""
        def fail(problem):
            raise ValueError("model file %s: %s" % (path, problem))
        if not os.path.exists(path):
            raise FileNotFoundError("model file %s does not exist" % path)
        try:
            z = np.load(path, allow_pickle=False)
            arrays = {k: z[k] for k in z.files}
        except Exception as exc:  # noqa: BLE001  (zip / npy errors of every kind: one message)
            fail("not a readable .npz (%s)" % exc)
        if META_KEY not in arrays:
            fail("no %s member" % META_KEY)
        try:
            meta = json.loads(bytes(arrays.pop(META_KEY)).decode())
        except ValueError as exc:
            fail("%s is not JSON (%s)" % (META_KEY, exc))
        check_format(meta, FORMAT, FORMAT_VERSION,
                     lambda field, problem: fail(field + " " + problem))
        for key, want in (("grid", GRID), ("table_half", [TABLE_HALF_X, TABLE_HALF_Y])):
            if meta.get(key) != want:
                fail("%s %r, this code's heat map has %r" % (key, meta.get(key), want))
        if meta.get("inputs") not in INPUT_SETS:
            fail("inputs %r: expected one of %s" % (meta.get("inputs"), ", ".join(INPUT_SETS)))
        cols = [FEATURES[i] for i in INPUT_SETS[meta["inputs"]]]
        if meta.get("features") != cols:
            fail("features %r do not match inputs %r (%r)" % (meta.get("features"), meta["inputs"],
                                                              cols))
        for key in ("hidden", "channels", "history"):
            v = meta.get(key)
            if not isinstance(v, int) or isinstance(v, bool) or not 1 <= v <= 10000:
                fail("%s %r is not a positive integer" % (key, v))
        if meta["channels"] % 2:
            fail("channels %d is not even" % meta["channels"])
        model = cls(meta["inputs"], meta["hidden"], meta["channels"], meta["history"],
                    int(meta.get("seed", 0)), meta)
        state = model.net.state_dict()
        if set(arrays) != set(state):
            fail("tensors %s, expected %s" % (sorted(arrays), sorted(state)))
        for k, v in state.items():
            a = arrays[k]
            if a.dtype != np.float32 or tuple(a.shape) != tuple(v.shape):
                fail("%s is %s %s, expected float32 %s" % (k, a.dtype, tuple(a.shape),
                                                           tuple(v.shape)))
            if not np.all(np.isfinite(a)):
                fail("%s has non-finite values" % k)
        model.net.load_state_dict({k: torch.from_numpy(a.copy()) for k, a in arrays.items()})
        model.net.eval()
        model.model_id = os.path.basename(path)
        return model
